//! Pixel reconstruction filters applied by sampling them: each sample's position in its
//! pixel is drawn from the filter's distribution, and the sample lands in that one pixel,
//! so the film's sums stay exact and independent of how work is split (a splatting filter
//! would add each sample to several pixels). The expected image is the one a splatting
//! renderer such as Mitsuba gives with the same filter; only its noise differs (pixels
//! independent, not correlated).
//!
//! Filters with Mitsuba's definitions (its `src/rfilters/`): `box` (radius 0.5: the
//! uniform jitter, bit for bit what wavepath always did), `tent` (1 − |x|/r) and `gaussian`
//! (exp(−x²/2σ²) less its value at the radius 4σ, clamped at 0), separable in x and y.

use wide::f32x8;

/// Intervals of a tabulated filter's cumulative distribution, equally wide in x: the
/// sampled density is the filter's weight averaged over each (1/64 pixel for Mitsuba's
/// Gaussian), in the tails as at the centre.
const TABLE: usize = 256;

/// A separable pixel filter, sampled.
// The table is inline (1 KB) because the camera that holds the filter is `Copy`.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum PixelFilter {
    /// The uniform jitter over the pixel.
    #[default]
    Box,
    /// 1 − |x|/radius.
    Tent {
        /// Where the filter reaches 0, in pixels.
        radius: f32,
    },
    /// Any other filter: its cumulative distribution at TABLE + 1 equally spaced offsets
    /// from −radius to radius.
    Tabulated {
        /// Where the filter reaches 0, in pixels.
        radius: f32,
        /// The cumulative weight, from 0 to 1.
        cdf: [f32; TABLE + 1],
    },
}

impl PixelFilter {
    /// Mitsuba's `gaussian` of standard deviation `stddev` (pixels), radius 4σ.
    pub fn gaussian(stddev: f32) -> Self {
        let radius = 4.0 * f64::from(stddev);
        let alpha = -1.0 / (2.0 * f64::from(stddev) * f64::from(stddev));
        let bias = (alpha * radius * radius).exp();
        Self::tabulated(radius, |x| ((alpha * x * x).exp() - bias).max(0.0))
    }

    /// The filter `weight` on [−radius, radius], tabulated.
    fn tabulated(radius: f64, weight: impl Fn(f64) -> f64) -> Self {
        // Each interval's weight by the midpoint rule on a grid far finer than the table.
        const FINE: usize = 256;
        let width = 2.0 * radius / TABLE as f64;
        let mut cumulative = [0.0f64; TABLE + 1];
        for k in 0..TABLE {
            let start = -radius + k as f64 * width;
            let mass: f64 = (0..FINE)
                .map(|j| weight(start + (j as f64 + 0.5) * width / FINE as f64))
                .sum::<f64>()
                * width
                / FINE as f64;
            cumulative[k + 1] = cumulative[k] + mass;
        }
        let total = cumulative[TABLE];
        let cdf = cumulative.map(|c| (c / total) as f32);
        Self::Tabulated {
            radius: radius as f32,
            cdf,
        }
    }

    /// How far from the pixel's centre samples land, in pixels.
    pub fn radius(&self) -> f32 {
        match self {
            Self::Box => 0.5,
            Self::Tent { radius } | Self::Tabulated { radius, .. } => *radius,
        }
    }

    /// Whether samples stay inside their pixel.
    pub fn is_box(&self) -> bool {
        matches!(self, Self::Box)
    }

    /// The position in the pixel (0 at its corner, 0.5 at its centre) of the uniform
    /// number `u` ∈ [0, 1).
    #[inline(always)]
    pub fn position(&self, u: f32) -> f32 {
        match self {
            Self::Box => u,
            Self::Tent { radius } => {
                let offset = if u < 0.5 {
                    -1.0 + (2.0 * u).sqrt()
                } else {
                    1.0 - (2.0 * (1.0 - u)).sqrt()
                };
                0.5 + radius * offset
            }
            Self::Tabulated { radius, cdf } => {
                // The interval whose cumulative weight spans u, then linear within it.
                let k = (cdf[1..TABLE].partition_point(|&c| c <= u)).min(TABLE - 1);
                let (c0, c1) = (cdf[k], cdf[k + 1]);
                let t = if c1 > c0 {
                    ((u - c0) / (c1 - c0)).clamp(0.0, 1.0)
                } else {
                    0.5
                };
                0.5 - radius + 2.0 * radius * (k as f32 + t) / TABLE as f32
            }
        }
    }

    /// [`Self::position`] of eight numbers.
    #[inline(always)]
    pub fn positions(&self, u: f32x8) -> f32x8 {
        match self {
            Self::Box => u,
            _ => f32x8::from(u.to_array().map(|u| self.position(u))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The positions of 2^16 stratified numbers, binned into `bins` cells over
    /// [0.5 − r, 0.5 + r], against the filter's own weight integrated over each cell: the
    /// sampled distribution is the filter's within a bin's 1/TABLE of weight, well inside
    /// 1 % of the total per cell.
    fn matches(filter: PixelFilter, weight: impl Fn(f64) -> f64) {
        let r = f64::from(filter.radius());
        let (n, bins) = (1usize << 16, 32);
        let mut counts = vec![0usize; bins];
        for i in 0..n {
            let x = f64::from(filter.position((i as f32 + 0.5) / n as f32)) - 0.5;
            assert!(x.abs() <= r + 1e-6, "{x}");
            let bin = (((x + r) / (2.0 * r)) * bins as f64) as usize;
            counts[bin.min(bins - 1)] += 1;
        }
        let fine = 1 << 12;
        let cell = |b: usize| -> f64 {
            (0..fine)
                .map(|k| {
                    weight(-r + 2.0 * r * (b as f64 + (k as f64 + 0.5) / fine as f64) / bins as f64)
                })
                .sum::<f64>()
        };
        let total: f64 = (0..bins).map(cell).sum();
        for (b, &count) in counts.iter().enumerate() {
            let expected = cell(b) / total;
            let sampled = count as f64 / n as f64;
            assert!(
                (sampled - expected).abs() < 0.01 * expected.max(1.0 / bins as f64),
                "bin {b}: {sampled} against {expected}"
            );
        }
    }

    #[test]
    fn the_box_is_the_uniform_jitter_bit_for_bit() {
        for u in [0.0, 0.25, 0.999_999] {
            assert_eq!(PixelFilter::Box.position(u).to_bits(), u.to_bits());
        }
    }

    #[test]
    fn tent_and_gaussian_positions_follow_mitsubas_filters() {
        matches(PixelFilter::Tent { radius: 1.0 }, |x| {
            (1.0 - x.abs()).max(0.0)
        });
        matches(PixelFilter::Tent { radius: 1.25 }, |x| {
            (1.0 - x.abs() / 1.25).max(0.0)
        });
        let (sigma, r) = (0.5f64, 2.0f64);
        let bias = (-r * r / (2.0 * sigma * sigma)).exp();
        matches(PixelFilter::gaussian(0.5), |x| {
            ((-x * x / (2.0 * sigma * sigma)).exp() - bias).max(0.0)
        });
    }

    #[test]
    fn lanes_are_the_scalar_positions() {
        let filter = PixelFilter::gaussian(0.5);
        let u = [0.0, 0.1, 0.2, 0.3, 0.5, 0.7, 0.9, 0.999];
        let lanes = filter.positions(f32x8::from(u)).to_array();
        for (lane, &value) in u.iter().enumerate() {
            assert_eq!(lanes[lane].to_bits(), filter.position(value).to_bits());
        }
    }
}
