//! The estimators: which strategies sample light at a vertex, how they are combined, how a
//! path picks its next direction, and when Russian roulette ends it.
//!
//! All of them are the lecture's path tracer at heart: one continuation direction per
//! bounce, Russian roulette dividing by the survival probability, and (except `bsdf`)
//! next-event estimation, a point on the emitters converted by cos θ' / |x' − p|². They
//! differ in the choices below, which are associated constants so that each estimator's
//! shade kernel is compiled without the others' branches.
//!
//! How an emitter's light is counted, so that it is never counted twice:
//!
//! | estimator | NEE at non-delta vertices | emitter hit by a continuation ray |
//! |---|---|---|
//! | `lecture`, `cosine` | weight 1 | 0 (NEE counted it), except after a delta bounce: 1 |
//! | `mis` | power-heuristic weight | power-heuristic weight; after a delta bounce: 1 |
//! | `bsdf`, `hemisphere-only` | none | 1 |
//!
//! A camera ray always counts the emission it sees.
//!
//! The lecture's rejected estimators are run on these kernels with a path policy
//! ([`crate::policy::PathPolicy`]) that ends or splits paths differently:
//!
//! | `--estimator` | kernel | policy | the lecture's reason to reject it |
//! |---|---|---|---|
//! | `whitted` | `cosine` | ends a path after its first non-delta vertex (NEE there), follows mirrors and glass, no roulette | wrong: stops at diffuse surfaces, so no light passes between them |
//! | `direct` | `cosine` | one vertex: emission seen and NEE at the first hit | misses all indirect light |
//! | `branching` | `lecture` | N children per vertex (`--branching N`), each 1/N of the weight, up to `--max-depth`, no roulette | the ray count explodes as N^depth |
//! | `hemisphere-only` | its own: no NEE, uniform hemisphere, P_RR = 0.8 | as `lecture` | most continuation rays never reach the light |
//!
//! `--max-depth D` caps any estimator at D vertices and turns Russian roulette off (the
//! lecture's 3- against 17-bounce energy loss).

use crate::named::Named;
use glam::Vec3;

/// A way of estimating the rendering equation along a path.
pub trait Estimator: Copy + Send + Sync + 'static {
    /// The name used by `--estimator`.
    const NAME: &'static str;
    /// Whether next-event estimation (a shadow ray to a sampled emitter point) runs at
    /// every vertex whose BSDF is not a pure delta.
    const NEE: bool;
    /// Whether NEE and BSDF sampling are combined by multiple importance sampling (power
    /// heuristic); without it, NEE alone accounts for emitters seen by non-delta bounces.
    const MIS: bool;
    /// Whether continuation directions at non-delta vertices are sampled uniformly over the
    /// hemisphere (the lecture's choice) rather than from the BSDF.
    const UNIFORM_HEMISPHERE: bool;

    /// The probability that a path survives Russian roulette after shading vertex
    /// `bounce` (0 = the camera ray's hit) with `throughput`; a survivor's throughput is
    /// divided by it. 1 means no roulette. By default the throughput-based roulette from
    /// bounce [`RR_START`] on ([`throughput_roulette`]).
    #[inline(always)]
    fn survival_probability(bounce: u32, throughput: Vec3) -> f32 {
        throughput_roulette(bounce, throughput)
    }
}

/// The lecture's final algorithm, exactly: NEE with pdf 1/A, uniform hemisphere sampling
/// (pdf 1/2π) of the continuation, and a fixed P_RR = 0.8 at every shading point.
#[derive(Clone, Copy, Debug, Default)]
pub struct Lecture;

/// The lecture's survival probability.
pub const LECTURE_P_RR: f32 = 0.8;

impl Estimator for Lecture {
    const NAME: &'static str = "lecture";
    const NEE: bool = true;
    const MIS: bool = false;
    const UNIFORM_HEMISPHERE: bool = true;

    #[inline(always)]
    fn survival_probability(_bounce: u32, _throughput: Vec3) -> f32 {
        LECTURE_P_RR
    }
}

/// NEE as the lecture's, but continuation directions from the BSDF (cosine-weighted for a
/// Lambertian surface, where the cos θ / π cancels) and throughput-based roulette from
/// bounce [`RR_START`] on.
#[derive(Clone, Copy, Debug, Default)]
pub struct Cosine;

/// Multiple importance sampling: NEE and BSDF sampling both count an emitter, each weighted
/// by the power heuristic (Veach 1997), so glossy surfaces and small lights are both well
/// served.
#[derive(Clone, Copy, Debug, Default)]
pub struct Mis;

/// BSDF sampling only: no shadow rays, emitters count when a continuation ray hits them.
/// The reference for what NEE and MIS buy.
#[derive(Clone, Copy, Debug, Default)]
pub struct BsdfOnly;

/// The lecture's first, wasteful path tracer: no NEE at all, uniform hemisphere sampling,
/// emitters counted when a continuation ray hits them, P_RR = 0.8 as in `lecture`, so the
/// two differ only by NEE.
#[derive(Clone, Copy, Debug, Default)]
pub struct HemisphereOnly;

impl Estimator for HemisphereOnly {
    const NAME: &'static str = "hemisphere-only";
    const NEE: bool = false;
    const MIS: bool = false;
    const UNIFORM_HEMISPHERE: bool = true;

    #[inline(always)]
    fn survival_probability(_bounce: u32, _throughput: Vec3) -> f32 {
        LECTURE_P_RR
    }
}

/// First bounce at which the throughput-based estimators play Russian roulette.
pub const RR_START: u32 = 3;

/// Paths end after this many vertices whatever the estimator: a guard for scenes where a
/// path never loses energy nor leaves (a closed lossless mirror box), whose radiance is
/// infinite anyway. At albedo ρ < 1 what it cuts is at most ρ^65536 of the radiance
/// (e^-65 at ρ = 0.999).
pub const MAX_VERTICES: u32 = 1 << 16;

/// Throughput-based roulette: survive with probability min(max throughput, 1), as pbrt-v4
/// does; the caller passes the throughput with the path's refraction η² multiplied back in
/// ([`crate::policy::survives_roulette`]). Survivors' throughput is divided by it, so it
/// stays near 1 and the second moment of a path's weight shrinks by ρ per bounce: finite
/// variance for any albedo ρ < 1.
///
/// A cap below 1 (wavepath had 0.95, and Mitsuba 3 uses 0.95) makes the variance infinite
/// once ρ > √cap: each bounce then multiplies the second moment by ρ²/cap > 1
/// (`tests/stress.rs`, ρ = 0.99 and 0.999).
#[inline(always)]
fn throughput_roulette(bounce: u32, throughput: Vec3) -> f32 {
    if bounce < RR_START {
        1.0
    } else {
        throughput.max_element().min(1.0)
    }
}

impl Estimator for Cosine {
    const NAME: &'static str = "cosine";
    const NEE: bool = true;
    const MIS: bool = false;
    const UNIFORM_HEMISPHERE: bool = false;
}

impl Estimator for Mis {
    const NAME: &'static str = "mis";
    const NEE: bool = true;
    const MIS: bool = true;
    const UNIFORM_HEMISPHERE: bool = false;
}

impl Estimator for BsdfOnly {
    const NAME: &'static str = "bsdf";
    const NEE: bool = false;
    const MIS: bool = false;
    const UNIFORM_HEMISPHERE: bool = false;
}

/// The power heuristic (β = 2) weight of a strategy with density `pdf` against another
/// with density `other`, both per solid angle.
#[inline(always)]
pub fn power_heuristic(pdf: f32, other: f32) -> f32 {
    let (a, b) = (pdf * pdf, other * other);
    if a + b > 0.0 { a / (a + b) } else { 0.0 }
}

/// Code generic over an estimator kernel, run for the kernel an [`EstimatorKind`] chosen at
/// run time stands for ([`EstimatorKind::with_kernel`]); renders go through
/// [`crate::features::dispatch`], which adds the feature set.
pub trait KernelVisitor {
    /// What the code returns.
    type Output;
    /// Runs the code for kernel `E`.
    fn visit<E: Estimator>(self) -> Self::Output;
}

/// A kernel's NEE and uniform-hemisphere choices, read through [`KernelVisitor`].
struct Choices;

impl KernelVisitor for Choices {
    type Output = (bool, bool);
    fn visit<E: Estimator>(self) -> (bool, bool) {
        (E::NEE, E::UNIFORM_HEMISPHERE)
    }
}

/// The estimators `--estimator` accepts, for choosing one at run time.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum EstimatorKind {
    /// [`Lecture`].
    Lecture,
    /// [`Cosine`].
    Cosine,
    /// [`Mis`]: the default, the best error per second measured (BENCHMARKS.md).
    #[default]
    Mis,
    /// [`BsdfOnly`].
    Bsdf,
    /// [`HemisphereOnly`].
    HemisphereOnly,
    /// Whitted-style ray tracing: the [`Cosine`] kernel; a path ends after its first
    /// non-delta vertex, and follows mirrors and glass until then. No Russian roulette.
    Whitted,
    /// Direct illumination: the [`Cosine`] kernel for one vertex (emission seen and NEE).
    Direct,
    /// Distributed ray tracing: the [`Lecture`] kernel with N children per vertex.
    Branching,
}

impl EstimatorKind {
    /// Every estimator, in the order the CLI lists them.
    pub const ALL: [EstimatorKind; 8] = [
        EstimatorKind::Lecture,
        EstimatorKind::Cosine,
        EstimatorKind::Mis,
        EstimatorKind::Bsdf,
        EstimatorKind::HemisphereOnly,
        EstimatorKind::Whitted,
        EstimatorKind::Direct,
        EstimatorKind::Branching,
    ];

    /// Every estimator whose paths never split (all but `branching`): these run on both
    /// pipelines and need no depth cap.
    pub const SINGLE_PATH: [EstimatorKind; 7] = [
        EstimatorKind::Lecture,
        EstimatorKind::Cosine,
        EstimatorKind::Mis,
        EstimatorKind::Bsdf,
        EstimatorKind::HemisphereOnly,
        EstimatorKind::Whitted,
        EstimatorKind::Direct,
    ];

    /// The unbiased path tracers: unbounded paths ended by Russian roulette, one
    /// continuation per vertex. Any two of them agree in expectation.
    pub const UNBIASED: [EstimatorKind; 5] = [
        EstimatorKind::Lecture,
        EstimatorKind::Cosine,
        EstimatorKind::Mis,
        EstimatorKind::Bsdf,
        EstimatorKind::HemisphereOnly,
    ];

    /// Calls `visitor` with the estimator kernel this kind runs: the one place that says
    /// which kernel that is (`whitted` and `direct` run [`Cosine`], `branching` runs
    /// [`Lecture`]).
    pub fn with_kernel<V: KernelVisitor>(self, visitor: V) -> V::Output {
        match self {
            EstimatorKind::Lecture | EstimatorKind::Branching => visitor.visit::<Lecture>(),
            EstimatorKind::Cosine | EstimatorKind::Whitted | EstimatorKind::Direct => {
                visitor.visit::<Cosine>()
            }
            EstimatorKind::Mis => visitor.visit::<Mis>(),
            EstimatorKind::Bsdf => visitor.visit::<BsdfOnly>(),
            EstimatorKind::HemisphereOnly => visitor.visit::<HemisphereOnly>(),
        }
    }

    /// Whether its kernel samples a point on the emitters at every vertex
    /// ([`Estimator::NEE`]).
    pub fn has_nee(self) -> bool {
        self.with_kernel(Choices).0
    }

    /// Whether its kernel continues paths in uniform-hemisphere directions
    /// ([`Estimator::UNIFORM_HEMISPHERE`]).
    pub fn samples_uniform_hemisphere(self) -> bool {
        self.with_kernel(Choices).1
    }

    /// The estimator's `--estimator` name.
    pub fn name(self) -> &'static str {
        match self {
            EstimatorKind::Lecture => Lecture::NAME,
            EstimatorKind::Cosine => Cosine::NAME,
            EstimatorKind::Mis => Mis::NAME,
            EstimatorKind::Bsdf => BsdfOnly::NAME,
            EstimatorKind::HemisphereOnly => HemisphereOnly::NAME,
            EstimatorKind::Whitted => "whitted",
            EstimatorKind::Direct => "direct",
            EstimatorKind::Branching => "branching",
        }
    }
}

impl Named for EstimatorKind {
    const WHAT: &'static str = "estimator";
    const ALL: &'static [Self] = &EstimatorKind::ALL;

    fn name(self) -> &'static str {
        EstimatorKind::name(self)
    }
}

impl std::str::FromStr for EstimatorKind {
    type Err = String;

    /// The value of that name ([`Named::from_name`]).
    fn from_str(name: &str) -> Result<Self, String> {
        Self::from_name(name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_kind_reports_its_kernels_choices_as_the_cli_describes_them() {
        for kind in EstimatorKind::ALL {
            // `--help`: `bsdf` is BSDF sampling only and `hemisphere-only` has no NEE; the
            // lecture's algorithm (and `branching`, its kernel with N children) samples the
            // uniform hemisphere, as does `hemisphere-only`.
            let nee = !matches!(kind, EstimatorKind::Bsdf | EstimatorKind::HemisphereOnly);
            let uniform = matches!(
                kind,
                EstimatorKind::Lecture | EstimatorKind::Branching | EstimatorKind::HemisphereOnly
            );
            assert_eq!(kind.has_nee(), nee, "{}", kind.name());
            assert_eq!(
                kind.samples_uniform_hemisphere(),
                uniform,
                "{}",
                kind.name()
            );
        }
    }
}
