//! A discrete distribution sampled in constant time: Walker's alias method, built by Vose's
//! algorithm (Vose, "A Linear Algorithm for Generating Random Numbers with a Given
//! Distribution", IEEE TSE 17(9), 1991; pbrt-v4's `AliasTable`).
//!
//! Next-event estimation picks one emitter per shadow ray in proportion to its power. A
//! binary search of the cumulative powers is a chain of log₂ n dependent loads: in
//! veach-mis, whose four spherical lights are 1 280 triangles, that search was a fifth of
//! the shade stage's time (BENCHMARKS.md, "Light selection"). The alias table splits the n
//! outcomes into n equal buckets, each holding at most two outcomes: one number picks the
//! bucket, its fraction picks between the bucket's own outcome and its alias. One load.

/// One bucket: its own outcome (the bucket's index) with probability `threshold`, else
/// `alias`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Bucket {
    threshold: f32,
    alias: u32,
}

/// A distribution over `0..len` with given weights.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AliasTable {
    buckets: Vec<Bucket>,
}

impl AliasTable {
    /// The distribution with probabilities proportional to `weights` (each finite and
    /// positive; all at once in f64, so that rounding shifts no outcome's probability by
    /// more than an f32 threshold's resolution).
    pub fn new(weights: &[f64]) -> Self {
        let n = weights.len();
        let total: f64 = weights.iter().sum();
        // Each weight as a multiple of the mean: a bucket holds exactly 1.
        let mut scaled: Vec<f64> = weights.iter().map(|w| w * n as f64 / total).collect();
        let mut buckets: Vec<Bucket> = (0..n as u32)
            .map(|i| Bucket {
                threshold: 1.0,
                alias: i,
            })
            .collect();
        let (mut small, mut large): (Vec<usize>, Vec<usize>) =
            (0..n).partition(|&i| scaled[i] < 1.0);
        // Each step fills an under-full bucket from an over-full outcome, which keeps the
        // rest; Vose's order (both lists as stacks) keeps it linear.
        while let (Some(&s), Some(&l)) = (small.last(), large.last()) {
            small.pop();
            buckets[s] = Bucket {
                threshold: scaled[s] as f32,
                alias: l as u32,
            };
            scaled[l] = (scaled[l] + scaled[s]) - 1.0;
            if scaled[l] < 1.0 {
                large.pop();
                small.push(l);
            }
        }
        // What is left on either list holds (up to rounding) exactly one bucket's worth:
        // its own bucket, threshold 1, as initialised.
        Self { buckets }
    }

    /// How many outcomes.
    pub fn len(&self) -> usize {
        self.buckets.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.buckets.is_empty()
    }

    /// The outcome that `u` in [0, 1) picks. The outcomes' shares of [0, 1) are their
    /// probabilities, to within the f32 resolution of `u` · len.
    ///
    /// # Panics
    /// If the table is empty.
    #[inline(always)]
    pub fn sample(&self, u: f32) -> usize {
        let n = self.buckets.len();
        let x = u * n as f32;
        // `u` just below 1 can round `x` up to n.
        let i = (x as usize).min(n - 1);
        let bucket = self.buckets[i];
        if x - (i as f32) < bucket.threshold {
            i
        } else {
            bucket.alias as usize
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each outcome's share of 2²⁰ evenly spaced numbers in [0, 1), against its probability.
    fn shares(table: &AliasTable) -> Vec<f64> {
        let steps = 1u32 << 20;
        let mut counts = vec![0u64; table.len()];
        for k in 0..steps {
            counts[table.sample(k as f32 / steps as f32)] += 1;
        }
        counts
            .iter()
            .map(|&c| c as f64 / f64::from(steps))
            .collect()
    }

    #[test]
    fn every_outcome_gets_its_probability() {
        for weights in [
            vec![1.0],
            vec![0.5, 13.5],
            vec![1.0, 1.0, 1.0],
            (1..=37).map(|i| f64::from(i * i % 11 + 1)).collect(),
            (0..3000).map(|i| 1.0 + f64::from(i % 7) * 1e3).collect(),
        ] {
            let table = AliasTable::new(&weights);
            let total: f64 = weights.iter().sum();
            let n = weights.len();
            // The grid's numbers fall into buckets and sides of thresholds to within one
            // grid step at each bucket's two ends and at its threshold, so an outcome's
            // share is exact to within three steps per bucket it appears in (its own, and
            // those it is the alias of), plus the f32 thresholds' rounding (2⁻²⁴ of a
            // bucket, 1/n).
            let mut appearances = vec![0usize; n];
            for (i, bucket) in table.buckets.iter().enumerate() {
                appearances[i] += usize::from(bucket.threshold > 0.0);
                if bucket.threshold < 1.0 {
                    appearances[bucket.alias as usize] += 1;
                }
            }
            let step = 1.0 / f64::from(1u32 << 20);
            for (i, (share, w)) in shares(&table).iter().zip(&weights).enumerate() {
                let p = w / total;
                let bound =
                    appearances[i] as f64 * (3.0 * step + f64::from(f32::EPSILON) / n as f64);
                assert!(
                    (share - p).abs() <= bound,
                    "{n} weights, outcome {i}: share {share} against {p} (bound {bound})"
                );
            }
        }
    }

    #[test]
    fn numbers_next_to_one_pick_a_valid_outcome() {
        let table = AliasTable::new(&[3.0, 1.0, 2.0]);
        for u in [1.0 - f32::EPSILON / 2.0, 1.0 - f32::EPSILON, 0.0] {
            assert!(table.sample(u) < 3);
        }
    }
}
