//! Stage **generate**: camera rays for a batch, one per (pixel, sample) of a tile.

use crate::camera::Camera;
use crate::film::Tile;
use crate::queue::{PathItem, PathQueue};
use crate::rng::{SamplerKind, dim, sample_key, uniform2};
use glam::Vec3;

/// Which camera samples a batch holds: samples `first_sample .. first_sample + samples` of
/// every pixel of `tile`, with random numbers from (`seed`, `sampler`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BatchSamples {
    /// The pixels.
    pub tile: Tile,
    /// The first sample index.
    pub first_sample: u32,
    /// How many consecutive sample indices of each pixel.
    pub samples: u32,
    /// The render's seed.
    pub seed: u64,
    /// Where the random numbers come from.
    pub sampler: SamplerKind,
}

impl BatchSamples {
    /// Paths in the batch: pixels × samples.
    pub fn len(&self) -> usize {
        self.tile.pixels() * self.samples as usize
    }

    /// Whether the batch holds no path.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Fills `paths` with the camera rays of `batch`, each uniform within its pixel (a box
/// filter), and zeroes their entries of the sample-radiance buffer `radiance`.
///
/// Slot `s · pixels + p` holds sample `first_sample + s` of the tile's pixel `p`, so the
/// accumulate stage can add each pixel's samples in increasing sample order.
pub fn generate(
    camera: &Camera,
    batch: &BatchSamples,
    paths: &mut PathQueue,
    radiance: &mut [Vec3],
) {
    let n = batch.len();
    paths.set_len(n);
    for slot in 0..n {
        paths.set(slot, camera_path(camera, batch, slot));
    }
    radiance[..n].fill(Vec3::ZERO);
}

/// The camera path in slot `slot` of `batch`: slots run over the tile's pixels for sample
/// `first_sample`, then for the next sample, and so on.
#[inline(always)]
pub fn camera_path(camera: &Camera, batch: &BatchSamples, slot: usize) -> PathItem {
    let pixels = batch.tile.pixels();
    let (x, y) = batch.tile.pixel(slot % pixels);
    let sample = batch.first_sample + (slot / pixels) as u32;
    let key = sample_key(batch.sampler, batch.seed, y * camera.width() + x, sample);
    let [jx, jy] = uniform2(key, dim::PIXEL_X);
    let (fx, fy) = (x as f32 + jx, y as f32 + jy);
    PathItem {
        origin: camera.origin(),
        direction: camera.direction(fx, fy),
        throughput: Vec3::ONE,
        eta_scale: 1.0,
        prev_pdf: 0.0,
        key,
        slot: slot as u32,
        alive: true,
    }
}
