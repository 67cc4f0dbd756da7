//! `wavepath render`: a scene to an EXR and its PNG preview, checkpointed if asked, with a
//! JSON summary of what the render cost as the last line on stdout.

use super::common::{
    exr_path, fits_reference, named, parse_sample_range, parse_threads, prepare_showing_progress,
};
use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use wavepath::checkpoint::{CheckpointPlan, CheckpointedRender, render_checkpointed};
use wavepath::compare::compare;
use wavepath::film::file::{FilmIdentity, write_film};
use wavepath::image::Image;
use wavepath::pipeline::PipelineKind;
use wavepath::prepare::{Overrides, Prepared};
use wavepath::scene::hash::Hashing;
use wavepath::sys::atomic_file::check_writable;
use wavepath::sys::inputs_and_outputs::refuse_outputs_over_inputs;
use wavepath_stages::accel::tracer::BvhKind;
use wavepath_stages::estimator::EstimatorKind;
use wavepath_stages::sampling::rng::SamplerKind;

/// The arguments of `wavepath render`.
#[derive(clap::Args)]
pub struct RenderArgs {
    /// The scene: a scene.toml, a Mitsuba scene.xml, or an .obj (with its MTL) for a quick
    /// look.
    scene: PathBuf,
    /// A parameter of a Mitsuba scene, NAME=VALUE (Mitsuba's -D), over its <default>:
    /// each `$NAME` in the file becomes VALUE. May be repeated.
    #[arg(long, short = 'D', value_name = "NAME=VALUE", value_parser = parse_define)]
    define: Vec<(String, String)>,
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
    #[arg(long, value_parser = named::<EstimatorKind>())]
    estimator: Option<EstimatorKind>,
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
    #[arg(long, value_parser = named::<BvhKind>(), default_value = BvhKind::Bvh8.name())]
    bvh: BvhKind,
    /// How paths flow: `wavefront` (batches through bulk stage kernels) or `megakernel`
    /// (each path from camera to end before the next, for A/B: same random numbers, same
    /// image bits; on the default `--bvh bvh8` only).
    #[arg(
        long,
        value_parser = named::<PipelineKind>(),
        default_value = PipelineKind::Wavefront.name()
    )]
    pipeline: PipelineKind,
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
    #[arg(
        long,
        value_parser = named::<SamplerKind>(),
        default_value = SamplerKind::Independent.name()
    )]
    sampler: SamplerKind,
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
    /// Start over although --checkpoint names an existing checkpoint, which the render's
    /// first checkpoint then replaces. Without --resume or --restart, an existing
    /// checkpoint is refused, so that forgetting --resume loses nothing.
    #[arg(long, requires = "checkpoint", conflicts_with = "resume")]
    restart: bool,
    /// Exit status when SIGINT/SIGTERM stopped the render before its last sample (the image
    /// and checkpoint are written all the same). By default 75 (EX_TEMPFAIL): a batch
    /// system sees the task as unfinished and can retry it, resuming; 0 treats a stopped
    /// render as done.
    #[arg(long, value_name = "CODE", default_value_t = 75)]
    stopped_exit_code: u8,
}

/// `wavepath render`; its exit status is 0, or `--stopped-exit-code` (75 by default) when
/// a signal stopped the render before its last sample.
pub fn render_command(args: RenderArgs) -> Result<ExitCode> {
    let overrides = checked_overrides(&args)?;
    let stop = stop_on_signals()?;
    let job = prepare_job(&args, &overrides)?;
    let run = render_showing_progress(&job, &stop)?;
    let written = write_images(&job, &run)?;
    write_profile(&args, &job, &run)?;
    report(&args, &job, &run, &written)?;
    Ok(if run.stopped {
        ExitCode::from(args.stopped_exit_code)
    } else {
        ExitCode::SUCCESS
    })
}

/// `NAME=VALUE` of `--define`.
fn parse_define(text: &str) -> Result<(String, String), String> {
    match text.split_once('=') {
        Some((name, value)) if !name.is_empty() => Ok((name.to_string(), value.to_string())),
        _ => Err(format!("`{text}` is not NAME=VALUE")),
    }
}

/// The flags as [`Overrides`] of the scene's settings, refusing the values no scene could
/// make sense of before the scene is loaded.
fn checked_overrides(args: &RenderArgs) -> Result<Overrides> {
    let overrides = Overrides {
        spp: args.spp,
        sample_range: args.sample_range,
        seed: args.seed,
        width: args.width,
        height: args.height,
        threads: args.threads,
        estimator: args.estimator,
        max_depth: args.max_depth,
        branching: args.branching,
        batch_paths: args.batch,
        bvh: Some(args.bvh),
        pipeline: Some(args.pipeline),
        specialize: Some(!args.no_specialize),
        camera_bins: Some(!args.no_camera_bins),
        shadow_occluders: Some(!args.no_shadow_occluders),
        ray_lanes: Some(!args.no_ray_lanes),
        sampler: Some(args.sampler),
        // The film's identity is written with the scene's hash.
        hashing: Hashing::WhileLoading,
        // Read once and kept for the process, as the arguments are.
        defines: Vec::leak(args.define.clone()),
    };
    if overrides.batch_paths == Some(0) {
        bail!("--batch must be positive");
    }
    if !(args.checkpoint_every.is_finite() && args.checkpoint_every >= 0.0) {
        bail!("--checkpoint-every must be a non-negative number of seconds");
    }
    Ok(overrides)
}

/// A render ready to start: the loaded scene, and where and against what its result goes.
struct Job {
    /// The scene and its settings.
    prepared: Prepared,
    /// The output EXR.
    out: PathBuf,
    /// The image of `--reference`.
    reference: Option<Image>,
    /// What the film's samples belong to, written with it.
    identity: FilmIdentity,
    /// Where and how often to checkpoint.
    plan: CheckpointPlan,
}

/// Loads the scene and checks every output path and the reference, so that none of them
/// fails only after the render has run.
fn prepare_job(args: &RenderArgs, overrides: &Overrides) -> Result<Job> {
    let mut prepared = prepare_showing_progress(&args.scene, overrides)?;
    let out = args
        .out
        .clone()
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
    let png = out.with_extension("png");
    let mut outputs: Vec<(&std::path::Path, &str)> =
        vec![(&out, "--out"), (&png, "the PNG beside --out")];
    outputs.extend(args.checkpoint.as_deref().map(|p| (p, "--checkpoint")));
    outputs.extend(args.stats.as_deref().map(|p| (p, "--stats")));
    let mut inputs: Vec<&std::path::Path> = prepared
        .scene
        .sources
        .paths()
        .iter()
        .map(PathBuf::as_path)
        .collect();
    inputs.extend(args.reference.as_deref());
    refuse_outputs_over_inputs(&outputs, &inputs)?;
    let reference = args.reference.as_deref().map(Image::read_exr).transpose()?;
    if let Some(reference) = &reference {
        fits_reference(reference, &prepared.world.camera)?;
    }
    let identity = FilmIdentity::new(
        &prepared.scene.sources.hash()?,
        &prepared.settings,
        args.bvh,
        // The flag, not whether the scene got bins: that follows from the scene and the
        // resolution, which are checked on their own.
        !args.no_camera_bins,
        !args.no_shadow_occluders,
    );
    let plan = CheckpointPlan {
        path: args.checkpoint.clone(),
        every: std::time::Duration::from_secs_f64(args.checkpoint_every),
        resume: args.resume,
        restart: args.restart,
    };
    Ok(Job {
        prepared,
        out,
        reference,
        identity,
        plan,
    })
}

/// Renders the job with a progress bar of its passes on stderr, until its last sample or
/// until `stop` is raised.
fn render_showing_progress(job: &Job, stop: &AtomicBool) -> Result<CheckpointedRender> {
    let (prepared, settings) = (&job.prepared, &job.prepared.settings);
    let pixels =
        u64::from(prepared.world.camera.width()) * u64::from(prepared.world.camera.height());
    let bar = ProgressBar::new(u64::from(
        settings
            .spp
            .div_ceil(wavepath::pipeline::batch_shape(settings).0),
    ));
    bar.set_style(
        ProgressStyle::with_template("{bar:40} pass {pos}/{len} {msg} ETA {eta}")
            .context("progress bar template")?,
    );
    let run = render_checkpointed(
        prepared,
        &job.identity,
        &job.plan,
        stop,
        |p| {
            bar.set_position(u64::from(p.done));
            let mpaths = pixels as f64 * f64::from(p.spp_done) / p.seconds.max(1e-9) * 1e-6;
            bar.set_message(format!("{} spp, {mpaths:.2} Mpaths/s", p.spp_done));
        },
        |note| bar.suspend(|| eprintln!("{note}")),
    )?;
    bar.finish_and_clear();
    Ok(run)
}

/// The images a render wrote.
struct Written {
    /// The film's mean, as written.
    image: Image,
    /// The PNG preview beside the EXR.
    png: PathBuf,
    /// Seconds spent writing the EXR and the PNG.
    seconds: f64,
}

/// Writes the film as the output EXR and its mean as the PNG preview.
fn write_images(job: &Job, run: &CheckpointedRender) -> Result<Written> {
    let image = run.film.mean();
    let png = job.out.with_extension("png");
    // The PNG is encoded beside the EXR (`rayon::join`): the EXR's checksum and
    // channel extraction keep one thread busy, and the PNG's deflate would follow them.
    let write_start = std::time::Instant::now();
    let (exr_written, png_written) = rayon::join(
        || {
            write_film(
                &run.film,
                &job.identity,
                std::slice::from_ref(&run.held),
                std::slice::from_ref(&run.requested),
                &job.out,
            )
        },
        || image.write_png(&png),
    );
    exr_written.and(png_written)?;
    Ok(Written {
        image,
        png,
        seconds: write_start.elapsed().as_secs_f64(),
    })
}

/// Prints the per-stage profile (`--profile`) and writes it as JSON (`--stats`).
fn write_profile(args: &RenderArgs, job: &Job, run: &CheckpointedRender) -> Result<()> {
    let (prepared, settings, output) = (&job.prepared, &job.prepared.settings, &run.cost);
    let left_out = wavepath_stages::features::left_out(
        &prepared.world,
        settings.estimator,
        settings.specialize,
    );
    if args.profile {
        say(format_args!(
            "{}",
            output.profile.table(output.seconds, settings.threads)
        ));
        for l in &left_out {
            say(format_args!("  left out: {}: {}\n", l.stage, l.reason));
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
        wavepath::sys::atomic_file::write_atomically(path, text.as_bytes())?;
    }
    Ok(())
}

/// The JSON summary printed as the last line on stdout. The fields are in alphabetical
/// order, the order the summary has always had (serde_json's maps sort their keys).
#[derive(Serialize)]
struct Summary {
    bvh_build_seconds: f64,
    camera_bins: Option<CameraBinsSummary>,
    checkpoints_written: u32,
    dielectric_events: u64,
    estimator: &'static str,
    estimator_label: String,
    height: u32,
    load_seconds: f64,
    max_depth: Option<u32>,
    missed_rays: u64,
    nan_or_inf_dropped: u64,
    out: String,
    path_state_bytes: usize,
    paths: u64,
    paths_per_second: f64,
    peak_queue_paths: u64,
    pipeline: &'static str,
    queue_bytes_per_path: usize,
    rays: u64,
    rays_per_second: f64,
    /// With `--reference`, as are `relmse` and `rmse`.
    #[serde(skip_serializing_if = "Option::is_none")]
    relative_bias: Option<[f64; 3]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    relmse: Option<f64>,
    requested_sample_range: [u32; 2],
    resumed_from: Option<u32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    rmse: Option<f64>,
    sample_range: [u32; 2],
    sampler: &'static str,
    scene: String,
    seconds: f64,
    seed: u64,
    shadow_occluders_left_out: usize,
    specialized: bool,
    spp: u64,
    stopped_by_signal: bool,
    texture_lookups: u64,
    threads: usize,
    width: u32,
    write_seconds: f64,
}

/// How many of the image's pixel blocks camera bins cover, in the summary.
#[derive(Serialize)]
struct CameraBinsSummary {
    binned_blocks: usize,
    bvh_blocks: usize,
    triangles_per_binned_block: f64,
}

/// What the render cost, as the summary reports it, and its error against the reference.
fn summary(
    args: &RenderArgs,
    job: &Job,
    run: &CheckpointedRender,
    written: &Written,
) -> Result<Summary> {
    let (prepared, settings, output) = (&job.prepared, &job.prepared.settings, &run.cost);
    let error = job
        .reference
        .as_ref()
        .map(|reference| compare(&written.image, reference))
        .transpose()?;
    Ok(Summary {
        bvh_build_seconds: prepared.world.build_time.as_secs_f64(),
        camera_bins: prepared.world.tracer.camera_bins.as_ref().map(|bins| {
            let counts = bins.counts();
            CameraBinsSummary {
                binned_blocks: counts.binned,
                bvh_blocks: counts.over,
                triangles_per_binned_block: counts.triangles as f64 / counts.binned as f64,
            }
        }),
        checkpoints_written: run.checkpoints,
        dielectric_events: output.profile.dielectric_events,
        estimator: settings.estimator.name(),
        estimator_label: settings.estimator_label(),
        height: prepared.world.camera.height(),
        load_seconds: prepared.load_seconds,
        max_depth: (settings.max_depth != u32::MAX).then_some(settings.max_depth),
        missed_rays: output.profile.missed_rays,
        nan_or_inf_dropped: run.film.dropped(),
        out: job.out.display().to_string(),
        path_state_bytes: wavepath_stages::queue::PathQueue::ITEM_BYTES,
        paths: output.paths,
        paths_per_second: output.paths as f64 / output.seconds,
        peak_queue_paths: output.profile.peak_paths,
        pipeline: settings.pipeline.name(),
        queue_bytes_per_path: wavepath::pipeline::queue_bytes_per_path(
            prepared.world.environment.is_some(),
        ),
        rays: output.profile.rays(),
        rays_per_second: output.profile.rays() as f64 / output.seconds,
        relative_bias: error.as_ref().map(|e| e.relative_bias),
        relmse: error.as_ref().map(|e| e.relmse),
        requested_sample_range: [run.requested.start, run.requested.end],
        resumed_from: run.resumed_from,
        rmse: error.as_ref().map(|e| e.rmse),
        sample_range: [settings.first_sample, run.held.end],
        sampler: settings.sampler.name(),
        scene: args.scene.display().to_string(),
        seconds: output.seconds,
        seed: settings.seed,
        shadow_occluders_left_out: prepared.world.tracer.shadow_occluders_left_out(),
        specialized: settings.specialize,
        spp: run.spp(),
        stopped_by_signal: run.stopped,
        texture_lookups: output.profile.texture_lookups,
        threads: settings.threads,
        width: prepared.world.camera.width(),
        write_seconds: written.seconds,
    })
}

/// Says on stderr what was rendered (and what a signal left undone), then prints the JSON
/// summary on stdout.
fn report(args: &RenderArgs, job: &Job, run: &CheckpointedRender, written: &Written) -> Result<()> {
    let (prepared, settings, output) = (&job.prepared, &job.prepared.settings, &run.cost);
    let summary =
        serde_json::to_string(&summary(args, job, run, written)?).context("summary JSON")?;
    if run.stopped {
        say(format_args!(
            "stopped by a signal after sample index {} of {}..{} ({} spp); the image holds what was rendered{}\n",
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
        ));
    }
    say(format_args!(
        "rendered {} ({}x{}, {} spp, {}) in {:.2} s: {:.2} Mpaths/s, {:.2} Mrays/s -> {}, {}\n",
        args.scene.display(),
        prepared.world.camera.width(),
        prepared.world.camera.height(),
        run.spp(),
        settings.estimator_label(),
        output.seconds,
        output.paths as f64 / output.seconds * 1e-6,
        output.profile.rays() as f64 / output.seconds * 1e-6,
        job.out.display(),
        written.png.display()
    ));
    // As `say`: the files are written; a closed stdout must not make the render fail.
    let _ = writeln!(std::io::stdout(), "{summary}");
    Ok(())
}

/// Writes `text` to stderr, ignoring a failure: what is said after the image is written
/// (the summary, the profile) must not turn a finished render into a failed one when
/// stderr is a pipe that was closed (`wavepath render … 2>&1 | head`), where `eprintln!`
/// would panic.
fn say(text: std::fmt::Arguments<'_>) {
    let _ = std::io::stderr().write_fmt(text);
}

/// A flag that SIGINT, SIGTERM or SIGHUP raises, so that the render stops after its current pass and
/// writes what it has. Every further SIGINT or SIGTERM only raises it again: supervisors
/// such as GNU `timeout` send SIGTERM to the process and then to its group, and a second
/// signal that ended the process at once lost everything since the last checkpoint. To end
/// a render at once there is SIGKILL, which leaves the last checkpoint whole. SIGXFSZ (a
/// file-size limit reached) is caught too, so that a write over the limit fails with an
/// error the render reports instead of killing it.
fn stop_on_signals() -> Result<Arc<AtomicBool>> {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM, SIGXFSZ};
    let stop = Arc::new(AtomicBool::new(false));
    // SIGHUP too: a closed terminal or a dropped SSH session stops the render as Ctrl-C
    // does, with its image and checkpoint, instead of killing it.
    for signal in [SIGINT, SIGTERM, SIGHUP] {
        signal_hook::flag::register(signal, Arc::clone(&stop))
            .context("cannot install the signal handlers")?;
    }
    signal_hook::flag::register(SIGXFSZ, Arc::new(AtomicBool::new(false)))
        .context("cannot install the signal handlers")?;
    Ok(stop)
}
