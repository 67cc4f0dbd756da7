//! `wavepath gen`: procedural meshes written as OBJ files.

use anyhow::{Result, bail};
use clap::Subcommand;
use std::path::{Path, PathBuf};

/// The meshes `wavepath gen` generates.
#[derive(Subcommand)]
pub enum GenCommand {
    /// A geodesic sphere: the icosahedron subdivided LEVELS times (20·4^LEVELS triangles).
    Icosphere(IcosphereArgs),
    /// A UV sphere with a displaced radius, 2·U·(V−1) triangles: with the defaults the
    /// 1,046,528-triangle mesh of scenes/bigmesh (and of the Embree peer script).
    DisplacedSphere(DisplacedSphereArgs),
}

/// The arguments of `wavepath gen icosphere`.
#[derive(clap::Args)]
pub struct IcosphereArgs {
    /// Subdivision levels (0 = the icosahedron; 4 = 5120 triangles).
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u32).range(0..=9))]
    levels: u32,
    /// Radius.
    #[arg(long, default_value_t = 1.0)]
    radius: f32,
    /// Centre, as X,Y,Z.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "0,0,0",
        allow_negative_numbers = true
    )]
    center: Vec<f32>,
    /// Material library to reference (`mtllib`).
    #[arg(long)]
    mtllib: Option<String>,
    /// Material of every face (`usemtl`).
    #[arg(long)]
    material: Option<String>,
    /// Also write vertex normals (smooth shading).
    #[arg(long)]
    smooth: bool,
    /// Output OBJ file.
    #[arg(long)]
    out: PathBuf,
}

/// The arguments of `wavepath gen displaced-sphere`.
#[derive(clap::Args)]
pub struct DisplacedSphereArgs {
    /// Segments around the axis.
    #[arg(long, default_value_t = 1024, value_parser = clap::value_parser!(u32).range(3..=1 << 14))]
    u: u32,
    /// Rings from pole to pole.
    #[arg(long, default_value_t = 512, value_parser = clap::value_parser!(u32).range(3..=1 << 14))]
    v: u32,
    /// Radius before displacement.
    #[arg(long, default_value_t = 0.3)]
    radius: f32,
    /// Centre, as X,Y,Z.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "0.25,0.45,0.25",
        allow_negative_numbers = true
    )]
    center: Vec<f32>,
    /// Output OBJ file.
    #[arg(long)]
    out: PathBuf,
}

/// `wavepath gen`: writes the mesh the subcommand names.
pub fn gen_command(command: GenCommand) -> Result<()> {
    match command {
        GenCommand::Icosphere(args) => icosphere_command(args),
        GenCommand::DisplacedSphere(args) => displaced_sphere_command(args),
    }
}

/// `wavepath gen icosphere`.
fn icosphere_command(args: IcosphereArgs) -> Result<()> {
    let centre = centre_arg(&args.center, args.radius)?;
    let triangles: Vec<[glam::Vec3; 3]> = wavepath::procedural::icosphere(args.levels)
        .into_iter()
        .map(|t| t.map(|p| centre + args.radius * p))
        .collect();
    let options = wavepath::procedural::ObjOptions {
        mtllib: args.mtllib,
        material: args.material,
        smooth_about: args.smooth.then_some(centre),
    };
    write_mesh(&triangles, &options, &args.out)
}

/// `wavepath gen displaced-sphere`.
fn displaced_sphere_command(args: DisplacedSphereArgs) -> Result<()> {
    let centre = centre_arg(&args.center, args.radius)?;
    let triangles = wavepath::procedural::displaced_sphere(args.u, args.v, centre, args.radius);
    write_mesh(&triangles, &Default::default(), &args.out)
}

/// `--center` and `--radius` of a generated sphere, checked.
fn centre_arg(center: &[f32], radius: f32) -> Result<glam::Vec3> {
    if center.len() != 3 {
        bail!("--center takes three numbers, X,Y,Z");
    }
    let centre = glam::Vec3::from_slice(center);
    if !(radius.is_finite() && radius > 0.0 && centre.is_finite()) {
        bail!("--radius must be positive and --center finite");
    }
    Ok(centre)
}

/// Writes `triangles` to `path` as an OBJ file and says so on stderr.
fn write_mesh(
    triangles: &[[glam::Vec3; 3]],
    options: &wavepath::procedural::ObjOptions,
    path: &Path,
) -> Result<()> {
    wavepath::sys::atomic_file::write_atomically_by(path, |file| {
        let mut out = std::io::BufWriter::new(file);
        wavepath::procedural::write_obj(triangles, options, &mut out)?;
        std::io::Write::flush(&mut out)?;
        Ok(())
    })?;
    eprintln!("wrote {} triangles to {}", triangles.len(), path.display());
    Ok(())
}
