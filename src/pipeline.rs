//! The wave loop: which stages run, in what order, on which batch, on which thread.
//!
//! DESIGN.md's lesson from pbrt-v4, Cycles and Dr.Jit is that a CPU wavefront streaming a
//! million paths' state through DRAM at every stage loses to a per-path loop. So each
//! worker owns a cache-sized batch (a tile of pixels × a run of sample indices, a few
//! thousand paths, its queues well inside the 2 MiB L2) and runs it through every stage
//! until its last path ends; the stages stay bulk kernels over that batch. The batch size
//! was picked by the sweep in BENCHMARKS.md.
//!
//! Determinism: a path's arithmetic depends only on its own random numbers, a tile's film
//! is written by one worker at a time, and the accumulate stage adds each pixel's samples
//! in increasing sample order, pass after pass. So the film's bits depend on
//! (scene, spp, seed) only: not on the thread count nor on the batch size.

use crate::film::Film;
use crate::profile::{Profile, Stage};
use anyhow::{Context, Result, bail};
use crossbeam::utils::CachePadded;
use glam::Vec3;
use rayon::prelude::*;
use std::ops::ControlFlow;
use std::sync::Mutex;
use std::time::Instant;
use wavepath_stages::estimator::{Estimator, EstimatorKind, MAX_VERTICES};
use wavepath_stages::features::{FeatureSet, Kernel, SceneFeatures, dispatch};
use wavepath_stages::film::tile::FilmTile;
use wavepath_stages::kernels;
use wavepath_stages::megakernel::{finish_paths, trace_paths};
use wavepath_stages::named::Named;
use wavepath_stages::policy::{MAX_BRANCH_LEAVES, PathPolicy};
use wavepath_stages::queue::{EscapedQueue, HitQueue, PathQueue, ShadowQueue};
use wavepath_stages::sampling::rng::SamplerKind;
use wavepath_stages::stage::accumulate::accumulate;
use wavepath_stages::stage::branch::branch;
use wavepath_stages::stage::compact::compact;
use wavepath_stages::stage::escape::escape;
use wavepath_stages::stage::generate::{BatchSamples, generate};
use wavepath_stages::stage::intersect::{intersect, intersect_camera};
use wavepath_stages::stage::occlude::occlude;
use wavepath_stages::stage::shade::shade;
use wavepath_stages::world::World;

/// Children per vertex of the `branching` estimator unless `--branching` says otherwise.
pub const DEFAULT_BRANCHING: u32 = 2;

/// Default paths per batch (the sweep in BENCHMARKS.md).
pub const DEFAULT_BATCH_PATHS: usize = 4096;
/// At most this many sample indices of a pixel go into one batch, and one pass renders
/// this many samples of every pixel.
pub const SAMPLES_PER_PASS: u32 = 16;

/// How paths flow through the work.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PipelineKind {
    /// Batches of paths through bulk stage kernels, wave after wave (wavepath's design).
    #[default]
    Wavefront,
    /// Each path from camera to end before the next (`stages::megakernel`): the A/B
    /// baseline and test oracle. Same random numbers, same bits.
    Megakernel,
}

impl PipelineKind {
    /// Every pipeline, in the order the CLI lists them.
    pub const ALL: [PipelineKind; 2] = [PipelineKind::Wavefront, PipelineKind::Megakernel];

    /// The name used on the command line and in the stats.
    pub fn name(self) -> &'static str {
        match self {
            PipelineKind::Wavefront => "wavefront",
            PipelineKind::Megakernel => "megakernel",
        }
    }
}

impl Named for PipelineKind {
    const WHAT: &'static str = "pipeline";
    const ALL: &'static [Self] = &PipelineKind::ALL;

    fn name(self) -> &'static str {
        PipelineKind::name(self)
    }
}

impl std::str::FromStr for PipelineKind {
    type Err = String;

    /// The value of that name ([`Named::from_name`]).
    fn from_str(name: &str) -> Result<Self, String> {
        Self::from_name(name)
    }
}

/// How to render.
#[derive(Clone, Copy, Debug)]
pub struct RenderSettings {
    /// Samples per pixel.
    pub spp: u32,
    /// Index of the first sample of every pixel [`render`] renders: it renders sample
    /// indices `first_sample .. first_sample + spp`. A sample's random numbers depend on its
    /// index, not on the range, so ranges render independently (a shard of a longer render).
    pub first_sample: u32,
    /// Seed of the random numbers.
    pub seed: u64,
    /// Worker threads.
    pub threads: usize,
    /// The estimator.
    pub estimator: EstimatorKind,
    /// Paths end after this many vertices, without Russian roulette (`u32::MAX`: unbounded,
    /// and Russian roulette ends them).
    pub max_depth: u32,
    /// Children per vertex of the `branching` estimator (ignored by the others).
    pub branching: u32,
    /// Target number of paths per batch.
    pub batch_paths: usize,
    /// Wavefront or per-path loop.
    pub pipeline: PipelineKind,
    /// Compile-time specialisation to the scene's features (false: the general kernels,
    /// for A/B).
    pub specialize: bool,
    /// Where the random numbers come from.
    pub sampler: SamplerKind,
}

impl Default for RenderSettings {
    fn default() -> Self {
        Self {
            spp: 16,
            first_sample: 0,
            seed: 0,
            threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
            estimator: EstimatorKind::default(),
            max_depth: u32::MAX,
            branching: DEFAULT_BRANCHING,
            batch_paths: DEFAULT_BATCH_PATHS,
            pipeline: PipelineKind::default(),
            specialize: true,
            sampler: SamplerKind::default(),
        }
    }
}

impl RenderSettings {
    /// How paths end and split under these settings, or why the combination is refused.
    pub fn policy(&self) -> Result<PathPolicy> {
        if self.max_depth == 0 {
            bail!("--max-depth must be at least 1 (the first surface a camera ray hits)");
        }
        let capped = self.max_depth != u32::MAX;
        let mut policy = PathPolicy {
            max_vertices: self.max_depth.min(MAX_VERTICES),
            roulette: !capped,
            ..PathPolicy::default()
        };
        match self.estimator {
            EstimatorKind::Whitted => {
                policy.stop_after_non_delta = true;
                policy.roulette = false;
            }
            EstimatorKind::Direct => {
                if capped && self.max_depth != 1 {
                    bail!(
                        "--estimator direct is one vertex deep; --max-depth does not apply to it"
                    );
                }
                policy.max_vertices = 1;
                policy.roulette = false;
            }
            EstimatorKind::Branching => {
                if !capped {
                    bail!(
                        "--estimator branching needs --max-depth D (in converge: branching:D): \
                         with N children per vertex an unbounded path tree never ends"
                    );
                }
                if self.branching == 0 {
                    bail!("--branching must be at least 1");
                }
                policy.branching = self.branching;
                let leaves = policy.leaves();
                if leaves > MAX_BRANCH_LEAVES {
                    bail!(
                        "--branching {} with --max-depth {} traces {}^{} = {} paths per camera \
                         sample at the last vertex; more than {MAX_BRANCH_LEAVES} is refused \
                         (lower N or D)",
                        self.branching,
                        self.max_depth,
                        self.branching,
                        self.max_depth - 1,
                        if leaves == u64::MAX {
                            "more than 2^64".to_string()
                        } else {
                            leaves.to_string()
                        }
                    );
                }
                if self.pipeline == PipelineKind::Megakernel && policy.branching > 1 {
                    bail!(
                        "--estimator branching runs on the wavefront only (its children are \
                         queue expansion); use --pipeline wavefront"
                    );
                }
            }
            _ => {}
        }
        Ok(policy)
    }

    /// The estimator's name as tables and CSVs show it: `lecture:3` for a depth cap of 3
    /// vertices, `branching2:4` for 2 children per vertex and 4 vertices.
    pub fn estimator_label(&self) -> String {
        let name = self.estimator.name();
        match self.estimator {
            EstimatorKind::Direct => name.to_string(),
            EstimatorKind::Branching => format!("{name}{}:{}", self.branching, self.max_depth),
            _ if self.max_depth != u32::MAX => format!("{name}:{}", self.max_depth),
            _ => name.to_string(),
        }
    }

    /// Paths one camera sample becomes at its last vertex (1 but for `branching`), for
    /// sizing batches; settings [`Self::policy`] refuses count as 1.
    fn leaves(&self) -> u64 {
        self.policy().map_or(1, |p| p.leaves())
    }

    /// Sample indices per pass when `count` are to be rendered: at most
    /// [`SAMPLES_PER_PASS`], and few enough that one pixel's paths, branched, fit a batch.
    fn samples_per_pass(&self, count: u32) -> u32 {
        let camera_paths = (self.batch_paths.max(1) as u64 / self.leaves()).max(1);
        count
            .clamp(1, SAMPLES_PER_PASS)
            .min(u32::try_from(camera_paths).unwrap_or(u32::MAX))
    }
}

/// Progress after a pass.
#[derive(Clone, Copy, Debug)]
pub struct PassProgress {
    /// Passes finished.
    pub done: u32,
    /// Passes in all.
    pub total: u32,
    /// Samples per pixel finished (of this call's range).
    pub spp_done: u32,
    /// The sample index after the last one finished: every pixel now holds the samples
    /// of the call's range below it.
    pub next_sample: u32,
    /// Seconds since the render began.
    pub seconds: f64,
}

/// What a render produced.
#[derive(Clone, Debug)]
pub struct RenderOutput {
    /// The per-pixel sums.
    pub film: Film,
    /// Per-stage counts and worker-seconds.
    pub profile: Profile,
    /// Wall time of the render (scene loading and BVH build excluded).
    pub seconds: f64,
    /// Paths traced (pixels × spp).
    pub paths: u64,
}

impl RenderOutput {
    /// Rays traced: closest-hit plus shadow rays.
    pub fn rays(&self) -> u64 {
        self.profile.rays()
    }
}

/// One worker's queues, allocated once per render.
struct Scratch {
    paths: PathQueue,
    hits: HitQueue,
    shadows: ShadowQueue,
    /// Sized 0 when the scene has no environment: the escape stage does not exist then.
    escaped: EscapedQueue,
    /// The batch's sample-radiance buffer: one entry per path slot.
    radiance: Vec<Vec3>,
    profile: Profile,
}

impl Scratch {
    fn new(capacity: usize, environment: bool) -> Self {
        Self {
            paths: PathQueue::with_capacity(capacity),
            hits: HitQueue::with_capacity(capacity),
            shadows: ShadowQueue::with_capacity(capacity),
            escaped: EscapedQueue::with_capacity(if environment { capacity } else { 0 }),
            radiance: vec![Vec3::ZERO; capacity],
            profile: Profile::default(),
        }
    }
}

/// Bytes of queue state per in-flight path: the path itself, its hit, its shadow ray, its
/// sample radiance, and its escaped-ray entry when the scene has an environment.
pub fn queue_bytes_per_path(environment: bool) -> usize {
    PathQueue::ITEM_BYTES
        + HitQueue::ITEM_BYTES
        + ShadowQueue::ITEM_BYTES
        + std::mem::size_of::<Vec3>()
        + if environment {
            EscapedQueue::ITEM_BYTES
        } else {
            0
        }
}

/// The batch shape for `settings`: (samples per pass, tile side in pixels). A batch holds
/// about `batch_paths` paths at its widest: for `branching`, that many at the last vertex.
pub fn batch_shape(settings: &RenderSettings) -> (u32, u32) {
    let samples = settings.samples_per_pass(settings.spp);
    let camera_paths = settings.batch_paths.max(1) as f64 / settings.leaves() as f64;
    let side = ((camera_paths / f64::from(samples)).sqrt().round() as u32).max(1);
    (samples, side)
}

/// Why the per-path loop refuses obvhs's trees ([`wavepath_stages::megakernel::trace_paths`]
/// traces the BVH8 only).
pub const MEGAKERNEL_NEEDS_BVH8: &str = "--pipeline megakernel traces wavepath's BVH8 only \
    (it is the wavefront's A/B on the default tree); drop --bvh or use --pipeline wavefront";

/// Renders `world` with `settings` (samples `first_sample .. first_sample + spp` of every
/// pixel), calling `on_pass` after every pass.
pub fn render(
    world: &World,
    settings: &RenderSettings,
    mut on_pass: impl FnMut(PassProgress),
) -> Result<RenderOutput> {
    let mut film = film_for(world, settings, false);
    let end = settings
        .first_sample
        .checked_add(settings.spp)
        .context("the sample range ends beyond 2^32 - 1")?;
    let run = render_samples(
        world,
        settings,
        &mut film,
        settings.first_sample..end,
        |progress, _| {
            on_pass(progress);
            ControlFlow::Continue(())
        },
    )?;
    Ok(RenderOutput {
        film,
        profile: run.profile,
        seconds: run.seconds,
        paths: run.paths,
    })
}

/// An empty film for `world`, cut into the tiles `settings`' batches use; `halves` keeps
/// the odd samples apart for the two-half error estimate.
pub fn film_for(world: &World, settings: &RenderSettings, halves: bool) -> Film {
    let (_, side) = batch_shape(settings);
    let (width, height) = (world.camera.width(), world.camera.height());
    if halves {
        Film::with_halves(width, height, side)
    } else {
        Film::new(width, height, side)
    }
}

/// What rendering a range of samples cost.
#[derive(Clone, Debug)]
pub struct SampleRun {
    /// Per-stage counts and worker-seconds.
    pub profile: Profile,
    /// Wall time.
    pub seconds: f64,
    /// Paths traced (pixels × samples).
    pub paths: u64,
    /// The sample index after the last one rendered: `samples.end`, or less if `on_pass`
    /// stopped the render.
    pub next_sample: u32,
}

/// Adds samples `samples` (sample indices, the same for every pixel) of `world` to `film`
/// (whose tiles set the batches' pixels), calling `on_pass` with the film after every
/// pass; `on_pass` returning `Break` ends the render there (every pixel then holds the same
/// samples). Sample indices key the random numbers, so rendering 0..a then a..b gives the
/// same film bits as 0..b in one call.
pub fn render_samples(
    world: &World,
    settings: &RenderSettings,
    film: &mut Film,
    samples: std::ops::Range<u32>,
    mut on_pass: impl FnMut(PassProgress, &Film) -> ControlFlow<()>,
) -> Result<SampleRun> {
    render_samples_with(world, settings, film, samples, &mut on_pass)
}

/// [`render_samples`] with the callback behind a pointer, so that this function, and every
/// stage kernel instantiated under it, is compiled once, in this crate. Generic over the
/// callback, every crate that called it with a closure compiled its own copy of all the
/// kernels: each test binary took over two minutes to build (BENCHMARKS.md, "Build time and code size").
fn render_samples_with(
    world: &World,
    settings: &RenderSettings,
    film: &mut Film,
    samples: std::ops::Range<u32>,
    on_pass: &mut dyn FnMut(PassProgress, &Film) -> ControlFlow<()>,
) -> Result<SampleRun> {
    if settings.pipeline == PipelineKind::Megakernel && world.tracer.bvh8().is_none() {
        bail!(MEGAKERNEL_NEEDS_BVH8);
    }
    let samples_start = samples.start;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(settings.threads.max(1))
        .build()
        .context("cannot start the worker threads")?;
    let policy = settings.policy()?;
    let side = film.tile_side();
    let count = samples.end.saturating_sub(samples.start);
    let samples_per_pass = settings.samples_per_pass(count);
    // Bounded by MAX_BRANCH_LEAVES (the policy refuses more) times a batch's camera paths.
    let capacity = (side * side * samples_per_pass) as usize * policy.leaves() as usize;
    let scratch: Vec<CachePadded<Mutex<Scratch>>> = (0..pool.current_num_threads())
        .map(|_| {
            CachePadded::new(Mutex::new(Scratch::new(
                capacity,
                world.environment.is_some(),
            )))
        })
        .collect();
    let passes = count.div_ceil(samples_per_pass);
    let features = SceneFeatures::of(world);

    let start = Instant::now();
    let mut next_sample = samples.start;
    for pass in 0..passes {
        let first = samples.start + pass * samples_per_pass;
        let samples = samples_per_pass.min(samples.end - first);
        pool.install(|| {
            film.tiles.par_iter_mut().for_each(|tile| {
                // Each worker only ever locks its own scratch, so the lock is never contended.
                let worker = rayon::current_thread_index().unwrap_or(0) % scratch.len();
                let mut guard = scratch[worker]
                    .lock()
                    .unwrap_or_else(|poisoned| poisoned.into_inner());
                let batch = Batch {
                    world,
                    settings,
                    policy: &policy,
                    tile,
                    first,
                    samples,
                    scratch: &mut guard,
                };
                dispatch(settings.estimator, features, settings.specialize, batch);
            });
        });
        next_sample = first + samples;
        let progress = PassProgress {
            done: pass + 1,
            total: passes,
            spp_done: next_sample - samples_start,
            next_sample,
            seconds: start.elapsed().as_secs_f64(),
        };
        if on_pass(progress, film).is_break() {
            break;
        }
    }
    let seconds = start.elapsed().as_secs_f64();

    let mut profile = Profile::default();
    for s in &scratch {
        profile.merge(
            &s.lock()
                .unwrap_or_else(|poisoned| poisoned.into_inner())
                .profile,
        );
    }
    let paths = u64::from(world.camera.width())
        * u64::from(world.camera.height())
        * u64::from(next_sample - samples_start);
    Ok(SampleRun {
        profile,
        seconds,
        paths,
        next_sample,
    })
}

/// One batch: samples `first .. first + samples` of every pixel of `tile`.
struct Batch<'a> {
    world: &'a World,
    settings: &'a RenderSettings,
    policy: &'a PathPolicy,
    tile: &'a mut FilmTile,
    first: u32,
    samples: u32,
    scratch: &'a mut Scratch,
}

impl Batch<'_> {
    /// The camera samples of the batch.
    fn samples(&self) -> BatchSamples {
        BatchSamples {
            tile: self.tile.tile,
            first_sample: self.first,
            samples: self.samples,
            seed: self.settings.seed,
            sampler: self.settings.sampler,
        }
    }
}

/// A batch runs with the estimator and feature set [`dispatch`] chose, on the pipeline the
/// settings name.
impl Kernel for Batch<'_> {
    type Output = ();

    fn run<E: Estimator, F: FeatureSet>(self) {
        match self.settings.pipeline {
            PipelineKind::Wavefront => trace_batch::<E, F>(self),
            PipelineKind::Megakernel => loop_batch::<E, F>(self),
        }
    }
}

/// Runs one batch (samples `first .. first + samples` of every pixel of `tile`) through
/// every stage until its last path has ended, or until at most [`kernels::tail_paths`] are left and
/// the per-path loop takes them to their ends, then into the film.
fn trace_batch<E: Estimator, F: FeatureSet>(b: Batch<'_>) {
    let camera_samples = b.samples();
    let Batch {
        world,
        policy,
        tile,
        first,
        scratch,
        ..
    } = b;
    let Scratch {
        paths,
        hits,
        shadows,
        escaped,
        radiance,
        profile,
    } = scratch;
    let t = Instant::now();
    generate(&world.camera, &camera_samples, paths, radiance);
    let batch = paths.len();
    profile.record(Stage::Generate, t, batch, batch);
    profile.peak_paths = profile.peak_paths.max(batch as u64);

    // The per-path loop follows one continuation and traces the BVH8 only: branching
    // paths and obvhs's trees (`--bvh`) keep every wave.
    let tail_allowed = policy.branching <= 1 && world.tracer.bvh8().is_some();
    let tail_paths = kernels::tail_paths(world.tracer.all_triangles.is_some());
    let mut bounce = 0;
    while !paths.is_empty() {
        let traced = paths.len();
        if tail_allowed && bounce > 0 && traced <= tail_paths {
            let t = Instant::now();
            let counts = finish_paths::<E, F>(world, policy, paths, bounce, radiance);
            profile.record(Stage::PathLoop, t, traced, traced);
            profile.add_path_loop(&counts);
            paths.clear();
            break;
        }
        let t = Instant::now();
        if bounce == 0 {
            intersect_camera(world, &camera_samples, paths, hits);
        } else {
            intersect(world, paths, hits);
        }
        profile.record(Stage::Intersect, t, traced, traced);
        profile.closest_rays += traced as u64;

        if policy.branches_at(bounce) {
            let t = Instant::now();
            let children = branch(bounce, policy.branching, paths, hits);
            profile.record(Stage::Branch, t, traced, children);
            profile.peak_paths = profile.peak_paths.max(children as u64);
        }

        let n = paths.len();
        let depth = policy.depth(bounce);
        let t = Instant::now();
        let shaded = shade::<E, F>(world, depth, paths, hits, shadows, escaped, radiance);
        profile.record(Stage::Shade, t, n, shaded.shadow_rays);
        profile.missed_rays += shaded.missed as u64;
        profile.texture_lookups += shaded.texture_lookups as u64;
        profile.dielectric_events += shaded.dielectric_events as u64;

        if world.environment.is_some() {
            let t = Instant::now();
            let lit = escape::<E>(world, bounce, escaped, paths, radiance);
            profile.record(Stage::Escape, t, escaped.len(), lit);
        }

        let t = Instant::now();
        let unblocked = occlude(world, shadows, radiance);
        profile.record(Stage::Occlude, t, shaded.shadow_rays, unblocked);
        profile.unblocked_shadow_rays += unblocked as u64;
        profile.shadow_rays += shaded.shadow_rays as u64;

        let t = Instant::now();
        let counts = compact::<E>(bounce, policy, paths);
        profile.record(Stage::Compact, t, n, counts.survived);
        bounce += 1;
    }

    let t = Instant::now();
    accumulate(&radiance[..batch], first, tile);
    profile.record(Stage::Accumulate, t, batch, batch);
}

/// The same batch through the per-path loop: one timed call for all of its paths' work,
/// then the same accumulate stage.
fn loop_batch<E: Estimator, F: FeatureSet>(b: Batch<'_>) {
    let samples = b.samples();
    let batch = samples.len();
    let t = Instant::now();
    let counts = trace_paths::<E, F>(b.world, &samples, b.policy, &mut b.scratch.radiance);
    let profile = &mut b.scratch.profile;
    profile.record(Stage::PathLoop, t, batch, batch);
    profile.peak_paths = 1;
    profile.add_path_loop(&counts);

    let t = Instant::now();
    accumulate(&b.scratch.radiance[..batch], b.first, b.tile);
    profile.record(Stage::Accumulate, t, batch, batch);
}
