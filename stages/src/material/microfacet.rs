//! The GGX (Trowbridge–Reitz) microfacet distribution with height-correlated Smith masking,
//! its visible-normal sampling, and the Fresnel terms the BSDFs use.
//!
//! Directions are in the local shading frame (z = normal), on the z ≥ 0 side.

use crate::sampling::sincos::sin_cos_turns;
use glam::{Vec2, Vec3};
use std::f32::consts::PI;
use wide::f32x8;

/// GGX normal distribution D(m) for roughness α (the microfacet normals' density per
/// projected solid angle: ∫ D(m) cos θm dm = 1).
#[inline(always)]
pub fn ggx_d(m: Vec3, alpha: f32) -> f32 {
    let a2 = alpha * alpha;
    let c2 = m.z * m.z;
    let denom = c2 * (a2 - 1.0) + 1.0;
    a2 / (PI * denom * denom)
}

/// Smith's Λ(w) for GGX.
#[inline(always)]
pub fn ggx_lambda(w: Vec3, alpha: f32) -> f32 {
    let c2 = w.z * w.z;
    if c2 <= 0.0 {
        return f32::INFINITY;
    }
    let tan2 = (1.0 - c2).max(0.0) / c2;
    0.5 * (-1.0 + (1.0 + alpha * alpha * tan2).sqrt())
}

/// Smith masking G1(w) = 1 / (1 + Λ(w)).
#[inline(always)]
pub fn ggx_g1(w: Vec3, alpha: f32) -> f32 {
    1.0 / (1.0 + ggx_lambda(w, alpha))
}

/// Height-correlated masking-shadowing G2(wo, wi) = 1 / (1 + Λ(wo) + Λ(wi)) (Heitz 2014).
#[inline(always)]
pub fn ggx_g2(wo: Vec3, wi: Vec3, alpha: f32) -> f32 {
    1.0 / (1.0 + ggx_lambda(wo, alpha) + ggx_lambda(wi, alpha))
}

/// A microfacet normal sampled from the distribution of normals visible from `wo`
/// (Heitz, "Sampling the GGX Distribution of Visible Normals", JCGT 7(4), 2018); its density
/// is G1(wo) · max(0, wo·m) · D(m) / wo.z.
#[inline(always)]
pub fn sample_visible_normal(wo: Vec3, alpha: f32, u: Vec2) -> Vec3 {
    // Stretch to the hemisphere configuration.
    let vh = Vec3::new(alpha * wo.x, alpha * wo.y, wo.z).normalize();
    let len_sq = vh.x * vh.x + vh.y * vh.y;
    let t1 = if len_sq > 0.0 {
        Vec3::new(-vh.y, vh.x, 0.0) / len_sq.sqrt()
    } else {
        Vec3::X
    };
    let t2 = vh.cross(t1);
    // A point on the projected disk, warped towards the visible half.
    let r = u.x.sqrt();
    let (sin_phi, cos_phi) = sin_cos_turns(u.y);
    let p1 = r * cos_phi;
    let s = 0.5 * (1.0 + vh.z);
    let p2 = (1.0 - s) * (1.0 - p1 * p1).max(0.0).sqrt() + s * r * sin_phi;
    let nh = p1 * t1 + p2 * t2 + (1.0 - p1 * p1 - p2 * p2).max(0.0).sqrt() * vh;
    // Unstretch.
    Vec3::new(alpha * nh.x, alpha * nh.y, nh.z.max(0.0)).normalize()
}

/// Density, per solid angle of the reflected direction, of reflecting `wo` about a visible
/// normal sampled by [`sample_visible_normal`]: G1(wo) · D(m) / (4 wo.z), m the half vector.
#[inline(always)]
pub fn visible_normal_reflection_pdf(wo: Vec3, m: Vec3, alpha: f32) -> f32 {
    ggx_g1(wo, alpha) * ggx_d(m, alpha) / (4.0 * wo.z)
}

/// Schlick's approximation of Fresnel reflectance with normal-incidence reflectance `f0`.
#[inline(always)]
pub fn fresnel_schlick(f0: Vec3, cos_theta: f32) -> Vec3 {
    let k = (1.0 - cos_theta.clamp(0.0, 1.0)).powi(5);
    f0 + (Vec3::ONE - f0) * k
}

/// Exact Fresnel reflectance of a smooth dielectric interface for unpolarised light, with
/// `cos_i` ≥ 0 the cosine on the incident side and `eta` = η_transmitted / η_incident.
/// Returns 1 under total internal reflection.
#[inline(always)]
pub fn fresnel_dielectric(cos_i: f32, eta: f32) -> f32 {
    let sin2_t = (1.0 - cos_i * cos_i).max(0.0) / (eta * eta);
    if sin2_t >= 1.0 {
        return 1.0;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    let rs = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    let rp = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    0.5 * (rs * rs + rp * rp)
}

/// [`fresnel_dielectric`] lane by lane, given its `sin2_t` (computed the
/// same way by the caller, who needs it for the refraction too).
#[inline(always)]
pub fn fresnel_dielectric_lanes(cos_i: f32x8, eta: f32x8, sin2_t: f32x8) -> f32x8 {
    let one = f32x8::ONE;
    let cos_t = (one - sin2_t).sqrt();
    let rs = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    let rp = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    let partial = f32x8::splat(0.5) * (rs * rs + rp * rp);
    sin2_t.simd_ge(one).select(one, partial)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fresnel_dielectric_limits() {
        // Normal incidence: ((η − 1) / (η + 1))²; grazing: 1; beyond the critical angle: 1.
        assert!((fresnel_dielectric(1.0, 1.5) - 0.04).abs() < 1e-6);
        assert!((fresnel_dielectric(0.0, 1.5) - 1.0).abs() < 1e-6);
        assert_eq!(fresnel_dielectric(0.3, 1.0 / 1.5), 1.0);
        assert!(
            fresnel_dielectric(0.9, 1.0) < 1e-9,
            "no interface, no reflection"
        );
    }

    #[test]
    fn schlick_is_f0_at_normal_incidence_and_one_at_grazing() {
        let f0 = Vec3::new(0.9, 0.5, 0.1);
        assert!((fresnel_schlick(f0, 1.0) - f0).length() < 1e-6);
        assert!((fresnel_schlick(f0, 0.0) - Vec3::ONE).length() < 1e-6);
    }
}
