//! Stage **occlude**: shadow rays, stopping at the first blocker.

use crate::queue::ShadowQueue;
use crate::world::World;
use glam::Vec3;

/// Traces every shadow ray; an unblocked one adds its contribution to its path's slot of
/// the sample-radiance buffer `radiance`.
/// Returns how many were unblocked.
pub fn occlude(world: &World, shadows: &ShadowQueue, radiance: &mut [Vec3]) -> usize {
    let mut unblocked = 0;
    for j in 0..shadows.len() {
        if !world.occluded(shadows.origin[j], shadows.direction[j], shadows.distance[j]) {
            radiance[shadows.slot[j] as usize] += shadows.contribution[j];
            unblocked += 1;
        }
    }
    unblocked
}
