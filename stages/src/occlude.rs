//! Stage **occlude**: shadow rays, stopping at the first blocker.

use crate::queue::{PathQueue, ShadowQueue};
use crate::world::World;

/// Traces every shadow ray; an unblocked one adds its contribution to its path's radiance.
/// Returns how many were unblocked.
pub fn occlude(world: &World, shadows: &ShadowQueue, paths: &mut PathQueue) -> usize {
    let mut unblocked = 0;
    for j in 0..shadows.len() {
        if !world.occluded(shadows.origin[j], shadows.direction[j], shadows.distance[j]) {
            paths.radiance[shadows.path[j] as usize] += shadows.contribution[j];
            unblocked += 1;
        }
    }
    unblocked
}
