//! Points on triangles, and ray origins moved off them so a spawned ray cannot re-hit the
//! surface it leaves.
//!
//! A fixed epsilon either leaks light (too small for large coordinates) or opens gaps at
//! contacts (too large for small ones). The hit point is interpolated from barycentrics
//! (whose error does not grow with the ray's length, unlike `origin + t · direction`), and
//! spawned rays start a fixed number of float ulps off the surface along its normal, with
//! an absolute floor near the origin where ulps vanish (Wächter and Binder, "A Fast and
//! Robust Method for Avoiding Self-Intersection", Ray Tracing Gems, ch. 6). The offset
//! scales with the coordinates' magnitude, as the rounding error it guards against does.

use glam::Vec3;

/// A point on a triangle.
#[derive(Clone, Copy, Debug)]
pub struct SurfacePoint {
    /// The interpolated position.
    pub position: Vec3,
    /// Barycentric weights of the triangle's vertices (v0, v1, v2).
    pub barycentric: Vec3,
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
    // Clamping keeps the point on the triangle when the hit grazed an edge.
    let b1 = (s.dot(p) * inv_det).clamp(0.0, 1.0);
    let b2 = (direction.dot(q) * inv_det).clamp(0.0, 1.0 - b1);
    point_from_barycentric(v, b1, b2)
}

/// The point with barycentrics (1 − b1 − b2, b1, b2) on triangle `v`.
#[inline(always)]
pub fn point_from_barycentric(v: [Vec3; 3], b1: f32, b2: f32) -> SurfacePoint {
    let b0 = 1.0 - b1 - b2;
    SurfacePoint {
        position: b0 * v[0] + b1 * v[1] + b2 * v[2],
        barycentric: Vec3::new(b0, b1, b2),
    }
}

/// Below this magnitude a coordinate is offset by an absolute amount (ulps are too small).
const ORIGIN_REGION: f32 = 1.0 / 32.0;
/// The absolute offset used near the origin, per unit of normal.
const FLOAT_SCALE: f32 = 1.0 / 65536.0;
/// The offset in ulps, per unit of normal.
const INT_SCALE: f32 = 256.0;

/// `position` moved off its surface to the side of the unit normal `normal` that `towards`
/// points into.
#[inline(always)]
pub fn offset_origin(position: Vec3, normal: Vec3, towards: Vec3) -> Vec3 {
    let n = if towards.dot(normal) < 0.0 {
        -normal
    } else {
        normal
    };
    let mut out = position;
    for axis in 0..3 {
        let p = position[axis];
        let ulps = (INT_SCALE * n[axis]) as i32;
        let stepped =
            f32::from_bits(
                (p.to_bits() as i32).wrapping_add(if p < 0.0 { -ulps } else { ulps }) as u32,
            );
        out[axis] = if p.abs() < ORIGIN_REGION {
            p + FLOAT_SCALE * n[axis]
        } else {
            stepped
        };
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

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
            let p = Vec3::new(0.7, -2.0, 1.3) * scale;
            let up = offset_origin(p, Vec3::Y, Vec3::Y);
            let down = offset_origin(p, Vec3::Y, Vec3::new(0.3, -1.0, 0.0));
            assert!(up.y > p.y && down.y < p.y, "scale {scale}");
            assert_eq!((up.x, up.z), (p.x, p.z), "tangential coordinates untouched");
        }
        let on_plane = offset_origin(Vec3::new(5.0, 0.0, 5.0), Vec3::Y, Vec3::Y);
        assert!(
            on_plane.y > 0.0,
            "a point exactly on a plane through the origin still moves"
        );
    }
}
