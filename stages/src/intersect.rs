//! Stage **intersect**: the closest hit of every path's ray. The first wave of a batch,
//! its camera rays, goes through [`intersect_camera`], which knows each ray's pixel and so
//! can use the world's per-block triangle lists ([`crate::camera_bins`]).

use crate::film::Tile;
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

/// [`intersect`] for a batch's camera rays, straight from the generate stage: slot
/// `s · pixels + p` holds a ray from the camera's origin through the tile's pixel `p`, which
/// picks its block of the world's camera bins ([`World::camera_hit`]).
pub fn intersect_camera(world: &World, tile: &Tile, paths: &PathQueue, hits: &mut HitQueue) {
    let n = paths.len();
    hits.set_len(n);
    let (mut x, mut y) = (tile.x0, tile.y0);
    for i in 0..n {
        let (t, triangle) = world.camera_hit(x, y, paths.direction[i]);
        hits.t[i] = t;
        hits.triangle[i] = triangle;
        x += 1;
        if x == tile.x0 + tile.width {
            x = tile.x0;
            y += 1;
            if y == tile.y0 + tile.height {
                y = tile.y0;
            }
        }
    }
}
