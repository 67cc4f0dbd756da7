//! Stage **accumulate**: a batch's finished samples into the film's f64 sums.

use crate::film::tile::FilmTile;
use glam::Vec3;

/// Adds `finished` (slot `s · pixels + p` = sample `first_sample + s` of the tile's pixel
/// p) to `film`, each pixel's samples in increasing sample order. A NaN or infinite sample
/// never reaches the film: it is dropped and counted. Returns how many were dropped.
pub fn accumulate(finished: &[Vec3], first_sample: u32, film: &mut FilmTile) -> u64 {
    let pixels = film.tile.pixels();
    let mut dropped = 0;
    // One sample index per run of `pixels` slots: walking the runs finds each slot's pixel
    // and sample without dividing by `pixels` per slot (the stage 9 % faster).
    for (run, samples) in finished.chunks(pixels).enumerate() {
        let odd = (first_sample as usize + run) % 2 == 1;
        let pixel_sums = film
            .sum
            .iter_mut()
            .zip(film.sum_sq.iter_mut())
            .zip(film.count.iter_mut());
        for (radiance, ((sum, sum_sq), count)) in samples.iter().zip(pixel_sums) {
            if !radiance.is_finite() {
                dropped += 1;
                continue;
            }
            for ((sum, sum_sq), v) in sum.iter_mut().zip(sum_sq).zip(radiance.to_array()) {
                sum.add_f32(v);
                // Exact: an f32 squared has at most 48 significant bits.
                *sum_sq += f64::from(v) * f64::from(v);
            }
            *count += 1;
        }
        // The odd half in a pass of its own, which tests finiteness again: with it inside the
        // loop above (one test per sample) the stage was 1.21× slower (BENCHMARKS.md,
        // "Exact sums and checkpoints").
        if let Some(halves) = film.odd.as_mut().filter(|_| odd) {
            let odd_sums = halves.sum.iter_mut().zip(halves.count.iter_mut());
            for (radiance, (sum, count)) in samples.iter().zip(odd_sums) {
                if radiance.is_finite() {
                    for (sum, v) in sum.iter_mut().zip(radiance.to_array()) {
                        sum.add_f32(v);
                    }
                    *count += 1;
                }
            }
        }
    }
    film.dropped += dropped;
    dropped
}
