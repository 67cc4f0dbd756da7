//! Warps: maps from the unit square to directions and points, each with its density.
//!
//! Every warp here is checked by `tests/warps.rs`: its density integrates to 1 over its
//! domain and a chi-square test finds its samples distributed as that density says.

use crate::sampling::sincos::{sin_cos_quarter, sin_cos_turns};
use crate::simd::vec3x8::Lanes3;
use glam::{Vec2, Vec3};
use std::f32::consts::{FRAC_1_PI, FRAC_PI_4};
use wide::f32x8;

/// 1 / (2π): the density of the uniform hemisphere, per steradian.
pub const UNIFORM_HEMISPHERE_PDF: f32 = 0.5 * FRAC_1_PI;

/// A direction uniformly distributed over the hemisphere z ≥ 0 (density 1/2π).
///
/// cos θ = u.x is itself uniform in [0, 1), which is what makes the hemisphere's area
/// uniform (Archimedes' hat-box theorem).
#[inline(always)]
pub fn uniform_hemisphere(u: Vec2) -> Vec3 {
    let z = u.x;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let (s, c) = sin_cos_turns(u.y);
    Vec3::new(r * c, r * s, z)
}

/// A direction uniformly distributed over the whole sphere (density 1/4π).
#[inline(always)]
pub fn uniform_sphere(u: Vec2) -> Vec3 {
    let z = 1.0 - 2.0 * u.x;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let (s, c) = sin_cos_turns(u.y);
    Vec3::new(r * c, r * s, z)
}

/// A direction over the hemisphere z ≥ 0 with density cos θ / π (Malley's method: a
/// uniform point on the unit disk, lifted to the hemisphere).
#[inline(always)]
pub fn cosine_hemisphere(u: Vec2) -> Vec3 {
    let d = concentric_disk(u);
    let z = (1.0 - d.length_squared()).max(0.0).sqrt();
    Vec3::new(d.x, d.y, z)
}

/// The density of [`cosine_hemisphere`] at a direction whose cosine to the normal is `cos_theta`.
#[inline(always)]
pub fn cosine_hemisphere_pdf(cos_theta: f32) -> f32 {
    cos_theta.max(0.0) * FRAC_1_PI
}

/// A uniform point on the unit disk by Shirley and Chiu's concentric map, which keeps
/// strata compact (less distortion than the polar map r = √u).
#[inline(always)]
pub fn concentric_disk(u: Vec2) -> Vec2 {
    let o = 2.0 * u - Vec2::ONE;
    if o.x == 0.0 && o.y == 0.0 {
        return Vec2::ZERO;
    }
    // θ = (π/4)(y/x), or π/2 − (π/4)(x/y) nearer the y axis, whose sine and cosine are the
    // cosine and sine of (π/4)(x/y): either way one angle in [−π/4, π/4]. Which axis is
    // nearer is a coin flip per sample, so it selects values instead of taking a branch
    // the CPU would mispredict half the time.
    let x_major = o.x.abs() > o.y.abs();
    let (major, minor) = if x_major { (o.x, o.y) } else { (o.y, o.x) };
    let (s, c) = sin_cos_quarter(FRAC_PI_4 * (minor / major));
    let (along, across) = (major * c, major * s);
    if x_major {
        Vec2::new(along, across)
    } else {
        Vec2::new(across, along)
    }
}

/// Barycentric coordinates (b1, b2) of a point uniformly distributed over a triangle
/// (density 1/area); the first barycentric is 1 − b1 − b2.
#[inline(always)]
pub fn uniform_triangle(u: Vec2) -> Vec2 {
    let su = u.x.sqrt();
    Vec2::new(u.y * su, 1.0 - su)
}

/// An orthonormal basis (tangent, bitangent) completing the unit vector `n`, without
/// branches on the normal's orientation (Duff et al., JCGT 2017).
#[inline(always)]
pub fn orthonormal_basis(n: Vec3) -> (Vec3, Vec3) {
    let sign = 1.0f32.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    let t = Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
    let bt = Vec3::new(b, sign + n.y * n.y * a, -n.y);
    (t, bt)
}

/// `local` (z along `n`) expressed in world space.
#[inline(always)]
pub fn to_world(local: Vec3, n: Vec3) -> Vec3 {
    let (t, b) = orthonormal_basis(n);
    t * local.x + b * local.y + n * local.z
}

/// [`orthonormal_basis`] lane by lane: a tangent and a bitangent that make a
/// right-handed frame with each lane's unit `normal` (Duff et al. 2017).
#[inline(always)]
pub fn orthonormal_basis_lanes(normal: Lanes3) -> (Lanes3, Lanes3) {
    let one = f32x8::ONE;
    let sign = one.copysign(normal.z);
    let a = f32x8::splat(-1.0) / (sign + normal.z);
    let b = normal.x * normal.y * a;
    let tangent = Lanes3 {
        x: one + sign * normal.x * normal.x * a,
        y: sign * b,
        z: -sign * normal.x,
    };
    let bitangent = Lanes3 {
        x: b,
        y: sign + normal.y * normal.y * a,
        z: -normal.y,
    };
    (tangent, bitangent)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn basis_is_orthonormal() {
        for n in [
            Vec3::Z,
            -Vec3::Z,
            Vec3::X,
            Vec3::new(0.3, -0.4, 0.866).normalize(),
        ] {
            let (t, b) = orthonormal_basis(n);
            assert!(t.dot(n).abs() < 1e-6 && b.dot(n).abs() < 1e-6 && t.dot(b).abs() < 1e-6);
            assert!((t.length() - 1.0).abs() < 1e-6 && (b.length() - 1.0).abs() < 1e-6);
            assert!((t.cross(b) - n).length() < 1e-5, "right-handed");
        }
    }

    #[test]
    fn warps_land_in_their_domain() {
        for i in 0..64 {
            for j in 0..64 {
                let u = Vec2::new(i as f32 / 64.0, j as f32 / 64.0);
                let h = uniform_hemisphere(u);
                let c = cosine_hemisphere(u);
                assert!(h.z >= 0.0 && (h.length() - 1.0).abs() < 1e-5);
                assert!(c.z >= 0.0 && (c.length() - 1.0).abs() < 1e-5);
                let b = uniform_triangle(u);
                assert!(b.x >= 0.0 && b.y >= 0.0 && b.x + b.y <= 1.0 + 1e-6);
            }
        }
    }
}
