//! Points on triangles, and ray origins moved off them so a spawned ray cannot re-hit the
//! surface it leaves.
//!
//! A fixed epsilon either leaks light (too small for large coordinates) or opens gaps at
//! contacts (too large for small ones). Two bounds are combined instead:
//!
//! - the rounding error of the interpolated point itself. It is computed as
//!   v₀ + b₁(v₁ − v₀) + b₂(v₂ − v₀): one rounding at the point's own magnitude, the rest at
//!   the triangle's scale, so the bound is γ₁ · |p| + γ₅ · (|b₁ e₁| + |b₂ e₂|) per coordinate.
//!   pbrt-v4's b₀v₀ + b₁v₁ + b₂v₂ (§6.8) rounds three products of the vertices' magnitude,
//!   and its bound γ₇ · Σ |bᵢ vᵢ| is 7 ulps of |p| where this one is 1: for a Cornell box
//!   (2 units across) moved 1e5 away that is 2.1 % of the box against 0.3 %;
//! - plus γ₁₆ · (the triangle's extent) for the error of the *next* intersection test. The
//!   Möller–Trumbore test computes t from v₀ − origin and the edges, quantities of the
//!   triangle's size, so the error is of that size and not of the point's distance from the
//!   origin: a point near the centre of a floor with corners at ±1000 has coordinates ~0
//!   and, on the plane y = 0, an exact y, yet its next test errs by ~1e-4. (This term was
//!   γ₁₆ · max |vᵢ| until a Cornell box moved 1e5 away came out 17 % dark on its red wall:
//!   0.1 units of offset, 5 % of the box);
//! - then a margin along the normal after Wächter and Binder ("A Fast and Robust Method for
//!   Avoiding Self-Intersection", Ray Tracing Gems, ch. 6): their 256 ulps of the point's
//!   coordinates, but never more than 256 ulps of the triangle's extent, so that the offset
//!   does not grow with the distance from the origin, and without their absolute floor.
//!
//! With the second alone, 5 % of the shadow rays from a 2000-unit floor re-hit it
//! (`tests/environment.rs`). The γ₁₆ term keeps the box from vanishing for a point exactly
//! on an axis plane through the origin.

use crate::simd::vec3x8::{Lanes3, clamp, cross};
use glam::Vec3;
use wide::f32x8;

/// γ(n) of Higham's error analysis: the bound on the relative error of n rounded f32
/// operations (unit roundoff 2⁻²⁴).
pub const fn gamma(n: u32) -> f32 {
    let e = (n as f32) * f32::EPSILON * 0.5;
    e / (1.0 - e)
}

/// A point on a triangle with a bound on its rounding error.
#[derive(Clone, Copy, Debug)]
pub struct SurfacePoint {
    /// The interpolated position.
    pub position: Vec3,
    /// Per-coordinate bound on |computed − exact position|.
    pub error: Vec3,
    /// Barycentric weights of the triangle's vertices (v0, v1, v2).
    pub barycentric: Vec3,
    /// The triangle's size: the largest coordinate difference between its vertices.
    pub extent: f32,
}

/// Where the ray (`origin`, `direction`) meets the plane of triangle (v0, v1, v2),
/// interpolated from its barycentrics.
#[inline(always)]
pub fn hit_point(v: [Vec3; 3], origin: Vec3, direction: Vec3) -> SurfacePoint {
    let e1 = v[1] - v[0];
    let e2 = v[2] - v[0];
    let p = direction.cross(e2);
    let inv_det = 1.0 / e1.dot(p);
    let s = origin - v[0];
    let q = s.cross(e1);
    // Clamping keeps the point on the triangle when the hit grazed an edge. A ray in the
    // triangle's plane has no barycentrics (0 · ∞): a NaN b1 would make 1 − b1 a NaN bound,
    // on which `f32::clamp` panics, so it counts as 0 (b2 stays NaN, and so does the point).
    let b1 = s.dot(p) * inv_det;
    let b1 = if b1.is_nan() { 0.0 } else { b1.clamp(0.0, 1.0) };
    let b2 = (direction.dot(q) * inv_det).clamp(0.0, 1.0 - b1);
    // Written so that a NaN b2 counts as near: the lanes clamp such a point's b1 too.
    let far_from_edges = b1 >= NEAR_EDGE && b2 >= NEAR_EDGE && 1.0 - b1 - b2 >= NEAR_EDGE;
    if !far_from_edges {
        let on_edge = point_from_barycentric(v, b1, b2);
        let margin = edge_margin(on_edge.position.abs().max_element(), on_edge.extent);
        let b1 = b1.clamp(margin, 1.0 - 2.0 * margin);
        // 1 − 2·margin rounds, so 1 − b1 − margin can fall an ulp below the margin.
        let b2 = b2.clamp(margin, (1.0 - b1 - margin).max(margin));
        return point_from_barycentric(v, b1, b2);
    }
    point_from_barycentric(v, b1, b2)
}

/// Twice the largest [`edge_margin`]: a point whose barycentrics are all at least this far
/// from 0 is left where it is, so only hits this close to an edge pay for the margin (it
/// made the per-path loop 7 % slower when every hit paid). Clamping such a
/// point to the margin changes none of its bits, so the lanes, which clamp a whole group
/// if any of its points is near an edge, give the same points.
pub const NEAR_EDGE: f32 = 4.0 * EXTENT_ULPS * f32::EPSILON;

/// How far inside its triangle's edges a hit point is kept, as a barycentric: 2 ×
/// [`EXTENT_ULPS`] ulps of the smaller of the point's largest coordinate `magnitude` and the
/// triangle's `extent`, over the extent (0 for a degenerate triangle).
///
/// A hit exactly on the edge where two walls meet lies on both walls' planes, and its
/// origin, offset along its own wall's normal only ([`offset_origin`]), stayed on the
/// other's: the next ray met that wall at t = 0 from behind, turned outwards and left a
/// closed box (`tests/furnace.rs`: 1 of the 1.3·10⁶ rays of its `lecture` run).
/// Kept twice the normal offset's margin from the edge (on a well-shaped triangle, whose
/// altitudes are about its extent), the origin stays off a neighbour's plane for corners
/// down to about 30°. The margin is of the same scale as that offset, not of the triangle's
/// size: 2⁻¹⁴ of a plane 10⁴ across moved the points near its diagonal by 0.6 units, and a
/// light one unit above it came out 14 % too bright (`tests/stress.rs`).
#[inline(always)]
pub fn edge_margin(magnitude: f32, extent: f32) -> f32 {
    let margin = 2.0 * EXTENT_ULPS * f32::EPSILON * magnitude.min(extent) / extent;
    if margin > 0.0 { margin.min(0.25) } else { 0.0 }
}

/// The point with barycentrics (1 − b1 − b2, b1, b2) on triangle `v`.
#[inline(always)]
pub fn point_from_barycentric(v: [Vec3; 3], b1: f32, b2: f32) -> SurfacePoint {
    let (e1, e2) = (v[1] - v[0], v[2] - v[0]);
    let (d1, d2) = (b1 * e1, b2 * e2);
    let position = v[0] + (d1 + d2);
    let extent = e1
        .abs()
        .max(e2.abs())
        .max((v[2] - v[1]).abs())
        .max_element();
    SurfacePoint {
        position,
        error: gamma(1) * position.abs()
            + gamma(5) * (d1.abs() + d2.abs())
            + Vec3::splat(gamma(16) * extent),
        barycentric: Vec3::new(1.0 - b1 - b2, b1, b2),
        extent,
    }
}

/// The margin beyond the error box, in units of f32 epsilon × min(the point's largest
/// coordinate, the triangle's extent). Wächter and Binder step 256 ulps of the point's
/// coordinates, which grows with the distance from the origin (2 units at 1e5: a Cornell
/// box moved 1e5 away spawned every ray outside itself), and add an absolute 1/65536 near
/// the origin (7 % of a Cornell box scaled by 1e-4, which let light through its walls).
/// Bounding the step by the triangle's extent keeps it within the geometry's own scale,
/// and dropping the floor leaves the error box to do the work near the origin
/// (`tests/stress.rs`).
pub const EXTENT_ULPS: f32 = 256.0;

/// `point` moved off its surface to the side of the unit normal `normal` that `towards`
/// points into: out of its error box, then a margin of [`EXTENT_ULPS`] ulps of the
/// smaller of its coordinates and the triangle's extent.
#[inline(always)]
pub fn offset_origin(point: &SurfacePoint, normal: Vec3, towards: Vec3) -> Vec3 {
    let n = if towards.dot(normal) < 0.0 {
        -normal
    } else {
        normal
    };
    // The point's magnitude, or its error where that is larger (a point at the origin).
    let magnitude = point
        .position
        .abs()
        .max_element()
        .max(point.error.max_element());
    let scale = magnitude.min(point.extent);
    let distance = normal.abs().dot(point.error) + EXTENT_ULPS * f32::EPSILON * scale;
    point.position + distance * n
}

// The 8-lane twins of the functions above, operation for operation, for the lane kernels.

/// A surface point's lanes: [`SurfacePoint`] without the barycentrics.
pub struct PointLanes {
    /// The interpolated positions.
    pub position: Lanes3,
    /// Per-coordinate bounds on their rounding errors.
    pub error: Lanes3,
    /// The triangles' extents.
    pub extent: f32x8,
}

/// [`offset_origin`], lane by lane.
#[inline(always)]
pub fn offset_origin_lanes(point: &PointLanes, normal: Lanes3, towards: Lanes3) -> Lanes3 {
    let n = Lanes3::select(towards.dot(normal).simd_lt(f32x8::ZERO), -normal, normal);
    let magnitude = point
        .position
        .abs()
        .max_element()
        .max(point.error.max_element());
    let scale = magnitude.min(point.extent);
    let distance = normal.abs().dot(point.error) + f32x8::splat(EXTENT_ULPS * f32::EPSILON) * scale;
    point.position + n.scale(distance)
}

/// [`point_from_barycentric`] lane by lane: the points with barycentrics
/// (1 − b1 − b2, b1, b2) on triangles (`v0`, `v1`, `v2`), and those barycentrics.
#[inline(always)]
pub fn point_from_barycentric_lanes(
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

/// [`hit_point`] lane by lane: where each ray (`origin`, `direction`) meets
/// the plane of its triangle, and the point's barycentrics.
#[inline(always)]
pub fn hit_point_lanes(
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
        return point_from_barycentric_lanes(v0, v1, v2, b1, b2);
    }
    let (on_edge, _) = point_from_barycentric_lanes(v0, v1, v2, b1, b2);
    let magnitude = on_edge.position.abs().max_element();
    let margin = f32x8::splat(2.0 * EXTENT_ULPS * f32::EPSILON)
        * magnitude.fast_min(on_edge.extent)
        / on_edge.extent;
    let margin = margin
        .simd_gt(f32x8::ZERO)
        .select(margin.fast_min(f32x8::splat(0.25)), f32x8::ZERO);
    let b1 = clamp(b1, margin, f32x8::ONE - f32x8::splat(2.0) * margin);
    let b2 = clamp(b2, margin, (f32x8::ONE - b1 - margin).fast_max(margin));
    point_from_barycentric_lanes(v0, v1, v2, b1, b2)
}

/// Shadow rays stop this fraction short of the emitter, so that they do not hit the
/// emitter itself (pbrt's `ShadowEpsilon`).
pub const SHADOW_EPSILON: f32 = 1e-4;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::lcg;

    #[test]
    fn a_ray_in_the_triangles_plane_gives_a_nan_point_not_a_panic() {
        let v = [Vec3::ZERO, Vec3::X, Vec3::Y];
        let p = hit_point(v, Vec3::new(-1.0, 0.0, 0.0), Vec3::X);
        assert!((0.0..1.0).contains(&p.barycentric.y));
        assert!(p.position.is_nan());
    }

    #[test]
    fn hit_point_matches_ray_parameter() {
        let v = [
            Vec3::new(-1.0, -1.0, 0.0),
            Vec3::new(1.0, -1.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ];
        let o = Vec3::new(0.1, 0.2, 5.0);
        let p = hit_point(v, o, Vec3::NEG_Z);
        assert!((p.position - Vec3::new(0.1, 0.2, 0.0)).length() < 1e-6);
        assert!((p.barycentric.element_sum() - 1.0).abs() < 1e-6);
    }

    #[test]
    fn offset_moves_to_the_requested_side_at_every_scale() {
        for scale in [1e-3f32, 1.0, 1e3, 1e6] {
            let v = [
                Vec3::new(0.0, -2.0, 0.0),
                Vec3::new(2.0, -2.0, 0.0),
                Vec3::new(0.0, -2.0, 2.0),
            ]
            .map(|p| p * scale);
            let point = point_from_barycentric(v, 0.35, 0.3);
            let p = point.position;
            let up = offset_origin(&point, Vec3::Y, Vec3::Y);
            let down = offset_origin(&point, Vec3::Y, Vec3::new(0.3, -1.0, 0.0));
            assert!(
                up.y > p.y + point.error.y && down.y < p.y - point.error.y,
                "scale {scale}"
            );
            assert_eq!((up.x, up.z), (p.x, p.z), "tangential coordinates untouched");
        }
        let on_plane =
            point_from_barycentric([Vec3::ZERO, Vec3::X, Vec3::Z].map(|p| p * 5.0), 0.2, 0.2);
        assert!(
            offset_origin(&on_plane, Vec3::Y, Vec3::Y).y > 0.0,
            "a point on a plane through the origin still moves"
        );
    }

    #[test]
    fn a_point_near_the_centre_of_a_large_triangle_inherits_the_triangles_scale() {
        let v = [
            Vec3::new(-1000.0, 0.0, -1000.0),
            Vec3::new(1000.0, 0.0, -1000.0),
            Vec3::new(0.0, 0.0, 1000.0),
        ];
        let p = point_from_barycentric(v, 0.25, 0.5);
        assert!(p.position.length() < 1.0);
        assert!(
            p.error.y > 5e-4,
            "the error comes from the 2000-unit triangle, not from |p| (y is exact)"
        );
        assert!(
            offset_origin(&p, Vec3::Y, Vec3::Y).y > p.error.y,
            "the origin leaves the error box"
        );
    }

    const LANES: usize = 8;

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
            let (point, barycentric) = hit_point_lanes(
                Lanes3::from_fn(|l| v[l][0]),
                Lanes3::from_fn(|l| v[l][1]),
                Lanes3::from_fn(|l| v[l][2]),
                Lanes3::from_fn(|l| origin[l]),
                Lanes3::from_fn(|l| direction[l]),
            );
            for lane in 0..LANES {
                let want = hit_point(v[lane], origin[lane], direction[lane]);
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
