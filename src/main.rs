//! The `wavepath` command line.

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressFinish, ProgressStyle};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use wavepath::atomic_file::check_writable;
use wavepath::checkpoint::{CheckpointPlan, render_checkpointed};
use wavepath::compare::{compare, compare_where, is_lit_non_emitter};
use wavepath::converge::{Budget, CSV_HEADER, converge};
use wavepath::film_file::{FilmIdentity, FilmState, format_ranges, write_film};
use wavepath::image::Image;
use wavepath::pipeline::{DEFAULT_BRANCHING, PipelineKind, RenderSettings};
use wavepath::render::{Overrides, Prepared, prepare};
use wavepath::scene::hash::Hashing;
use wavepath_stages::estimator::EstimatorKind;
use wavepath_stages::rng::SamplerKind;
use wavepath_stages::world::BvhKind;

/// The system allocator with large blocks on transparent huge pages: a big scene's load and
/// BVH build take far fewer page faults ([`wavepath::huge_pages`]).
#[global_allocator]
static ALLOCATOR: wavepath::huge_pages::HugePageAllocator = wavepath::huge_pages::HugePageAllocator;

/// wavepath: a CPU path tracer whose rays never recurse. Paths live in structure-of-arrays
/// queues and flow through bulk stage kernels (generate → intersect → shade + NEE →
/// occlude → Russian-roulette compaction → accumulate).
#[derive(Parser)]
#[command(version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene (a scene.toml, or a bare .obj framed by a default camera) to
    /// OUT.exr (linear RGB, the film's mean, with layers for the variance of the mean, the
    /// sample count and the film's exact sums) and OUT.png (sRGB preview). The last line on
    /// stdout is a JSON summary of what the render cost. With --checkpoint, survives being
    /// killed; SIGINT/SIGTERM stop it cleanly after the current pass.
    Render(RenderArgs),
    /// Add up the shards of a render (`render --sample-range` on several machines) into
    /// one EXR: the mean and count are bit-identical to one process rendering every part's
    /// samples. Refuses parts of another scene or settings, overlapping ranges, and gaps
    /// (unless --allow-gaps).
    Merge(MergeArgs),
    /// Error against run time: render progressively (passes doubling the spp) with each
    /// estimator and record, after every pass, the render seconds, spp, paths, rays, RMSE,
    /// relMSE and efficiency 1/(relMSE·s) as CSV. The error is measured against
    /// --reference, or without one estimated from the even and odd samples' halves.
    Converge(ConvergeArgs),
    /// Compare an image with a reference: RMSE, relMSE = mean of (a−b)²/(b²+0.01) over
    /// pixels and channels (B is the reference), per-channel mean bias, and the share of the
    /// relMSE carried by the worst 0.1 % of pixels (fireflies).
    Compare(CompareArgs),
    /// Draw the convergence plot (relMSE against seconds and against spp, log–log, one line
    /// per estimator and sampler) of a CSV that `converge --csv` wrote, e.g. to redraw a
    /// committed measurement without re-running it.
    Plot(PlotArgs),
    /// Generate a procedural mesh as an OBJ file (reproducible: the same arguments give the
    /// same bytes).
    #[command(subcommand)]
    Gen(GenCommand),
    /// Measure raw ray throughput of the intersect and occlude stages on fixed ray sets
    /// (camera, incoherent, shadow rays; see BENCHMARKS.md), one JSON line per set and
    /// thread count. `--write-rays DIR` saves the triangles and rays so that a peer
    /// (`benches/embree_rays.py`) traces exactly the same ones.
    Rays(RaysArgs),
}

#[derive(clap::Args)]
struct PlotArgs {
    /// The CSV written by `wavepath converge --csv`.
    csv: PathBuf,
    /// The PNG to write.
    #[arg(long)]
    out: PathBuf,
}

#[derive(clap::Args)]
struct RaysArgs {
    /// The scene (a scene.toml or an .obj): its triangles, camera and emitters.
    scene: PathBuf,
    /// Rays per set.
    #[arg(long, default_value_t = 1 << 20)]
    rays: usize,
    /// Timed repetitions per set; the best and the median are reported.
    #[arg(long, default_value_t = 5)]
    reps: usize,
    /// Thread counts to measure, as N,M,...
    #[arg(long, value_delimiter = ',', default_value = "1,2", value_parser = parse_threads)]
    threads: Vec<usize>,
    /// Seed of the ray sets.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// BVH layout.
    #[arg(long, value_enum, default_value_t = BvhArg::Bvh8)]
    bvh: BvhArg,
    /// Trace every ray through the BVH, even in a scene of at most 64 triangles on a CPU
    /// with AVX-512, where by default sixteen rays at a time are tested against every
    /// triangle (rays in lanes), for A/B. Same hits, bit for bit.
    #[arg(long)]
    no_ray_lanes: bool,
    /// Also write the triangles and ray sets as little-endian f32 files into this folder.
    #[arg(long, value_name = "DIR")]
    write_rays: Option<PathBuf>,
}

#[derive(Subcommand)]
enum GenCommand {
    /// A geodesic sphere: the icosahedron subdivided LEVELS times (20·4^LEVELS triangles).
    Icosphere(IcosphereArgs),
    /// A UV sphere with a displaced radius, 2·U·(V−1) triangles: with the defaults the
    /// 1,046,528-triangle mesh of scenes/bigmesh (and of the Embree peer script).
    DisplacedSphere(DisplacedSphereArgs),
}

#[derive(clap::Args)]
struct DisplacedSphereArgs {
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

#[derive(clap::Args)]
struct IcosphereArgs {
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

#[derive(clap::Args)]
struct RenderArgs {
    /// The scene: a scene.toml, or an .obj (with its MTL) for a quick look.
    scene: PathBuf,
    /// Samples per pixel [default: the scene file's render.spp, 64 for a bare OBJ].
    #[arg(long)]
    spp: Option<u32>,
    /// Render only sample indices A (inclusive) to B (exclusive) of every pixel, instead of
    /// 0..spp: a shard of a longer render. A sample's random numbers depend on its index,
    /// not on the range, so shards are independent.
    #[arg(long, value_name = "A..B", value_parser = parse_sample_range, conflicts_with = "spp")]
    sample_range: Option<(u32, u32)>,
    /// Seed of the random numbers; the image bits depend only on scene, spp and seed.
    #[arg(long)]
    seed: Option<u64>,
    /// Worker threads [default: all cores], 1 to 1024. Does not change the image.
    #[arg(long, value_parser = parse_threads)]
    threads: Option<usize>,
    /// Output EXR; the PNG preview is written beside it [default: named after the
    /// scene's folder for a scene.toml, else after the file, in the current directory].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Estimator [default: mis]. Unbiased path tracers: `mis` (NEE and BSDF sampling
    /// combined by the power heuristic; the best error per second measured, see
    /// BENCHMARKS.md), `cosine` (NEE, BSDF-sampled directions, throughput Russian roulette),
    /// `lecture` (the lecture's algorithm exactly: NEE, uniform hemisphere, P_RR = 0.8),
    /// `bsdf` (BSDF sampling only), `hemisphere-only` (no NEE, uniform hemisphere: the
    /// lecture's first version). The lecture's rejected baselines (docs/estimators.md):
    /// `whitted` (NEE at the first diffuse or glossy surface, then stop; follows mirrors and
    /// glass), `direct` (emission seen and NEE at the first hit) and `branching` (N
    /// directions per hit, see --branching; needs --max-depth).
    #[arg(long, value_enum)]
    estimator: Option<EstimatorArg>,
    /// Image width in pixels [default: the scene file's].
    #[arg(long)]
    width: Option<u32>,
    /// Image height in pixels [default: the scene file's].
    #[arg(long)]
    height: Option<u32>,
    /// End paths after this many surface vertices, with Russian roulette off: the light of
    /// longer paths is lost (biased) [default: unbounded, ended by Russian roulette].
    #[arg(long)]
    max_depth: Option<u32>,
    /// Children per vertex for --estimator branching, each with 1/N of the weight: N^(D-1)
    /// paths per camera sample at the last of D vertices, refused above 65536 [default: 2].
    #[arg(long, value_name = "N")]
    branching: Option<u32>,
    /// Paths per batch: each worker runs a batch this large through every stage.
    #[arg(long)]
    batch: Option<usize>,
    /// BVH layout traversed by intersect and occlude.
    #[arg(long, value_enum, default_value_t = BvhArg::Bvh8)]
    bvh: BvhArg,
    /// How paths flow: `wavefront` (batches through bulk stage kernels) or `megakernel`
    /// (each path from camera to end before the next, for A/B: same random numbers, same
    /// image bits; on the default `--bvh bvh8` only).
    #[arg(long, value_enum, default_value_t = PipelineArg::Wavefront)]
    pipeline: PipelineArg,
    /// Run the general kernels (every feature handled by run-time tests) instead of the
    /// ones compiled for the scene's features, for A/B. The image is the same.
    #[arg(long)]
    no_specialize: bool,
    /// Trace every camera ray through the BVH, instead of testing the few triangles its 8x8
    /// pixel block can see (camera bins: small scenes, bvh8 only), for A/B. Same image
    /// statistics; not the same bits, as the two tests round differently at edges.
    #[arg(long)]
    no_camera_bins: bool,
    /// Trace shadow rays against every triangle, instead of leaving out those with the whole
    /// scene and the camera on one side (a room's walls: they never lie between two points of
    /// the scene; bvh8, scenes without an environment light, up to 4096 triangles), for A/B.
    /// Same image statistics; the bits may differ where the whole scene's test finds a
    /// blocker at a shadow ray's very end, by rounding.
    #[arg(long)]
    no_shadow_occluders: bool,
    /// Trace every secondary and shadow ray through a BVH, even in a scene of at most 64
    /// triangles on a CPU with AVX-512, where by default sixteen rays at a time are tested
    /// against every triangle (rays in lanes), for A/B. Same image, bit for bit.
    #[arg(long)]
    no_ray_lanes: bool,
    /// Random numbers: `independent` (one hash per pair of dimensions) or `sobol`
    /// (Owen-scrambled Sobol points, padded in pairs, for the camera and the first bounce of
    /// the first 65536 samples of each pixel; independent numbers elsewhere).
    #[arg(long, value_enum, default_value_t = SamplerArg::Independent)]
    sampler: SamplerArg,
    /// Print the per-stage profile table after the render (on stderr), with what the scene's
    /// pipeline left out and why.
    #[arg(long)]
    profile: bool,
    /// Write the per-stage profile as JSON: stages (calls, items in/out, seconds, bytes),
    /// what was left out and why, and totals.
    #[arg(long, value_name = "FILE.json")]
    stats: Option<PathBuf>,
    /// Also compare the result with this reference EXR and print the error.
    #[arg(long)]
    reference: Option<PathBuf>,
    /// Write the film's whole state to FILE (the same EXR format as the output) every
    /// --checkpoint-every seconds, atomically (temporary file, fsync, rename), at the end,
    /// and when stopped by SIGINT/SIGTERM: a kill loses at most one interval.
    #[arg(long, value_name = "FILE.exr")]
    checkpoint: Option<PathBuf>,
    /// Seconds between checkpoints.
    #[arg(
        long,
        value_name = "SECONDS",
        default_value_t = 300.0,
        requires = "checkpoint"
    )]
    checkpoint_every: f64,
    /// Continue from --checkpoint if the file exists (else start afresh, so that the same
    /// command serves a first run and a requeued one). The checkpoint must be of the same
    /// scene files and settings and start at the same sample; the result is bit-identical
    /// to an uninterrupted render. A larger --spp than the checkpoint's extends it.
    #[arg(long, requires = "checkpoint")]
    resume: bool,
    /// Exit status when SIGINT/SIGTERM stopped the render before its last sample (the image
    /// and checkpoint are written all the same): e.g. 75 (EX_TEMPFAIL), so that a batch
    /// system sees the task as unfinished and retries it, resuming.
    #[arg(long, value_name = "CODE", default_value_t = 0)]
    stopped_exit_code: u8,
}

#[derive(clap::Args)]
struct MergeArgs {
    /// The parts: EXR files written by `wavepath render` (or by an earlier merge).
    #[arg(required = true)]
    parts: Vec<PathBuf>,
    /// The merged EXR; its PNG preview is written beside it.
    #[arg(long)]
    out: PathBuf,
    /// Merge even if some sample indices between the lowest and the highest are in no part
    /// (the result records exactly which ranges it holds).
    #[arg(long)]
    allow_gaps: bool,
}

#[derive(clap::Args)]
struct ConvergeArgs {
    /// The scene (a scene.toml or an .obj).
    scene: PathBuf,
    /// Reference EXR to measure the error against [default: estimate it from two halves].
    #[arg(long)]
    reference: Option<PathBuf>,
    /// Stop starting passes once this much render time is spent (the last pass can double it).
    #[arg(long, conflicts_with = "max_spp", required_unless_present = "max_spp")]
    seconds: Option<f64>,
    /// Stop at this many samples per pixel.
    #[arg(long)]
    max_spp: Option<u32>,
    /// Estimators to run, one after the other, as a,b,... (names as for `render
    /// --estimator`); NAME:D caps one at D vertices without Russian roulette (`lecture:3`;
    /// `branching` needs one, e.g. `branching:4`).
    #[arg(long, value_delimiter = ',', default_value = "mis", value_parser = parse_estimator_spec)]
    estimator: Vec<(EstimatorKind, Option<u32>)>,
    /// Children per vertex for `branching` [default: 2].
    #[arg(long, value_name = "N")]
    branching: Option<u32>,
    /// Samplers to run each estimator with, as a,b,...
    #[arg(long, value_enum, value_delimiter = ',', default_value = "independent")]
    sampler: Vec<SamplerArg>,
    /// Write the rows as CSV here (they are always printed on stdout too).
    #[arg(long, value_name = "FILE.csv")]
    csv: Option<PathBuf>,
    /// Draw relMSE against seconds and against spp (log-log, slope -1 guide) as a PNG.
    #[arg(long, value_name = "FILE.png")]
    plot: Option<PathBuf>,
    /// Seed of the random numbers.
    #[arg(long)]
    seed: Option<u64>,
    /// Worker threads [default: all cores], 1 to 1024.
    #[arg(long, value_parser = parse_threads)]
    threads: Option<usize>,
    /// Image width in pixels [default: the scene file's].
    #[arg(long)]
    width: Option<u32>,
    /// Image height in pixels [default: the scene file's].
    #[arg(long)]
    height: Option<u32>,
}

#[derive(clap::Args)]
struct CompareArgs {
    /// The image to judge.
    a: PathBuf,
    /// The reference.
    b: PathBuf,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
}

#[derive(Clone, Copy, ValueEnum)]
enum EstimatorArg {
    Lecture,
    Cosine,
    Mis,
    Bsdf,
    HemisphereOnly,
    Whitted,
    Direct,
    Branching,
}

/// Refuses a reference of another size than the camera's image, before the render starts
/// rather than after it has run.
fn fits_reference(reference: &Image, camera: &wavepath_stages::camera::Camera) -> Result<()> {
    let (w, h) = (camera.width(), camera.height());
    if (reference.width, reference.height) != (w, h) {
        bail!(
            "the reference is {}x{} but the render is {w}x{h}",
            reference.width,
            reference.height
        );
    }
    Ok(())
}

/// Refuses an output path that does not end in `.exr`: the file is an EXR whatever its
/// name, and its PNG preview is written beside it with the extension replaced, so
/// `--out image.png` would have the preview overwrite the EXR.
fn exr_path(path: &Path, flag: &str) -> Result<()> {
    let exr = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("exr"));
    if !exr {
        bail!(
            "{flag} {} must end in .exr (an OpenEXR file)",
            path.display()
        );
    }
    Ok(())
}

/// Most worker threads a command starts: far more than any machine's cores, and few
/// enough to start (100 000 aborted the process while spawning them).
const MAX_THREADS: usize = 1024;

/// A thread count, 1 to [`MAX_THREADS`], for `--threads`.
fn parse_threads(text: &str) -> Result<usize, String> {
    let n: usize = text.parse().map_err(|e| format!("{e}"))?;
    if (1..=MAX_THREADS).contains(&n) {
        Ok(n)
    } else {
        Err(format!("must be 1 to {MAX_THREADS}"))
    }
}

/// `A..B`, for `render --sample-range`.
fn parse_sample_range(text: &str) -> Result<(u32, u32), String> {
    let (a, b) = text
        .split_once("..")
        .ok_or_else(|| format!("`{text}` is not a range A..B"))?;
    let index = |s: &str| {
        s.parse::<u32>()
            .map_err(|_| format!("`{s}` in `{text}` is not a sample index"))
    };
    let (a, b) = (index(a)?, index(b)?);
    if a >= b {
        return Err(format!("the range {text} is empty (A must be below B)"));
    }
    Ok((a, b))
}

/// `NAME` or `NAME:D` (a depth cap of D vertices), for `converge --estimator`.
fn parse_estimator_spec(spec: &str) -> Result<(EstimatorKind, Option<u32>), String> {
    let (name, depth) = match spec.split_once(':') {
        Some((name, depth)) => {
            let depth: u32 = depth
                .parse()
                .map_err(|_| format!("`{depth}` in `{spec}` is not a vertex count"))?;
            (name, Some(depth))
        }
        None => (spec, None),
    };
    let kind = EstimatorKind::ALL
        .into_iter()
        .find(|k| k.name() == name)
        .ok_or_else(|| {
            let names: Vec<&str> = EstimatorKind::ALL.iter().map(|k| k.name()).collect();
            format!("unknown estimator `{name}` (one of {})", names.join(", "))
        })?;
    Ok((kind, depth))
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum SamplerArg {
    Independent,
    Sobol,
}

fn sampler_kind(arg: SamplerArg) -> SamplerKind {
    match arg {
        SamplerArg::Independent => SamplerKind::Independent,
        SamplerArg::Sobol => SamplerKind::Sobol,
    }
}

#[derive(Clone, Copy, ValueEnum)]
enum PipelineArg {
    Wavefront,
    Megakernel,
}

#[derive(Clone, Copy, ValueEnum)]
enum BvhArg {
    /// wavepath's own 8-wide BVH: 8-lane node tests, leaves of up to 8 triangles in 4-lane packets.
    Bvh8,
    /// obvhs's compressed 8-wide BVH, one triangle test at a time.
    #[value(alias = "wide")]
    Cwbvh,
    /// obvhs's binary BVH.
    Binary,
}

impl BvhArg {
    fn name(self) -> &'static str {
        match self {
            BvhArg::Bvh8 => "bvh8",
            BvhArg::Cwbvh => "cwbvh",
            BvhArg::Binary => "binary",
        }
    }
}

fn estimator_kind(arg: EstimatorArg) -> EstimatorKind {
    match arg {
        EstimatorArg::Lecture => EstimatorKind::Lecture,
        EstimatorArg::Cosine => EstimatorKind::Cosine,
        EstimatorArg::Mis => EstimatorKind::Mis,
        EstimatorArg::Bsdf => EstimatorKind::Bsdf,
        EstimatorArg::HemisphereOnly => EstimatorKind::HemisphereOnly,
        EstimatorArg::Whitted => EstimatorKind::Whitted,
        EstimatorArg::Direct => EstimatorKind::Direct,
        EstimatorArg::Branching => EstimatorKind::Branching,
    }
}

fn converge_command(args: ConvergeArgs) -> Result<()> {
    let budget = match (args.seconds, args.max_spp) {
        (Some(s), _) if s.is_finite() && s > 0.0 => Budget::Seconds(s),
        (None, Some(n)) if n > 0 => Budget::MaxSpp(n),
        _ => bail!("give --seconds S (positive) or --max-spp N (positive)"),
    };
    for path in args.csv.iter().chain(&args.plot) {
        check_writable(path)?;
    }
    if args.branching.is_some()
        && !args
            .estimator
            .iter()
            .any(|(kind, _)| *kind == EstimatorKind::Branching)
    {
        bail!("--branching N applies to the branching estimator only");
    }
    let reference = args.reference.as_deref().map(Image::read_exr).transpose()?;
    let overrides = Overrides {
        seed: args.seed,
        width: args.width,
        height: args.height,
        threads: args.threads,
        ..Default::default()
    };
    let prepared = prepare_showing_progress(&args.scene, &overrides)?;
    if let Some(reference) = &reference {
        fits_reference(reference, &prepared.world.camera)?;
    }
    println!("{CSV_HEADER}");
    let mut rows = Vec::new();
    let runs = args
        .estimator
        .iter()
        .flat_map(|e| args.sampler.iter().map(move |s| (*e, *s)));
    for ((estimator, max_depth), sampler) in runs {
        let settings = RenderSettings {
            estimator,
            max_depth: max_depth.unwrap_or(u32::MAX),
            branching: args.branching.unwrap_or(DEFAULT_BRANCHING),
            sampler: sampler_kind(sampler),
            ..prepared.settings
        };
        settings.policy()?;
        let estimator_rows = converge(
            &prepared.world,
            &settings,
            reference.as_ref(),
            budget,
            |row| {
                println!("{}", row.csv());
                eprintln!(
                    "{} ({}): {} spp in {:.2} s, relMSE {:.3e}",
                    row.estimator, row.sampler, row.spp, row.seconds, row.relmse
                );
            },
        )?;
        rows.extend(estimator_rows);
    }
    if let Some(path) = &args.csv {
        let text: String = std::iter::once(CSV_HEADER.to_string())
            .chain(rows.iter().map(|r| r.csv()))
            .map(|line| line + "\n")
            .collect();
        std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))?;
    }
    if let Some(path) = &args.plot {
        wavepath::plot::plot_convergence(&rows, path)?;
    }
    Ok(())
}

fn bvh_kind(arg: BvhArg) -> BvhKind {
    match arg {
        BvhArg::Bvh8 => BvhKind::Bvh8,
        BvhArg::Cwbvh => BvhKind::Cwbvh,
        BvhArg::Binary => BvhKind::Binary,
    }
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// Runs the command; its exit status (0, or `render --stopped-exit-code` when a signal
/// stopped the render).
fn run(cli: Cli) -> Result<ExitCode> {
    match cli.command {
        Command::Render(args) => return render_command(args),
        Command::Merge(args) => merge_command(args),
        Command::Compare(args) => compare_command(args),
        Command::Plot(args) => plot_command(args),
        Command::Converge(args) => converge_command(args),
        Command::Gen(GenCommand::Icosphere(args)) => icosphere_command(args),
        Command::Gen(GenCommand::DisplacedSphere(args)) => displaced_sphere_command(args),
        Command::Rays(args) => rays_command(args),
    }?;
    Ok(ExitCode::SUCCESS)
}

/// [`prepare`], with a spinner on a terminal's stderr while the scene loads and its BVH is
/// built (seconds for a million triangles, which would otherwise pass in silence) and the
/// scene's warnings printed above it.
fn prepare_showing_progress(scene: &Path, overrides: &Overrides) -> Result<Prepared> {
    // Cleared however `prepare` ends, an error included.
    let spinner = ProgressBar::new_spinner().with_finish(ProgressFinish::AndClear);
    spinner.set_message(format!("loading {} and building its BVH", scene.display()));
    spinner.enable_steady_tick(std::time::Duration::from_millis(120));
    prepare(scene, overrides, |w| {
        spinner.suspend(|| eprintln!("warning: {w}"))
    })
}

fn render_command(args: RenderArgs) -> Result<ExitCode> {
    let overrides = Overrides {
        spp: args.spp,
        sample_range: args.sample_range,
        seed: args.seed,
        width: args.width,
        height: args.height,
        threads: args.threads,
        estimator: args.estimator.map(estimator_kind),
        max_depth: args.max_depth,
        branching: args.branching,
        batch_paths: args.batch,
        bvh: Some(bvh_kind(args.bvh)),
        pipeline: Some(match args.pipeline {
            PipelineArg::Wavefront => PipelineKind::Wavefront,
            PipelineArg::Megakernel => PipelineKind::Megakernel,
        }),
        specialize: Some(!args.no_specialize),
        camera_bins: Some(!args.no_camera_bins),
        shadow_occluders: Some(!args.no_shadow_occluders),
        ray_lanes: Some(!args.no_ray_lanes),
        sampler: Some(sampler_kind(args.sampler)),
        // The film's identity is written with the scene's hash.
        hashing: Hashing::WhileLoading,
    };
    if overrides.batch_paths == Some(0) {
        bail!("--batch must be positive");
    }
    if !(args.checkpoint_every.is_finite() && args.checkpoint_every >= 0.0) {
        bail!("--checkpoint-every must be a non-negative number of seconds");
    }
    let stop = stop_on_signals()?;
    let mut prepared = prepare_showing_progress(&args.scene, &overrides)?;
    let out = args
        .out
        .unwrap_or_else(|| PathBuf::from(format!("{}.exr", prepared.scene.name)));
    exr_path(&out, "--out")?;
    if let Some(checkpoint) = &args.checkpoint {
        exr_path(checkpoint, "--checkpoint")?;
    }
    for path in std::iter::once(&out)
        .chain(&args.stats)
        .chain(&args.checkpoint)
    {
        check_writable(path)?;
    }
    if args.checkpoint.as_deref() == Some(out.as_path()) {
        bail!("--checkpoint and --out must be different files");
    }
    let reference = args.reference.as_deref().map(Image::read_exr).transpose()?;
    if let Some(reference) = &reference {
        fits_reference(reference, &prepared.world.camera)?;
    }
    let identity = FilmIdentity::new(
        &prepared.scene.sources.hash()?,
        &prepared.settings,
        bvh_kind(args.bvh),
        // The flag, not whether the scene got bins: that follows from the scene and the
        // resolution, which are checked on their own.
        !args.no_camera_bins,
        !args.no_shadow_occluders,
    );
    let plan = CheckpointPlan {
        path: args.checkpoint.clone(),
        every: std::time::Duration::from_secs_f64(args.checkpoint_every),
        resume: args.resume,
    };

    let settings = prepared.settings;
    let pixels =
        u64::from(prepared.world.camera.width()) * u64::from(prepared.world.camera.height());
    let bar = ProgressBar::new(u64::from(
        settings
            .spp
            .div_ceil(wavepath::pipeline::batch_shape(&settings).0),
    ));
    bar.set_style(
        ProgressStyle::with_template("{bar:40} pass {pos}/{len} {msg} ETA {eta}")
            .context("progress bar template")?,
    );
    let run = render_checkpointed(
        &prepared,
        &identity,
        &plan,
        &stop,
        |p| {
            bar.set_position(u64::from(p.done));
            let mpaths = pixels as f64 * f64::from(p.spp_done) / p.seconds.max(1e-9) * 1e-6;
            bar.set_message(format!("{} spp, {mpaths:.2} Mpaths/s", p.spp_done));
        },
        |note| bar.suspend(|| eprintln!("{note}")),
    )?;
    bar.finish_and_clear();
    let output = &run.cost;

    let image = run.film.mean();
    let png = out.with_extension("png");
    // The PNG is encoded beside the EXR (`rayon::join`): the EXR's checksum and
    // channel extraction keep one thread busy, and the PNG's deflate would follow them.
    let write_start = std::time::Instant::now();
    let (exr_written, png_written) = rayon::join(
        || write_film(&run.film, &identity, std::slice::from_ref(&run.held), &out),
        || image.write_png(&png),
    );
    exr_written.and(png_written)?;
    let write_seconds = write_start.elapsed().as_secs_f64();
    let left_out = wavepath::features::left_out(&prepared.world, &settings);
    if args.profile {
        eprint!("{}", output.profile.table(output.seconds, settings.threads));
        for l in &left_out {
            eprintln!("  left out: {}: {}", l.stage, l.reason);
        }
    }
    if let Some(path) = &args.stats {
        let stats = output.profile.stats_json(
            output.seconds,
            prepared.load_seconds,
            settings.threads,
            output.paths,
            &left_out,
        );
        let text = serde_json::to_string_pretty(&stats).context("stats JSON")?;
        std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))?;
    }

    let mut summary = serde_json::json!({
        "scene": args.scene.display().to_string(),
        "out": out.display().to_string(),
        "estimator": settings.estimator.name(),
        "estimator_label": settings.estimator_label(),
        "max_depth": (settings.max_depth != u32::MAX).then_some(settings.max_depth),
        "peak_queue_paths": output.profile.peak_paths,
        "pipeline": settings.pipeline.name(),
        "sampler": settings.sampler.name(),
        "specialized": settings.specialize,
        "width": prepared.world.camera.width(),
        "height": prepared.world.camera.height(),
        "threads": settings.threads,
        "spp": run.spp(),
        "sample_range": [settings.first_sample, run.held.end],
        "resumed_from": run.resumed_from,
        "stopped_by_signal": run.stopped,
        "checkpoints_written": run.checkpoints,
        "seed": settings.seed,
        "seconds": output.seconds,
        "load_seconds": prepared.load_seconds,
        "bvh_build_seconds": prepared.world.build_time.as_secs_f64(),
        "write_seconds": write_seconds,
        "camera_bins": prepared.world.camera_bins.as_ref().map(|bins| {
            let counts = bins.counts();
            serde_json::json!({
                "binned_blocks": counts.binned,
                "bvh_blocks": counts.over,
                "triangles_per_binned_block": counts.triangles as f64 / counts.binned as f64,
            })
        }),
        "shadow_occluders_left_out": prepared.world.shadow_occluders_left_out(),
        "paths": output.paths,
        "rays": output.profile.rays(),
        "paths_per_second": output.paths as f64 / output.seconds,
        "rays_per_second": output.profile.rays() as f64 / output.seconds,
        "missed_rays": output.profile.missed_rays,
        "texture_lookups": output.profile.texture_lookups,
        "dielectric_events": output.profile.dielectric_events,
        "nan_or_inf_dropped": run.film.dropped(),
        "path_state_bytes": wavepath_stages::queue::PathQueue::ITEM_BYTES,
        "queue_bytes_per_path": wavepath::pipeline::queue_bytes_per_path(
            prepared.world.environment.is_some()
        ),
    });
    if let Some(reference) = &reference {
        let all = compare(&image, reference)?;
        summary["relmse"] = all.relmse.into();
        summary["rmse"] = all.rmse.into();
        summary["relative_bias"] = serde_json::to_value(all.relative_bias)?;
    }
    if run.stopped {
        eprintln!(
            "stopped by a signal after sample index {} of {}..{} ({} spp); the image holds              what was rendered{}",
            run.held.end,
            settings.first_sample,
            settings.first_sample + settings.spp,
            run.spp(),
            match &args.checkpoint {
                Some(c) => format!(
                    ", and {} can be continued with the same command and --resume",
                    c.display()
                ),
                None => String::new(),
            }
        );
    }
    eprintln!(
        "rendered {} ({}x{}, {} spp, {}) in {:.2} s: {:.2} Mpaths/s, {:.2} Mrays/s -> {}, {}",
        args.scene.display(),
        prepared.world.camera.width(),
        prepared.world.camera.height(),
        run.spp(),
        settings.estimator_label(),
        output.seconds,
        output.paths as f64 / output.seconds * 1e-6,
        output.profile.rays() as f64 / output.seconds * 1e-6,
        out.display(),
        png.display()
    );
    println!("{summary}");
    Ok(if run.stopped {
        ExitCode::from(args.stopped_exit_code)
    } else {
        ExitCode::SUCCESS
    })
}

/// A flag that SIGINT or SIGTERM raises, so that the render stops after its current pass and
/// writes what it has; a second signal ends the process at once. SIGXFSZ (a file-size
/// limit reached) is caught too, so that a write over the limit fails with an error the
/// render reports instead of killing it.
fn stop_on_signals() -> Result<Arc<AtomicBool>> {
    use signal_hook::consts::{SIGINT, SIGTERM, SIGXFSZ};
    let stop = Arc::new(AtomicBool::new(false));
    for (signal, status) in [(SIGINT, 130), (SIGTERM, 143)] {
        // Registered first, so it sees the flag still false at the first signal.
        signal_hook::flag::register_conditional_shutdown(signal, status, Arc::clone(&stop))
            .context("cannot install the signal handlers")?;
        signal_hook::flag::register(signal, Arc::clone(&stop))
            .context("cannot install the signal handlers")?;
    }
    signal_hook::flag::register(SIGXFSZ, Arc::new(AtomicBool::new(false)))
        .context("cannot install the signal handlers")?;
    Ok(stop)
}

fn merge_command(args: MergeArgs) -> Result<()> {
    exr_path(&args.out, "--out")?;
    check_writable(&args.out)?;
    let parts: Vec<(PathBuf, FilmState)> = args
        .parts
        .iter()
        .map(|path| Ok((path.clone(), FilmState::read(path)?)))
        .collect::<Result<_>>()?;
    let merged = wavepath::merge::merge(&parts, args.allow_gaps)?;
    merged.write(&args.out)?;
    let png = args.out.with_extension("png");
    merged.mean().write_png(&png)?;
    eprintln!(
        "merged {} parts ({}) -> {}, {}: sample indices {}, {} spp",
        parts.len(),
        wavepath::merge::describe(&parts),
        args.out.display(),
        png.display(),
        format_ranges(&merged.ranges),
        merged.spp()
    );
    println!(
        "{}",
        serde_json::json!({
            "out": args.out.display().to_string(),
            "parts": parts.len(),
            "sample_ranges": format_ranges(&merged.ranges),
            "spp": merged.spp(),
            "nan_or_inf_dropped": merged.dropped,
        })
    );
    Ok(())
}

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

fn write_mesh(
    triangles: &[[glam::Vec3; 3]],
    options: &wavepath::procedural::ObjOptions,
    path: &Path,
) -> Result<()> {
    let file =
        std::fs::File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
    let mut out = std::io::BufWriter::new(file);
    wavepath::procedural::write_obj(triangles, options, &mut out)
        .and_then(|()| std::io::Write::flush(&mut out))
        .with_context(|| format!("cannot write {}", path.display()))?;
    eprintln!("wrote {} triangles to {}", triangles.len(), path.display());
    Ok(())
}

fn rays_command(args: RaysArgs) -> Result<()> {
    if args.reps == 0 {
        bail!("--reps must be positive");
    }
    let overrides = Overrides {
        bvh: Some(bvh_kind(args.bvh)),
        ray_lanes: Some(!args.no_ray_lanes),
        ..Default::default()
    };
    let prepared = prepare_showing_progress(&args.scene, &overrides)?;
    let world = &prepared.world;
    let sets = wavepath::raybench::ray_sets(world, args.rays, args.seed)?;
    if let Some(dir) = &args.write_rays {
        wavepath::raybench::write_rays(dir, world, &sets)?;
    }
    for set in &sets {
        for &threads in &args.threads {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .context("cannot start the worker threads")?;
            let _warm_up = wavepath::raybench::trace(world, set, &pool);
            let runs: Vec<(f64, usize)> = (0..args.reps)
                .map(|_| wavepath::raybench::trace(world, set, &pool))
                .collect();
            let mut seconds: Vec<f64> = runs.iter().map(|r| r.0).collect();
            seconds.sort_by(f64::total_cmp);
            let (best, median) = (seconds[0], seconds[seconds.len() / 2]);
            let n = set.origins.len();
            let bvh8_leaves = match &world.accel {
                wavepath_stages::world::Accel::Bvh8(bvh) => {
                    Some(bvh.leaves_of_one_and_two_packets())
                }
                _ => None,
            };
            println!(
                "{}",
                serde_json::json!({
                    "tracer": "wavepath",
                    "mesh": prepared.scene.name,
                    "triangles": world.triangles.len(),
                    "build_s": world.build_time.as_secs_f64(),
                    "bvh": args.bvh.name(),
                    "bvh8_leaves_of_1_and_2_packets": bvh8_leaves,
                    "rays": set.name,
                    "query": set.query.name(),
                    "threads": threads,
                    "n": n,
                    "best_s": best,
                    "median_s": median,
                    "mrays_s": n as f64 / best / 1e6,
                    "median_mrays_s": n as f64 / median / 1e6,
                    "hit_or_occluded_frac": runs[0].1 as f64 / n as f64,
                })
            );
        }
    }
    Ok(())
}

/// `wavepath plot`: a convergence CSV to its PNG.
fn plot_command(args: PlotArgs) -> Result<()> {
    check_writable(&args.out)?;
    let text = std::fs::read_to_string(&args.csv)
        .with_context(|| format!("reading {}", args.csv.display()))?;
    let rows = wavepath::converge::parse_csv(&text)
        .with_context(|| format!("in {}", args.csv.display()))?;
    wavepath::plot::plot_convergence(&rows, &args.out)?;
    eprintln!("plotted {} rows -> {}", rows.len(), args.out.display());
    Ok(())
}

fn compare_command(args: CompareArgs) -> Result<()> {
    let a = Image::read_exr(&args.a)?;
    let b = Image::read_exr(&args.b)?;
    let all = compare(&a, &b)?;
    let lit = compare_where(&a, &b, is_lit_non_emitter)?;
    let predicted = Image::read_exr_layer(&args.a, "variance")?
        .map(|variance| wavepath::compare::variance_relmse(&variance, &b))
        .transpose()?;
    if args.json {
        println!(
            "{}",
            serde_json::json!({
                "all": all,
                "lit_non_emitter": lit,
                "variance_relmse": predicted,
            })
        );
        return Ok(());
    }
    print_comparison("all pixels", &all, &args.b);
    print_comparison("lit non-emitter pixels (reference <= 1)", &lit, &args.b);
    if let Some(predicted) = predicted {
        // Identical images (a render against itself, or two builds that must agree) have
        // no measured error to put the prediction beside.
        let share = if all.relmse > 0.0 {
            format!("{:.1}% of the measured", 100.0 * predicted / all.relmse)
        } else {
            "the images are identical: no measured error to compare it with".to_string()
        };
        println!(
            "{}'s variance layer predicts relMSE {predicted:.6e} ({share}; \
             for an unbiased render near 100%, the rest is bias or the reference's own error)",
            args.a.display(),
        );
    }
    Ok(())
}

fn print_comparison(label: &str, c: &wavepath::compare::Comparison, reference: &Path) {
    println!(
        "{label} ({} pixels) against {}:",
        c.pixels,
        reference.display()
    );
    println!("  RMSE    {:.6e}", c.rmse);
    println!("  relMSE  {:.6e}", c.relmse);
    println!(
        "  bias    R {:+.4e} ({:+.3}%)  G {:+.4e} ({:+.3}%)  B {:+.4e} ({:+.3}%)",
        c.bias[0],
        100.0 * c.relative_bias[0],
        c.bias[1],
        100.0 * c.relative_bias[1],
        c.bias[2],
        100.0 * c.relative_bias[2]
    );
    println!(
        "  fireflies: the worst {}% of pixels carry {:.1}% of the relMSE",
        100.0 * wavepath::compare::FIREFLY_FRACTION,
        100.0 * c.firefly_share
    );
}
