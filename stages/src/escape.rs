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

/// Adds the environment's radiance to every escaped path after vertex `bounce − 1`
/// (bounce 0 = camera rays). Returns how many paths gained radiance.
pub fn escape<E: Estimator>(
    world: &World,
    bounce: u32,
    escaped: &EscapedQueue,
    paths: &mut PathQueue,
) -> usize {
    let Some(environment) = &world.environment else {
        return 0;
    };
    let mut lit = 0;
    for j in 0..escaped.len() {
        let i = escaped.path[j] as usize;
        let direction = paths.direction[i];
        let prev_pdf = paths.prev_pdf[i];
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
        if weight > 0.0 {
            paths.radiance[i] += paths.throughput[i] * environment.eval(direction) * weight;
            lit += 1;
        }
    }
    lit
}
