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
}

/// Compares `image` with `reference` over the pixels where `keep(reference pixel)` holds.
pub fn compare_where(
    image: &Image,
    reference: &Image,
    keep: impl Fn([f32; 3]) -> bool,
) -> Result<Comparison> {
    image.check_same_size(reference)?;
    let (mut se, mut rel, mut n) = (0.0f64, 0.0f64, 0usize);
    let (mut sum_a, mut sum_b) = ([0.0f64; 3], [0.0f64; 3]);
    for (a, b) in image.pixels.iter().zip(&reference.pixels) {
        if !keep(*b) {
            continue;
        }
        n += 1;
        for c in 0..3 {
            let (a, b) = (f64::from(a[c]), f64::from(b[c]));
            let d = a - b;
            se += d * d;
            rel += d * d / (b * b + REL_MSE_EPSILON);
            sum_a[c] += a;
            sum_b[c] += b;
        }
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
    })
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
    }
}
