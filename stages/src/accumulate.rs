//! Stage **accumulate**: a batch's finished samples into the film's f64 sums.

use crate::film::FilmTile;
use glam::Vec3;

/// Adds `finished` (slot `s · pixels + p` = sample `first_sample + s` of the tile's pixel
/// p) to `film`, each pixel's samples in increasing sample order. A NaN or infinite sample
/// never reaches the film: it is dropped and counted. Returns how many were dropped.
pub fn accumulate(finished: &[Vec3], first_sample: u32, film: &mut FilmTile) -> u64 {
    let pixels = film.tile.pixels();
    let mut dropped = 0;
    for (slot, radiance) in finished.iter().enumerate() {
        if !radiance.is_finite() {
            dropped += 1;
            continue;
        }
        let p = slot % pixels;
        let value = radiance.to_array();
        for ((sum, sum_sq), v) in film.sum[p]
            .iter_mut()
            .zip(film.sum_sq[p].iter_mut())
            .zip(value)
        {
            sum.add_f32(v);
            // Exact: an f32 squared has at most 48 significant bits.
            *sum_sq += f64::from(v) * f64::from(v);
        }
        film.count[p] += 1;
        if let Some(odd) = &mut film.odd
            && (first_sample as usize + slot / pixels) % 2 == 1
        {
            for (sum, v) in odd.sum[p].iter_mut().zip(value) {
                sum.add_f32(v);
            }
            odd.count[p] += 1;
        }
    }
    film.dropped += dropped;
    dropped
}
