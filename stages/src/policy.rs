//! How paths end and split: the depth cap, Russian roulette, Whitted's stop at the first
//! surface that is not a perfect mirror or glass, and the branching estimator's children.
//!
//! The estimator's type ([`crate::estimator::Estimator`]) says how a vertex is sampled; the
//! policy says, at run time, whether a path goes on after it. It is one value per render,
//! so a test of it per path is perfectly predicted, and kernels are not compiled per policy.

use crate::estimator::{Estimator, MAX_VERTICES};
use crate::sampling::rng::{dim, uniform};
use glam::Vec3;

/// How many paths the branching estimator may trace per camera sample at its last vertex:
/// N^(D−1) for N children per vertex and D vertices. Beyond it a render is refused rather
/// than left to exhaust memory: the queues of one batch hold at least that many paths.
pub const MAX_BRANCH_LEAVES: u64 = 1 << 16;

/// The vertex a wave shades: its index along the path (0 = the camera ray's hit) and
/// whether the policy lets paths have another after it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Depth {
    /// Vertices before this one.
    pub bounce: u32,
    /// No continuation will be traced from this vertex.
    pub last: bool,
}

/// When paths end and whether they split, for one render.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PathPolicy {
    /// Paths end after this many vertices (at most [`MAX_VERTICES`]).
    pub max_vertices: u32,
    /// Whether the estimator's Russian roulette runs. Off whenever the depth is capped:
    /// a cap is the lecture's energy-loss illustration, and the paths it keeps are full
    /// weight.
    pub roulette: bool,
    /// Whitted's rule: a path ends after a vertex that was not a delta (mirror or glass)
    /// bounce, once its NEE is done.
    pub stop_after_non_delta: bool,
    /// Children per vertex (1: no branching). Each carries 1/N of the path's throughput.
    pub branching: u32,
}

impl Default for PathPolicy {
    fn default() -> Self {
        Self {
            max_vertices: MAX_VERTICES,
            roulette: true,
            stop_after_non_delta: false,
            branching: 1,
        }
    }
}

impl PathPolicy {
    /// Whether vertex `bounce` (0 = the camera ray's hit) is the last a path may have: no
    /// continuation will be traced from it, so its NEE takes all of the direct light.
    #[inline(always)]
    pub fn is_last_vertex(&self, bounce: u32) -> bool {
        bounce + 1 >= self.max_vertices
    }

    /// Vertex `bounce` as the shade stage sees it.
    #[inline(always)]
    pub fn depth(&self, bounce: u32) -> Depth {
        Depth {
            bounce,
            last: self.is_last_vertex(bounce),
        }
    }

    /// Whether the paths at vertex `bounce` split into [`Self::branching`] children before
    /// they are shaded. The last vertex does not: its children would have nowhere to go.
    #[inline(always)]
    pub fn branches_at(&self, bounce: u32) -> bool {
        self.branching > 1 && !self.is_last_vertex(bounce)
    }

    /// Paths traced per camera sample at the last vertex: N^(D−1), saturating.
    pub fn leaves(&self) -> u64 {
        if self.branching <= 1 {
            return 1;
        }
        u64::from(self.branching)
            .checked_pow(self.max_vertices.saturating_sub(1))
            .unwrap_or(u64::MAX)
    }

    /// Whether a path shaded at vertex `bounce` goes on: it is `alive` (its shade found a
    /// continuation), has vertices left, was not stopped by Whitted's rule (`prev_pdf` is
    /// 0 after a delta bounce) and survives Russian roulette, which divides its
    /// `throughput` by the survival probability.
    #[inline(always)]
    pub fn goes_on<E: Estimator>(
        &self,
        bounce: u32,
        alive: bool,
        prev_pdf: f32,
        key: u64,
        throughput: &mut Vec3,
        eta_scale: f32,
    ) -> bool {
        alive
            && !self.is_last_vertex(bounce)
            && !(self.stop_after_non_delta && prev_pdf != 0.0)
            && (!self.roulette || survives_roulette::<E>(bounce, key, throughput, eta_scale))
    }
}

/// Russian roulette for one path after vertex `bounce`: whether it survives, with the
/// survivor's `throughput` divided by its survival probability. The estimator judges
/// `throughput` × `eta_scale` (the path's η² from refractions): a path inside glass carries
/// 1/η² of radiance scaling that it gets back on leaving, and without this it was killed
/// 2.25 times as often there as outside.
#[inline(always)]
pub fn survives_roulette<E: Estimator>(
    bounce: u32,
    key: u64,
    throughput: &mut Vec3,
    eta_scale: f32,
) -> bool {
    let q = E::survival_probability(bounce, *throughput * eta_scale);
    if q >= 1.0 {
        return true;
    }
    let survives = uniform(key, dim::at_bounce(bounce, dim::ROULETTE)) < q;
    if survives {
        *throughput /= q;
    }
    survives
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimator::Lecture;

    #[test]
    fn leaves_count_the_paths_at_the_last_vertex() {
        let policy = |branching, max_vertices| PathPolicy {
            branching,
            max_vertices,
            ..PathPolicy::default()
        };
        assert_eq!(policy(1, MAX_VERTICES).leaves(), 1);
        assert_eq!(policy(3, 1).leaves(), 1);
        assert_eq!(policy(3, 4).leaves(), 27);
        assert_eq!(policy(2, 200).leaves(), u64::MAX);
        assert!(policy(3, 4).branches_at(2) && !policy(3, 4).branches_at(3));
    }

    #[test]
    fn whitted_stops_after_a_non_delta_vertex_only() {
        let whitted = PathPolicy {
            stop_after_non_delta: true,
            roulette: false,
            ..PathPolicy::default()
        };
        let mut throughput = Vec3::ONE;
        assert!(whitted.goes_on::<Lecture>(0, true, 0.0, 1, &mut throughput, 1.0));
        assert!(!whitted.goes_on::<Lecture>(0, true, 0.3, 1, &mut throughput, 1.0));
        assert_eq!(throughput, Vec3::ONE, "no roulette, no reweighting");
    }
}
