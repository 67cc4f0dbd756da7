//! Raw ray throughput of the intersect and occlude stages, on fixed ray sets that can be
//! written out and traced by a peer (Embree, `benches/embree_rays.py`) ray for ray.
//!
//! The ray sets follow `../shared/peers/embree_rays.py`: camera rays (the scene's camera,
//! jittered within pixels), incoherent rays (origins uniform in the scene's bounding box
//! shrunk by 0.1 %, directions uniform on the sphere) traced for the closest hit and for
//! occlusion, and shadow rays from those origins towards a point sampled on the emitters
//! (power-proportional, as NEE picks them), stopping at 0.999 of the distance. The stages
//! trace them in batches of the render's batch size, one batch per worker at a time.

use crate::pipeline::DEFAULT_BATCH_PATHS;
use crate::sys::atomic_file::write_atomically;
use anyhow::{Context, Result, bail};
use glam::{Vec2, Vec3};
use rayon::prelude::*;
use std::path::Path;
use std::time::Instant;
use wavepath_stages::queue::NO_HIT;
use wavepath_stages::queue::{HitQueue, PathQueue, ShadowItem, ShadowQueue};
use wavepath_stages::sampling::rng::{path_key, uniform};
use wavepath_stages::stage::intersect::intersect;
use wavepath_stages::world::World;

/// Which query a ray set is traced with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Query {
    /// The closest hit (the intersect stage).
    Closest,
    /// Any hit before `tfar`: the occlude stage's traversal, of every triangle.
    Occluded,
}

impl Query {
    /// The name used in the JSON lines (Embree's query names).
    pub fn name(self) -> &'static str {
        match self {
            Query::Closest => "INTERSECT",
            Query::Occluded => "OCCLUDED",
        }
    }
}

/// A fixed set of rays and the query to trace them with.
#[derive(Clone, Debug)]
pub struct RaySet {
    /// `primary`, `random` or `shadow`.
    pub name: &'static str,
    /// How they are traced.
    pub query: Query,
    /// Ray origins.
    pub origins: Vec<Vec3>,
    /// Unit directions.
    pub directions: Vec<Vec3>,
    /// Ray lengths (infinity: unbounded).
    pub tfar: Vec<f32>,
}

/// The four ray sets, `n` rays each, for `world` (whose camera gives the primary rays).
pub fn ray_sets(world: &World, n: usize, seed: u64) -> Result<Vec<RaySet>> {
    if n == 0 {
        bail!("--rays must be positive");
    }
    // Each set draws from its own keys (seed, set) so the sets are independent.
    let u = |set: u64, i: usize, d: u32| uniform(path_key(seed ^ (set << 32), i as u32, 0), d);
    let camera = &world.camera;
    let (width, height) = (camera.width(), camera.height());
    let pixels = (width as usize) * (height as usize);
    let primary_directions: Vec<Vec3> = (0..n)
        .map(|i| {
            let p = i % pixels;
            let fx = (p % width as usize) as f32 + u(1, i, 0);
            let fy = (p / width as usize) as f32 + u(1, i, 1);
            camera.direction(fx, fy)
        })
        .collect();

    let (lo, hi) = bounds(world);
    let (centre, half) = ((lo + hi) * 0.5, (hi - lo) * 0.5 * 0.999);
    let random_origin =
        |i: usize| centre + half * (2.0 * Vec3::new(u(2, i, 0), u(2, i, 1), u(2, i, 2)) - 1.0);
    let origins: Vec<Vec3> = (0..n).map(random_origin).collect();
    let random_directions: Vec<Vec3> = (0..n)
        .map(|i| {
            let z = 1.0 - 2.0 * u(3, i, 0);
            let phi = std::f32::consts::TAU * u(3, i, 1);
            let r = (1.0 - z * z).max(0.0).sqrt();
            Vec3::new(r * phi.cos(), r * phi.sin(), z)
        })
        .collect();

    let mut sets = vec![
        RaySet {
            name: "primary",
            query: Query::Closest,
            origins: vec![camera.origin(); n],
            directions: primary_directions,
            tfar: vec![f32::INFINITY; n],
        },
        RaySet {
            name: "random",
            query: Query::Closest,
            origins: origins.clone(),
            directions: random_directions.clone(),
            tfar: vec![f32::INFINITY; n],
        },
        RaySet {
            name: "random",
            query: Query::Occluded,
            origins: origins.clone(),
            directions: random_directions,
            tfar: vec![f32::INFINITY; n],
        },
    ];
    if !world.lights.is_empty() {
        let (mut directions, mut tfar) = (Vec::with_capacity(n), Vec::with_capacity(n));
        for (i, o) in origins.iter().enumerate() {
            let light = world.lights.sample(
                u(4, i, 0).min(1.0 - f32::EPSILON),
                Vec2::new(u(4, i, 1), u(4, i, 2)),
            );
            let to_light = light.position - *o;
            let distance = to_light.length();
            directions.push(to_light / distance.max(f32::MIN_POSITIVE));
            tfar.push(0.999 * distance);
        }
        sets.push(RaySet {
            name: "shadow",
            query: Query::Occluded,
            origins,
            directions,
            tfar,
        });
    }
    Ok(sets)
}

/// The world's bounding box.
fn bounds(world: &World) -> (Vec3, Vec3) {
    let (mut lo, mut hi) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
    for t in &world.tracer.triangles {
        for v in [t.v0, t.v1, t.v2] {
            lo = lo.min(v.into());
            hi = hi.max(v.into());
        }
    }
    (lo, hi)
}

/// One worker's queues.
struct Queues {
    paths: PathQueue,
    hits: HitQueue,
    shadows: ShadowQueue,
}

impl Queues {
    fn new() -> Self {
        Self {
            paths: PathQueue::with_capacity(DEFAULT_BATCH_PATHS),
            hits: HitQueue::with_capacity(DEFAULT_BATCH_PATHS),
            shadows: ShadowQueue::with_capacity(DEFAULT_BATCH_PATHS),
        }
    }
}

/// Traces `set` through the intersect or occlude stage on `pool`; returns the wall seconds
/// and how many rays hit (closest) or were occluded.
pub fn trace(world: &World, set: &RaySet, pool: &rayon::ThreadPool) -> (f64, usize) {
    let n = set.origins.len();
    let start = Instant::now();
    let hits: usize = pool.install(|| {
        (0..n.div_ceil(DEFAULT_BATCH_PATHS))
            .into_par_iter()
            .map_init(Queues::new, |q, batch| {
                let range = batch * DEFAULT_BATCH_PATHS..((batch + 1) * DEFAULT_BATCH_PATHS).min(n);
                trace_batch(world, set, range, q)
            })
            .sum()
    });
    (start.elapsed().as_secs_f64(), hits)
}

fn trace_batch(
    world: &World,
    set: &RaySet,
    range: std::ops::Range<usize>,
    q: &mut Queues,
) -> usize {
    let len = range.len();
    match set.query {
        Query::Closest => {
            q.paths.set_len(len);
            q.paths.origin[..len].copy_from_slice(&set.origins[range.clone()]);
            q.paths.direction[..len].copy_from_slice(&set.directions[range]);
            intersect(world, &q.paths, &mut q.hits);
            q.hits.triangle[..len]
                .iter()
                .filter(|&&t| t != NO_HIT)
                .count()
        }
        Query::Occluded => {
            q.shadows.clear();
            for (j, i) in range.enumerate() {
                q.shadows.push(ShadowItem {
                    origin: set.origins[i],
                    direction: set.directions[i],
                    distance: set.tfar[i],
                    contribution: Vec3::ONE,
                    slot: j as u32,
                });
            }
            // The whole scene, as Embree traces it: these are not all segments between
            // points of the scene, which the occlude stage's shadow tree assumes.
            let mut blocked = 0;
            world.tracer.occluded_each(
                &q.shadows.origin[..len],
                &q.shadows.direction[..len],
                &q.shadows.distance[..len],
                |_, hit| blocked += usize::from(hit),
            );
            blocked
        }
    }
}

/// Writes the world's triangles (`triangles.f32`: 9 little-endian f32 per triangle) and each
/// ray set (`<name>-<query>.f32`: origin, direction, tfar, 7 f32 per ray) into `dir`, for a
/// peer to trace the very same rays.
pub fn write_rays(dir: &Path, world: &World, sets: &[RaySet]) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let triangles: Vec<f32> = world
        .tracer
        .triangles
        .iter()
        .flat_map(|t| [t.v0, t.v1, t.v2])
        .flat_map(|v| v.to_array())
        .collect();
    write_f32s(&dir.join("triangles.f32"), &triangles)?;
    for set in sets {
        let rays: Vec<f32> = (0..set.origins.len())
            .flat_map(|i| {
                let (o, d) = (set.origins[i], set.directions[i]);
                [o.x, o.y, o.z, d.x, d.y, d.z, set.tfar[i]]
            })
            .collect();
        let name = format!("{}-{}.f32", set.name, set.query.name());
        write_f32s(&dir.join(name), &rays)?;
    }
    Ok(())
}

fn write_f32s(path: &Path, values: &[f32]) -> Result<()> {
    let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    write_atomically(path, &bytes)
}
