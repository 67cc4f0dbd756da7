//! Counter-based random numbers.
//!
//! A path's random numbers are a pure function of (seed, pixel, sample index, bounce,
//! dimension): nothing depends on the thread, the batch size or the order in which the
//! queues hold the paths. That is what makes an image's bits depend only on
//! (scene, spp, seed) and what lets a render be split by sample range.
//!
//! The mixer is the SplitMix64 finalizer (Steele, Lea, Flood, OOPSLA 2014; constants of
//! Stafford's "variant 13"), a bijection on 64-bit words with full avalanche, so distinct
//! counters never share a key and neighbouring counters are decorrelated.
//!
//! Two samplers share that interface. `independent` hashes (key, pair of dimensions) and
//! gives each of the pair's two dimensions 24 bits of the hash ([`dim::pair`]). `sobol` draws
//! the camera's and the first bounce's decisions ([`SOBOL_BOUNCES`]) that come in pairs
//! (pixel jitter, point on the light, direction, …) as 2D points of an Owen-scrambled Sobol
//! sequence (Burley, JCGT 2020: the `sobol_burley`
//! crate's sequence, its two dimensions computed without a loop by
//! [`crate::sampling::sobol_pair`]), indexed by the sample index and padded: each pair of dimensions
//! of each pixel has its own scramble and shuffle, seeded by a hash of (seed, pixel, pair). It is still
//! a pure function of (seed, pixel, sample, dimension). The key says which sampler made it
//! (its top bit), so the kernels need no extra parameter.

use crate::named::Named;
use crate::sampling::sobol_pair::{hash_lanes, sobol_pair, sobol_pair_lanes};
use sobol_burley::parts::hash;
use wide::{f32x8, u32x8};

/// Multiplier that spreads consecutive dimension counters over the 64-bit space
/// (2^64 / golden ratio, as in SplitMix64).
const GOLDEN_GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

/// [`GOLDEN_GAMMA`]'s 32-bit counterpart (2^32 / golden ratio), for the Sobol seeds.
const GOLDEN_GAMMA_32: u32 = 0x9E37_79B9;

/// Domain separator so that a seed of 0 does not feed zeros into the mixer.
const SEED_SALT: u64 = 0xD1B5_4A32_D192_ED03;

/// SplitMix64's finalizer: a bijective 64-bit mix with full avalanche.
#[inline(always)]
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Which sequence a path's random numbers come from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SamplerKind {
    /// Independent uniform numbers: a hash of (seed, pixel, sample, dimension).
    #[default]
    Independent,
    /// Owen-scrambled Sobol points, padded in pairs of dimensions, for the first
    /// [`SOBOL_SAMPLES`] samples of each pixel; independent numbers after that.
    Sobol,
}

impl SamplerKind {
    /// Every sampler, in the order the CLI lists them.
    pub const ALL: [SamplerKind; 2] = [SamplerKind::Independent, SamplerKind::Sobol];

    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            SamplerKind::Independent => "independent",
            SamplerKind::Sobol => "sobol",
        }
    }
}

impl Named for SamplerKind {
    const WHAT: &'static str = "sampler";
    const ALL: &'static [Self] = &SamplerKind::ALL;

    fn name(self) -> &'static str {
        SamplerKind::name(self)
    }
}

impl std::str::FromStr for SamplerKind {
    type Err = String;

    /// The value of that name ([`Named::from_name`]).
    fn from_str(name: &str) -> Result<Self, String> {
        Self::from_name(name)
    }
}

/// Samples per pixel the Sobol sequence covers (`sobol_burley`'s limit, 2^16).
pub const SOBOL_SAMPLES: u32 = 1 << 16;

/// The top bit of a key marks a Sobol path.
const SOBOL_FLAG: u64 = 1 << 63;

/// The key of one independent path: everything that identifies it, hashed once at
/// generation so that each later random number costs one mix.
#[inline(always)]
pub fn path_key(seed: u64, pixel: u32, sample: u32) -> u64 {
    let pixel_sample = (u64::from(pixel) << 32) | u64::from(sample);
    mix64(mix64(seed ^ SEED_SALT) ^ pixel_sample) & !SOBOL_FLAG
}

/// The key of one path under `sampler`. A Sobol key keeps the sample index in its low 32
/// bits (the sequence index) and 31 bits of a (seed, pixel) hash above it.
#[inline(always)]
pub fn sample_key(sampler: SamplerKind, seed: u64, pixel: u32, sample: u32) -> u64 {
    match sampler {
        SamplerKind::Independent => path_key(seed, pixel, sample),
        SamplerKind::Sobol => {
            let pixel_hash = mix64(mix64(seed ^ SEED_SALT) ^ u64::from(pixel)) >> 33;
            SOBOL_FLAG | (pixel_hash << 32) | u64::from(sample)
        }
    }
}

/// The key of child `child` of a path with key `key` split at vertex `bounce` (the
/// branching estimator): an independent key, so siblings draw independent numbers. A
/// child of a Sobol path continues with independent numbers.
#[inline(always)]
pub fn child_key(key: u64, bounce: u32, child: u32) -> u64 {
    let which = (u64::from(bounce) << 32) | u64::from(child);
    mix64(key ^ mix64(which ^ SEED_SALT)) & !SOBOL_FLAG
}

/// The uniform number in [0, 1) of dimension `dim` of the path with key `key`.
///
/// 24 bits: every value is exactly representable as an f32 and strictly below 1.
#[inline(always)]
pub fn uniform(key: u64, dim: u32) -> f32 {
    if from_sequence(key, dim) {
        return sobol(key, dim);
    }
    independent(key, dim)
}

/// The independent sampler's number: its half of the hash of (key, its pair of dimensions).
#[inline(always)]
fn independent(key: u64, dim: u32) -> f32 {
    let (pair, component) = dim::pair(dim);
    half(independent_bits(key, pair), component)
}

/// The hash of (key, pair of dimensions) whose two 24-bit halves ([`half`]) are the pair's
/// two independent numbers. One hash per pair rather than per dimension: on AVX2 a 64-bit
/// multiply is three 32-bit ones, and the hashes were some 14 % of the diffuse shade
/// stage's samples (`perf`, BENCHMARKS.md, "The shade stage's lane kernels"). The finalizer's output passes
/// BigCrush as a whole word, so two disjoint fields of it are as independent as two words
/// (`tests`: 2D histogram and correlation of pairs).
#[inline(always)]
fn independent_bits(key: u64, pair: u32) -> u64 {
    mix64(key ^ (u64::from(pair) + 1).wrapping_mul(GOLDEN_GAMMA))
}

/// Number `component` (0 or 1) of a pair's hash `bits`, as a float in [0, 1): the top 24
/// bits for the first, bits 16 to 39 for the second.
#[inline(always)]
fn half(bits: u64, component: u32) -> f32 {
    ((bits >> (40 - 24 * component)) as u32 & 0x00FF_FFFF) as f32 * (1.0 / (1u32 << 24) as f32)
}

/// Dimensions `dim` and `dim + 1`, a pair ([`dim::pair`]: `dim` must be its first) that
/// the Sobol sampler draws as one 2D point and the independent one from one hash, in one
/// call: the same numbers as two [`uniform`] calls.
#[inline(always)]
pub fn uniform2(key: u64, dim: u32) -> [f32; 2] {
    if from_sequence(key, dim) {
        let (pair, component) = dim::pair(dim);
        debug_assert!(component == 0 && dim::pair(dim + 1) == (pair, 1));
        return sobol_pair(key as u32, sobol_scramble(key, pair)).map(below_one);
    }
    let (pair, component) = dim::pair(dim);
    debug_assert!(component == 0 && dim::pair(dim + 1) == (pair, 1));
    let bits = independent_bits(key, pair);
    [half(bits, 0), half(bits, 1)]
}

/// [`uniform2`] for eight paths at once (lane `i` of each array from `keys[i]`), the same
/// bits. Where every lane is a Sobol path at a dimension the sequence covers (all of a
/// wave's first-bounce vertices under `--sampler sobol`), the eight 2D points are computed
/// in SIMD lanes; otherwise lane by lane.
#[inline(always)]
pub fn uniform2_lanes(keys: &[u64; 8], dim: u32) -> [f32x8; 2] {
    // Loops, not `[T; 8]::map`: the maps' closures were sometimes left out of line, as
    // calls in the shade stage's lanes, depending on what else the crate held (a 6 % slower
    // shade stage after an unrelated change, BENCHMARKS.md "The shade stage's lane kernels").
    let mut from_sequence_lanes = 0u32;
    for (lane, &key) in keys.iter().enumerate() {
        from_sequence_lanes |= u32::from(from_sequence(key, dim)) << lane;
    }
    if from_sequence_lanes == 0 {
        let (pair, _) = dim::pair(dim);
        let mut bits = [0u64; 8];
        for (bits, &key) in bits.iter_mut().zip(keys) {
            *bits = independent_bits(key, pair);
        }
        // The halves in a loop of their own, as the two maps before it took them.
        let (mut first, mut second) = ([0.0f32; 8], [0.0f32; 8]);
        for lane in 0..8 {
            (first[lane], second[lane]) = (half(bits[lane], 0), half(bits[lane], 1));
        }
        return [f32x8::from(first), f32x8::from(second)];
    }
    if from_sequence_lanes == 0xff {
        return sobol_lanes(keys, dim);
    }
    mixed_lanes(keys, dim)
}

/// [`uniform2_lanes`] where some lanes come from the sequence and some do not (a wave
/// holding paths past [`SOBOL_SAMPLES`]): lane by lane, out of line, as it is rare.
#[inline(never)]
fn mixed_lanes(keys: &[u64; 8], dim: u32) -> [f32x8; 2] {
    let (mut first, mut second) = ([0.0f32; 8], [0.0f32; 8]);
    for (lane, &key) in keys.iter().enumerate() {
        [first[lane], second[lane]] = uniform2(key, dim);
    }
    [f32x8::from(first), f32x8::from(second)]
}

/// [`uniform2_lanes`] where every lane's numbers come from the sequence. Out of line: with
/// this inlined into the caller and no branch of its own for independent lanes, the
/// independent sampler's shade stage, which never runs it, was 13 % slower (BENCHMARKS.md,
/// "Samplers"); out of line and with that branch it is as fast as before.
#[inline(never)]
fn sobol_lanes(keys: &[u64; 8], dim: u32) -> [f32x8; 2] {
    let (pair, _) = dim::pair(dim);
    let (mut index, mut pixel_hash) = ([0u32; 8], [0u32; 8]);
    for (lane, &key) in keys.iter().enumerate() {
        (index[lane], pixel_hash[lane]) = (key as u32, (key >> 32) as u32);
    }
    let seed = hash_lanes(u32x8::from(pixel_hash) ^ u32x8::splat(pair_salt(pair)));
    let below_one = f32x8::splat(1.0 - f32::EPSILON / 2.0);
    sobol_pair_lanes(u32x8::from(index), seed).map(|u| u.min(below_one))
}

/// Bounces whose decisions the Sobol sampler draws from the sequence (the camera's always
/// are); deeper bounces take independent numbers. Stratifying the pixel and the first
/// bounce buys most of what the sequence can: with every bounce drawn from it, the Cornell
/// box's relMSE at 256 spp was 4 % lower but the render 28 % slower (a pair costs several
/// hashes and scrambles), so efficiency was 194 against 240 (BENCHMARKS.md).
pub const SOBOL_BOUNCES: u32 = 1;

/// Whether dimension `dim` of the path with key `key` comes from the Sobol sequence: a
/// Sobol key, a sample index the sequence covers, and a dimension of the camera or of the
/// first [`SOBOL_BOUNCES`] bounces.
#[inline(always)]
fn from_sequence(key: u64, dim: u32) -> bool {
    key & SOBOL_FLAG != 0 && (key as u32) < SOBOL_SAMPLES && dim < dim::at_bounce(SOBOL_BOUNCES, 0)
}

/// The seed of pair `pair`'s scramble and shuffle for the Sobol key `key`: a 32-bit hash
/// of the key's (seed, pixel) hash and the pair. 32 bits, not [`mix64`], so that eight
/// lanes take one vector hash ([`sobol_lanes`]) where 64-bit multiplies would be scalar.
#[inline(always)]
fn sobol_scramble(key: u64, pair: u32) -> u32 {
    hash((key >> 32) as u32 ^ pair_salt(pair))
}

/// What [`sobol_scramble`] mixes into the pixel's hash for pair `pair`: distinct for
/// every pair and never zero.
#[inline(always)]
fn pair_salt(pair: u32) -> u32 {
    pair.wrapping_add(1).wrapping_mul(GOLDEN_GAMMA_32)
}

/// Keeps the crate's f32 (which could round up to 1.0 in theory) in [0, 1).
#[inline(always)]
fn below_one(u: f32) -> f32 {
    u.min(1.0 - f32::EPSILON / 2.0)
}

/// Dimension `dim` of a Sobol key: component `c` of the 2D point of pair `p`, where
/// [`dim::pair`] groups the dimensions that are used together.
#[inline(always)]
fn sobol(key: u64, dim: u32) -> f32 {
    let (pair, component) = dim::pair(dim);
    below_one(sobol_pair(key as u32, sobol_scramble(key, pair))[component as usize])
}

/// How a path's dimensions are laid out: the camera's first, then a fixed block per bounce.
///
/// Fixed offsets (rather than a running counter) keep a given random decision on the same
/// dimension whatever else the path did, which keeps estimators that share decisions
/// comparable and keeps the layout readable.
pub mod dim {
    /// Jitter of the camera sample inside its pixel, x.
    pub const PIXEL_X: u32 = 0;
    /// Jitter of the camera sample inside its pixel, y.
    pub const PIXEL_Y: u32 = 1;
    /// Dimensions used before the first bounce.
    const CAMERA_DIMS: u32 = 2;
    /// Dimensions reserved per bounce.
    pub const PER_BOUNCE: u32 = 8;

    /// Which emitting triangle next-event estimation picks.
    pub const LIGHT_SELECT: u32 = 0;
    /// First coordinate of the point on the chosen emitter.
    pub const LIGHT_U: u32 = 1;
    /// Second coordinate of the point on the chosen emitter.
    pub const LIGHT_V: u32 = 2;
    /// First coordinate of the continuation direction.
    pub const DIRECTION_U: u32 = 3;
    /// Second coordinate of the continuation direction.
    pub const DIRECTION_V: u32 = 4;
    /// The Russian-roulette decision.
    pub const ROULETTE: u32 = 5;
    /// Which lobe a BSDF samples (e.g. reflection or refraction at glass).
    pub const LOBE: u32 = 6;

    /// The dimension of decision `which` (one of the constants above) at bounce `bounce`.
    #[inline(always)]
    pub const fn at_bounce(bounce: u32, which: u32) -> u32 {
        CAMERA_DIMS + bounce * PER_BOUNCE + which
    }

    /// The (pair, component) of dimension `dim`: the decisions that form a 2D sample
    /// (pixel x/y, the point on the light, the direction) share a pair, so that the Sobol
    /// sampler gives them the sequence's 2D stratification; the rest are paired among
    /// themselves. The independent sampler draws each pair from one hash.
    #[inline(always)]
    pub const fn pair(dim: u32) -> (u32, u32) {
        if dim < CAMERA_DIMS {
            return (0, dim);
        }
        let bounce = (dim - CAMERA_DIMS) / PER_BOUNCE;
        let (slot, component) = match (dim - CAMERA_DIMS) % PER_BOUNCE {
            LIGHT_U => (0, 0),
            LIGHT_V => (0, 1),
            DIRECTION_U => (1, 0),
            DIRECTION_V => (1, 1),
            LIGHT_SELECT => (2, 0),
            ROULETTE => (2, 1),
            LOBE => (3, 0),
            _ => (3, 1),
        };
        (1 + bounce * 4 + slot, component)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_is_in_unit_interval_and_deterministic() {
        let key = path_key(7, 123, 45);
        for d in 0..1000 {
            let u = uniform(key, d);
            assert!((0.0..1.0).contains(&u));
            assert_eq!(u.to_bits(), uniform(key, d).to_bits());
        }
    }

    #[test]
    fn uniform2_gives_the_numbers_of_two_uniform_calls() {
        for sampler in [SamplerKind::Independent, SamplerKind::Sobol] {
            for sample in [0, 1, 77, SOBOL_SAMPLES + 3] {
                let key = sample_key(sampler, 9, 1234, sample);
                for first in [dim::PIXEL_X, dim::at_bounce(2, dim::LIGHT_U)] {
                    let [u, v] = uniform2(key, first);
                    assert_eq!(u.to_bits(), uniform(key, first).to_bits());
                    assert_eq!(v.to_bits(), uniform(key, first + 1).to_bits());
                }
            }
        }
    }

    #[test]
    fn uniform2_lanes_gives_the_numbers_of_uniform2() {
        let keys_of = |sampler, first_sample: u32| -> [u64; 8] {
            std::array::from_fn(|lane| {
                sample_key(
                    sampler,
                    3,
                    1000 + lane as u32,
                    first_sample + 37 * lane as u32,
                )
            })
        };
        let sobol = keys_of(SamplerKind::Sobol, 5);
        let mut mixed = sobol;
        mixed[3] = keys_of(SamplerKind::Independent, 5)[3];
        let mut past_the_sequence = sobol;
        past_the_sequence[6] = sample_key(SamplerKind::Sobol, 3, 77, SOBOL_SAMPLES + 1);
        for (case, keys) in [
            ("sobol", sobol),
            ("independent", keys_of(SamplerKind::Independent, 5)),
            ("one independent lane", mixed),
            ("one lane past the sequence", past_the_sequence),
        ] {
            for first in [
                dim::PIXEL_X,
                dim::at_bounce(0, dim::LIGHT_U),
                dim::at_bounce(0, dim::DIRECTION_U),
                dim::at_bounce(SOBOL_BOUNCES, dim::DIRECTION_U),
            ] {
                let [u, v] = uniform2_lanes(&keys, first);
                for (lane, &key) in keys.iter().enumerate() {
                    let [x, y] = uniform2(key, first);
                    assert_eq!(
                        (u.to_array()[lane].to_bits(), v.to_array()[lane].to_bits()),
                        (x.to_bits(), y.to_bits()),
                        "{case}, dimension {first}, lane {lane}"
                    );
                }
            }
        }
    }

    /// The first 2^k points of a pair of an Owen-scrambled Sobol sequence form a (0, k, 2)-net:
    /// each of the 16 × 16 cells holds exactly one of 256 points, in every pair of every pixel.
    #[test]
    fn sobol_pairs_are_stratified() {
        for pixel in [0, 5, 99_999] {
            for first in [
                dim::PIXEL_X,
                dim::at_bounce(0, dim::LIGHT_U),
                dim::at_bounce(SOBOL_BOUNCES - 1, dim::DIRECTION_U),
            ] {
                let mut cells = [0u32; 256];
                for sample in 0..256 {
                    let [u, v] = uniform2(sample_key(SamplerKind::Sobol, 4, pixel, sample), first);
                    assert!((0.0..1.0).contains(&u) && (0.0..1.0).contains(&v));
                    cells[(u * 16.0) as usize * 16 + (v * 16.0) as usize] += 1;
                }
                assert!(
                    cells.iter().all(|&c| c == 1),
                    "pixel {pixel}, dimension {first}"
                );
            }
        }
    }

    /// Beyond the first [`SOBOL_BOUNCES`] bounces a Sobol path draws the independent
    /// sampler's hash of its key, still a pure function of (seed, pixel, sample, dimension).
    #[test]
    fn sobol_paths_draw_independent_numbers_beyond_the_first_bounces() {
        let key = sample_key(SamplerKind::Sobol, 4, 17, 3);
        for which in [dim::LIGHT_U, dim::DIRECTION_U, dim::ROULETTE] {
            let d = dim::at_bounce(SOBOL_BOUNCES, which);
            assert_eq!(uniform(key, d), independent(key, d));
            if dim::pair(d).1 == 0 {
                assert_eq!(
                    uniform2(key, d),
                    [independent(key, d), independent(key, d + 1)]
                );
            }
            let before = dim::at_bounce(SOBOL_BOUNCES - 1, which);
            assert_ne!(uniform(key, before), independent(key, before));
        }
    }

    /// The independent sampler's two halves of one hash: over 2^18 paths, the 16 × 16 cells
    /// of each pair (at the camera, at a bounce's light point, its select/roulette pair)
    /// are filled uniformly (χ² with 255 degrees of freedom below its mean + 4σ) and the two
    /// numbers are uncorrelated (|r| < 4/√n, r's standard error without correlation).
    #[test]
    fn independent_pairs_are_uniform_and_uncorrelated_in_2d() {
        let n = 1u32 << 18;
        for (first, second) in [
            (dim::PIXEL_X, dim::PIXEL_Y),
            (
                dim::at_bounce(0, dim::LIGHT_U),
                dim::at_bounce(0, dim::LIGHT_V),
            ),
            (
                dim::at_bounce(7, dim::LIGHT_SELECT),
                dim::at_bounce(7, dim::ROULETTE),
            ),
        ] {
            assert_eq!(dim::pair(first).0, dim::pair(second).0);
            let mut cells = [0u32; 256];
            let (mut su, mut sv, mut suu, mut svv, mut suv) = (0.0, 0.0, 0.0, 0.0, 0.0);
            for i in 0..n {
                let key = path_key(11, i % 4096, i / 4096);
                let (u, v) = (uniform(key, first), uniform(key, second));
                cells[(u * 16.0) as usize * 16 + (v * 16.0) as usize] += 1;
                let (u, v) = (f64::from(u), f64::from(v));
                (su, sv, suu, svv, suv) = (su + u, sv + v, suu + u * u, svv + v * v, suv + u * v);
            }
            let expected = f64::from(n) / 256.0;
            let chi_square: f64 = cells
                .iter()
                .map(|&c| (f64::from(c) - expected).powi(2) / expected)
                .sum();
            let dof = 255.0f64;
            assert!(
                chi_square < dof + 4.0 * (2.0 * dof).sqrt(),
                "dimension {first}: chi-square {chi_square}"
            );
            let n = f64::from(n);
            let covariance = suv / n - (su / n) * (sv / n);
            let r =
                covariance / ((suu / n - (su / n).powi(2)) * (svv / n - (sv / n).powi(2))).sqrt();
            assert!(
                r.abs() < 4.0 / n.sqrt(),
                "dimension {first}: correlation {r}"
            );
        }
    }

    #[test]
    fn keys_differ_across_seed_pixel_and_sample() {
        let k = path_key(0, 1, 2);
        assert_ne!(k, path_key(1, 1, 2));
        assert_ne!(k, path_key(0, 2, 2));
        assert_ne!(k, path_key(0, 1, 3));
        assert_ne!(k, path_key(0, 2, 1));
    }

    #[test]
    fn mean_and_variance_match_uniform() {
        // Mean 1/2 and variance 1/12 of U(0,1); with n samples the standard error of the
        // mean is sqrt(1/12/n). 4 sigma bound.
        let n = 200_000u32;
        let mut sum = 0.0f64;
        let mut sum_sq = 0.0f64;
        for i in 0..n {
            let u = f64::from(uniform(path_key(3, i, i / 7), dim::at_bounce(i % 5, 3)));
            sum += u;
            sum_sq += u * u;
        }
        let mean = sum / f64::from(n);
        let var = sum_sq / f64::from(n) - mean * mean;
        let se = (1.0 / 12.0 / f64::from(n)).sqrt();
        assert!((mean - 0.5).abs() < 4.0 * se, "mean {mean}");
        assert!((var - 1.0 / 12.0).abs() < 0.002, "variance {var}");
    }
}
