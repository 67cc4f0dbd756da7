//! An exact sum of f32 values, so that a pixel's sum does not depend on the order its
//! samples are added in.
//!
//! Every finite f32 is an integer multiple of 2^-149 (the smallest subnormal) below 2^128,
//! that is below 2^277 units. Held as a 320-bit two's-complement integer in those units, a
//! sum of up to 2^32 of them (a `u32` sample count) is below 2^309 and never rounds. So
//! adding samples one by one, adding the sums of two shards of a render, or adding them in
//! any other order and grouping gives the same bits: resuming, splitting a render across
//! machines and merging the parts reproduce the single-process film exactly. An f64 sum
//! (pbrt-v4's `double rgbSum`) depends on the grouping, in its last bits.

/// An exact sum of f32 values (see the module documentation).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct ExactSum {
    /// Little-endian 64-bit limbs of a two's-complement integer, in units of 2^-149.
    limbs: [u64; LIMBS],
}

const LIMBS: usize = 5;
/// Exponent of the unit of the lowest limb.
const UNIT_EXPONENT: i32 = -149;

impl ExactSum {
    /// Number of 32-bit words in [`Self::to_words`].
    pub const WORDS: usize = 2 * LIMBS;

    /// Adds `value` exactly. Must be finite (the accumulate stage drops NaN and infinities
    /// before they get here); a NaN or infinity is ignored.
    // Always inlined: as a call per channel the accumulate stage was 1.19× slower
    // (BENCHMARKS.md, "Exact sums and checkpoints").
    #[inline(always)]
    pub fn add_f32(&mut self, value: f32) {
        let bits = value.to_bits();
        let biased_exponent = (bits >> 23) & 0xff;
        let fraction = bits & 0x7f_ffff;
        if biased_exponent == 0xff {
            debug_assert!(false, "ExactSum::add_f32 got {value}");
            return;
        }
        // value = mantissa · 2^(shift − 149): subnormals have shift 0 and no hidden bit.
        let (mantissa, shift) = if biased_exponent == 0 {
            (fraction, 0)
        } else {
            (fraction | 0x80_0000, biased_exponent - 1)
        };
        if mantissa == 0 {
            return;
        }
        let wide = u128::from(mantissa) << (shift % 64);
        let limb = (shift / 64) as usize;
        if bits >> 31 == 0 {
            self.add_at(limb, wide);
        } else {
            self.sub_at(limb, wide);
        }
    }

    /// Adds another exact sum, exactly.
    pub fn add(&mut self, other: &ExactSum) {
        let mut carry = false;
        for (a, b) in self.limbs.iter_mut().zip(other.limbs) {
            let (s, c1) = a.overflowing_add(b);
            let (s, c2) = s.overflowing_add(u64::from(carry));
            *a = s;
            carry = c1 || c2;
        }
    }

    /// Subtracts another exact sum, exactly.
    pub fn sub(&mut self, other: &ExactSum) {
        let mut negated = ExactSum {
            limbs: negate(other.limbs),
        };
        negated.add(self);
        *self = negated;
    }

    /// Adds `wide` (below 2^88) times the unit of limb `limb` (at most 3).
    #[inline(always)]
    fn add_at(&mut self, limb: usize, wide: u128) {
        let (lo, hi) = (wide as u64, (wide >> 64) as u64);
        let (s, c0) = self.limbs[limb].overflowing_add(lo);
        self.limbs[limb] = s;
        let (s, c1) = self.limbs[limb + 1].overflowing_add(hi);
        let (s, c2) = s.overflowing_add(u64::from(c0));
        self.limbs[limb + 1] = s;
        let mut carry = c1 || c2;
        for l in &mut self.limbs[limb + 2..] {
            if !carry {
                break;
            }
            let (s, c) = l.overflowing_add(1);
            *l = s;
            carry = c;
        }
    }

    /// Subtracts `wide` (below 2^88) times the unit of limb `limb` (at most 3).
    #[inline(always)]
    fn sub_at(&mut self, limb: usize, wide: u128) {
        let (lo, hi) = (wide as u64, (wide >> 64) as u64);
        let (s, b0) = self.limbs[limb].overflowing_sub(lo);
        self.limbs[limb] = s;
        let (s, b1) = self.limbs[limb + 1].overflowing_sub(hi);
        let (s, b2) = s.overflowing_sub(u64::from(b0));
        self.limbs[limb + 1] = s;
        let mut borrow = b1 || b2;
        for l in &mut self.limbs[limb + 2..] {
            if !borrow {
                break;
            }
            let (s, b) = l.overflowing_sub(1);
            *l = s;
            borrow = b;
        }
    }

    /// The sum rounded once to the nearest f64 (ties to even).
    pub fn to_f64(&self) -> f64 {
        let negative = self.limbs[LIMBS - 1] >> 63 == 1;
        let magnitude = if negative {
            negate(self.limbs)
        } else {
            self.limbs
        };
        let Some(top) = magnitude.iter().rposition(|&l| l != 0) else {
            return 0.0;
        };
        let (bits, low_limb) = if top == 0 {
            (u128::from(magnitude[0]), 0)
        } else {
            let mut bits = (u128::from(magnitude[top]) << 64) | u128::from(magnitude[top - 1]);
            // The 128 bits hold at least 65 significant ones, so bit 0 lies below f64's
            // rounding position: setting it for any lower non-zero bit makes the one
            // rounding of `as f64` the rounding of the whole number.
            if magnitude[..top - 1].iter().any(|&l| l != 0) {
                bits |= 1;
            }
            (bits, top - 1)
        };
        let exponent = 64 * low_limb as i32 + UNIT_EXPONENT;
        // An exact power of two (the exponent lies in -149..=43, well inside f64's normal
        // range), so the product does not round.
        let scale = f64::from_bits(((exponent + 1023) as u64) << 52);
        let value = bits as f64 * scale;
        if negative { -value } else { value }
    }

    /// The sum as 32-bit words, least significant first: for storing it without loss.
    pub fn to_words(&self) -> [u32; Self::WORDS] {
        let mut words = [0; Self::WORDS];
        for (i, limb) in self.limbs.iter().enumerate() {
            words[2 * i] = *limb as u32;
            words[2 * i + 1] = (limb >> 32) as u32;
        }
        words
    }

    /// Word `w` (below [`Self::WORDS`]) of [`Self::to_words`] alone: the EXR writer asks for
    /// one word of each pixel per channel, and making all ten for each of the thirty
    /// word channels took 6 % of a 1080p render's run time in `perf`.
    pub fn word(&self, w: usize) -> u32 {
        (self.limbs[w / 2] >> (32 * (w % 2))) as u32
    }

    /// The sum [`Self::to_words`] wrote.
    pub fn from_words(words: [u32; Self::WORDS]) -> Self {
        let mut limbs = [0; LIMBS];
        for (i, limb) in limbs.iter_mut().enumerate() {
            *limb = u64::from(words[2 * i]) | (u64::from(words[2 * i + 1]) << 32);
        }
        Self { limbs }
    }
}

/// Two's-complement negation of a 320-bit integer.
fn negate(limbs: [u64; LIMBS]) -> [u64; LIMBS] {
    let mut out = [0; LIMBS];
    let mut carry = true;
    for (o, l) in out.iter_mut().zip(limbs) {
        let (s, c) = (!l).overflowing_add(u64::from(carry));
        *o = s;
        carry = c;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sum_of(values: &[f32]) -> ExactSum {
        let mut s = ExactSum::default();
        values.iter().for_each(|&v| s.add_f32(v));
        s
    }

    #[test]
    fn single_values_come_back_exactly() {
        for v in [
            0.0f32,
            1.0,
            -1.0,
            0.1,
            3.5e-3,
            f32::MIN_POSITIVE,
            f32::from_bits(1),
            -f32::from_bits(0x7f_ffff),
            f32::MAX,
            -f32::MAX,
            1.0e30,
            123_456.79,
        ] {
            assert_eq!(sum_of(&[v]).to_f64(), f64::from(v), "{v:e}");
        }
    }

    #[test]
    fn the_sum_does_not_depend_on_order_or_grouping() {
        // Values over 60 binary orders of magnitude: an f64 sum of these rounds, and its
        // bits change with the order.
        let values: Vec<f32> = (0..10_000u32)
            .map(|i| {
                let h = i.wrapping_mul(0x9e37_79b9) ^ (i >> 3);
                let e = (h % 60) as i32 - 30;
                (1.0 + (h >> 8) as f32 / 16_777_216.0)
                    * 2f32.powi(e)
                    * if h & 1 == 0 { 1.0 } else { -0.5 }
            })
            .collect();
        let forward = sum_of(&values);
        let reversed: Vec<f32> = values.iter().rev().copied().collect();
        assert_eq!(forward, sum_of(&reversed));
        let (a, b) = values.split_at(3_333);
        let mut grouped = sum_of(b);
        grouped.add(&sum_of(a));
        assert_eq!(forward, grouped);
        let f64_forward: f64 = values.iter().map(|&v| f64::from(v)).sum();
        let f64_reversed: f64 = reversed.iter().map(|&v| f64::from(v)).sum();
        assert_ne!(f64_forward, f64_reversed, "the f64 sums should differ here");
    }

    #[test]
    fn cancellation_is_exact() {
        let s = sum_of(&[1.0e30, 1.0e-30, -1.0e30]);
        assert_eq!(s.to_f64(), f64::from(1.0e-30f32));
        assert_eq!(sum_of(&[f32::MAX, -f32::MAX]), ExactSum::default());
        assert_eq!(sum_of(&[-2.0, 0.5]).to_f64(), -1.5);
    }

    #[test]
    fn a_long_sum_of_maxima_does_not_overflow() {
        let mut s = sum_of(&[f32::MAX]);
        // 2^32 copies, by doubling.
        for _ in 0..32 {
            let copy = s;
            s.add(&copy);
        }
        assert_eq!(s.to_f64(), f64::from(f32::MAX) * 2f64.powi(32));
    }

    #[test]
    fn to_f64_rounds_once_to_nearest_even() {
        // 1 + 2^-53 is a tie between 1 and 1 + 2^-52: even is 1.
        let tie = sum_of(&[1.0, 2f32.powi(-53)]);
        assert_eq!(tie.to_f64(), 1.0);
        // Anything above the tie, however far below, rounds up.
        let above = sum_of(&[1.0, 2f32.powi(-53), f32::from_bits(1)]);
        assert_eq!(above.to_f64(), 1.0 + f64::EPSILON);
    }

    #[test]
    fn words_round_trip() {
        let s = sum_of(&[1.0e20, -3.0e-40, 7.25]);
        assert_eq!(ExactSum::from_words(s.to_words()), s);
        let words: Vec<u32> = (0..ExactSum::WORDS).map(|w| s.word(w)).collect();
        assert_eq!(
            words,
            s.to_words(),
            "one word at a time gives the same words"
        );
    }
}
