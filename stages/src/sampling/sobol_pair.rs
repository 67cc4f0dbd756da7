//! The first two dimensions of Burley's Owen-scrambled Sobol sequence, without a loop.
//!
//! The Sobol sampler only ever draws dimensions 0 and 1 of a sequence (it is padded: each
//! pair of decisions has its own scramble, see [`crate::sampling::rng`]). `sobol_burley::sample_4d`
//! computes them by XOR-ing one direction vector per set bit of the *shuffled* index,
//! which has about 8 of its 16 bits set at random: a loop whose exit the branch predictor
//! cannot guess. It made a `--sampler sobol` render 1.75× as slow as an independent one
//! (Cornell box, 64 spp, 2026-12-16), and the loop was the hottest code of the shade stage.
//!
//! Both dimensions have closed forms. Dimension 0's generator matrix is the identity (the
//! van der Corput sequence). Dimension 1's is Pascal's triangle mod 2: in the crate's
//! bit-reversed form, index bit `p` (counted from the top) contributes row `p`, whose bit
//! `j` is C(p, j) mod 2, which by Lucas's theorem is set exactly when the bits of `j` are a
//! subset of those of `p`. So output bit `j` is the XOR of the index bits at every `p ⊇ j`:
//! a superset transform over the 4-bit positions, four shift-mask-XOR steps on the whole
//! word. The shuffle, the scramble and the seeds are the crate's own functions and
//! constants, so the result is bit for bit `sobol_burley::sample_4d(index, 0, seed)[..2]`,
//! which the tests check for every index. Having no tables and no loop, the same steps run
//! on eight lanes at once ([`sobol_pair_lanes`]).

use sobol_burley::parts::{hash, owen_scramble_rev};
use wide::{f32x8, u32x8};

/// The crate's salt for the seed of its index shuffle (`sobol_burley::sample_4d`).
const SHUFFLE_SALT: u32 = 0x79c6_8e4a;
/// The crate's multiplier of the seed in the per-dimension scramble.
const SCRAMBLE_SEED_MULTIPLIER: u32 = 0x9c8f_2d3b;
/// The crate's constants of the scramble of dimensions 0 and 1 of a set.
const SCRAMBLE_SALT: [u32; 2] = [0x912f_69ba, 0x174f_18ab];
/// The constant `sobol_burley::parts::hash` XORs in first, so that 0 does not map to 0.
const HASH_SALT: u32 = 0xe6fe_3beb;

/// `(mask, shift)` of the superset transform's steps: bit `j` with bit `b` of its position
/// clear takes in bit `j + 2^b`.
const SUPERSET_STEPS: [(u32, u32); 4] = [(0x5555, 1), (0x3333, 2), (0x0f0f, 4), (0x00ff, 8)];

/// Dimensions 0 and 1 of sample `index` (< 2^16) of the Sobol sequence scrambled and
/// shuffled by `seed`, each in [0, 1).
#[inline(always)]
pub fn sobol_pair(index: u32, seed: u32) -> [f32; 2] {
    let shuffled_rev = owen_scramble_rev(index.reverse_bits(), hash(seed ^ SHUFFLE_SALT));
    // The crate uses the top 16 bits of the shuffled index, reversed into the low ones.
    let dim0_rev = shuffled_rev.reverse_bits() & 0xffff;
    let mut dim1_rev = dim0_rev;
    for (mask, shift) in SUPERSET_STEPS {
        dim1_rev ^= (dim1_rev >> shift) & mask;
    }
    let seed = seed.wrapping_mul(SCRAMBLE_SEED_MULTIPLIER);
    [(dim0_rev, SCRAMBLE_SALT[0]), (dim1_rev, SCRAMBLE_SALT[1])].map(|(rev, salt)| {
        let bits = owen_scramble_rev(rev, hash(seed ^ salt)).reverse_bits();
        f32::from_bits((bits >> 9) | 0x3f80_0000) - 1.0
    })
}

/// [`sobol_pair`] for eight (index, seed) pairs at once, lane by lane the same bits.
#[inline(always)]
pub fn sobol_pair_lanes(index: u32x8, seed: u32x8) -> [f32x8; 2] {
    let shuffled_rev = owen_scramble_lanes(
        reverse_bits(index),
        hash_lanes(seed ^ u32x8::splat(SHUFFLE_SALT)),
    );
    let dim0_rev = reverse_bits(shuffled_rev) & u32x8::splat(0xffff);
    let mut dim1_rev = dim0_rev;
    for (mask, shift) in SUPERSET_STEPS {
        dim1_rev ^= (dim1_rev >> shift) & u32x8::splat(mask);
    }
    let seed = seed * u32x8::splat(SCRAMBLE_SEED_MULTIPLIER);
    [(dim0_rev, SCRAMBLE_SALT[0]), (dim1_rev, SCRAMBLE_SALT[1])].map(|(rev, salt)| {
        let bits = reverse_bits(owen_scramble_lanes(
            rev,
            hash_lanes(seed ^ u32x8::splat(salt)),
        ));
        f32x8::from_bits((bits >> 9) | u32x8::splat(0x3f80_0000)) - f32x8::ONE
    })
}

/// `sobol_burley::parts::hash` on each lane.
#[inline(always)]
pub fn hash_lanes(n: u32x8) -> u32x8 {
    let mut n = n ^ u32x8::splat(HASH_SALT);
    n ^= n >> 16;
    n *= u32x8::splat(0x7feb_352d);
    n ^= n >> 15;
    n *= u32x8::splat(0x846c_a68b);
    n ^ (n >> 16)
}

/// `sobol_burley::parts::owen_scramble_rev` on each lane.
#[inline(always)]
fn owen_scramble_lanes(n_rev: u32x8, scramble: u32x8) -> u32x8 {
    let mut n = n_rev ^ (n_rev * u32x8::splat(0x3d20_adea));
    n += scramble;
    n *= (scramble >> 16) | u32x8::splat(1);
    n ^= n * u32x8::splat(0x0552_6c56);
    n ^ (n * u32x8::splat(0x53a2_2864))
}

/// `u32::reverse_bits` on each lane: swap halves, bytes, nibbles, pairs and bits.
#[inline(always)]
fn reverse_bits(x: u32x8) -> u32x8 {
    let swap = |x: u32x8, mask: u32, shift: u32| {
        ((x >> shift) & u32x8::splat(mask)) | ((x & u32x8::splat(mask)) << shift)
    };
    let x = (x >> 16) | (x << 16);
    let x = swap(x, 0x00ff_00ff, 8);
    let x = swap(x, 0x0f0f_0f0f, 4);
    let x = swap(x, 0x3333_3333, 2);
    swap(x, 0x5555_5555, 1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::rng::mix64;

    #[test]
    fn matches_sobol_burley_bit_for_bit_at_every_index() {
        let seeds = [0u32, 1, 0xffff_ffff]
            .into_iter()
            .chain((0..5).map(|i| mix64(i) as u32));
        for seed in seeds {
            for index in 0..1u32 << 16 {
                let [a, b, _, _] = sobol_burley::sample_4d(index, 0, seed);
                let [x, y] = sobol_pair(index, seed);
                assert_eq!(
                    (x.to_bits(), y.to_bits()),
                    (a.to_bits(), b.to_bits()),
                    "index {index}, seed {seed:#x}"
                );
            }
        }
    }

    #[test]
    fn lanes_give_the_scalar_bits() {
        let mut state = 0x1234_5678_9abc_def0u64;
        let mut next = || {
            state = mix64(state);
            state as u32
        };
        for round in 0..20_000 {
            let index: [u32; 8] = std::array::from_fn(|_| next() & 0xffff);
            let seed: [u32; 8] = std::array::from_fn(|lane| match (round, lane) {
                (0, 0) => 0,
                (0, 1) => u32::MAX,
                _ => next(),
            });
            let [u, v] = sobol_pair_lanes(u32x8::from(index), u32x8::from(seed));
            for lane in 0..8 {
                let [x, y] = sobol_pair(index[lane], seed[lane]);
                assert_eq!(
                    (u.to_array()[lane].to_bits(), v.to_array()[lane].to_bits()),
                    (x.to_bits(), y.to_bits()),
                    "index {}, seed {:#x}",
                    index[lane],
                    seed[lane]
                );
            }
        }
    }
}
