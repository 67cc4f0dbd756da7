//! Row-major access to a film's per-pixel sums, whichever storage holds them: the render's
//! tiles ([`Film`]) or a file's row-major arrays ([`crate::film::file::FilmState`]). The
//! EXR writer reads pixels through it, so that a film is written without first being
//! copied into row-major order (at 1920×1080 the copy alone is 300 MB).

use crate::film::{Film, variance_of_mean};
use wavepath_stages::film::exact_sum::ExactSum;
use wavepath_stages::film::tile::FilmTile;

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

    /// Calls `visit` with pixels `x0..x0 + count` of row `y` (inside the film), in order.
    /// The same pixels as [`Self::pixel`] gives; storage that can walk a row faster than
    /// pixel by pixel says how.
    fn for_each_in_row(&self, y: u32, x0: u32, count: u32, mut visit: impl FnMut(PixelSum<'_>)) {
        for x in x0..x0 + count {
            visit(self.pixel(x, y));
        }
    }
}

impl PixelSums for Film {
    fn width(&self) -> u32 {
        self.width
    }

    fn height(&self) -> u32 {
        self.height
    }

    fn pixel(&self, x: u32, y: u32) -> PixelSum<'_> {
        let tile = self.tile_at(x, y);
        let i = ((y - tile.tile.y0) * tile.tile.width + (x - tile.tile.x0)) as usize;
        tile_pixel(tile, i)
    }

    /// Tile by tile along the row: finding each pixel's tile anew took two integer
    /// divisions per pixel and channel, a fifth of a 1080p file's write time in `perf`.
    fn for_each_in_row(&self, y: u32, x0: u32, count: u32, mut visit: impl FnMut(PixelSum<'_>)) {
        let end = x0 + count;
        let mut x = x0;
        while x < end {
            let tile = self.tile_at(x, y);
            let (tx0, width) = (tile.tile.x0, tile.tile.width);
            let row_start = ((y - tile.tile.y0) * width) as usize;
            let run_end = end.min(tx0 + width);
            for i in (x - tx0)..(run_end - tx0) {
                visit(tile_pixel(tile, row_start + i as usize));
            }
            x = run_end;
        }
    }
}

/// A film's per-pixel sums, changed row by row: how a file's rows are put into the
/// render's tiles (resuming) or added to a merged film, one row at a time.
pub trait PixelSumsMut: PixelSums {
    /// Calls `update(x, sum, sum_sq, count)` with each pixel of row `y` (inside the film),
    /// in order.
    fn update_row(
        &mut self,
        y: u32,
        update: impl FnMut(u32, &mut [ExactSum; 3], &mut [f64; 3], &mut u32),
    );
}

impl PixelSumsMut for Film {
    fn update_row(
        &mut self,
        y: u32,
        mut update: impl FnMut(u32, &mut [ExactSum; 3], &mut [f64; 3], &mut u32),
    ) {
        let mut x = 0;
        while x < self.width {
            let tile = self.tile_at_mut(x, y);
            let (tx0, width) = (tile.tile.x0, tile.tile.width);
            let row_start = ((y - tile.tile.y0) * width) as usize;
            for i in row_start..row_start + width as usize {
                update(x, &mut tile.sum[i], &mut tile.sum_sq[i], &mut tile.count[i]);
                x += 1;
            }
            debug_assert_eq!(x, tx0 + width);
        }
    }
}

impl Film {
    /// The tile holding pixel (`x`, `y`): the film's tiles are the grid
    /// [`wavepath_stages::film::tile::tiles`] cuts, row by row, so it follows from the coordinates.
    fn tile_at(&self, x: u32, y: u32) -> &FilmTile {
        let side = self.tile_side();
        let tiles_per_row = self.width.div_ceil(side);
        let tile = &self.tiles[((y / side) * tiles_per_row + x / side) as usize];
        debug_assert!(
            (tile.tile.x0..tile.tile.x0 + tile.tile.width).contains(&x)
                && (tile.tile.y0..tile.tile.y0 + tile.tile.height).contains(&y)
        );
        tile
    }

    /// [`Self::tile_at`], to change.
    fn tile_at_mut(&mut self, x: u32, y: u32) -> &mut FilmTile {
        let side = self.tile_side();
        let tiles_per_row = self.width.div_ceil(side);
        &mut self.tiles[((y / side) * tiles_per_row + x / side) as usize]
    }
}

/// The sums of `tile`'s pixel `i` (row-major within the tile).
fn tile_pixel(tile: &FilmTile, i: usize) -> PixelSum<'_> {
    PixelSum {
        sum: &tile.sum[i],
        sum_sq: &tile.sum_sq[i],
        count: tile.count[i],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_row_walked_tile_by_tile_gives_the_pixels_one_by_one() {
        // 37 × 20 in tiles of 16: the right-hand tiles are 5 wide, the bottom ones 4 high.
        let mut film = Film::new(37, 20, 16);
        for tile in &mut film.tiles {
            for (i, count) in tile.count.iter_mut().enumerate() {
                let (x, y) = (tile.tile.x0 + i as u32 % tile.tile.width, tile.tile.y0);
                let y = y + i as u32 / tile.tile.width;
                *count = y * 1000 + x;
            }
        }
        for y in [0, 15, 16, 19] {
            for (x0, count) in [
                (0, 37),
                (3, 20),
                (15, 2),
                (16, 21),
                (31, 6),
                (36, 1),
                (5, 0),
            ] {
                let mut walked = Vec::new();
                film.for_each_in_row(y, x0, count, |p| walked.push(p.count));
                let one_by_one: Vec<u32> =
                    (x0..x0 + count).map(|x| film.pixel(x, y).count).collect();
                assert_eq!(walked, one_by_one, "row {y} from {x0}, {count} pixels");
                let expected: Vec<u32> = (x0..x0 + count).map(|x| y * 1000 + x).collect();
                assert_eq!(walked, expected);
            }
        }
    }
}
