//! Each stage kernel alone, on fixed input queues recorded from the Cornell box: one batch
//! of 4096 paths (a 16×16 tile × 16 samples, the default batch), taken through the real
//! stages up to the wave each benchmark needs, then run again and again on copies of that
//! wave. What the per-stage profile attributes to a stage inside a render, isolated from
//! the others (no cache left warm by the previous stage but its own input). On a CPU with
//! AVX-512 the Cornell box's intersect and occlude stages test its 36 triangles sixteen
//! rays at a time instead of traversing the BVH (`wavepath_stages::accel::all_triangles`), as in
//! a render.
//!
//! A second group traces the big mesh's incoherent rays (the Cornell box with the
//! million-triangle displaced sphere of `scenes/bigmesh/`, made in memory) through the
//! intersect and occlude stages' queue traversal, rays in turn, and through the lone-ray
//! traversal the per-path loop uses, on the same rays.
//!
//! Run: `cargo bench --bench stages`

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use glam::Vec3;
use std::path::Path;
use std::time::Duration;
use wavepath::prepare::{Overrides, prepare};
use wavepath::procedural::{displaced_sphere, flat_input_triangles};
use wavepath::raybench::{Query, ray_sets};
use wavepath_stages::accel::tracer::BvhKind;
use wavepath_stages::estimator::Mis;
use wavepath_stages::features::Features;
use wavepath_stages::film::tile::{FilmTile, Tile};
use wavepath_stages::material::bsdf::kinds;
use wavepath_stages::policy::PathPolicy;
use wavepath_stages::queue::{EscapedQueue, HitQueue, PathQueue, ShadowQueue};
use wavepath_stages::sampling::rng::SamplerKind;
use wavepath_stages::stage::accumulate::accumulate;
use wavepath_stages::stage::compact::compact;
use wavepath_stages::stage::generate::{BatchSamples, generate};
use wavepath_stages::stage::intersect::intersect;
use wavepath_stages::stage::occlude::occlude;
use wavepath_stages::stage::shade::shade;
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

/// Rays per traced set: enough that the nodes they visit do not stay in the 32 MiB L3
/// between iterations, as a render's rays would not.
const BIG_MESH_RAYS: usize = 1 << 18;

fn big_mesh_rays(c: &mut Criterion) {
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell-box/scene.toml");
    let Ok(prepared) = prepare(&scene, &Overrides::default(), |_| {}) else {
        panic!("the Cornell box scene must load");
    };
    let mut input = prepared.scene.input.clone();
    // The sphere is not a light (the shadow rays aim at the box's light, as in
    // `wavepath rays`); which other material it has does not matter to rays.
    let Some(material) = input
        .triangles
        .iter()
        .map(|t| t.material)
        .find(|&m| !input.materials[m as usize].is_emissive())
    else {
        panic!("the Cornell box has a material that does not emit");
    };
    // `wavepath gen displaced-sphere`'s defaults: the mesh of scenes/bigmesh/.
    let sphere = displaced_sphere(1024, 512, Vec3::new(0.25, 0.45, 0.25), 0.3);
    input
        .triangles
        .extend(flat_input_triangles(sphere, material));
    let Ok(world) = World::build(&input, prepared.world.camera, BvhKind::Bvh8) else {
        panic!("the big mesh must build");
    };
    let Ok(sets) = ray_sets(&world, BIG_MESH_RAYS, 1) else {
        panic!("ray sets");
    };
    let mut group = c.benchmark_group("big_mesh_rays");
    group
        .sample_size(20)
        .measurement_time(Duration::from_secs(6))
        .throughput(Throughput::Elements(BIG_MESH_RAYS as u64));
    let (mut t, mut triangle) = (vec![0.0; BIG_MESH_RAYS], vec![0; BIG_MESH_RAYS]);
    for set in sets.iter().filter(|set| set.name != "primary") {
        let (o, d, tfar) = (&set.origins, &set.directions, &set.tfar);
        match set.query {
            Query::Closest => {
                group.bench_function(format!("{}_closest_in_turn", set.name), |b| {
                    b.iter(|| world.tracer.closest_hits(o, d, &mut t, &mut triangle))
                });
                group.bench_function(format!("{}_closest_alone", set.name), |b| {
                    b.iter(|| {
                        for i in 0..o.len() {
                            (t[i], triangle[i]) = world.tracer.closest_hit(o[i], d[i]);
                        }
                    })
                });
            }
            Query::Occluded => {
                let mut blocked = 0usize;
                group.bench_function(format!("{}_occluded_in_turn", set.name), |b| {
                    b.iter(|| {
                        world
                            .tracer
                            .occluded_each(o, d, tfar, |_, hit| blocked += usize::from(hit))
                    })
                });
                group.bench_function(format!("{}_occluded_alone", set.name), |b| {
                    b.iter(|| {
                        for i in 0..o.len() {
                            blocked += usize::from(world.tracer.occluded(o[i], d[i], tfar[i]));
                        }
                    })
                });
                std::hint::black_box(blocked);
            }
        }
    }
    std::hint::black_box((&t, &triangle));
    group.finish();
}

criterion_group!(benches, stages, big_mesh_rays);
criterion_main!(benches);
