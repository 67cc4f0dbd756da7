//! Stage **intersect**: the closest hit of every path's ray.

use crate::queue::{HitQueue, PathQueue};
use crate::world::World;

/// Writes the closest hit of each path's ray into `hits` (index-aligned with `paths`).
pub fn intersect(world: &World, paths: &PathQueue, hits: &mut HitQueue) {
    let n = paths.len();
    hits.set_len(n);
    for i in 0..n {
        let (t, triangle) = world.closest_hit(paths.origin[i], paths.direction[i]);
        hits.t[i] = t;
        hits.triangle[i] = triangle;
    }
}
