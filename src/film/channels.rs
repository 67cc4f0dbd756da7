//! The channels of wavepath's EXR file ([`crate::film::file`]), computed from the film's
//! sums one scan line at a time while the encoder asks for them. Materialising all 43
//! channels first held 357 MB beside the film at 1920×1080 (BENCHMARKS.md, "Peak memory").

use crate::film::pixel_sums::{PixelSum, PixelSums};
use exr::block::lines::LineRefMut;
use exr::image::write::samples::{SamplesWriter, WritableSamples};
use exr::math::RoundingMode;
use exr::meta::attribute::{LevelMode, SampleType};
use exr::meta::header::Header;

/// What one channel holds for each pixel.
#[derive(Clone, Copy, Debug)]
pub enum Column {
    /// The mean of channel `c` (f32; 0 where the pixel has no sample).
    Mean(usize),
    /// The variance of that mean, s²/n (f32; 0 below 2 samples).
    Variance(usize),
    /// Word `w` (least significant first) of channel `c`'s exact sum (u32).
    SumWord(usize, usize),
    /// The low (`false`) or high (`true`) 32 bits of channel `c`'s f64 sum of squares (u32).
    SumSquaresHalf(usize, bool),
    /// Accepted samples (u32).
    Count,
}

impl Column {
    fn sample_type(self) -> SampleType {
        match self {
            Column::Mean(_) | Column::Variance(_) => SampleType::F32,
            _ => SampleType::U32,
        }
    }

    /// The pixel's value, as the 4 bytes the channel's sample type stores.
    fn bytes(self, p: PixelSum<'_>) -> [u8; 4] {
        match self {
            Column::Mean(c) => p.mean(c).to_ne_bytes(),
            Column::Variance(c) => p.variance(c).to_ne_bytes(),
            Column::SumWord(c, w) => p.sum[c].word(w).to_ne_bytes(),
            Column::SumSquaresHalf(c, high) => {
                let bits = p.sum_sq[c].to_bits();
                ((if high { bits >> 32 } else { bits }) as u32).to_ne_bytes()
            }
            Column::Count => p.count.to_ne_bytes(),
        }
    }
}

/// One channel of `pixels`, as the EXR writer takes it.
#[derive(Debug)]
pub struct LazyChannel<'a, P> {
    /// Whose pixels.
    pub pixels: &'a P,
    /// Which value of each.
    pub column: Column,
}

// Not derived: a derive would require `P: Copy`, and only the reference is copied.
impl<P> Clone for LazyChannel<'_, P> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<P> Copy for LazyChannel<'_, P> {}

impl<'s, 'a: 's, P: PixelSums> WritableSamples<'s> for LazyChannel<'a, P> {
    fn sample_type(&self) -> SampleType {
        self.column.sample_type()
    }

    fn infer_level_modes(&self) -> (LevelMode, RoundingMode) {
        (LevelMode::Singular, RoundingMode::Down)
    }

    type Writer = Self;

    fn create_samples_writer(&'s self, _: &Header) -> Self::Writer {
        *self
    }
}

impl<P: PixelSums> SamplesWriter for LazyChannel<'_, P> {
    fn extract_line(&self, line: LineRefMut<'_>) {
        let (x0, y) = (line.location.position.x(), line.location.position.y());
        // Every sample type here is 4 bytes wide; the encoder sizes the line for it.
        let mut out = line.value.chunks_exact_mut(4);
        let count = out.len() as u32;
        self.pixels
            .for_each_in_row(y as u32, x0 as u32, count, |pixel| {
                if let Some(out) = out.next() {
                    out.copy_from_slice(&self.column.bytes(pixel));
                }
            });
    }
}
