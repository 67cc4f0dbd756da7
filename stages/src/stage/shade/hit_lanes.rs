//! Hit points and points on triangles, eight at a time.
//!
//! Every shaded vertex starts with [`crate::geometry::surface::hit_point`]: two cross products, a
//! division and the point's error bound, a chain the scalar shade code waits on before
//! anything else. The wavefront has a queue of hits, so the shade stage computes them for
//! [`CHUNK`] paths at a time in lanes ([`HitPoints`]) and shades each vertex from its
//! precomputed point; the per-path loop computes its one point in the scalar code. Both are
//! the same operations in the same order (`vec3x8.rs`), so the points are bit-identical
//! (`tests/pipelines.rs`, and the tests below).

use crate::geometry::surface::{SurfacePoint, hit_point_lanes};
use crate::queue::NO_HIT;
use crate::queue::{HitQueue, PathQueue};
use crate::simd::vec3x8::Lanes3;
use crate::world::World;
use glam::Vec3;

/// Paths whose hit points are computed ahead of their shading: a few groups of eight,
/// small enough for the points to stay in the L1 cache until they are shaded.
pub const CHUNK: usize = 64;

const LANES: usize = 8;

/// The hit points of a chunk of the path queue, computed ahead of shading.
pub struct HitPoints {
    start: usize,
    points: [SurfacePoint; CHUNK],
}

impl Default for HitPoints {
    fn default() -> Self {
        Self::new()
    }
}

impl HitPoints {
    /// Room for a chunk's points.
    pub fn new() -> Self {
        let origin = SurfacePoint {
            position: Vec3::ZERO,
            error: Vec3::ZERO,
            barycentric: Vec3::ZERO,
            extent: 0.0,
        };
        Self {
            start: 0,
            points: [origin; CHUNK],
        }
    }

    /// Computes the hit points of paths `start .. start + len` (`len` ≤ [`CHUNK`]) of
    /// `paths`, whose rays hit `hits`. A path that missed gets a meaningless point.
    pub fn compute(
        &mut self,
        world: &World,
        paths: &PathQueue,
        hits: &HitQueue,
        start: usize,
        len: usize,
    ) {
        debug_assert!(len <= CHUNK);
        self.start = start;
        for group in (0..len).step_by(LANES) {
            let live = (len - group).min(LANES);
            // Lanes past the chunk's end repeat its last path; a miss has no triangle, so
            // its lane computes on zeros (a NaN point that shading never reads).
            let path = |lane: usize| start + group + lane.min(live - 1);
            let vertices: [[Vec3; 3]; LANES] = std::array::from_fn(|lane| {
                let triangle = hits.triangle[path(lane)];
                if triangle == NO_HIT {
                    [Vec3::ZERO; 3]
                } else {
                    world.vertices(triangle)
                }
            });
            let (point, barycentric) = hit_point_lanes(
                Lanes3::from_fn(|lane| vertices[lane][0]),
                Lanes3::from_fn(|lane| vertices[lane][1]),
                Lanes3::from_fn(|lane| vertices[lane][2]),
                Lanes3::from_fn(|lane| paths.origin[path(lane)]),
                Lanes3::from_fn(|lane| paths.direction[path(lane)]),
            );
            let extent = point.extent.to_array();
            for (lane, slot) in self.points[group..group + live].iter_mut().enumerate() {
                *slot = SurfacePoint {
                    position: point.position.lane(lane),
                    error: point.error.lane(lane),
                    barycentric: barycentric.lane(lane),
                    extent: extent[lane],
                };
            }
        }
    }

    /// The hit point of path `i` of the queue (which must lie in the chunk computed last).
    #[inline(always)]
    pub fn get(&self, i: usize) -> SurfacePoint {
        self.points[i - self.start]
    }
}
