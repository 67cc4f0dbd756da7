//! Scene files in, [`wavepath_stages::world::World`] inputs out: a `scene.toml` with its
//! OBJ/MTL meshes, or a bare OBJ framed by a default camera.

pub mod file;
pub mod hash;
pub mod mitsuba;
pub mod mtl;
pub mod obj;
pub mod statements;

use anyhow::{Context, Result, bail};
use glam::Vec3;
use hash::{Hashing, Sources};
use std::path::{Path, PathBuf};
use wavepath_stages::camera::Camera;
use wavepath_stages::film::pixel_filter::PixelFilter;
use wavepath_stages::light::environment::{Environment, EnvironmentMap};
use wavepath_stages::world::SceneInput;

/// A loaded scene, ready to build a world from.
#[derive(Debug)]
pub struct Scene {
    /// Triangles and materials.
    pub input: SceneInput,
    /// The camera as the file describes it (or the default framing).
    pub view: View,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Samples per pixel.
    pub spp: u32,
    /// Path vertices at most, when the scene caps them (a Mitsuba integrator's
    /// `max_depth`); `None` leaves paths to Russian roulette.
    pub max_depth: Option<u32>,
    /// How samples are placed in their pixels (a Mitsuba film's `rfilter`; a box for
    /// `scene.toml` scenes).
    pub pixel_filter: PixelFilter,
    /// Random seed.
    pub seed: u64,
    /// The name default outputs are called by.
    pub name: String,
    /// Non-fatal problems found while loading, for the user.
    pub warnings: Vec<String>,
    /// Every file the scene was read from, in reading order, and their hash.
    pub sources: Sources,
}

/// Where the camera is and what it sees.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    /// Eye position.
    pub origin: Vec3,
    /// Point looked at.
    pub target: Vec3,
    /// Up direction.
    pub up: Vec3,
    /// Vertical field of view in degrees.
    pub vfov: f32,
}

impl Scene {
    /// The camera for this scene's view at `width` × `height`.
    pub fn camera(&self, width: u32, height: u32) -> Result<Camera> {
        let v = &self.view;
        Camera::look_at(v.origin, v.target, v.up, v.vfov, width, height)
            .map(|camera| camera.with_filter(self.pixel_filter))
            .context("invalid camera")
    }
}

/// Loads a `.toml` scene file, a Mitsuba `.xml` scene (with `defines` for its parameters)
/// or a bare `.obj`, hashing its files as `hashing` says.
pub fn load(path: &Path, hashing: Hashing, defines: &[(String, String)]) -> Result<Scene> {
    let extension = |name: &str| {
        path.extension()
            .is_some_and(|e| e.eq_ignore_ascii_case(name))
    };
    if extension("toml") {
        load_toml(path, hashing)
    } else if extension("xml") {
        mitsuba::convert::load(path, hashing, defines)
    } else {
        load_bare_obj(path, hashing)
    }
}

fn load_toml(path: &Path, hashing: Hashing) -> Result<Scene> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read scene file {}", path.display()))?;
    let (file, unknown) = file::parse(&text)
        .map_err(|e| anyhow::anyhow!("{}: {}", path.display(), e.to_string().trim_end()))?;
    let mut warnings: Vec<String> = unknown
        .iter()
        .map(|k| format!("{}: unknown key `{k}` ignored", path.display()))
        .collect();
    if file.mesh.is_empty() {
        bail!(
            "{}: no [[mesh]] entry: a scene needs at least one OBJ",
            path.display()
        );
    }
    let width = positive(file.film.width, "film.width", path)?;
    let height = positive(file.film.height, "film.height", path)?;
    let spp = positive(file.render.spp, "render.spp", path)?;
    let dir = path.parent().unwrap_or(Path::new(""));
    let objs: Vec<PathBuf> = file.mesh.iter().map(|m| dir.join(&m.obj)).collect();
    let mut sources = Sources::new(hashing);
    sources.push(path.to_path_buf());
    let mut input = load_meshes(&objs, &mut warnings, &mut sources)?;
    if let Some(env) = &file.environment {
        input.environment = Some(environment(env, dir, path, &mut sources)?);
    }
    let view = match &file.camera {
        Some(c) => View {
            origin: c.origin.into(),
            target: c.target.into(),
            up: c.up.into(),
            vfov: c.vfov,
        },
        None => framing(&input),
    };
    Ok(Scene {
        input,
        view,
        width,
        height,
        spp,
        max_depth: None,
        pixel_filter: PixelFilter::Box,
        seed: file.render.seed,
        name: default_name(path),
        warnings,
        sources,
    })
}

/// The environment a `[environment]` section describes.
fn environment(
    section: &file::EnvironmentSection,
    dir: &Path,
    path: &Path,
    sources: &mut Sources,
) -> Result<Environment> {
    match (&section.radiance, &section.file) {
        (Some(r), None) => {
            let radiance = Vec3::from(*r);
            if !radiance.is_finite() || radiance.min_element() < 0.0 {
                bail!(
                    "{}: `environment.radiance` must be finite and non-negative",
                    path.display()
                );
            }
            Ok(Environment::Constant(radiance))
        }
        (None, Some(f)) => {
            let map_path = dir.join(f);
            let image = crate::image::Image::read_exr(&map_path)?;
            sources.push(map_path.clone());
            let texels = image.pixels.iter().map(|p| Vec3::from(*p)).collect();
            let map = EnvironmentMap::new(image.width as usize, image.height as usize, texels)
                .map_err(|e| anyhow::anyhow!("{}: {e}", map_path.display()))?;
            Ok(Environment::Map(map))
        }
        _ => bail!(
            "{}: [environment] takes exactly one of `radiance` or `file`",
            path.display()
        ),
    }
}

fn load_bare_obj(path: &Path, hashing: Hashing) -> Result<Scene> {
    let mut warnings = Vec::new();
    let mut sources = Sources::new(hashing);
    let input = load_meshes(&[path.to_path_buf()], &mut warnings, &mut sources)?;
    let view = framing(&input);
    let side = file::DEFAULT_RESOLUTION as u32;
    Ok(Scene {
        input,
        view,
        width: side,
        height: side,
        spp: file::DEFAULT_SPP as u32,
        max_depth: None,
        pixel_filter: PixelFilter::Box,
        seed: 0,
        name: default_name(path),
        warnings,
        sources,
    })
}

fn load_meshes(
    objs: &[PathBuf],
    warnings: &mut Vec<String>,
    sources: &mut Sources,
) -> Result<SceneInput> {
    let mut input = SceneInput::default();
    let mut degenerate = 0;
    for obj in objs {
        // Named before it is parsed, so that it is hashed meanwhile.
        sources.push(obj.clone());
        let mesh = obj::load(
            obj,
            input.materials.len() as u32,
            input.textures.len() as u32,
        )?;
        input.textures.extend(mesh.textures);
        degenerate += mesh.degenerate;
        warnings.extend(mesh.warnings);
        mesh.sources.into_iter().for_each(|path| sources.push(path));
        input.triangles.extend(mesh.triangles);
        input.materials.extend(mesh.materials);
    }
    if degenerate > 0 {
        warnings.push(format!(
            "skipped {degenerate} degenerate triangle(s) (area zero, or too large for f32)"
        ));
    }
    if input.triangles.is_empty() {
        bail!(
            "{}: no triangles to render",
            objs.iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    Ok(input)
}

fn positive(value: i64, key: &str, path: &Path) -> Result<u32> {
    match u32::try_from(value) {
        Ok(v) if v > 0 => Ok(v),
        _ => bail!(
            "{}: `{key}` must be a positive integer, got {value}",
            path.display()
        ),
    }
}

/// The default output name: the folder's name for `…/name/scene.toml`, else the file stem.
pub fn default_name(path: &Path) -> String {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "render".into());
    if stem == "scene"
        && let Some(folder) = path
            .canonicalize()
            .ok()
            .as_deref()
            .and_then(Path::parent)
            .and_then(Path::file_name)
    {
        return folder.to_string_lossy().into_owned();
    }
    stem
}

/// The default camera: looking down −z at the bounding box's centre, from far enough that
/// the bounding sphere fills the default vertical field of view.
pub fn framing(input: &SceneInput) -> View {
    let (lo, hi) = input.triangles.iter().flat_map(|t| t.positions).fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(p), hi.max(p)),
    );
    let centre = 0.5 * (lo + hi);
    let radius = (0.5 * (hi - lo).length()).max(1e-6);
    let distance = radius / (0.5 * file::DEFAULT_VFOV.to_radians()).sin();
    View {
        origin: centre + Vec3::Z * distance,
        target: centre,
        up: Vec3::Y,
        vfov: file::DEFAULT_VFOV,
    }
}
