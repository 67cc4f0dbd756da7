//! The film's storage: per-pixel f64 sums of the samples, tile by tile.
//!
//! The radiance sums are exact ([`ExactSum`]): at a million samples per pixel an f32 sum
//! stops growing and an f64 sum (pbrt-v4's `double rgbSum[3]`) depends on the order of
//! its additions, so a render split into shards and merged would differ from one process
//! in the last bits. An exact sum does not. The second moments, which only feed the
//! variance estimate, are f64. A tile owns its pixels, so the worker that renders a tile
//! writes its sums without locks, and each pixel's samples are always added in increasing
//! sample order: the f64 second moments' bits do not depend on threads, batch size or on
//! stopping and resuming either.

use crate::film::exact_sum::ExactSum;

/// A rectangle of the image, in pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Tile {
    /// Left column.
    pub x0: u32,
    /// Top row.
    pub y0: u32,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
}

impl Tile {
    /// Number of pixels.
    pub fn pixels(&self) -> usize {
        self.width as usize * self.height as usize
    }

    /// Image coordinates of the tile's `i`-th pixel (row-major inside the tile).
    #[inline(always)]
    pub fn pixel(&self, i: usize) -> (u32, u32) {
        let w = self.width as usize;
        (self.x0 + (i % w) as u32, self.y0 + (i / w) as u32)
    }
}

/// The sums of one tile's pixels.
#[derive(Clone, Debug)]
pub struct FilmTile {
    /// Which pixels.
    pub tile: Tile,
    /// Σ radiance per pixel (RGB), exact.
    pub sum: Vec<[ExactSum; 3]>,
    /// Σ radiance² per pixel (RGB), for the per-pixel variance.
    pub sum_sq: Vec<[f64; 3]>,
    /// Samples accepted per pixel.
    pub count: Vec<u32>,
    /// Samples dropped because they were NaN or infinite.
    pub dropped: u64,
    /// The odd-numbered samples' sums alone, when the film keeps two halves (for the
    /// error estimate from two independent half-renders).
    pub odd: Option<OddSums>,
}

/// Σ radiance and count of each pixel's odd-numbered samples; the even half is the total
/// minus these.
#[derive(Clone, Debug)]
pub struct OddSums {
    /// Σ radiance per pixel (RGB) over odd sample indices, exact.
    pub sum: Vec<[ExactSum; 3]>,
    /// Accepted odd samples per pixel.
    pub count: Vec<u32>,
}

impl FilmTile {
    /// Bytes of sums a tile keeps per pixel (without the odd half's): what a film of
    /// `width × height` needs at least, to refuse one that cannot fit before it is made.
    pub const BYTES_PER_PIXEL: usize =
        size_of::<[ExactSum; 3]>() + size_of::<[f64; 3]>() + size_of::<u32>();

    /// An empty tile; `halves` also keeps the odd samples' sums apart.
    pub fn new(tile: Tile, halves: bool) -> Self {
        let n = tile.pixels();
        Self {
            tile,
            sum: vec![[ExactSum::default(); 3]; n],
            sum_sq: vec![[0.0; 3]; n],
            count: vec![0; n],
            dropped: 0,
            odd: halves.then(|| OddSums {
                sum: vec![[ExactSum::default(); 3]; n],
                count: vec![0; n],
            }),
        }
    }

    /// Σ radiance of pixel `i`, each channel rounded once to f64.
    pub fn sum_f64(&self, i: usize) -> [f64; 3] {
        self.sum[i].map(|s| s.to_f64())
    }
}

/// Splits a `width` × `height` image into tiles of at most `tile_size` × `tile_size`,
/// row by row.
pub fn tiles(width: u32, height: u32, tile_size: u32) -> Vec<Tile> {
    let s = tile_size.max(1);
    let mut out = Vec::new();
    for y0 in (0..height).step_by(s as usize) {
        for x0 in (0..width).step_by(s as usize) {
            out.push(Tile {
                x0,
                y0,
                width: s.min(width - x0),
                height: s.min(height - y0),
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tiles_cover_the_image_once() {
        let t = tiles(37, 20, 16);
        assert_eq!(t.iter().map(Tile::pixels).sum::<usize>(), 37 * 20);
        assert_eq!(t.len(), 3 * 2);
        assert_eq!(
            t[2],
            Tile {
                x0: 32,
                y0: 0,
                width: 5,
                height: 16
            }
        );
    }
}
