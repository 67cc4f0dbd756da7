//! Traversing several rays in turn, one visit each, so that each ray's next node load has
//! the other rays' visits to arrive ([`in_turn`]).
//!
//! In a tree far larger than the caches (the million-triangle mesh: 10 MB of nodes, 58 MB
//! of packets) a ray's traversal is a chain of dependent loads: which child comes next is
//! known only once the current node's boxes have arrived, so one ray alone waits on memory
//! at almost every visit, and the out-of-order core cannot look that far ahead. Taking
//! turns between [`IN_FLIGHT`] rays, a step asks the cache for what the ray visits next,
//! and by the time the ray's turn comes again the load has had the others' steps to arrive
//! (Kocberber et al., "Asynchronous Memory Access Chaining", VLDB 2015). Each ray's visits,
//! and so its result, are those of its traversal alone.

use super::{Bvh8, SMALL_STACK};

/// Rays traversed in turn. A cache miss to memory costs a few hundred cycles and a visit a
/// few tens, so a handful hide it; 8 and 16 traced the big mesh's rays equally fast, 4 and
/// 2 slower (BENCHMARKS.md, "Big-mesh rays in turn").
pub(super) const IN_FLIGHT: usize = 8;

impl Bvh8 {
    /// Whether a queue's rays are traversed [`in_turn`]: in trees worth prefetching
    /// ([`Self::prefetch`]), and shallow enough for each lane's stack to stay on the call
    /// stack; otherwise one ray at a time.
    #[inline(always)]
    pub(super) fn takes_turns(&self) -> bool {
        self.prefetch && self.stack_size <= SMALL_STACK
    }
}

/// A traversal that can be interrupted after any visit.
pub(super) trait Stepwise {
    /// Makes one visit, asking the cache for what the next one reads, and returns whether
    /// the traversal goes on; once it has ended, returns false and changes nothing.
    fn step_ahead(&mut self, bvh: &Bvh8) -> bool;
}

/// Runs the traversals of rays `0..n` in `bvh` to their ends, [`IN_FLIGHT`] at a time,
/// one step each in turn. `begin(i)` makes ray `i`'s traversal, `restart(t, i)` turns an
/// ended one into ray `i`'s (reusing its stack), and `finish(i, t)` takes ray `i`'s ended
/// traversal.
#[inline(always)]
pub(super) fn in_turn<T: Stepwise>(
    bvh: &Bvh8,
    n: usize,
    mut begin: impl FnMut(usize) -> T,
    mut restart: impl FnMut(&mut T, usize),
    mut finish: impl FnMut(usize, &T),
) {
    if n < IN_FLIGHT {
        for i in 0..n {
            let mut traversal = begin(i);
            while traversal.step_ahead(bvh) {}
            finish(i, &traversal);
        }
        return;
    }
    const IDLE: usize = usize::MAX;
    let mut lanes: [(usize, T); IN_FLIGHT] = std::array::from_fn(|i| (i, begin(i)));
    let mut started = IN_FLIGHT;
    let mut active = IN_FLIGHT;
    while active > 0 {
        for (ray, traversal) in &mut lanes {
            // An idle lane's traversal has ended, so its step only returns false.
            if traversal.step_ahead(bvh) || *ray == IDLE {
                continue;
            }
            finish(*ray, traversal);
            if started < n {
                *ray = started;
                restart(traversal, started);
                started += 1;
            } else {
                *ray = IDLE;
                active -= 1;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accel::bvh8::tests::soup;
    use crate::test_support::lcg;
    use glam::Vec3;

    /// A stand-in traversal that takes `need` steps.
    struct Countdown {
        ray: usize,
        taken: usize,
        need: usize,
    }

    impl Stepwise for Countdown {
        fn step_ahead(&mut self, _: &Bvh8) -> bool {
            if self.taken == self.need {
                return false;
            }
            self.taken += 1;
            self.taken < self.need
        }
    }

    #[test]
    fn every_ray_runs_all_its_steps_and_is_finished_once() {
        let (bvh, _) = soup(1, 1);
        let need = |i: usize| (i * 7) % 5 + 1;
        for n in [0, 1, 3, IN_FLIGHT, IN_FLIGHT + 1, 100] {
            let mut finished = vec![0usize; n];
            let mut steps = vec![0usize; n];
            let fresh = |i| Countdown {
                ray: i,
                taken: 0,
                need: need(i),
            };
            in_turn(
                &bvh,
                n,
                fresh,
                |t, i| *t = fresh(i),
                |i, t| {
                    assert_eq!(i, t.ray);
                    finished[i] += 1;
                    steps[i] = t.taken;
                },
            );
            assert!(finished.iter().all(|&f| f == 1), "n = {n}: {finished:?}");
            assert!((0..n).all(|i| steps[i] == need(i)), "n = {n}");
        }
    }

    /// In a tree large enough to prefetch, rays taken in turn find exactly what each finds
    /// alone: the same closest hit (distance bits and triangle) and the same occlusion.
    #[test]
    fn rays_taken_in_turn_find_what_each_finds_alone() {
        let (bvh, _) = soup(40_000, 7);
        assert!(
            bvh.prefetch,
            "the tree is large enough to be traversed in turn"
        );
        let mut s = 9u64;
        // 1003 rays: lanes refill many times, and the last round is not full.
        let n = 1003;
        let origins: Vec<Vec3> = (0..n)
            .map(|_| Vec3::new(lcg(&mut s), lcg(&mut s), lcg(&mut s)) * 1.5)
            .collect();
        let directions: Vec<Vec3> = (0..n)
            .map(|_| Vec3::new(lcg(&mut s), lcg(&mut s), lcg(&mut s)).normalize())
            .collect();
        let t_max: Vec<f32> = (0..n)
            .map(|i| [0.05, 0.3, 2.0, f32::INFINITY][i % 4])
            .collect();
        let bits = |hit: Option<(f32, u32)>| hit.map(|(t, i)| (t.to_bits(), i));
        for count in [n, IN_FLIGHT - 1] {
            let mut closest = vec![None; count];
            bvh.closest_hits(&origins[..count], &directions[..count], |i, hit| {
                closest[i] = Some(bits(hit));
            });
            let mut blocked = vec![None; count];
            bvh.occluded_each(
                &origins[..count],
                &directions[..count],
                &t_max[..count],
                |i, b| blocked[i] = Some(b),
            );
            let mut hits = 0;
            for i in 0..count {
                let alone = bvh.closest_hit(origins[i], directions[i], f32::INFINITY);
                hits += usize::from(alone.is_some());
                assert_eq!(closest[i], Some(bits(alone)), "ray {i} of {count}");
                let alone = bvh.occluded(origins[i], directions[i], t_max[i]);
                assert_eq!(blocked[i], Some(alone), "segment {i} of {count}");
            }
            assert!(hits > count / 4, "{hits} of {count} rays hit something");
        }
    }
}
