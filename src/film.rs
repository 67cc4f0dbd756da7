//! The whole film: the stage tiles' f64 sums, and the image of their means.

use crate::image::Image;
use wavepath_stages::film::{FilmTile, tiles};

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
        Self {
            width,
            height,
            tiles: tiles(width, height, tile_side)
                .into_iter()
                .map(FilmTile::new)
                .collect(),
        }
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
                f(x, y, tile.sum[i], tile.sum_sq[i], tile.count[i]);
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
