//! Row-major access to a film's per-pixel sums, whichever storage holds them: the render's
//! tiles ([`Film`]) or a file's row-major arrays ([`crate::film_file::FilmState`]). The
//! EXR writer reads pixels through it, so that a film is written without first being
//! copied into row-major order (at 1920×1080 the copy alone is 300 MB).

use crate::film::{Film, variance_of_mean};
use wavepath_stages::exact_sum::ExactSum;

/// One pixel's sums.
#[derive(Clone, Copy, Debug)]
pub struct PixelSum<'a> {
    /// Σ radiance per channel, exact.
    pub sum: &'a [ExactSum; 3],
    /// Σ radiance² per channel.
    pub sum_sq: &'a [f64; 3],
    /// Accepted samples.
    pub count: u32,
}

impl PixelSum<'_> {
    /// The mean of channel `c`: the exact sum rounded once to f64, divided by the count,
    /// rounded to f32; 0 where the pixel has no sample.
    pub fn mean(&self, c: usize) -> f32 {
        (self.sum[c].to_f64() / f64::from(self.count.max(1))) as f32
    }

    /// The variance of that mean, s²/n ([`variance_of_mean`]; 0 below 2 samples).
    pub fn variance(&self, c: usize) -> f32 {
        variance_of_mean(self.sum[c].to_f64(), self.sum_sq[c], self.count) as f32
    }
}

/// A film's per-pixel sums, addressed by image coordinates.
pub trait PixelSums: Sync {
    /// Width in pixels.
    fn width(&self) -> u32;
    /// Height in pixels.
    fn height(&self) -> u32;
    /// The sums of pixel (`x`, `y`), which must lie inside the film.
    fn pixel(&self, x: u32, y: u32) -> PixelSum<'_>;
}

impl PixelSums for Film {
    fn width(&self) -> u32 {
        self.width
    }

    fn height(&self) -> u32 {
        self.height
    }

    /// The film's tiles are the grid [`wavepath_stages::film::tiles`] cuts, row by row, so
    /// the tile holding a pixel follows from its coordinates.
    fn pixel(&self, x: u32, y: u32) -> PixelSum<'_> {
        let side = self.tile_side();
        let tiles_per_row = self.width.div_ceil(side);
        let tile = &self.tiles[((y / side) * tiles_per_row + x / side) as usize];
        debug_assert!(
            (tile.tile.x0..tile.tile.x0 + tile.tile.width).contains(&x)
                && (tile.tile.y0..tile.tile.y0 + tile.tile.height).contains(&y)
        );
        let i = ((y - tile.tile.y0) * tile.tile.width + (x - tile.tile.x0)) as usize;
        PixelSum {
            sum: &tile.sum[i],
            sum_sq: &tile.sum_sq[i],
            count: tile.count[i],
        }
    }
}
