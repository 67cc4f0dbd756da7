//! Stage **RR-compact**: the path policy (depth cap, Russian roulette, Whitted's stop),
//! then the survivors packed to the queue's front.

use crate::estimator::Estimator;
use crate::policy::PathPolicy;
use crate::queue::PathQueue;

/// What compaction did to a wave.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CompactCounts {
    /// Paths that go on to the next wave.
    pub survived: usize,
    /// Paths that ended (missed, killed by roulette, by the depth cap or by Whitted's rule).
    pub ended: usize,
}

/// After shading vertex `bounce` (0 = the camera ray's hit): ends the paths that `policy`
/// does not let go on ([`PathPolicy::goes_on`]; a Russian-roulette survivor's throughput is
/// divided by its survival probability, so the estimate stays unbiased) and packs the
/// survivors, in order, to the front of `paths`. An ended path's radiance is already in
/// its slot of the sample-radiance buffer.
pub fn compact<E: Estimator>(
    bounce: u32,
    policy: &PathPolicy,
    paths: &mut PathQueue,
) -> CompactCounts {
    let n = paths.len();
    let mut write = 0;
    for read in 0..n {
        let goes_on = policy.goes_on::<E>(
            bounce,
            paths.alive[read],
            paths.prev_pdf[read],
            paths.key[read],
            &mut paths.throughput[read],
            paths.eta_scale[read],
        );
        if goes_on {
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
