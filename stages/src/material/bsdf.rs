//! BSDFs: how a surface scatters light, each with its sampling routine and density.
//!
//! All directions are in the local shading frame (z = the shading normal) and point away
//! from the surface: `wo` towards where the path came from, `wi` towards where it goes.
//! "f·cos" below is f(wo, wi) · |cos θi|, the integrand factor the estimators multiply by.
//!
//! Every BSDF here is tested in `tests/bsdf.rs`: chi-square of its samples against its
//! density, the density integrating to 1, energy (albedo ≤ 1, = 1 when lossless) and
//! reciprocity.

use crate::material::microfacet::{
    fresnel_dielectric, fresnel_schlick, ggx_d, ggx_g1, ggx_g2, sample_visible_normal,
    visible_normal_reflection_pdf,
};
use crate::sampling::warp::{cosine_hemisphere, cosine_hemisphere_pdf};
use glam::{Vec2, Vec3};
use std::f32::consts::FRAC_1_PI;

/// A surface's scattering model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bsdf {
    /// Lambertian diffuse reflection, two-sided: f = ρ/π.
    Lambertian {
        /// Reflectance ρ.
        reflectance: Vec3,
    },
    /// A perfect mirror, two-sided: all light reflected about the normal, scaled by `reflectance`.
    Mirror {
        /// Reflectance per channel.
        reflectance: Vec3,
    },
    /// A smooth dielectric interface (glass): Fresnel-weighted specular reflection and
    /// refraction. The geometric normal's side is outside.
    Dielectric {
        /// Index of refraction inside relative to outside.
        ior: f32,
        /// Tint applied to transmitted light.
        transmission: Vec3,
    },
    /// Rough plastic, two-sided: a GGX specular lobe with Schlick Fresnel (F0 = `specular`)
    /// over Ashikhmin and Shirley's diffuse term (2000), which is reciprocal and scaled by
    /// (1 − F0) and by the Fresnel transmission at both directions so that the two lobes
    /// together do not reflect more than arrives.
    Plastic {
        /// Diffuse reflectance (the MTL's `Kd`).
        diffuse: Vec3,
        /// Specular reflectance at normal incidence (the MTL's `Ks`).
        specular: Vec3,
        /// GGX roughness of the specular lobe.
        alpha: f32,
    },
    /// A rough conductor: GGX microfacets with Schlick Fresnel, two-sided.
    Conductor {
        /// Reflectance at normal incidence (F0).
        reflectance: Vec3,
        /// GGX roughness α (the distribution's width; α² = the slope variance / 2).
        alpha: f32,
    },
}

/// A direction sampled from a BSDF.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BsdfSample {
    /// The sampled direction, local frame.
    pub wi: Vec3,
    /// f·cos / pdf: what the path's throughput is multiplied by.
    pub weight: Vec3,
    /// The density per solid angle the direction was sampled with (for a delta lobe, the
    /// probability of choosing the lobe).
    pub pdf: f32,
    /// Whether the direction came from a delta (specular) lobe: no other strategy can
    /// sample it, so it takes no MIS weight and the next emitter hit counts in full.
    pub delta: bool,
    /// η_t/η_i of the interface the direction refracts through (1 for a reflection). The
    /// weight of a refraction holds 1/η², which is radiance scaling and not absorption, so
    /// Russian roulette judges the throughput with the η² of every crossing multiplied back
    /// in (pbrt-v4's `etaScale`).
    pub eta: f32,
}

/// Bit masks naming the kinds of [`Bsdf`], so that a kernel can be compiled for the kinds a
/// scene has: an arm whose kind is not in the mask is dead code, not a branch per ray.
pub mod kinds {
    /// [`super::Bsdf::Lambertian`].
    pub const LAMBERTIAN: u8 = 1;
    /// [`super::Bsdf::Mirror`].
    pub const MIRROR: u8 = 2;
    /// [`super::Bsdf::Dielectric`].
    pub const DIELECTRIC: u8 = 4;
    /// [`super::Bsdf::Plastic`].
    pub const PLASTIC: u8 = 8;
    /// [`super::Bsdf::Conductor`].
    pub const CONDUCTOR: u8 = 16;
    /// Every kind: the general kernel.
    pub const ALL: u8 = LAMBERTIAN | MIRROR | DIELECTRIC | PLASTIC | CONDUCTOR;

    /// Whether `mask` contains `kind`.
    #[inline(always)]
    pub const fn has(mask: u8, kind: u8) -> bool {
        mask & kind != 0
    }
}

use kinds::has;

/// A set of BSDF kinds known at compile time (a [`kinds`] mask as a type).
pub trait KindSet {
    /// The mask.
    const KINDS: u8;
}

/// Every kind: what the unrestricted methods compile for.
#[derive(Clone, Copy, Debug, Default)]
pub struct AllKinds;

impl KindSet for AllKinds {
    const KINDS: u8 = kinds::ALL;
}

/// Roughness below which a conductor is treated as a perfect mirror (GGX's density
/// overflows f32 as α → 0).
pub const MIN_ALPHA: f32 = 1e-3;

impl Bsdf {
    /// This BSDF's bit in [`kinds`].
    pub fn kind(&self) -> u8 {
        match self {
            Bsdf::Lambertian { .. } => kinds::LAMBERTIAN,
            Bsdf::Mirror { .. } => kinds::MIRROR,
            Bsdf::Dielectric { .. } => kinds::DIELECTRIC,
            Bsdf::Plastic { .. } => kinds::PLASTIC,
            Bsdf::Conductor { .. } => kinds::CONDUCTOR,
        }
    }

    /// Whether every lobe is a delta: next-event estimation cannot help here.
    #[inline(always)]
    pub fn is_delta(&self) -> bool {
        self.is_delta_among::<AllKinds>()
    }

    /// [`Bsdf::is_delta`] for a BSDF whose kind is in `K`.
    #[inline(always)]
    pub fn is_delta_among<K: KindSet>(&self) -> bool {
        match self {
            Bsdf::Mirror { .. } => has(K::KINDS, kinds::MIRROR),
            Bsdf::Dielectric { .. } => has(K::KINDS, kinds::DIELECTRIC),
            _ => false,
        }
    }

    /// Whether the BSDF only reflects (so the shading frame can be flipped to `wo`'s side).
    #[inline(always)]
    pub fn is_two_sided_reflector(&self) -> bool {
        self.is_two_sided_reflector_among::<AllKinds>()
    }

    /// [`Bsdf::is_two_sided_reflector`] for a BSDF whose kind is in `K`.
    #[inline(always)]
    pub fn is_two_sided_reflector_among<K: KindSet>(&self) -> bool {
        !(has(K::KINDS, kinds::DIELECTRIC) && matches!(self, Bsdf::Dielectric { .. }))
    }

    /// f(wo, wi) · |cos θi| (zero for delta BSDFs, whose f is a distribution).
    #[inline(always)]
    pub fn eval(&self, wo: Vec3, wi: Vec3) -> Vec3 {
        self.eval_among::<AllKinds>(wo, wi)
    }

    /// [`Bsdf::eval`] compiled for the kinds in `K` only (any other kind evaluates to 0;
    /// the caller guarantees there is none).
    #[inline(always)]
    pub fn eval_among<K: KindSet>(&self, wo: Vec3, wi: Vec3) -> Vec3 {
        // Every non-delta BSDF here only reflects: nothing for directions on opposite sides
        // (and delta BSDFs are 0 anyway).
        if wo.z * wi.z <= 0.0 {
            return Vec3::ZERO;
        }
        match *self {
            Bsdf::Lambertian { reflectance } if has(K::KINDS, kinds::LAMBERTIAN) => {
                reflectance * (FRAC_1_PI * wi.z.abs())
            }
            Bsdf::Conductor { reflectance, alpha } if has(K::KINDS, kinds::CONDUCTOR) => {
                let (wo, wi) = if wo.z < 0.0 { (-wo, -wi) } else { (wo, wi) };
                let m = (wo + wi).normalize();
                let f = ggx_d(m, alpha) * ggx_g2(wo, wi, alpha) / (4.0 * wo.z * wi.z);
                fresnel_schlick(reflectance, wi.dot(m)) * (f * wi.z)
            }
            Bsdf::Plastic {
                diffuse,
                specular,
                alpha,
            } if has(K::KINDS, kinds::PLASTIC) => {
                // The coat handles the two-sided flip itself; the diffuse term uses |cos|.
                coat(specular, alpha).eval(wo, wi)
                    + ashikhmin_shirley_diffuse(diffuse, specular, wo.z, wi.z) * wi.z.abs()
            }
            _ => Vec3::ZERO,
        }
    }

    /// The density per solid angle with which [`Bsdf::sample`] returns `wi` (zero for delta
    /// BSDFs).
    #[inline(always)]
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        self.pdf_among::<AllKinds>(wo, wi)
    }

    /// [`Bsdf::pdf`] compiled for the kinds in `K` only.
    #[inline(always)]
    pub fn pdf_among<K: KindSet>(&self, wo: Vec3, wi: Vec3) -> f32 {
        if wo.z * wi.z <= 0.0 {
            return 0.0;
        }
        match *self {
            Bsdf::Lambertian { .. } if has(K::KINDS, kinds::LAMBERTIAN) => {
                cosine_hemisphere_pdf(wi.z.abs())
            }
            Bsdf::Conductor { alpha, .. } if has(K::KINDS, kinds::CONDUCTOR) => {
                let (wo, wi) = if wo.z < 0.0 { (-wo, -wi) } else { (wo, wi) };
                visible_normal_reflection_pdf(wo, (wo + wi).normalize(), alpha)
            }
            Bsdf::Plastic {
                diffuse,
                specular,
                alpha,
            } if has(K::KINDS, kinds::PLASTIC) => {
                let p = plastic_specular_probability(diffuse, specular);
                p * coat(specular, alpha).pdf(wo, wi)
                    + (1.0 - p) * cosine_hemisphere_pdf(wi.z.abs())
            }
            _ => 0.0,
        }
    }

    /// Samples `wi` given `wo` from two uniform numbers for the direction and one to choose
    /// between lobes. `None` when the sample carries no energy (e.g. a microfacet reflection
    /// below the horizon).
    #[inline(always)]
    pub fn sample(&self, wo: Vec3, u: Vec2, u_lobe: f32) -> Option<BsdfSample> {
        self.sample_among::<AllKinds>(wo, u, u_lobe)
    }

    /// [`Bsdf::sample`] compiled for the kinds in `K` only (any other kind samples
    /// nothing).
    #[inline(always)]
    pub fn sample_among<K: KindSet>(&self, wo: Vec3, u: Vec2, u_lobe: f32) -> Option<BsdfSample> {
        match *self {
            Bsdf::Lambertian { reflectance } if has(K::KINDS, kinds::LAMBERTIAN) => {
                let mut wi = cosine_hemisphere(u);
                if wo.z < 0.0 {
                    wi.z = -wi.z;
                }
                let pdf = cosine_hemisphere_pdf(wi.z.abs());
                (pdf > 0.0).then_some(BsdfSample {
                    wi,
                    weight: reflectance,
                    pdf,
                    delta: false,
                    eta: 1.0,
                })
            }
            Bsdf::Mirror { reflectance } if has(K::KINDS, kinds::MIRROR) => Some(BsdfSample {
                wi: Vec3::new(-wo.x, -wo.y, wo.z),
                weight: reflectance,
                pdf: 1.0,
                delta: true,
                eta: 1.0,
            }),
            Bsdf::Dielectric { ior, transmission } if has(K::KINDS, kinds::DIELECTRIC) => {
                sample_dielectric(wo, ior, transmission, u_lobe)
            }
            Bsdf::Plastic {
                diffuse,
                specular,
                alpha,
            } if has(K::KINDS, kinds::PLASTIC) => {
                // One lobe sampled, the density of both: the weight is f·cos / (mixture pdf).
                let p = plastic_specular_probability(diffuse, specular);
                let wi = if u_lobe < p {
                    coat(specular, alpha).sample(wo, u, 0.0)?.wi
                } else {
                    let mut wi = cosine_hemisphere(u);
                    if wo.z < 0.0 {
                        wi.z = -wi.z;
                    }
                    wi
                };
                let pdf = self.pdf_among::<K>(wo, wi);
                (pdf > 0.0).then(|| BsdfSample {
                    wi,
                    weight: self.eval_among::<K>(wo, wi) / pdf,
                    pdf,
                    delta: false,
                    eta: 1.0,
                })
            }
            Bsdf::Conductor { reflectance, alpha } if has(K::KINDS, kinds::CONDUCTOR) => {
                let flip = if wo.z < 0.0 { -1.0 } else { 1.0 };
                let wo_up = wo * flip;
                let m = sample_visible_normal(wo_up, alpha, u);
                let wi_up = 2.0 * wo_up.dot(m) * m - wo_up;
                if wi_up.z <= 0.0 {
                    return None;
                }
                let pdf = visible_normal_reflection_pdf(wo_up, m, alpha);
                // f·cos / pdf = F · G2 / G1(wo) for visible-normal sampling.
                let weight = fresnel_schlick(reflectance, wi_up.dot(m))
                    * (ggx_g2(wo_up, wi_up, alpha) / ggx_g1(wo_up, alpha));
                (pdf > 0.0).then_some(BsdfSample {
                    wi: wi_up * flip,
                    weight,
                    pdf,
                    delta: false,
                    eta: 1.0,
                })
            }
            _ => None,
        }
    }
}

/// The specular coat of [`Bsdf::Plastic`]: a GGX lobe of normal-incidence reflectance
/// `specular`.
#[inline(always)]
fn coat(specular: Vec3, alpha: f32) -> Bsdf {
    Bsdf::Conductor {
        reflectance: specular,
        alpha,
    }
}

/// The probability that [`Bsdf::Plastic`] samples its specular lobe: in proportion to the
/// lobes' reflectances, kept within [0.1, 0.9] so that neither lobe is starved.
#[inline(always)]
fn plastic_specular_probability(diffuse: Vec3, specular: Vec3) -> f32 {
    let (d, s) = (diffuse.max_element(), specular.max_element());
    if d + s <= 0.0 {
        0.5
    } else {
        (s / (d + s)).clamp(0.1, 0.9)
    }
}

/// Ashikhmin and Shirley's diffuse BRDF ("An Anisotropic Phong BRDF Model", 2000, eq. 5):
/// 28/(23π) · Rd · (1 − Rs) · (1 − (1 − cos θo / 2)⁵) · (1 − (1 − cos θi / 2)⁵). Symmetric in
/// the two directions, and it gives up the energy the specular lobe takes.
#[inline(always)]
fn ashikhmin_shirley_diffuse(diffuse: Vec3, specular: Vec3, cos_o: f32, cos_i: f32) -> Vec3 {
    let k = |c: f32| 1.0 - (1.0 - 0.5 * c.abs()).powi(5);
    diffuse * (Vec3::ONE - specular) * (28.0 / (23.0 * std::f32::consts::PI) * k(cos_o) * k(cos_i))
}

/// Reflection or refraction at a smooth dielectric, chosen with the Fresnel probability.
///
/// Radiance scaling: radiance crossing into a denser medium is compressed into a smaller
/// solid angle, L_t = (η_t/η_i)² · (1 − F) · L_i. A path traced from the camera carries
/// importance the other way, so its throughput is multiplied by (η_i/η_t)² = 1/η² on each
/// crossing, η = η_t/η_i of the direction the path travels. A path that enters and leaves a
/// closed object picks up η² · 1/η² = 1 (that is why a lossless sphere in a uniform
/// environment is invisible).
#[inline(always)]
fn sample_dielectric(wo: Vec3, ior: f32, transmission: Vec3, u_lobe: f32) -> Option<BsdfSample> {
    let entering = wo.z > 0.0;
    // η_t / η_i for the direction the light travels towards wo, i.e. the side wi is on.
    let eta = if entering { ior } else { 1.0 / ior };
    let cos_o = wo.z.abs();
    let reflectance = fresnel_dielectric(cos_o, eta);
    if u_lobe < reflectance {
        return Some(BsdfSample {
            wi: Vec3::new(-wo.x, -wo.y, wo.z),
            weight: Vec3::ONE,
            pdf: reflectance,
            delta: true,
            eta: 1.0,
        });
    }
    let sin2_t = (1.0 - cos_o * cos_o).max(0.0) / (eta * eta);
    let cos_t = (1.0 - sin2_t).max(0.0).sqrt();
    let n = if entering { Vec3::Z } else { Vec3::NEG_Z };
    let wi = -wo / eta + n * (cos_o / eta - cos_t);
    Some(BsdfSample {
        wi,
        weight: transmission / (eta * eta),
        pdf: 1.0 - reflectance,
        delta: true,
        eta,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dielectric_refraction_obeys_snell() {
        let ior = 1.5;
        let wo = Vec3::new(0.6, 0.0, 0.8);
        // u_lobe near 1 always refracts (F < 1 here).
        let s = Bsdf::Dielectric {
            ior,
            transmission: Vec3::ONE,
        }
        .sample(wo, Vec2::ZERO, 0.999)
        .expect("refracts");
        assert!(s.wi.z < 0.0, "goes inside");
        let sin_o = (1.0 - wo.z * wo.z).sqrt();
        let sin_i = (1.0 - s.wi.z * s.wi.z).sqrt();
        assert!((sin_o - ior * sin_i).abs() < 1e-5, "sin θo = η sin θt");
        assert!((s.wi.length() - 1.0).abs() < 1e-5);
        assert!(s.wi.x < 0.0, "refracted ray continues across the normal");
    }

    #[test]
    fn total_internal_reflection_always_reflects() {
        let wo = Vec3::new(0.9, 0.0, -(1.0f32 - 0.81).sqrt());
        let s = Bsdf::Dielectric {
            ior: 1.5,
            transmission: Vec3::ONE,
        }
        .sample(wo, Vec2::ZERO, 0.999)
        .expect("reflects");
        assert_eq!(s.wi, Vec3::new(-wo.x, -wo.y, wo.z));
        assert_eq!(s.weight, Vec3::ONE);
    }
}
