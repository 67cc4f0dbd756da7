//! A watertight ray–triangle test (Woop, Benthin and Wald, "Watertight Ray/Triangle
//! Intersection", JCGT 2(1), 2013).
//!
//! obvhs's own test is Möller–Trumbore, which decides each triangle's edges independently:
//! a ray through an edge shared by two triangles can miss both, and light leaks through the
//! seam (the closed-box test in `tests/furnace.rs` saw 77 of 328 325 rays escape that way).
//! Here the ray is sheared into a frame where it points along +z, and each edge's 2D edge
//! function is evaluated the same way for both triangles that share it (falling back to f64
//! when it is exactly 0), so a ray through a shared edge always hits at least one of them.

use glam::Vec3A;
use obvhs::triangle::Triangle;

/// A ray prepared for the watertight test: its origin and the rows of the shear that
/// takes its direction to +z.
///
/// Woop et al. permute the axes (kx, ky, kz) and shear with scalars; the same map written
/// as three precomputed rows (e_kx − Sx e_kz, e_ky − Sy e_kz, Sz e_kz) lets each vertex be
/// transformed with dot products instead of dynamic component indexing, which kept SIMD
/// vectors in registers. A vertex shared by two triangles goes through the same arithmetic
/// in both, which is what watertightness needs.
#[derive(Clone, Copy, Debug)]
pub struct ShearedRay {
    origin: Vec3A,
    row_x: Vec3A,
    row_y: Vec3A,
    row_z: Vec3A,
}

/// Woop et al.'s axis permutation for a ray along `direction`: (kx, ky, kz), with kz the
/// axis of the direction's largest component, and kx and ky swapped when that component is
/// negative, so that the winding is kept.
#[inline(always)]
pub fn shear_axes(direction: Vec3A) -> [usize; 3] {
    let a = direction.abs();
    let kz = if a.x > a.y {
        if a.x > a.z { 0 } else { 2 }
    } else if a.y > a.z {
        1
    } else {
        2
    };
    let (kx, ky) = ((kz + 1) % 3, (kz + 2) % 3);
    if direction[kz] < 0.0 {
        [ky, kx, kz]
    } else {
        [kx, ky, kz]
    }
}

/// The shear constants of the ray along `direction` with axes `[kx, ky, kz]`
/// ([`shear_axes`]): d_kx / d_kz, d_ky / d_kz and 1 / d_kz, the first two as products with
/// the third. One division rather than three: a ray's setup is a large part of its cost in
/// a small scene, and any constants serve, provided every triangle of the ray is tested
/// with the same ones (which is what makes the test watertight).
#[inline(always)]
pub fn shear(direction: Vec3A, [kx, ky, kz]: [usize; 3]) -> [f32; 3] {
    let sz = 1.0 / direction[kz];
    [direction[kx] * sz, direction[ky] * sz, sz]
}

impl ShearedRay {
    /// Prepares the ray from `origin` along `direction` (need not be normalised, must not
    /// be zero).
    #[inline(always)]
    pub fn new(origin: Vec3A, direction: Vec3A) -> Self {
        let [kx, ky, kz] = shear_axes(direction);
        let [sx, sy, sz] = shear(direction, [kx, ky, kz]);
        let axis = |k: usize| Vec3A::AXES[k];
        Self {
            origin,
            row_x: axis(kx) - sx * axis(kz),
            row_y: axis(ky) - sy * axis(kz),
            row_z: sz * axis(kz),
        }
    }

    /// Distance along the ray (in units of the direction's length) to `tri`, if it lies in
    /// [`t_min`, `t_max`]; infinity otherwise. Either side of the triangle counts.
    #[inline(always)]
    pub fn intersect(&self, tri: &Triangle, t_min: f32, t_max: f32) -> f32 {
        let a = tri.v0 - self.origin;
        let b = tri.v1 - self.origin;
        let c = tri.v2 - self.origin;
        let (ax, ay) = (self.row_x.dot(a), self.row_y.dot(a));
        let (bx, by) = (self.row_x.dot(b), self.row_y.dot(b));
        let (cx, cy) = (self.row_x.dot(c), self.row_y.dot(c));
        let mut u = cx * by - cy * bx;
        let mut v = ax * cy - ay * cx;
        let mut w = bx * ay - by * ax;
        if u == 0.0 || v == 0.0 || w == 0.0 {
            // An edge passes exactly through the ray: decide in double precision so that
            // both triangles sharing the edge see the same sign.
            let d = |p: f32, q: f32, r: f32, t: f32| {
                (f64::from(p) * f64::from(q) - f64::from(r) * f64::from(t)) as f32
            };
            u = d(cx, by, cy, bx);
            v = d(ax, cy, ay, cx);
            w = d(bx, ay, by, ax);
        }
        if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
            return f32::INFINITY;
        }
        let det = u + v + w;
        if det == 0.0 {
            return f32::INFINITY;
        }
        let t_scaled = u * self.row_z.dot(a) + v * self.row_z.dot(b) + w * self.row_z.dot(c);
        let t = t_scaled / det;
        if t >= t_min && t <= t_max {
            t
        } else {
            f32::INFINITY
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::tri;

    #[test]
    fn hits_inside_misses_outside_either_winding() {
        let t = tri([-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [0.0, 1.0, 0.0]);
        let flipped = tri([-1.0, -1.0, 0.0], [0.0, 1.0, 0.0], [1.0, -1.0, 0.0]);
        for d in [Vec3A::NEG_Z, Vec3A::new(0.1, -0.2, -1.0)] {
            let r = ShearedRay::new(Vec3A::new(0.0, 0.0, 2.0), d);
            let hit = r.intersect(&t, 0.0, f32::INFINITY);
            assert!(hit.is_finite() && hit > 1.9 && hit < 2.2, "{hit}");
            assert_eq!(
                r.intersect(&flipped, 0.0, f32::INFINITY).to_bits(),
                hit.to_bits()
            );
        }
        let outside = ShearedRay::new(Vec3A::new(3.0, 0.0, 2.0), Vec3A::NEG_Z);
        assert!(outside.intersect(&t, 0.0, f32::INFINITY).is_infinite());
        let behind = ShearedRay::new(Vec3A::new(0.0, 0.0, 2.0), Vec3A::Z);
        assert!(behind.intersect(&t, 0.0, f32::INFINITY).is_infinite());
        let short = ShearedRay::new(Vec3A::new(0.0, 0.0, 2.0), Vec3A::NEG_Z);
        assert!(short.intersect(&t, 0.0, 1.5).is_infinite());
    }

    #[test]
    fn rays_through_a_shared_edge_hit_one_of_its_triangles() {
        // A quad split along its diagonal; rays aimed exactly at points of the diagonal.
        let a = tri([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]);
        let b = tri([0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]);
        for i in 1..1000 {
            let s = i as f32 / 1000.0;
            let origin = Vec3A::new(0.37, -0.21, 1.3);
            let r = ShearedRay::new(origin, Vec3A::new(s, s, 0.0) - origin);
            let hits = [a, b]
                .iter()
                .filter(|t| r.intersect(t, 0.0, f32::INFINITY).is_finite())
                .count();
            assert!(
                hits >= 1,
                "ray through the diagonal at {s} missed both triangles"
            );
        }
    }
}
