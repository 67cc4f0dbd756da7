//! Hit points and points on triangles, eight at a time.
//!
//! Every shaded vertex starts with [`crate::geometry::surface::hit_point`]: two cross products, a
//! division and the point's error bound, a chain the scalar shade code waits on before
//! anything else. The wavefront has a queue of hits, so the shade stage computes them for
//! [`CHUNK`] paths at a time in lanes ([`HitPoints`]) and shades each vertex from its
//! precomputed point; the per-path loop computes its one point in the scalar code. Both are
//! the same operations in the same order (`vec3x8.rs`), so the points are bit-identical
//! (`tests/pipelines.rs`, and the tests below).

use crate::geometry::surface::{EXTENT_ULPS, NEAR_EDGE, SurfacePoint, gamma};
use crate::queue::NO_HIT;
use crate::queue::{HitQueue, PathQueue};
use crate::simd::vec3x8::{Lanes3, PointLanes};
use crate::world::World;
use glam::Vec3;
use wide::f32x8;

/// Paths whose hit points are computed ahead of their shading: a few groups of eight,
/// small enough for the points to stay in the L1 cache until they are shaded.
pub const CHUNK: usize = 64;

const LANES: usize = 8;

/// [`crate::geometry::surface::point_from_barycentric`] lane by lane: the points with barycentrics
/// (1 − b1 − b2, b1, b2) on triangles (`v0`, `v1`, `v2`), and those barycentrics.
#[inline(always)]
pub fn point_from_barycentric(
    v0: Lanes3,
    v1: Lanes3,
    v2: Lanes3,
    b1: f32x8,
    b2: f32x8,
) -> (PointLanes, Lanes3) {
    let (e1, e2) = (v1 - v0, v2 - v0);
    let (d1, d2) = (e1.scale(b1), e2.scale(b2));
    let position = v0 + (d1 + d2);
    let extent = e1.abs().max(e2.abs()).max((v2 - v1).abs()).max_element();
    let point = PointLanes {
        position,
        error: position.abs().scale(f32x8::splat(gamma(1)))
            + (d1.abs() + d2.abs()).scale(f32x8::splat(gamma(5)))
            + Lanes3::splat(Vec3::splat(gamma(16))).scale(extent),
        extent,
    };
    let barycentric = Lanes3 {
        x: f32x8::ONE - b1 - b2,
        y: b1,
        z: b2,
    };
    (point, barycentric)
}

/// [`crate::geometry::surface::hit_point`] lane by lane: where each ray (`origin`, `direction`) meets
/// the plane of its triangle, and the point's barycentrics.
#[inline(always)]
pub fn hit_point(
    v0: Lanes3,
    v1: Lanes3,
    v2: Lanes3,
    origin: Lanes3,
    direction: Lanes3,
) -> (PointLanes, Lanes3) {
    let e1 = v1 - v0;
    let e2 = v2 - v0;
    let p = cross(direction, e2);
    let inv_det = f32x8::ONE / e1.dot(p);
    let s = origin - v0;
    let q = cross(s, e1);
    let b1 = s.dot(p) * inv_det;
    let b1 = b1
        .is_nan()
        .select(f32x8::ZERO, clamp(b1, f32x8::ZERO, f32x8::ONE));
    let b2 = clamp(direction.dot(q) * inv_det, f32x8::ZERO, f32x8::ONE - b1);
    // surface::edge_margin, lane by lane, where any lane is near an edge.
    let near = f32x8::splat(NEAR_EDGE);
    let far = b1.simd_ge(near) & b2.simd_ge(near) & (f32x8::ONE - b1 - b2).simd_ge(near);
    if far.to_bitmask() == 0xFF {
        return point_from_barycentric(v0, v1, v2, b1, b2);
    }
    let (on_edge, _) = point_from_barycentric(v0, v1, v2, b1, b2);
    let magnitude = on_edge.position.abs().max_element();
    let margin = f32x8::splat(2.0 * EXTENT_ULPS * f32::EPSILON)
        * magnitude.fast_min(on_edge.extent)
        / on_edge.extent;
    let margin = margin
        .simd_gt(f32x8::ZERO)
        .select(margin.fast_min(f32x8::splat(0.25)), f32x8::ZERO);
    let b1 = clamp(b1, margin, f32x8::ONE - f32x8::splat(2.0) * margin);
    let b2 = clamp(b2, margin, (f32x8::ONE - b1 - margin).fast_max(margin));
    point_from_barycentric(v0, v1, v2, b1, b2)
}

/// glam's `Vec3::cross`, lane by lane.
#[inline(always)]
fn cross(a: Lanes3, b: Lanes3) -> Lanes3 {
    Lanes3 {
        x: a.y * b.z - b.y * a.z,
        y: a.z * b.x - b.z * a.x,
        z: a.x * b.y - b.x * a.y,
    }
}

/// `f32::clamp` lane by lane (a NaN stays NaN).
#[inline(always)]
fn clamp(x: f32x8, min: f32x8, max: f32x8) -> f32x8 {
    let x = x.simd_lt(min).select(min, x);
    x.simd_gt(max).select(max, x)
}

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
            let (point, barycentric) = hit_point(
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::surface;
    use crate::test_support::lcg;

    /// The same bits, or both NaN (whose payload the instruction order may change).
    fn same(a: f32, b: f32) -> bool {
        a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
    }

    fn same3(a: Vec3, b: Vec3) -> bool {
        (0..3).all(|i| same(a[i], b[i]))
    }

    #[test]
    fn lanes_give_the_scalar_hit_points_bit_for_bit() {
        let mut state = 3;
        let mut r = move || lcg(&mut state);
        for _ in 0..500 {
            // Triangles of every size and place, among them slivers, with rays through,
            // beside (clamped barycentrics) and parallel to them.
            let scale = 10f32.powi((r() * 8.0) as i32 - 4);
            let v: [[Vec3; 3]; LANES] = std::array::from_fn(|_| {
                let centre = Vec3::new(r(), r(), r()) * 100.0;
                std::array::from_fn(|_| centre + Vec3::new(r(), r(), r()) * scale)
            });
            let origin: [Vec3; LANES] = std::array::from_fn(|_| Vec3::new(r(), r(), r()) * 200.0);
            let direction: [Vec3; LANES] = std::array::from_fn(|lane| {
                let [a, b, c] = v[lane];
                let target = a * r() + b * r() + c * r();
                let d = (target - origin[lane]).normalize();
                if lane == 7 { (b - a).normalize() } else { d }
            });
            let (point, barycentric) = hit_point(
                Lanes3::from_fn(|l| v[l][0]),
                Lanes3::from_fn(|l| v[l][1]),
                Lanes3::from_fn(|l| v[l][2]),
                Lanes3::from_fn(|l| origin[l]),
                Lanes3::from_fn(|l| direction[l]),
            );
            for lane in 0..LANES {
                let want = surface::hit_point(v[lane], origin[lane], direction[lane]);
                assert!(same3(point.position.lane(lane), want.position));
                assert!(same3(point.error.lane(lane), want.error));
                assert!(
                    same3(barycentric.lane(lane), want.barycentric),
                    "lane {lane}: {} vs {} ({:?})",
                    barycentric.lane(lane),
                    want.barycentric,
                    v[lane]
                );
                assert!(same(point.extent.to_array()[lane], want.extent));
            }
        }
    }
}
