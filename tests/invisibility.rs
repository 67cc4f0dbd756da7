//! Invisibility: in a constant environment of radiance L, a lossless glass sphere and a white
//! mirror sphere must vanish: every pixel equals L. Mirror and glass are delta BSDFs, so
//! every estimator counts the environment seen through them in full, and each crossing of
//! the glass multiplies the throughput by 1/η² going in and η² coming out. `whitted` too:
//! it follows exactly the delta chains. (`direct` stops at the first surface, so a sphere
//! goes black under it.)

mod common;

use common::scene_path;
use wavepath::pipeline::render;
use wavepath::prepare::{Overrides, prepare};
use wavepath_stages::estimator::EstimatorKind;

/// The environment's radiance in `scenes/furnace-sphere/scene.toml`.
const L: f64 = 1.0;

#[test]
fn glass_and_mirror_spheres_vanish_in_a_constant_environment() {
    let estimators = EstimatorKind::UNBIASED
        .into_iter()
        .chain([EstimatorKind::Whitted]);
    for estimator in estimators {
        let overrides = Overrides {
            // 256 spp, not fewer: under `lecture` (P_RR = 0.8 from the first bounce) a glass
            // pixel's samples are a skewed mixture of 0 and 1.25^k, and at 64 spp their sample
            // σ understated the spread (z = 5.0 at one pixel, which gave 0.998 ± 0.008 at
            // 4096 spp; VALIDATION.md).
            spp: Some(256),
            width: Some(48),
            height: Some(24),
            threads: Some(2),
            estimator: Some(estimator),
            ..Default::default()
        };
        let prepared = prepare(&scene_path("furnace-sphere/scene.toml"), &overrides, |_| {})
            .expect("scene loads");
        let out = render(&prepared.world, &prepared.settings, |_| {}).expect("renders");
        assert_eq!(out.film.dropped(), 0);
        let (mut exact, mut noisy, mut worst_z) = (0, 0, 0.0f64);
        out.film.for_each_pixel(|x, y, sum, sum_sq, n| {
            let n = f64::from(n);
            for c in 0..3 {
                let mean = sum[c] / n;
                let var = ((sum_sq[c] / n - mean * mean) * n / (n - 1.0)).max(0.0);
                let se = (var / n).sqrt();
                if se <= 1e-6 * L {
                    // No variance (a miss, or a pure mirror chain): equal up to f32 rounding.
                    exact += 1;
                    assert!(
                        (mean - L).abs() <= 1e-5 * L,
                        "{estimator:?} pixel ({x},{y}) c{c}: {mean} with no variance"
                    );
                } else {
                    // 48 × 24 × 3 comparisons: 5σ keeps the family-wise false alarm under 0.1 %.
                    noisy += 1;
                    let z = (mean - L) / se;
                    worst_z = worst_z.max(z.abs());
                    assert!(
                        z.abs() < 5.0,
                        "{estimator:?} pixel ({x},{y}) c{c}: {mean} ± {se} (z {z:.2})"
                    );
                }
            }
        });
        eprintln!(
            "{estimator:?}: {exact} exact pixel-channels, {noisy} noisy ones, largest |z| {worst_z:.2}"
        );
    }
}
