//! The per-path loop (a "megakernel"): each path traced from the camera to its end before
//! the next one starts, with the very functions the stages run per item.
//!
//! It is not how wavepath renders. It exists to keep the wavefront honest: DESIGN.md's
//! lesson is that a CPU wavefront easily loses to this loop, so `--pipeline megakernel`
//! measures the difference on the same machine, and because both pipelines make the same
//! calls in the same order per path, on the same random numbers, they must produce the
//! same bits — a test oracle for the stage plumbing (queues, compaction, slots).

use crate::accel::bvh8::Bvh8;
use crate::accel::tracer::bvh8_closest_hit as closest_hit;
use crate::estimator::Estimator;
use crate::features::FeatureSet;
use crate::policy::PathPolicy;
use crate::queue::{PathItem, PathQueue};
use crate::stage::escape::escaped_radiance;
use crate::stage::generate::{BatchSamples, camera_path};
use crate::stage::shade::vertex::shade_vertex;
use crate::world::World;
use glam::Vec3;

/// What the per-path loop did: the counts the stages report about themselves.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PathLoopCounts {
    /// Closest-hit rays traced.
    pub closest_rays: usize,
    /// Shadow rays traced.
    pub shadow_rays: usize,
    /// Shadow rays that reached their light.
    pub unblocked: usize,
    /// Closest-hit rays that left the scene.
    pub missed: usize,
    /// Texture lookups.
    pub texture_lookups: usize,
    /// Scattering events at dielectric surfaces.
    pub dielectric_events: usize,
}

/// Traces the batch the generate stage would make from `batch`, one path at a time, writing
/// each path's radiance to `radiance[slot]` exactly as the wavefront's stages do.
///
/// A path here has one continuation: a `policy` that branches is the wavefront's alone (its
/// children would be summed in another order than the wavefront's, so the bits could not
/// match); the caller refuses it.
///
/// The loop traces the world's BVH8, inlined, and nothing else: with obvhs's traversals
/// inlined beside it, each of the loop's specialised copies (about 120) held six more
/// traversals, half of the binary's code and of the release build's time; with them as
/// calls, the loop kept its registers across those calls and ran 2.7 % slower
/// (BENCHMARKS.md, "Build time and code size").
///
/// # Panics
/// If `world` was built with one of obvhs's trees ([`World::bvh8`] is `None`); the caller
/// refuses that first.
pub fn trace_paths<E: Estimator, F: FeatureSet>(
    world: &World,
    batch: &BatchSamples,
    policy: &PathPolicy,
    radiance: &mut [Vec3],
) -> PathLoopCounts {
    run::<E, F>(world, policy, Start::Camera(batch), radiance)
}

/// Takes the wavefront's paths `paths` (each before the closest hit of its vertex `bounce`,
/// with its radiance so far in `radiance[slot]`) to their ends one at a time, as
/// [`trace_paths`] would have from there: the same calls per path in the same order, so the
/// film is the same bits as if the wavefront had gone on. The wavefront hands a batch's
/// last few paths over to this once its waves are too small to pay for a stage call each
/// (long specular chains: the glossy box's batches end in hundreds of waves of one to
/// seven paths).
///
/// # Panics
/// As [`trace_paths`], if `world` has no BVH8; and if `bounce` is 0 (camera rays go through
/// the camera bins, which need the pixel).
pub fn finish_paths<E: Estimator, F: FeatureSet>(
    world: &World,
    policy: &PathPolicy,
    paths: &PathQueue,
    bounce: u32,
    radiance: &mut [Vec3],
) -> PathLoopCounts {
    assert!(bounce > 0, "camera rays are the wavefront's");
    run::<E, F>(world, policy, Start::Queue(paths, bounce), radiance)
}

/// Where the per-path loop's paths come from.
#[derive(Clone, Copy)]
enum Start<'a> {
    /// A batch's camera samples, from their first vertex.
    Camera(&'a BatchSamples),
    /// The wavefront's paths, before the closest hit of their vertex `bounce` (> 0).
    Queue(&'a PathQueue, u32),
}

/// The per-path loop over the paths `start` names. One function for both starts, out of
/// line, so that each estimator and feature set compiles the loop once: with the loop
/// inlined into [`trace_paths`] and [`finish_paths`] alike, the release build took 30 s
/// longer here (BENCHMARKS.md, "Build time and code size"); a call per path instead cost the loop 7 %.
#[inline(never)]
fn run<E: Estimator, F: FeatureSet>(
    world: &World,
    policy: &PathPolicy,
    start: Start<'_>,
    radiance: &mut [Vec3],
) -> PathLoopCounts {
    let Some(bvh) = world.tracer.bvh8() else {
        unreachable!("the per-path loop runs on the BVH8 only, and its caller refuses others")
    };
    let mut counts = PathLoopCounts::default();
    let n = match start {
        Start::Camera(batch) => batch.len(),
        Start::Queue(paths, _) => paths.len(),
    };
    for i in 0..n {
        let (mut path, bounce, hit) = match start {
            Start::Camera(batch) => {
                let path = camera_path(&world.camera, batch, i);
                radiance[path.slot as usize] = Vec3::ZERO;
                let (x, y) = batch.tile.pixel(i % batch.tile.pixels());
                let hit = world
                    .tracer
                    .camera_hit_through(x, y, path.direction, |o, d| closest_hit(bvh, o, d));
                (path, 0, hit)
            }
            Start::Queue(paths, bounce) => {
                let path = paths.get(i);
                (path, bounce, closest_hit(bvh, path.origin, path.direction))
            }
        };
        let gathered = &mut radiance[path.slot as usize];
        follow::<E, F>(
            world,
            bvh,
            policy,
            &mut path,
            gathered,
            bounce,
            hit,
            &mut counts,
        );
    }
    counts
}

/// One path from its vertex `bounce`, whose ray's closest hit is `hit`, to its end.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn follow<E: Estimator, F: FeatureSet>(
    world: &World,
    bvh: &Bvh8,
    policy: &PathPolicy,
    path: &mut PathItem,
    gathered: &mut Vec3,
    mut bounce: u32,
    mut hit: (f32, u32),
    counts: &mut PathLoopCounts,
) {
    loop {
        let (t, triangle) = hit;
        counts.closest_rays += 1;
        let depth = policy.depth(bounce);
        let vertex = shade_vertex::<E, F>(world, depth, path, gathered, triangle, t);
        counts.texture_lookups += usize::from(vertex.texture_lookup);
        counts.dielectric_events += usize::from(vertex.dielectric);
        if vertex.missed {
            counts.missed += 1;
            if F::ENVIRONMENT {
                let (d, pdf, throughput) = (path.direction, path.prev_pdf, path.throughput);
                if let Some(gained) = escaped_radiance::<E>(world, bounce, d, pdf, throughput) {
                    *gathered += gained;
                }
            }
        }
        if let Some(shadow) = vertex.shadow {
            counts.shadow_rays += 1;
            let (o, d, t) = (shadow.origin, shadow.direction, shadow.distance);
            if !world
                .tracer
                .shadow_blocked_through(o, d, t, |o, d, t| bvh.occluded(o, d, t))
            {
                *gathered += shadow.contribution;
                counts.unblocked += 1;
            }
        }
        let goes_on = policy.goes_on::<E>(
            bounce,
            path.alive,
            path.prev_pdf,
            path.key,
            &mut path.throughput,
            path.eta_scale,
        );
        if !goes_on {
            return;
        }
        bounce += 1;
        hit = closest_hit(bvh, path.origin, path.direction);
    }
}
