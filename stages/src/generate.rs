//! Stage **generate**: camera rays for a batch, one per (pixel, sample) of a tile.

use crate::camera::Camera;
use crate::film::Tile;
use crate::queue::{PathItem, PathQueue};
use crate::rng::{dim, path_key, uniform};
use glam::Vec3;

/// Fills `paths` with the camera rays of samples `first_sample .. first_sample + samples`
/// of every pixel of `tile`, each uniform within its pixel (a box filter), and zeroes their
/// entries of the sample-radiance buffer `radiance`.
///
/// Slot `s · pixels + p` holds sample `first_sample + s` of the tile's pixel `p`, so the
/// accumulate stage can add each pixel's samples in increasing sample order.
pub fn generate(
    camera: &Camera,
    tile: Tile,
    first_sample: u32,
    samples: u32,
    seed: u64,
    paths: &mut PathQueue,
    radiance: &mut [Vec3],
) {
    let pixels = tile.pixels();
    let n = pixels * samples as usize;
    paths.set_len(n);
    for slot in 0..n {
        paths.set(slot, camera_path(camera, tile, first_sample, seed, slot));
    }
    radiance[..n].fill(Vec3::ZERO);
}

/// The camera path in batch slot `slot` of `tile`: slots run over the tile's pixels for
/// sample `first_sample`, then for the next sample, and so on.
#[inline(always)]
pub fn camera_path(
    camera: &Camera,
    tile: Tile,
    first_sample: u32,
    seed: u64,
    slot: usize,
) -> PathItem {
    let pixels = tile.pixels();
    let (x, y) = tile.pixel(slot % pixels);
    let sample = first_sample + (slot / pixels) as u32;
    let key = path_key(seed, y * camera.width() + x, sample);
    let fx = x as f32 + uniform(key, dim::PIXEL_X);
    let fy = y as f32 + uniform(key, dim::PIXEL_Y);
    PathItem {
        origin: camera.origin(),
        direction: camera.direction(fx, fy),
        throughput: Vec3::ONE,
        prev_pdf: 0.0,
        key,
        slot: slot as u32,
        alive: true,
    }
}
