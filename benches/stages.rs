//! Each stage kernel alone, on fixed input queues recorded from the Cornell box: one batch
//! of 4096 paths (a 16×16 tile × 16 samples, the default batch), taken through the real
//! stages up to the wave each benchmark needs, then run again and again on copies of that
//! wave. What the per-stage profile attributes to a stage inside a render, isolated from
//! the others (no cache left warm by the previous stage but its own input).
//!
//! Run: `cargo bench --bench stages`

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use glam::Vec3;
use std::path::Path;
use std::time::Duration;
use wavepath::render::{Overrides, prepare};
use wavepath_stages::accumulate::accumulate;
use wavepath_stages::bsdf::kinds;
use wavepath_stages::compact::compact;
use wavepath_stages::estimator::Mis;
use wavepath_stages::features::Features;
use wavepath_stages::film::{FilmTile, Tile};
use wavepath_stages::generate::{BatchSamples, generate};
use wavepath_stages::intersect::intersect;
use wavepath_stages::occlude::occlude;
use wavepath_stages::policy::PathPolicy;
use wavepath_stages::queue::{EscapedQueue, HitQueue, PathQueue, ShadowQueue};
use wavepath_stages::rng::SamplerKind;
use wavepath_stages::shade::shade;
use wavepath_stages::world::World;

/// The kernels the Cornell box runs: flat shading, no environment, no textures, diffuse only.
type Cornell = Features<false, false, false, { kinds::LAMBERTIAN }>;

const SIDE: u32 = 16;
const SAMPLES: u32 = 16;
const PATHS: usize = (SIDE * SIDE * SAMPLES) as usize;

/// One wave's queues, as the stages leave them.
#[derive(Clone)]
struct Wave {
    paths: PathQueue,
    hits: HitQueue,
    shadows: ShadowQueue,
    radiance: Vec<Vec3>,
}

impl Wave {
    fn new() -> Self {
        Self {
            paths: PathQueue::with_capacity(PATHS),
            hits: HitQueue::with_capacity(PATHS),
            shadows: ShadowQueue::with_capacity(PATHS),
            radiance: vec![Vec3::ZERO; PATHS],
        }
    }

    /// Shades the wave at vertex `bounce` into its shadow queue.
    fn shade(&mut self, world: &World, bounce: u32) {
        let mut escaped = EscapedQueue::with_capacity(0);
        let depth = PathPolicy::default().depth(bounce);
        shade::<Mis, Cornell>(
            world,
            depth,
            &mut self.paths,
            &self.hits,
            &mut self.shadows,
            &mut escaped,
            &mut self.radiance,
        );
    }
}

fn stages(c: &mut Criterion) {
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell-box/scene.toml");
    let overrides = Overrides {
        width: Some(64),
        height: Some(64),
        ..Default::default()
    };
    let Ok(prepared) = prepare(&scene, &overrides, |_| {}) else {
        panic!("the Cornell box scene must load");
    };
    let world = &prepared.world;
    // The tile in the middle of the image, where camera rays hit the tall box and floor.
    let tile = Tile {
        x0: 24,
        y0: 24,
        width: SIDE,
        height: SIDE,
    };
    let samples = BatchSamples {
        tile,
        first_sample: 0,
        samples: SAMPLES,
        seed: 1,
        sampler: SamplerKind::Independent,
    };
    let policy = PathPolicy::default();

    // Record: camera wave (generated, intersected, shaded), then the second wave.
    let mut camera_wave = Wave::new();
    generate(
        &world.camera,
        &samples,
        &mut camera_wave.paths,
        &mut camera_wave.radiance,
    );
    let generated = camera_wave.clone();
    intersect(world, &camera_wave.paths, &mut camera_wave.hits);
    let intersected = camera_wave.clone();
    camera_wave.shade(world, 0);
    let shaded = camera_wave.clone();
    let mut second_wave = camera_wave.clone();
    compact::<Mis>(0, &policy, &mut second_wave.paths);
    intersect(world, &second_wave.paths, &mut second_wave.hits);

    let mut group = c.benchmark_group("stages_cornell_box_4096_paths");
    group
        .sample_size(50)
        .measurement_time(Duration::from_secs(4));
    let per_item = |group: &mut criterion::BenchmarkGroup<_>, n: usize| {
        group.throughput(Throughput::Elements(n as u64));
    };

    per_item(&mut group, PATHS);
    group.bench_function("generate", |b| {
        b.iter_batched_ref(
            || generated.clone(),
            |w| generate(&world.camera, &samples, &mut w.paths, &mut w.radiance),
            BatchSize::LargeInput,
        )
    });
    per_item(&mut group, generated.paths.len());
    group.bench_function("intersect_camera_rays", |b| {
        b.iter_batched_ref(
            || generated.clone(),
            |w| intersect(world, &w.paths, &mut w.hits),
            BatchSize::LargeInput,
        )
    });
    per_item(&mut group, second_wave.paths.len());
    group.bench_function("intersect_second_bounce", |b| {
        b.iter_batched_ref(
            || second_wave.clone(),
            |w| intersect(world, &w.paths, &mut w.hits),
            BatchSize::LargeInput,
        )
    });
    per_item(&mut group, intersected.paths.len());
    group.bench_function("shade_mis", |b| {
        b.iter_batched_ref(
            || intersected.clone(),
            |w| w.shade(world, 0),
            BatchSize::LargeInput,
        )
    });
    per_item(&mut group, shaded.shadows.len());
    group.bench_function("occlude", |b| {
        b.iter_batched_ref(
            || shaded.clone(),
            |w| occlude(world, &w.shadows, &mut w.radiance),
            BatchSize::LargeInput,
        )
    });
    per_item(&mut group, shaded.paths.len());
    group.bench_function("compact", |b| {
        b.iter_batched_ref(
            || shaded.clone(),
            |w| compact::<Mis>(0, &policy, &mut w.paths),
            BatchSize::LargeInput,
        )
    });
    per_item(&mut group, PATHS);
    group.bench_function("accumulate", |b| {
        b.iter_batched_ref(
            || FilmTile::new(tile, false),
            |film| accumulate(&shaded.radiance, 0, film),
            BatchSize::LargeInput,
        )
    });
    group.finish();
}

criterion_group!(benches, stages);
criterion_main!(benches);
