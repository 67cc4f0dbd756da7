//! Stage **escape**: paths whose ray left the scene pick up the environment's radiance.
//!
//! It exists only when the scene has an environment (pbrt-v4's escaped-ray queue likewise
//! exists only with infinite lights); without one, shade simply ends missed paths. The
//! weight follows the estimator's rule for emitters ([`crate::estimator`]): in full for a
//! camera ray, after a delta bounce, and without NEE; by the power heuristic under MIS
//! (against NEE's density of sampling that direction); not at all under pure NEE, which
//! already counted the environment.

use crate::estimator::{Estimator, power_heuristic};
use crate::queue::{EscapedQueue, PathQueue};
use crate::world::World;
use glam::Vec3;

/// Adds the environment's radiance to every escaped path after vertex `bounce − 1`
/// (bounce 0 = camera rays). Returns how many paths gained radiance.
pub fn escape<E: Estimator>(
    world: &World,
    bounce: u32,
    escaped: &EscapedQueue,
    paths: &PathQueue,
    radiance: &mut [Vec3],
) -> usize {
    let mut lit = 0;
    for j in 0..escaped.len() {
        let i = escaped.path[j] as usize;
        let gained = escaped_radiance::<E>(
            world,
            bounce,
            paths.direction[i],
            paths.prev_pdf[i],
            paths.throughput[i],
        );
        if let Some(gained) = gained {
            radiance[paths.slot[i] as usize] += gained;
            lit += 1;
        }
    }
    lit
}

/// The radiance one escaped path gains (already weighted and multiplied by its
/// `throughput`), or `None` when the estimator gives the environment no weight here or the
/// scene has none.
#[inline(always)]
pub fn escaped_radiance<E: Estimator>(
    world: &World,
    bounce: u32,
    direction: Vec3,
    prev_pdf: f32,
    throughput: Vec3,
) -> Option<Vec3> {
    let environment = world.environment.as_ref()?;
    let weight = if bounce == 0 || prev_pdf == 0.0 || !E::NEE {
        1.0
    } else if E::MIS {
        power_heuristic(
            prev_pdf,
            environment.pdf(direction) * world.environment_selection,
        )
    } else {
        0.0
    };
    (weight > 0.0).then(|| throughput * environment.eval(direction) * weight)
}
