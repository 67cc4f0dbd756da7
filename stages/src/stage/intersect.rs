//! Stage **intersect**: the closest hit of every path's ray. The first wave of a batch,
//! its camera rays, goes through [`intersect_camera`], which knows each ray's pixel and so
//! can use the world's per-block triangle lists ([`crate::accel::camera_bins`]).

use crate::queue::{HitQueue, PathQueue};
use crate::stage::generate::{BatchSamples, CameraSlots};
use crate::world::World;

/// Writes the closest hit of each path's ray into `hits` (index-aligned with `paths`).
pub fn intersect(world: &World, paths: &PathQueue, hits: &mut HitQueue) {
    let n = paths.len();
    hits.set_len(n);
    world.tracer.closest_hits(
        &paths.origin[..n],
        &paths.direction[..n],
        &mut hits.t[..n],
        &mut hits.triangle[..n],
    );
}

/// [`intersect`] for the camera rays of `batch`, straight from the generate stage: each
/// slot's ray starts at the camera's origin and goes through its pixel (in the generate
/// stage's slot order), which picks its block of the world's camera bins
/// ([`World::camera_hit`]).
pub fn intersect_camera(
    world: &World,
    batch: &BatchSamples,
    paths: &PathQueue,
    hits: &mut HitQueue,
) {
    if world.tracer.camera_bins.is_none() {
        // Camera rays are the queue's rays, from the camera's origin: the BVH's batch
        // traversal ([`World::closest_hits`]) gives the same hits as `camera_hit`.
        return intersect(world, paths, hits);
    }
    let n = paths.len();
    hits.set_len(n);
    let mut slots = CameraSlots::new(batch);
    for i in 0..n {
        let (x, y, _) = slots.next();
        let (t, triangle) = world.tracer.camera_hit(x, y, paths.direction[i]);
        hits.t[i] = t;
        hits.triangle[i] = triangle;
    }
}
