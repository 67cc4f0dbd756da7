//! The whole film: the stage tiles' f64 sums, and the image of their means.

pub mod channels;
pub mod file;
pub mod pixel_sums;
pub mod reading;

use crate::compare::REL_MSE_EPSILON;
use crate::image::Image;
use serde::Serialize;
use wavepath_stages::film::tile::{FilmTile, OddSums, tiles};

/// Per-pixel sums of a render, held as the tiles the workers own.
#[derive(Clone, Debug)]
pub struct Film {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// The tiles, covering every pixel once.
    pub tiles: Vec<FilmTile>,
}

impl Film {
    /// An empty film cut into tiles of `tile_side` × `tile_side`.
    pub fn new(width: u32, height: u32, tile_side: u32) -> Self {
        Self::build(width, height, tile_side, false)
    }

    /// An empty film that also keeps the odd-numbered samples' sums apart, so that the
    /// error can be estimated from two independent halves ([`Film::half_difference`]).
    pub fn with_halves(width: u32, height: u32, tile_side: u32) -> Self {
        Self::build(width, height, tile_side, true)
    }

    fn build(width: u32, height: u32, tile_side: u32, halves: bool) -> Self {
        Self {
            width,
            height,
            tiles: tiles(width, height, tile_side)
                .into_iter()
                .map(|tile| FilmTile::new(tile, halves))
                .collect(),
        }
    }

    /// The side of the film's tiles (its first tile's width).
    pub fn tile_side(&self) -> u32 {
        self.tiles
            .first()
            .map_or(1, |t| t.tile.width.max(t.tile.height))
    }

    /// The error of the film's mean estimated from its two halves (even and odd sample
    /// indices), without a reference: per pixel and channel, ((even mean − odd mean) / 2)²
    /// is an unbiased estimate of the variance of the full mean when the halves are
    /// independent and of equal size. `None` if the film keeps no halves or a pixel has
    /// no sample in one half. The relMSE divides by (even mean · odd mean) + 0.01, an
    /// estimate of the unknown reference² + 0.01.
    pub fn half_difference(&self) -> Option<ErrorEstimate> {
        let (mut squared, mut relative, mut n) = (0.0f64, 0.0f64, 0usize);
        for tile in &self.tiles {
            let odd = tile.odd.as_ref()?;
            for i in 0..tile.tile.pixels() {
                for c in 0..3 {
                    let (even_mean, odd_mean) = half_means(tile, odd, i, c)?;
                    let variance = 0.25 * (even_mean - odd_mean).powi(2);
                    squared += variance;
                    // even · odd estimates μ² without bias (the halves are independent);
                    // the full mean's square would put the noise in the denominator too,
                    // shrinking the estimate where a pixel's error is large (measured: half
                    // the true relMSE at 2–8 spp, VALIDATION.md).
                    let mean_sq = (even_mean * odd_mean).max(0.0);
                    relative += variance / (mean_sq + REL_MSE_EPSILON);
                    n += 1;
                }
            }
        }
        (n > 0).then(|| ErrorEstimate {
            rmse: (squared / n as f64).sqrt(),
            relmse: relative / n as f64,
        })
    }

    /// The relMSE that each pixel's variance of the mean ([`variance_of_mean`]) predicts:
    /// the mean over pixels and channels of variance / (b² + 0.01), with b² the reference
    /// pixel's square; without a reference, (even mean · odd mean) when the film keeps
    /// halves (an unbiased estimate of μ², as in [`Film::half_difference`]), else the
    /// film's own mean squared (which puts noise in the denominator and underestimates at
    /// low spp). NaN while a pixel has fewer than 2 samples.
    pub fn variance_relmse(&self, reference: Option<&Image>) -> anyhow::Result<f64> {
        if let Some(r) = reference
            && (r.width, r.height) != (self.width, self.height)
        {
            anyhow::bail!(
                "the reference is {}x{} but the film is {}x{}",
                r.width,
                r.height,
                self.width,
                self.height
            );
        }
        let (mut sum, mut n) = (0.0f64, 0usize);
        for tile in &self.tiles {
            for i in 0..tile.tile.pixels() {
                let count = tile.count[i];
                if count < 2 {
                    return Ok(f64::NAN);
                }
                let (x, y) = tile.tile.pixel(i);
                let s = tile.sum_f64(i);
                for (c, &sum_c) in s.iter().enumerate() {
                    let mean = sum_c / f64::from(count);
                    let halves = tile
                        .odd
                        .as_ref()
                        .and_then(|odd| half_means(tile, odd, i, c));
                    let square = match (reference, halves) {
                        (Some(r), _) => f64::from(r.get(x, y)[c]).powi(2),
                        (None, Some((even_mean, odd_mean))) => (even_mean * odd_mean).max(0.0),
                        (None, None) => mean * mean,
                    };
                    sum += variance_of_mean(sum_c, tile.sum_sq[i][c], count)
                        / (square + REL_MSE_EPSILON);
                    n += 1;
                }
            }
        }
        Ok(sum / n.max(1) as f64)
    }

    /// Samples dropped for being NaN or infinite.
    pub fn dropped(&self) -> u64 {
        self.tiles.iter().map(|t| t.dropped).sum()
    }

    /// Visits every pixel: (x, y, Σ radiance, Σ radiance², accepted sample count).
    pub fn for_each_pixel(&self, mut f: impl FnMut(u32, u32, [f64; 3], [f64; 3], u32)) {
        for tile in &self.tiles {
            for i in 0..tile.tile.pixels() {
                let (x, y) = tile.tile.pixel(i);
                f(x, y, tile.sum_f64(i), tile.sum_sq[i], tile.count[i]);
            }
        }
    }

    /// The mean of each pixel's accepted samples (0 where none was accepted).
    pub fn mean(&self) -> Image {
        let mut image = Image::black(self.width, self.height);
        self.for_each_pixel(|x, y, sum, _, count| {
            let n = f64::from(count.max(1));
            image.set(x, y, sum.map(|s| (s / n) as f32));
        });
        image
    }
}

/// Pixel `i`'s means over its even and its odd sample indices in channel `c`, or `None` if
/// either half is empty. The even half's sum is the exact total minus the odd sums.
fn half_means(tile: &FilmTile, odd: &OddSums, i: usize, c: usize) -> Option<(f64, f64)> {
    let (count_odd, count) = (odd.count[i], tile.count[i]);
    if count_odd == 0 || count_odd == count {
        return None;
    }
    let mut even_sum = tile.sum[i][c];
    even_sum.sub(&odd.sum[i][c]);
    Some((
        even_sum.to_f64() / f64::from(count - count_odd),
        odd.sum[i][c].to_f64() / f64::from(count_odd),
    ))
}

/// The variance of the mean of `count` samples whose sum is `sum` and sum of squares
/// `sum_sq`: (Σx² − (Σx)²/n) / (n (n − 1)), or 0 for fewer than 2 samples.
pub fn variance_of_mean(sum: f64, sum_sq: f64, count: u32) -> f64 {
    let n = f64::from(count);
    if count < 2 {
        return 0.0;
    }
    (sum_sq - sum * sum / n).max(0.0) / (n * (n - 1.0))
}

/// An error estimated without a reference.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ErrorEstimate {
    /// Estimated √(mean squared error) over pixels and channels.
    pub rmse: f64,
    /// Estimated relMSE, as `compare` defines it but relative to the film's own mean.
    pub relmse: f64,
}
