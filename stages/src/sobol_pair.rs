//! The first two dimensions of Burley's Owen-scrambled Sobol sequence, without a loop.
//!
//! The Sobol sampler only ever draws dimensions 0 and 1 of a sequence (it is padded: each
//! pair of decisions has its own scramble, see [`crate::rng`]). `sobol_burley::sample_4d`
//! computes them by XOR-ing one direction vector per set bit of the *shuffled* index,
//! which has about 8 of its 16 bits set at random: a loop whose exit the branch predictor
//! cannot guess. It made a `--sampler sobol` render 1.75× as slow as an independent one
//! (Cornell box, 64 spp, 2026-12-16), and the loop was the hottest code of the shade stage.
//!
//! Both dimensions have closed forms: dimension 0's generator matrix is the identity (the
//! van der Corput sequence) and dimension 1's is Pascal's triangle mod 2, whose rows are
//! applied here four index bits at a time from a 256-byte table built at compile time. The
//! shuffle, the scramble and the seeds are the crate's own functions and constants, so the
//! result is bit for bit `sobol_burley::sample_4d(index, 0, seed)[..2]`, which the tests
//! check for every index.

use sobol_burley::parts::{Int4, hash, hash_int4, owen_scramble_int4_rev, owen_scramble_rev};

/// The crate's salt for the seed of its index shuffle (`sobol_burley::sample_4d`).
const SHUFFLE_SALT: u32 = 0x79c6_8e4a;
/// The crate's multiplier of the seed in the per-dimension scramble.
const SCRAMBLE_SEED_MULTIPLIER: u32 = 0x9c8f_2d3b;
/// The crate's per-dimension constants of the scramble, dimensions 0 to 3 of a set.
const SCRAMBLE_SALT: [u32; 4] = [0x912f_69ba, 0x174f_18ab, 0x691e_72ca, 0xb40c_c1b8];

/// Dimension 1's direction vectors in the crate's bit-reversed form: vector `p` belongs to
/// bit `p` counted from the top of the reversed index, and is row `p` of Pascal's
/// triangle mod 2 (each row is the previous one XOR itself shifted by one).
const fn pascal_rows() -> [u32; 16] {
    let mut rows = [0u32; 16];
    rows[0] = 1;
    let mut p = 1;
    while p < 16 {
        rows[p] = rows[p - 1] ^ (rows[p - 1] << 1);
        p += 1;
    }
    rows
}

/// `NIBBLE_TABLES[q][n]`: the XOR of dimension 1's vectors for the bits of nibble `n` when
/// it is the `q`-th nibble (from the top) of the 16 index bits the crate uses.
const NIBBLE_TABLES: [[u32; 16]; 4] = {
    let rows = pascal_rows();
    let mut tables = [[0u32; 16]; 4];
    let mut q = 0;
    while q < 4 {
        let mut n = 0;
        while n < 16 {
            let mut xor = 0;
            let mut b = 0;
            while b < 4 {
                // The nibble's highest bit is the earliest of its four positions.
                if n & (8 >> b) != 0 {
                    xor ^= rows[4 * q + b];
                }
                b += 1;
            }
            tables[q][n] = xor;
            n += 1;
        }
        q += 1;
    }
    tables
};

/// Dimensions 0 and 1 of sample `index` (< 2^16) of the Sobol sequence scrambled and
/// shuffled by `seed`, each in [0, 1).
#[inline(always)]
pub fn sobol_pair(index: u32, seed: u32) -> [f32; 2] {
    let shuffled_rev = owen_scramble_rev(index.reverse_bits(), hash(seed ^ SHUFFLE_SALT));
    let top = shuffled_rev >> 16;
    let dim0_rev = (shuffled_rev & 0xffff_0000).reverse_bits();
    let dim1_rev = NIBBLE_TABLES[0][(top >> 12) as usize & 0xf]
        ^ NIBBLE_TABLES[1][(top >> 8) as usize & 0xf]
        ^ NIBBLE_TABLES[2][(top >> 4) as usize & 0xf]
        ^ NIBBLE_TABLES[3][top as usize & 0xf];
    // The two scrambles run side by side in the crate's 4-lane integers (two lanes idle).
    let seed = seed.wrapping_mul(SCRAMBLE_SEED_MULTIPLIER);
    let scramble = Int4::from(SCRAMBLE_SALT.map(|salt| seed ^ salt));
    let sobol_rev = Int4::from([dim0_rev, dim1_rev, 0, 0]);
    let [u, v, _, _] = owen_scramble_int4_rev(sobol_rev, hash_int4(scramble))
        .reverse_bits()
        .to_f32_norm();
    [u, v]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::mix64;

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
}
