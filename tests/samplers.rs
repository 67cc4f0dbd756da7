//! The Sobol sampler changes which numbers a path draws, not what the estimator converges
//! to: in a white furnace its image mean must equal the exact radiance.

mod common;

use common::{furnace_of, inside_camera, inward_icosphere, render_input};
use wavepath::pipeline::RenderSettings;
use wavepath_stages::estimator::EstimatorKind;
use wavepath_stages::sampling::rng::SamplerKind;

/// Samples of one pixel are deliberately not independent under Sobol, but pixels are (each
/// has its own scramble), so the standard error comes from the spread of the pixel means.
#[test]
fn sobol_furnace_mean_equals_le_over_one_minus_rho() {
    let (rho, le) = (0.8f32, 0.5f32);
    let exact = f64::from(le) / (1.0 - f64::from(rho));
    for estimator in [EstimatorKind::Mis, EstimatorKind::Lecture] {
        let settings = RenderSettings {
            spp: 32,
            seed: 21,
            threads: 2,
            estimator,
            sampler: SamplerKind::Sobol,
            ..Default::default()
        };
        let scene = furnace_of(inward_icosphere(4), rho, le);
        let out = render_input(&scene, inside_camera(24, 24), &settings);
        let mut means = Vec::new();
        out.film
            .for_each_pixel(|_, _, sum, _, count| means.push(sum[0] / f64::from(count)));
        let n = means.len() as f64;
        let mean = means.iter().sum::<f64>() / n;
        let variance = means.iter().map(|m| (m - mean).powi(2)).sum::<f64>() / (n - 1.0);
        let se = (variance / n).sqrt();
        let z = (mean - exact) / se;
        eprintln!("{estimator:?} + sobol: {mean:.5} ± {se:.5} (exact {exact}), z {z:+.2}");
        assert!(se > 0.0 && z.abs() < 4.0, "{estimator:?}: z = {z:.2}");
    }
}
