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

/// Multiplier that spreads consecutive dimension counters over the 64-bit space
/// (2^64 / golden ratio, as in SplitMix64).
const GOLDEN_GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

/// Domain separator so that a seed of 0 does not feed zeros into the mixer.
const SEED_SALT: u64 = 0xD1B5_4A32_D192_ED03;

/// SplitMix64's finalizer: a bijective 64-bit mix with full avalanche.
#[inline(always)]
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The key of one path: everything that identifies it, hashed once at generation so that
/// each later random number costs one mix.
#[inline(always)]
pub fn path_key(seed: u64, pixel: u32, sample: u32) -> u64 {
    let pixel_sample = (u64::from(pixel) << 32) | u64::from(sample);
    mix64(mix64(seed ^ SEED_SALT) ^ pixel_sample)
}

/// The uniform number in [0, 1) of dimension `dim` of the path with key `key`.
///
/// 24 bits: every value is exactly representable as an f32 and strictly below 1.
#[inline(always)]
pub fn uniform(key: u64, dim: u32) -> f32 {
    let bits = mix64(key ^ (u64::from(dim) + 1).wrapping_mul(GOLDEN_GAMMA));
    (bits >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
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
