//! Stage **branch** (the `branching` estimator only): every path whose ray hit a surface
//! becomes N children before that hit is shaded, each with 1/N of the throughput and its own
//! random numbers, so that each samples its own light point and continuation direction.
//! This is the lecture's "distributed ray tracing", whose ray count it rejects as growing
//! as N^depth; the wavefront version is queue expansion.
//!
//! A path whose ray missed is not split: its children would all see the same environment.

use crate::queue::NO_HIT;
use crate::queue::{HitQueue, PathItem, PathQueue};
use crate::sampling::rng::child_key;

/// Splits each path of `paths` that hit something (per `hits`, index-aligned) into
/// `children` paths at vertex `bounce`, in place and in order (a parent's children take
/// consecutive places), and returns the new length of both queues.
///
/// # Panics
/// If the children do not fit the queues' capacity: the pipeline sizes its batches for
/// [`crate::policy::PathPolicy::leaves`], so that is a sizing bug, not bad input.
pub fn branch(bounce: u32, children: u32, paths: &mut PathQueue, hits: &mut HitQueue) -> usize {
    let n = paths.len();
    let k = children as usize;
    let total: usize = (0..n)
        .map(|i| if hits.triangle[i] == NO_HIT { 1 } else { k })
        .sum();
    paths.set_len(total);
    hits.set_len(total);
    let share = 1.0 / children as f32;
    // Backwards, so that no parent is overwritten before it is read: parent i's children
    // start at or after i.
    let mut write = total;
    for i in (0..n).rev() {
        let parent = paths.get(i);
        let (t, triangle) = (hits.t[i], hits.triangle[i]);
        if triangle == NO_HIT {
            write -= 1;
            paths.set(write, parent);
            hits.t[write] = t;
            hits.triangle[write] = triangle;
            continue;
        }
        for child in (0..children).rev() {
            write -= 1;
            paths.set(
                write,
                PathItem {
                    throughput: parent.throughput * share,
                    key: child_key(parent.key, bounce, child),
                    ..parent
                },
            );
            hits.t[write] = t;
            hits.triangle[write] = triangle;
        }
    }
    debug_assert_eq!(write, 0);
    total
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    #[test]
    fn hit_paths_split_in_order_and_misses_stay_single() {
        let mut paths = PathQueue::with_capacity(8);
        let mut hits = HitQueue::with_capacity(8);
        for (slot, triangle) in [(0u32, 5u32), (1, NO_HIT), (2, 7)] {
            paths.push(PathItem {
                throughput: Vec3::splat(3.0),
                key: 100 + u64::from(slot),
                slot,
                alive: true,
                ..Default::default()
            });
            hits.set_len(hits.len() + 1);
            hits.triangle[slot as usize] = triangle;
            hits.t[slot as usize] = slot as f32;
        }
        assert_eq!(branch(2, 3, &mut paths, &mut hits), 7);
        let slots: Vec<u32> = (0..7).map(|i| paths.slot[i]).collect();
        assert_eq!(slots, [0, 0, 0, 1, 2, 2, 2]);
        let triangles: Vec<u32> = (0..7).map(|i| hits.triangle[i]).collect();
        assert_eq!(triangles, [5, 5, 5, NO_HIT, 7, 7, 7]);
        assert_eq!(paths.throughput[1], Vec3::ONE, "each child carries 1/3");
        assert_eq!(paths.throughput[3], Vec3::splat(3.0), "a miss is not split");
        assert_ne!(
            paths.key[0], paths.key[1],
            "siblings draw their own numbers"
        );
        assert_eq!(paths.key[3], 101);
    }
}
