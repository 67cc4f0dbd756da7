//! The estimators: how a path picks its next direction and when Russian roulette ends it.
//!
//! Both are the lecture's path tracer: next-event estimation at every hit (a point on the
//! emitters with density 1/A, converted by cos θ · cos θ' / |x' − p|²), one continuation
//! direction per bounce, emitters hit by a continuation ray adding nothing (their light
//! was already counted by NEE). They differ only in the two choices below, and are
//! monomorphised so neither pays for the other's branches.

use crate::warp::{cosine_hemisphere, uniform_hemisphere};
use glam::{Vec2, Vec3};

/// A way of continuing a path: its direction sampling and its Russian roulette.
pub trait Estimator: Copy + Send + Sync + 'static {
    /// The name used by `--estimator`.
    const NAME: &'static str;

    /// A continuation direction in the local frame (z along the shading normal) and the
    /// factor f_r · cos θ / pdf divided by the albedo ρ (so the throughput is multiplied by
    /// ρ times this factor).
    fn sample_continuation(u: Vec2) -> (Vec3, f32);

    /// The probability that a path survives Russian roulette after shading vertex
    /// `bounce` (0 = the camera ray's hit) with `throughput`; a survivor's throughput is
    /// divided by it. 1 means no roulette.
    fn survival_probability(bounce: u32, throughput: Vec3) -> f32;
}

/// The lecture's final algorithm, exactly: uniform hemisphere sampling (pdf 1/2π) and a
/// fixed survival probability P_RR = 0.8 at every shading point from the first one on.
#[derive(Clone, Copy, Debug, Default)]
pub struct Lecture;

/// The lecture's survival probability.
pub const LECTURE_P_RR: f32 = 0.8;

impl Estimator for Lecture {
    const NAME: &'static str = "lecture";

    #[inline(always)]
    fn sample_continuation(u: Vec2) -> (Vec3, f32) {
        // f_r · cos / pdf = (ρ/π) · cos θ · 2π = ρ · 2 cos θ.
        let d = uniform_hemisphere(u);
        (d, 2.0 * d.z)
    }

    #[inline(always)]
    fn survival_probability(_bounce: u32, _throughput: Vec3) -> f32 {
        LECTURE_P_RR
    }
}

/// Cosine-weighted hemisphere sampling, which cancels the Lambertian cos θ / π exactly,
/// and throughput-based Russian roulette from bounce [`COSINE_RR_START`] on, which kills
/// paths in proportion to how little they can still contribute.
#[derive(Clone, Copy, Debug, Default)]
pub struct Cosine;

/// First bounce at which [`Cosine`] plays Russian roulette.
pub const COSINE_RR_START: u32 = 3;
/// Cap on [`Cosine`]'s survival probability, so that no path lives forever in a
/// near-lossless scene.
pub const COSINE_RR_MAX: f32 = 0.95;

impl Estimator for Cosine {
    const NAME: &'static str = "cosine";

    #[inline(always)]
    fn sample_continuation(u: Vec2) -> (Vec3, f32) {
        // f_r · cos / pdf = (ρ/π) · cos θ / (cos θ / π) = ρ.
        (cosine_hemisphere(u), 1.0)
    }

    #[inline(always)]
    fn survival_probability(bounce: u32, throughput: Vec3) -> f32 {
        if bounce < COSINE_RR_START {
            1.0
        } else {
            throughput.max_element().min(COSINE_RR_MAX)
        }
    }
}

/// The estimators `--estimator` accepts, for choosing one at run time.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum EstimatorKind {
    /// [`Lecture`].
    Lecture,
    /// [`Cosine`].
    #[default]
    Cosine,
}

impl EstimatorKind {
    /// Every estimator, in the order the CLI lists them.
    pub const ALL: [EstimatorKind; 2] = [EstimatorKind::Lecture, EstimatorKind::Cosine];

    /// The estimator's `--estimator` name.
    pub fn name(self) -> &'static str {
        match self {
            EstimatorKind::Lecture => Lecture::NAME,
            EstimatorKind::Cosine => Cosine::NAME,
        }
    }
}
