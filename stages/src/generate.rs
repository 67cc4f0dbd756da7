//! Stage **generate**: camera rays for a batch, one per (pixel, sample) of a tile.

use crate::camera::Camera;
use crate::film::Tile;
use crate::queue::PathQueue;
use crate::rng::{dim, path_key, uniform};
use glam::Vec3;

/// Fills `paths` with the camera rays of samples `first_sample .. first_sample + samples`
/// of every pixel of `tile`, each uniform within its pixel (a box filter).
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
) {
    let pixels = tile.pixels();
    let n = pixels * samples as usize;
    paths.set_len(n);
    let origin = camera.origin();
    let width = camera.width();
    for slot in 0..n {
        let (x, y) = tile.pixel(slot % pixels);
        let sample = first_sample + (slot / pixels) as u32;
        let key = path_key(seed, y * width + x, sample);
        let fx = x as f32 + uniform(key, dim::PIXEL_X);
        let fy = y as f32 + uniform(key, dim::PIXEL_Y);
        paths.origin[slot] = origin;
        paths.direction[slot] = camera.direction(fx, fy);
        paths.throughput[slot] = Vec3::ONE;
        paths.radiance[slot] = Vec3::ZERO;
        paths.prev_pdf[slot] = 0.0;
        paths.key[slot] = key;
        paths.slot[slot] = slot as u32;
        paths.alive[slot] = true;
    }
}
