//! Error of an image against a reference: RMSE, relMSE and per-channel mean bias.

use crate::image::Image;
use anyhow::Result;
use serde::Serialize;

/// The ε in relMSE's denominator, which keeps black reference pixels from dominating.
pub const REL_MSE_EPSILON: f64 = 0.01;

/// How far an image is from a reference.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct Comparison {
    /// √(mean over pixels and channels of (a − b)²).
    pub rmse: f64,
    /// Mean over pixels and channels of (a − b)² / (b² + 0.01), b the reference.
    pub relmse: f64,
    /// Per-channel mean of a − b.
    pub bias: [f64; 3],
    /// Per-channel (mean of a − mean of b) / mean of b.
    pub relative_bias: [f64; 3],
    /// Per-channel mean of the image.
    pub mean: [f64; 3],
    /// Per-channel mean of the reference.
    pub reference_mean: [f64; 3],
    /// Pixels compared.
    pub pixels: usize,
    /// Share of the relMSE's sum carried by the worst [`FIREFLY_FRACTION`] of the pixels
    /// (at least one): near that fraction for evenly spread noise, near 1 when a few
    /// fireflies make the error.
    pub firefly_share: f64,
}

/// The relMSE that the per-pixel variance of the image's mean (`variance`, the layer
/// wavepath writes) predicts against `reference`: the mean over pixels and channels of
/// variance / (b² + 0.01). For an unbiased render it estimates the expected relMSE; the
/// measured relMSE minus it estimates what bias adds.
pub fn variance_relmse(variance: &Image, reference: &Image) -> Result<f64> {
    variance.check_same_size(reference)?;
    let mut sum = 0.0f64;
    for (v, b) in variance.pixels.iter().zip(&reference.pixels) {
        for c in 0..3 {
            let b = f64::from(b[c]);
            sum += f64::from(v[c]) / (b * b + REL_MSE_EPSILON);
        }
    }
    Ok(sum / (3 * variance.pixels.len().max(1)) as f64)
}

/// The fraction of pixels, worst first, whose share of the error [`Comparison`] reports.
pub const FIREFLY_FRACTION: f64 = 1e-3;

/// Compares `image` with `reference` over the pixels where `keep(reference pixel)` holds.
pub fn compare_where(
    image: &Image,
    reference: &Image,
    keep: impl Fn([f32; 3]) -> bool,
) -> Result<Comparison> {
    image.check_same_size(reference)?;
    let (mut se, mut rel, mut n) = (0.0f64, 0.0f64, 0usize);
    let mut rel_per_pixel = Vec::with_capacity(image.pixels.len());
    let (mut sum_a, mut sum_b) = ([0.0f64; 3], [0.0f64; 3]);
    for (a, b) in image.pixels.iter().zip(&reference.pixels) {
        if !keep(*b) {
            continue;
        }
        n += 1;
        let mut pixel_rel = 0.0;
        for c in 0..3 {
            let (a, b) = (f64::from(a[c]), f64::from(b[c]));
            let d = a - b;
            se += d * d;
            pixel_rel += d * d / (b * b + REL_MSE_EPSILON);
            sum_a[c] += a;
            sum_b[c] += b;
        }
        rel += pixel_rel;
        rel_per_pixel.push(pixel_rel);
    }
    let count = n.max(1) as f64;
    let mean = sum_a.map(|s| s / count);
    let reference_mean = sum_b.map(|s| s / count);
    let bias = [0, 1, 2].map(|c| mean[c] - reference_mean[c]);
    let relative_bias = [0, 1, 2].map(|c| bias[c] / reference_mean[c]);
    Ok(Comparison {
        rmse: (se / (3.0 * count)).sqrt(),
        relmse: rel / (3.0 * count),
        bias,
        relative_bias,
        mean,
        reference_mean,
        pixels: n,
        firefly_share: worst_share(&mut rel_per_pixel, rel),
    })
}

/// The share of `total` (the sum of `errors`) carried by the worst [`FIREFLY_FRACTION`] of
/// `errors`, which it reorders.
fn worst_share(errors: &mut [f64], total: f64) -> f64 {
    if errors.is_empty() || total <= 0.0 {
        return 0.0;
    }
    let worst = ((errors.len() as f64 * FIREFLY_FRACTION).ceil() as usize).max(1);
    let first_worst = errors.len() - worst;
    errors.select_nth_unstable_by(first_worst, f64::total_cmp);
    errors[first_worst..].iter().sum::<f64>() / total
}

/// Compares `image` with `reference` over every pixel.
pub fn compare(image: &Image, reference: &Image) -> Result<Comparison> {
    compare_where(image, reference, |_| true)
}

/// Whether a reference pixel is a lit non-emitter: every channel at most 1 and not black
/// (the Cornell box's emitter is the only part of it brighter than 1).
pub fn is_lit_non_emitter(reference: [f32; 3]) -> bool {
    reference.iter().all(|&v| v <= 1.0) && reference.iter().any(|&v| v > 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metrics_of_a_known_difference() {
        let mut a = Image::black(2, 1);
        let mut b = Image::black(2, 1);
        a.set(0, 0, [1.0, 1.0, 1.0]);
        b.set(0, 0, [0.5, 0.5, 0.5]);
        let c = compare(&a, &b).expect("same size");
        assert!((c.rmse - (0.25f64 / 2.0).sqrt()).abs() < 1e-12);
        assert!((c.relmse - 0.25 / 0.26 / 2.0).abs() < 1e-12);
        assert!((c.bias[0] - 0.25).abs() < 1e-12);
        assert!((c.relative_bias[1] - 1.0).abs() < 1e-12);
        assert_eq!(
            c.firefly_share, 1.0,
            "one of two pixels carries all the error"
        );
    }

    #[test]
    fn firefly_share_is_the_worst_pixels_share_of_the_error() {
        let mut errors: Vec<f64> = (0..2000).map(|_| 1.0).collect();
        errors[7] = 998.0;
        errors[1500] = 1000.0;
        // 2 of 2000 pixels are the worst 0.1 %: (998 + 1000) of 3996.
        let share = worst_share(&mut errors, 3996.0);
        assert!((share - 1998.0 / 3996.0).abs() < 1e-12);
        let mut even = vec![2.0; 5000];
        assert!((worst_share(&mut even, 10000.0) - 5.0 * 2.0 / 10000.0).abs() < 1e-12);
    }
}
