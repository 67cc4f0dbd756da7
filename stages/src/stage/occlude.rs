//! Stage **occlude**: shadow rays, stopping at the first blocker.

use crate::queue::ShadowQueue;
use crate::world::World;
use glam::Vec3;

/// Traces every shadow ray; an unblocked one adds its contribution to its path's slot of
/// the sample-radiance buffer `radiance`.
/// Returns how many were unblocked.
pub fn occlude(world: &World, shadows: &ShadowQueue, radiance: &mut [Vec3]) -> usize {
    let n = shadows.len();
    let mut unblocked = 0;
    world.tracer.shadows_blocked_each(
        &shadows.origin[..n],
        &shadows.direction[..n],
        &shadows.distance[..n],
        |j, blocked| {
            if !blocked {
                radiance[shadows.slot[j] as usize] += shadows.contribution[j];
                unblocked += 1;
            }
        },
    );
    unblocked
}
