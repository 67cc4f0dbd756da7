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
use crate::queue::{HitQueue, PathQueue};
use crate::queue::{NO_HIT, soa_batch};
use crate::simd::vec3x8::Lanes3;
use crate::world::World;
use glam::Vec3;

/// Paths whose hit points are computed ahead of their shading: a few groups of eight,
/// small enough for the points to stay in the L1 cache until they are shaded.
pub const CHUNK: usize = 64;

const LANES: usize = 8;

soa_batch! {
    /// A chunk's hit points, one column per field.
    pub struct ChunkPoints of SurfacePoint [CHUNK] {
        pub position: Vec3,
        pub error: Vec3,
        pub barycentric: Vec3,
        pub extent: f32,
    }
}

/// The hit points of a chunk of the path queue, computed ahead of shading.
#[derive(Default)]
pub struct HitPoints {
    start: usize,
    points: ChunkPoints,
}

impl HitPoints {
    /// Room for a chunk's points.
    pub fn new() -> Self {
        Self::default()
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
        self.points.clear();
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
            for (lane, &extent) in extent.iter().enumerate().take(live) {
                self.points.push(SurfacePoint {
                    position: point.position.lane(lane),
                    error: point.error.lane(lane),
                    barycentric: barycentric.lane(lane),
                    extent,
                });
            }
        }
    }

    /// The hit point of path `i` of the queue (which must lie in the chunk computed last).
    #[inline(always)]
    pub fn get(&self, i: usize) -> SurfacePoint {
        self.points.get(i - self.start)
    }
}
