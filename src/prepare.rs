//! From a scene path and the user's overrides to a built world and render settings: the
//! part of `wavepath render` that tests and benchmarks share with the CLI.

use crate::pipeline::{MEGAKERNEL_NEEDS_BVH8, PipelineKind, RenderSettings};
use crate::scene::hash::Hashing;
use crate::scene::{self, Scene};
use crate::sys::memory::check_fits;
use anyhow::{Context, Result, anyhow, bail};
use std::path::Path;
use std::time::Instant;
use wavepath_stages::accel::tracer::{BvhKind, ShadowTree};
use wavepath_stages::estimator::EstimatorKind;
use wavepath_stages::film::tile::FilmTile;
use wavepath_stages::sampling::rng::SamplerKind;
use wavepath_stages::world::World;

/// Settings the user gives on the command line, over the scene file's.
#[derive(Clone, Copy, Debug, Default)]
pub struct Overrides {
    /// Samples per pixel.
    pub spp: Option<u32>,
    /// Render only sample indices `start .. end` of every pixel (a shard); sets the spp.
    pub sample_range: Option<(u32, u32)>,
    /// Random seed.
    pub seed: Option<u64>,
    /// Image width.
    pub width: Option<u32>,
    /// Image height.
    pub height: Option<u32>,
    /// Worker threads.
    pub threads: Option<usize>,
    /// Estimator.
    pub estimator: Option<EstimatorKind>,
    /// Maximum path vertices.
    pub max_depth: Option<u32>,
    /// Children per vertex of the `branching` estimator.
    pub branching: Option<u32>,
    /// Paths per batch.
    pub batch_paths: Option<usize>,
    /// BVH layout.
    pub bvh: Option<BvhKind>,
    /// Wavefront or per-path loop.
    pub pipeline: Option<PipelineKind>,
    /// Whether kernels are specialised to the scene's features.
    pub specialize: Option<bool>,
    /// Random-number sequence.
    pub sampler: Option<SamplerKind>,
    /// Whether camera rays may use the world's camera bins (default: yes).
    pub camera_bins: Option<bool>,
    /// Whether shadow rays may skip the triangles that cannot block one (default: yes).
    pub shadow_occluders: Option<bool>,
    /// Whether rays may be traced sixteen at a time against every triangle of a small scene
    /// on a CPU with AVX-512 (default: yes; `wavepath_stages::accel::all_triangles`).
    pub ray_lanes: Option<bool>,
    /// When the scene's files are hashed (default: only if asked for).
    pub hashing: Hashing,
    /// Parameters of a Mitsuba scene (`--define NAME=VALUE`), over its `<default>`s. For
    /// the life of the process, so that the overrides stay `Copy`.
    pub defines: &'static [(String, String)],
}

/// A scene ready to render.
pub struct Prepared {
    /// The loaded scene file.
    pub scene: Scene,
    /// The compiled scene.
    pub world: World,
    /// How to render it.
    pub settings: RenderSettings,
    /// Seconds spent reading files and building the world (BVH included).
    pub load_seconds: f64,
}

/// Bytes per pixel a render holds at its peak besides the film's sums: the preview image
/// and the EXR encoder's buffers. Measured: peak RSS 185 bytes per pixel at 3840×2160 and
/// 205 at 1920×1080 (`/usr/bin/time -v`, 1 spp, 2026-12-18), of which 148 are the sums.
const OUTPUT_BYTES_PER_PIXEL: u64 = 40;

/// Refuses a resolution whose film could not be allocated: more pixels than a `u32` counts
/// (the stages index pixels with one), or more memory than this process may take
/// ([`check_fits`]: the machine's, its cgroup's or its address space's limit). A merge
/// holds one film too, and is checked the same way.
pub fn film_fits(width: u32, height: u32) -> Result<()> {
    let pixels = u64::from(width) * u64::from(height);
    if pixels > u64::from(u32::MAX) {
        bail!(
            "{width}x{height} is {pixels} pixels; at most {} fit one image",
            u32::MAX
        );
    }
    let per_pixel = FilmTile::BYTES_PER_PIXEL as u64 + OUTPUT_BYTES_PER_PIXEL;
    check_fits(
        &format!("a {width}x{height} film ({per_pixel} bytes per pixel)"),
        pixels * per_pixel,
    )
}

/// Loads `path`, applies `overrides`, builds the world. `warn` hears each non-fatal problem
/// as soon as loading finds it, so a warning is not lost when a later step fails.
pub fn prepare(path: &Path, overrides: &Overrides, mut warn: impl FnMut(&str)) -> Result<Prepared> {
    let start = Instant::now();
    let scene = scene::load(path, overrides.hashing, overrides.defines)?;
    scene.warnings.iter().for_each(|w| warn(w));
    let width = overrides.width.unwrap_or(scene.width);
    let height = overrides.height.unwrap_or(scene.height);
    let (first_sample, spp) = match overrides.sample_range {
        Some((start, end)) if overrides.spp.is_some() => {
            bail!("give --spp or --sample-range {start}..{end}, not both")
        }
        Some((start, end)) if start >= end => {
            bail!("the sample range {start}..{end} is empty")
        }
        Some((start, end)) => (start, end - start),
        None => (0, overrides.spp.unwrap_or(scene.spp)),
    };
    if width == 0 || height == 0 {
        bail!("resolution must be positive, got {width}x{height}");
    }
    if spp == 0 {
        bail!("spp must be positive");
    }
    film_fits(width, height)?;
    if overrides.branching.is_some() && overrides.estimator != Some(EstimatorKind::Branching) {
        bail!("--branching N applies to --estimator branching only");
    }
    if overrides.pipeline == Some(PipelineKind::Megakernel)
        && overrides.bvh.is_some_and(|bvh| bvh != BvhKind::Bvh8)
    {
        bail!(MEGAKERNEL_NEEDS_BVH8);
    }
    let camera = scene
        .camera(width, height)
        .with_context(|| path.display().to_string())?;
    let mut world = World::build(&scene.input, camera, overrides.bvh.unwrap_or_default())
        .map_err(|e| anyhow!("{}: {e}", path.display()))?;
    if overrides.camera_bins == Some(false) {
        world.tracer.camera_bins = None;
    }
    if overrides.shadow_occluders == Some(false) {
        world.tracer.shadow_tree = ShadowTree::Whole("--no-shadow-occluders");
        world.tracer.shadow_lanes = None;
    }
    if overrides.ray_lanes == Some(false) {
        world.tracer.all_triangles = None;
        world.tracer.shadow_lanes = None;
    }
    let defaults = RenderSettings::default();
    let settings = RenderSettings {
        spp,
        first_sample,
        seed: overrides.seed.unwrap_or(scene.seed),
        threads: overrides.threads.unwrap_or(defaults.threads).max(1),
        estimator: overrides.estimator.unwrap_or_default(),
        max_depth: overrides
            .max_depth
            .or(scene.max_depth)
            .unwrap_or(defaults.max_depth),
        branching: overrides.branching.unwrap_or(defaults.branching),
        batch_paths: overrides.batch_paths.unwrap_or(defaults.batch_paths),
        pipeline: overrides.pipeline.unwrap_or(defaults.pipeline),
        specialize: overrides.specialize.unwrap_or(defaults.specialize),
        sampler: overrides.sampler.unwrap_or(defaults.sampler),
    };
    // Refuse impossible settings before the render starts, not at its first batch.
    settings.policy()?;
    Ok(Prepared {
        scene,
        world,
        settings,
        load_seconds: start.elapsed().as_secs_f64(),
    })
}
