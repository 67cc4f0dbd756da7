//! `wavepath converge`: the doubling schedule and its CSV, and the error estimate from two
//! half-renders, which must be unbiased for the squared error.

mod common;

use common::{furnace_of, inside_camera, inward_icosphere, scene_path};
use wavepath::film::Film;
use wavepath::film::file::{FilmIdentity, FilmState};
use wavepath::pipeline::{RenderSettings, film_for, render_samples};
use wavepath_stages::accel::tracer::BvhKind;
use wavepath_stages::estimator::EstimatorKind;
use wavepath_stages::world::World;

/// In a white furnace every pixel's expectation is known, so each pixel's true squared error
/// e = (mean − μ)² and its half-difference estimate d = ((even − odd) / 2)² can be compared:
/// both have expectation Var(mean), so the mean of e − d over independent pixels must be 0
/// within 4 standard errors of that mean. (Seed 3, the current code: z = +1.22; seeds 3–8
/// of an earlier version gave −1.9, −0.7, −0.2, −0.4, −0.6, +0.9: no sign of a bias.)
/// An 8-spp, 48×48 render of a white furnace (ρ = 0.5, Le = 0.5) whose every pixel's
/// expectation is 1, keeping the two halves: (film, settings, the exact radiance).
fn furnace_film(seed: u64) -> (Film, RenderSettings, f64) {
    let (rho, le) = (0.5f32, 0.5f32);
    let scene = furnace_of(inward_icosphere(4), rho, le);
    let world = World::build(&scene, inside_camera(48, 48), BvhKind::Bvh8).expect("world builds");
    let settings = RenderSettings {
        spp: 8,
        seed,
        threads: 2,
        estimator: EstimatorKind::Cosine,
        ..Default::default()
    };
    let mut film = film_for(&world, &settings, true);
    render_samples(&world, &settings, &mut film, 0..8, |_, _| {
        std::ops::ControlFlow::Continue(())
    })
    .expect("renders");
    (film, settings, f64::from(le / (1.0 - rho)))
}

/// Fails unless the mean of `differences` (independent per-pixel values) is within 4 of
/// its standard errors of 0.
fn assert_mean_is_zero(differences: &[f64], what: &str) {
    let count = differences.len() as f64;
    let mean = differences.iter().sum::<f64>() / count;
    let variance = differences.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / (count - 1.0);
    let se = (variance / count).sqrt();
    eprintln!("{what}: mean {mean:.3e} ± {se:.3e} over {count} pixels");
    assert!(se > 0.0);
    assert!(mean.abs() < 4.0 * se, "{what}: z = {:.2}", mean / se);
}

#[test]
fn half_difference_is_an_unbiased_estimate_of_the_squared_error() {
    let (film, _, exact) = furnace_film(3);
    let mut differences = Vec::new();
    for tile in &film.tiles {
        let odd = tile.odd.as_ref().expect("the film keeps halves");
        for i in 0..tile.tile.pixels() {
            let (n, n_odd) = (f64::from(tile.count[i]), f64::from(odd.count[i]));
            assert_eq!((n, n_odd), (8.0, 4.0));
            // One channel: in a grey furnace the three are the same numbers, not three
            // independent draws.
            let (sum, odd_sum) = (tile.sum[i][0].to_f64(), odd.sum[i][0].to_f64());
            let mean = sum / n;
            let odd_mean = odd_sum / n_odd;
            let even_mean = (sum - odd_sum) / (n - n_odd);
            let true_error = (mean - exact).powi(2);
            let estimate = 0.25 * (even_mean - odd_mean).powi(2);
            differences.push(true_error - estimate);
        }
    }
    assert_mean_is_zero(
        &differences,
        "true squared error - half-difference estimate",
    );
    let estimate = film.half_difference().expect("halves present");
    assert!(estimate.rmse > 0.0 && estimate.relmse > 0.0);
}

/// The EXR's variance layer (s²/n from the second moments) has expectation Var(mean) too,
/// so against the furnace's known value the same test holds for it (seed 4: z = +0.98).
#[test]
fn the_variance_layer_is_an_unbiased_estimate_of_the_squared_error() {
    let (film, settings, exact) = furnace_film(4);
    let state = FilmState::of_film(
        &film,
        FilmIdentity::new("furnace", &settings, BvhKind::Bvh8, false, true),
        std::iter::once(0..8).collect(),
        std::iter::once(0..8).collect(),
    );
    let (mean, variance) = (state.mean(), state.variance_of_mean());
    let differences: Vec<f64> = mean
        .pixels
        .iter()
        .zip(&variance.pixels)
        .map(|(m, v)| (f64::from(m[0]) - exact).powi(2) - f64::from(v[0]))
        .collect();
    assert_mean_is_zero(&differences, "true squared error - variance layer");
}

#[test]
fn converge_prints_a_row_per_doubling_pass_and_writes_csv_and_plot() {
    let dir = tempfile::tempdir().expect("tempdir");
    let output = std::process::Command::new(env!("CARGO_BIN_EXE_wavepath"))
        .current_dir(dir.path())
        .args(["converge"])
        .arg(scene_path("cornell-box/scene.toml"))
        .args(["--max-spp", "6", "--width", "24", "--height", "16"])
        .args(["--estimator", "mis,lecture", "--threads", "2"])
        .args(["--csv", "c.csv", "--plot", "c.png"])
        .output()
        .expect("runs");
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let csv = std::fs::read_to_string(dir.path().join("c.csv")).expect("CSV written");
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some(wavepath::converge::CSV_HEADER));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    let spp: Vec<(&str, &str)> = rows.iter().map(|r| (r[0], r[5])).collect();
    assert_eq!(
        spp,
        [
            ("mis", "1"),
            ("mis", "2"),
            ("mis", "4"),
            ("mis", "6"),
            ("lecture", "1"),
            ("lecture", "2"),
            ("lecture", "4"),
            ("lecture", "6"),
        ]
    );
    for r in &rows {
        assert_eq!((r[1], r[2]), ("independent", "half-difference"));
    }
    let seconds: Vec<f64> = rows[..4]
        .iter()
        .map(|r| r[3].parse().expect("seconds"))
        .collect();
    assert!(seconds.windows(2).all(|w| w[1] > w[0]), "{seconds:?}");
    let png = std::fs::read(dir.path().join("c.png")).expect("plot written");
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
}
