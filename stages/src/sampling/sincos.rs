//! Sine and cosine of the angles the warps need, by short polynomials instead of libm.
//!
//! Every sampled direction takes one sine and one cosine. libm's `sincosf` reduces any
//! argument and is a call (4.6 % of a Cornell box render's samples in `perf`); the warps'
//! angles are already known to lie in a small range, so a quarter-turn reduction that is
//! exact in f32 and two minimax polynomials on [−π/4, π/4] suffice. The polynomials are
//! Cephes' `sinf`/`cosf` kernels (S. Moshier): within one f32 epsilon of the exact values
//! there (0.86; libm's `sincosf` 0.53, measured against f64 in the tests below).

use std::f32::consts::FRAC_PI_4;
use wide::f32x8;

/// Cephes' `sinf` kernel: sin x ≈ x + x·z·(S2 + z·(S1 + z·S0)), z = x².
const SIN: [f32; 3] = [-1.951_529_6e-4, 8.332_161e-3, -1.666_665_5e-1];
/// Cephes' `cosf` kernel: cos x ≈ 1 − z/2 + z²·(C2 + z·(C1 + z·C0)), z = x².
const COS: [f32; 3] = [2.443_315_7e-5, -1.388_731_6e-3, 4.166_664_6e-2];

/// (sin x, cos x) for |x| ≤ π/4 (beyond, the error grows).
#[inline(always)]
pub fn sin_cos_quarter(x: f32) -> (f32, f32) {
    let z = x * x;
    let sin = ((SIN[0].mul_add(z, SIN[1])).mul_add(z, SIN[2]) * z).mul_add(x, x);
    let cos =
        ((COS[0].mul_add(z, COS[1])).mul_add(z, COS[2]) * z).mul_add(z, (-0.5f32).mul_add(z, 1.0));
    (sin, cos)
}

/// [`sin_cos_quarter`] in eight lanes, bit for bit: the polynomials' fused multiply-adds
/// are the CPU's FMA instructions where the build targets them (x86-64-v3, the default);
/// a build without FMA, where `wide` would round the product and the sum apart, runs the
/// scalar code lane by lane instead.
#[inline(always)]
pub fn sin_cos_quarter_lanes(x: f32x8) -> (f32x8, f32x8) {
    #[cfg(target_feature = "fma")]
    {
        let c = f32x8::splat;
        let z = x * x;
        let sin = ((c(SIN[0]).mul_add(z, c(SIN[1]))).mul_add(z, c(SIN[2])) * z).mul_add(x, x);
        let cos = ((c(COS[0]).mul_add(z, c(COS[1]))).mul_add(z, c(COS[2])) * z)
            .mul_add(z, c(-0.5).mul_add(z, f32x8::ONE));
        (sin, cos)
    }
    #[cfg(not(target_feature = "fma"))]
    {
        let lanes = x.to_array().map(sin_cos_quarter);
        (
            f32x8::from(lanes.map(|(s, _)| s)),
            f32x8::from(lanes.map(|(_, c)| c)),
        )
    }
}

/// (sin 2πu, cos 2πu) for u in [0, 1] (a fraction of a turn, as the warps draw angles).
///
/// u − k/4 for the nearest quarter k is exact (Sterbenz), so the reduction adds no error.
#[inline(always)]
pub fn sin_cos_turns(u: f32) -> (f32, f32) {
    let quarters = (4.0 * u).round();
    let angle = (u - 0.25 * quarters) * (8.0 * FRAC_PI_4);
    let (s, c) = sin_cos_quarter(angle);
    match (quarters as i32) & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lanes_give_the_scalar_bits() {
        let n = 1 << 16;
        for chunk in 0..n / 8 {
            let x: [f32; 8] = std::array::from_fn(|lane| {
                let i = chunk * 8 + lane;
                FRAC_PI_4 * (2.0 * i as f32 / n as f32 - 1.0)
            });
            let (s, c) = sin_cos_quarter_lanes(f32x8::from(x));
            for (lane, x) in x.into_iter().enumerate() {
                let (ss, cc) = sin_cos_quarter(x);
                assert_eq!(s.to_array()[lane].to_bits(), ss.to_bits(), "sin {x}");
                assert_eq!(c.to_array()[lane].to_bits(), cc.to_bits(), "cos {x}");
            }
        }
    }

    /// The largest error, in units of f32 epsilon, of `f` against the exact (f64) sine
    /// and cosine at 2^20 + 1 points of [lo, hi], with `angle` mapping a point to radians.
    fn worst_error(
        lo: f64,
        hi: f64,
        angle: impl Fn(f64) -> f64,
        f: impl Fn(f32) -> (f32, f32),
    ) -> f64 {
        let n = 1 << 20;
        let mut worst = 0.0f64;
        for i in 0..=n {
            let x = (lo + (hi - lo) * i as f64 / n as f64) as f32;
            let a = angle(f64::from(x));
            let (s, c) = f(x);
            // Absolute error for values near 0 (where 1 ulp of the value is meaningless to a
            // direction), relative elsewhere.
            for (got, want) in [(s, a.sin()), (c, a.cos())] {
                let error = (f64::from(got) - want).abs() / want.abs().max(0.5);
                worst = worst.max(error / f64::from(f32::EPSILON));
            }
        }
        worst
    }

    #[test]
    fn quarter_polynomials_err_by_less_than_one_epsilon() {
        let quarter = std::f64::consts::FRAC_PI_4;
        let ours = worst_error(-quarter, quarter, |x| x, sin_cos_quarter);
        let libm = worst_error(-quarter, quarter, |x| x, f32::sin_cos);
        // Measured: 0.86 (libm's sincosf: 0.53).
        assert!(ours <= 1.0, "{ours} epsilons (libm: {libm})");
    }

    #[test]
    fn turns_cover_the_whole_circle() {
        let tau = std::f64::consts::TAU;
        let worst = worst_error(0.0, 1.0, |u| tau * u, sin_cos_turns);
        // The polynomials' one epsilon, plus half of one from rounding 2π · (u − k/4).
        // Measured: 1.17.
        assert!(worst <= 1.5, "{worst} epsilons");
        assert_eq!(sin_cos_turns(0.0), (0.0, 1.0));
        assert_eq!(sin_cos_turns(0.25), (1.0, -0.0));
        assert_eq!(sin_cos_turns(1.0), (0.0, 1.0));
    }
}
