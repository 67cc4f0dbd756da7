//! Stage **generate**: camera rays for a batch, one per (pixel, sample) of a tile.

use crate::camera::Camera;
use crate::film::tile::Tile;
use crate::queue::{PathItem, PathQueue};
use crate::sampling::rng::{SamplerKind, dim, sample_key, uniform2, uniform2_lanes};
use glam::Vec3;
use wide::f32x8;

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
/// accumulate stage can add each pixel's samples in increasing sample order. Every path is
/// [`camera_path`]'s, bit for bit; the jitters are drawn and the directions normalised
/// eight at a time ([`crate::sampling::rng::uniform2_lanes`], [`Camera::directions`]), where one at
/// a time the Sobol points, square roots and divisions were most of this stage's time.
pub fn generate(
    camera: &Camera,
    batch: &BatchSamples,
    paths: &mut PathQueue,
    radiance: &mut [Vec3],
) {
    let n = batch.len();
    paths.set_len(n);
    let mut slots = CameraSlots::new(batch);
    let mut start = 0;
    while start < n {
        let live = LANES.min(n - start);
        let mut keys = [0u64; LANES];
        let (mut x, mut y) = ([0.0f32; LANES], [0.0f32; LANES]);
        for lane in 0..LANES {
            // Lanes past the batch's end repeat its last path: a valid ray, not stored.
            if lane < live {
                let (px, py, sample) = slots.next();
                keys[lane] = film_sample_key(camera, batch, px, py, sample);
                (x[lane], y[lane]) = (px as f32, py as f32);
            } else {
                (keys[lane], x[lane], y[lane]) = (keys[live - 1], x[live - 1], y[live - 1]);
            }
        }
        // film_sample's jitter, eight paths at a time.
        let [jx, jy] = uniform2_lanes(&keys, dim::PIXEL_X);
        let filter = camera.filter();
        let directions = camera.directions(
            f32x8::from(x) + filter.positions(jx),
            f32x8::from(y) + filter.positions(jy),
        );
        for (lane, &key) in keys.iter().enumerate().take(live) {
            let slot = start + lane;
            paths.set(slot, camera_item(camera, key, directions.lane(lane), slot));
        }
        start += live;
    }
    radiance[..n].fill(Vec3::ZERO);
}

/// Camera rays normalised per call of [`Camera::directions`].
const LANES: usize = 8;

/// The (x, y, sample) of a batch's slots in order, counted up rather than divided out of
/// the slot index: for the generate stage, and for the intersect stage's camera rays.
pub(crate) struct CameraSlots {
    tile: Tile,
    x: u32,
    y: u32,
    sample: u32,
}

impl CameraSlots {
    pub(crate) fn new(batch: &BatchSamples) -> Self {
        let tile = batch.tile;
        Self {
            tile,
            x: tile.x0,
            y: tile.y0,
            sample: batch.first_sample,
        }
    }

    /// The next slot's pixel and sample index: the tile's pixels row by row, then the
    /// next sample.
    #[inline(always)]
    pub(crate) fn next(&mut self) -> (u32, u32, u32) {
        let current = (self.x, self.y, self.sample);
        self.x += 1;
        if self.x == self.tile.x0 + self.tile.width {
            self.x = self.tile.x0;
            self.y += 1;
            if self.y == self.tile.y0 + self.tile.height {
                self.y = self.tile.y0;
                self.sample += 1;
            }
        }
        current
    }
}

/// The camera path in slot `slot` of `batch`: slots run over the tile's pixels for sample
/// `first_sample`, then for the next sample, and so on.
#[inline(always)]
pub fn camera_path(camera: &Camera, batch: &BatchSamples, slot: usize) -> PathItem {
    let pixels = batch.tile.pixels();
    let (x, y) = batch.tile.pixel(slot % pixels);
    let sample = batch.first_sample + (slot / pixels) as u32;
    let (key, fx, fy) = film_sample(camera, batch, x, y, sample);
    camera_item(camera, key, camera.direction(fx, fy), slot)
}

/// Sample `sample` of pixel (`x`, `y`): its path's random-number key and its film position
/// (the pixel's corner plus a uniform jitter).
#[inline(always)]
fn film_sample(
    camera: &Camera,
    batch: &BatchSamples,
    x: u32,
    y: u32,
    sample: u32,
) -> (u64, f32, f32) {
    let key = film_sample_key(camera, batch, x, y, sample);
    let [jx, jy] = uniform2(key, dim::PIXEL_X);
    let filter = camera.filter();
    (
        key,
        x as f32 + filter.position(jx),
        y as f32 + filter.position(jy),
    )
}

/// The random-number key of sample `sample` of pixel (`x`, `y`).
#[inline(always)]
fn film_sample_key(camera: &Camera, batch: &BatchSamples, x: u32, y: u32, sample: u32) -> u64 {
    sample_key(batch.sampler, batch.seed, y * camera.width() + x, sample)
}

/// A camera path with random-number key `key` leaving along `direction`, in slot `slot`.
#[inline(always)]
fn camera_item(camera: &Camera, key: u64, direction: Vec3, slot: usize) -> PathItem {
    PathItem {
        origin: camera.origin(),
        direction,
        throughput: Vec3::ONE,
        eta_scale: 1.0,
        prev_pdf: 0.0,
        key,
        slot: slot as u32,
        alive: true,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The eight-lane loop gives each slot exactly the path the per-path loop generates,
    /// in a batch whose length is not a multiple of eight and whose tile is off the
    /// image's origin, for both samplers.
    #[test]
    fn every_slot_holds_the_per_path_loops_camera_path() {
        let camera = Camera::look_at(Vec3::new(0.3, 1.0, 4.0), Vec3::ZERO, Vec3::Y, 50.0, 37, 23)
            .expect("valid camera");
        for sampler in [SamplerKind::Independent, SamplerKind::Sobol] {
            let batch = BatchSamples {
                tile: Tile {
                    x0: 11,
                    y0: 6,
                    width: 5,
                    height: 3,
                },
                first_sample: 4,
                samples: 3,
                seed: 9,
                sampler,
            };
            let mut paths = PathQueue::with_capacity(batch.len());
            let mut radiance = vec![Vec3::ONE; batch.len()];
            generate(&camera, &batch, &mut paths, &mut radiance);
            assert_eq!(paths.len(), 45);
            for slot in 0..batch.len() {
                let expected = camera_path(&camera, &batch, slot);
                let got = paths.get(slot);
                assert_eq!(got, expected, "slot {slot}, {sampler:?}");
                assert_eq!(
                    got.direction.to_array().map(f32::to_bits),
                    expected.direction.to_array().map(f32::to_bits)
                );
            }
            assert!(radiance.iter().all(|&r| r == Vec3::ZERO));
        }
    }
}
