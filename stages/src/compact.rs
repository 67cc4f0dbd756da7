//! Stage **RR-compact**: Russian roulette, then the survivors packed to the queue's front.

use crate::estimator::{Estimator, MAX_VERTICES};
use crate::queue::PathQueue;
use crate::rng::{dim, uniform};
use glam::Vec3;

/// What compaction did to a wave.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CompactCounts {
    /// Paths that go on to the next wave.
    pub survived: usize,
    /// Paths that ended (missed, killed by roulette or by the depth cap).
    pub ended: usize,
}

/// After shading vertex `bounce` (0 = the camera ray's hit): ends paths that are no longer
/// alive, that reached `max_depth` vertices (never more than [`MAX_VERTICES`]), or that
/// lose Russian roulette (survivors'
/// throughput divided by their survival probability, so the estimate stays unbiased);
/// packs the survivors, in order, to the front of `paths`. An ended path's radiance is
/// already in its slot of the sample-radiance buffer.
pub fn compact<E: Estimator>(bounce: u32, max_depth: u32, paths: &mut PathQueue) -> CompactCounts {
    let n = paths.len();
    let depth_left = bounce + 1 < max_depth.min(MAX_VERTICES);
    let mut write = 0;
    for read in 0..n {
        let alive = paths.alive[read]
            && depth_left
            && survives_roulette::<E>(bounce, paths.key[read], &mut paths.throughput[read]);
        if alive {
            if write != read {
                paths.move_item(read, write);
            }
            write += 1;
        }
    }
    paths.set_len(write);
    CompactCounts {
        survived: write,
        ended: n - write,
    }
}

/// Russian roulette for one path after vertex `bounce`: whether it survives, with the
/// survivor's `throughput` divided by its survival probability.
#[inline(always)]
pub fn survives_roulette<E: Estimator>(bounce: u32, key: u64, throughput: &mut Vec3) -> bool {
    let q = E::survival_probability(bounce, *throughput);
    if q >= 1.0 {
        return true;
    }
    let survives = uniform(key, dim::at_bounce(bounce, dim::ROULETTE)) < q;
    if survives {
        *throughput /= q;
    }
    survives
}
