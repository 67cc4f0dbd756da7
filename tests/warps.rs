//! Every warp integrates to 1 against its density and its samples pass a chi-square test
//! against that density (Mitsuba 3's approach to testing sampling routines).

use glam::{Vec2, Vec3};
use statrs::distribution::{ChiSquared, ContinuousCDF};
use std::f64::consts::PI;
use wavepath_stages::sampling::rng::{path_key, uniform};
use wavepath_stages::sampling::warp::{
    UNIFORM_HEMISPHERE_PDF, cosine_hemisphere, cosine_hemisphere_pdf, uniform_hemisphere,
    uniform_triangle,
};

const SAMPLES: u32 = 1_000_000;
/// Significance of each chi-square test: a correct warp fails with this probability.
const ALPHA: f64 = 1e-3;

fn unit_square(i: u32) -> Vec2 {
    let key = path_key(42, i, 0);
    Vec2::new(uniform(key, 0), uniform(key, 1))
}

/// Pearson's chi-square test of `observed` counts against `expected` probabilities;
/// returns the p-value. Bins must be chosen so that every expected count is at least 5.
fn chi_square_p_value(observed: &[u64], expected_probability: &[f64]) -> f64 {
    let n: u64 = observed.iter().sum();
    let mut statistic = 0.0;
    for (&o, &p) in observed.iter().zip(expected_probability) {
        let e = p * n as f64;
        assert!(e >= 5.0, "bin with expected count {e}: coarsen the bins");
        statistic += (o as f64 - e).powi(2) / e;
    }
    let dof = (observed.len() - 1) as f64;
    1.0 - ChiSquared::new(dof).expect("dof > 0").cdf(statistic)
}

/// Bins of the hemisphere in (cos θ, φ): `Z` × `P` cells.
const Z: usize = 16;
const P: usize = 32;

fn hemisphere_bin(d: Vec3) -> usize {
    let z = ((d.z as f64) * Z as f64).clamp(0.0, (Z - 1) as f64) as usize;
    let phi = (d.y as f64).atan2(d.x as f64).rem_euclid(2.0 * PI);
    let p = (phi / (2.0 * PI) * P as f64).clamp(0.0, (P - 1) as f64) as usize;
    z * P + p
}

/// Probability of each (cos θ, φ) cell under a density that depends on cos θ only, from
/// the cell's integral in z: ∫ pdf dω = Δφ · ∫ pdf(z) dz.
fn hemisphere_bin_probabilities(integral_in_z: impl Fn(f64, f64) -> f64) -> Vec<f64> {
    let dphi = 2.0 * PI / P as f64;
    (0..Z * P)
        .map(|b| {
            let (z0, z1) = ((b / P) as f64 / Z as f64, (b / P + 1) as f64 / Z as f64);
            dphi * integral_in_z(z0, z1)
        })
        .collect()
}

/// ∫ over the hemisphere of a density depending on z only, by the midpoint rule in z
/// (dω = dz dφ).
fn hemisphere_integral(pdf_of_z: impl Fn(f64) -> f64) -> f64 {
    let steps = 100_000;
    (0..steps)
        .map(|i| pdf_of_z((i as f64 + 0.5) / steps as f64))
        .sum::<f64>()
        / steps as f64
        * 2.0
        * PI
}

fn check_hemisphere_warp(
    warp: impl Fn(Vec2) -> Vec3,
    pdf_of_z: impl Fn(f64) -> f64,
    integral_in_z: impl Fn(f64, f64) -> f64,
) {
    assert!(
        (hemisphere_integral(&pdf_of_z) - 1.0).abs() < 1e-6,
        "density integrates to 1"
    );

    let mut counts = vec![0u64; Z * P];
    // A Monte Carlo integral through the warp and its density: ∫ cos²θ dω = 2π/3. (E[1/pdf]
    // would be the hemisphere's 2π, but under the cosine warp 1/pdf has infinite variance.)
    let (mut sum, mut sum_sq) = (0.0f64, 0.0f64);
    for i in 0..SAMPLES {
        let d = warp(unit_square(i));
        assert!((d.length() - 1.0).abs() < 1e-5 && d.z >= 0.0);
        counts[hemisphere_bin(d)] += 1;
        let z = f64::from(d.z);
        let pdf = pdf_of_z(z);
        let f = if pdf > 0.0 { z * z / pdf } else { 0.0 };
        sum += f;
        sum_sq += f * f;
    }
    let n = f64::from(SAMPLES);
    let mean = sum / n;
    let se = ((sum_sq / n - mean * mean) / n).sqrt();
    let exact = 2.0 * PI / 3.0;
    assert!(se > 0.0);
    assert!(
        (mean - exact).abs() < 4.0 * se,
        "∫cos² dω ≈ {mean} ± {se}, want 2π/3 = {exact}"
    );

    let p = chi_square_p_value(&counts, &hemisphere_bin_probabilities(integral_in_z));
    eprintln!("∫cos² dω = {mean:.6} ± {se:.1e} (2π/3 = {exact:.6}); chi-square p = {p:.3}");
    assert!(p > ALPHA, "chi-square rejects the warp: p = {p}");
}

#[test]
fn uniform_hemisphere_matches_its_density() {
    check_hemisphere_warp(
        uniform_hemisphere,
        |_| f64::from(UNIFORM_HEMISPHERE_PDF),
        |z0, z1| (z1 - z0) / (2.0 * PI),
    );
}

#[test]
fn cosine_hemisphere_matches_its_density() {
    check_hemisphere_warp(
        cosine_hemisphere,
        |z| f64::from(cosine_hemisphere_pdf(z as f32)),
        |z0, z1| (z1 * z1 - z0 * z0) / 2.0 / PI,
    );
}

#[test]
fn uniform_triangle_is_uniform_over_the_triangle() {
    // Cells of a M × M grid over (b1, b2); the triangle b1 + b2 ≤ 1 covers the cells with
    // i + j < M − 1 fully (area 1/M²) and the diagonal cells i + j = M − 1 half.
    const M: usize = 24;
    let mut counts = vec![0u64; M * M];
    for i in 0..SAMPLES {
        let b = uniform_triangle(unit_square(i));
        assert!(b.x >= 0.0 && b.y >= 0.0 && b.x + b.y <= 1.0 + 1e-6, "{b}");
        let (ci, cj) = (
            ((b.x as f64) * M as f64) as usize,
            ((b.y as f64) * M as f64) as usize,
        );
        counts[ci.min(M - 1) * M + cj.min(M - 1)] += 1;
    }
    let triangle_area = 0.5;
    let cell = |i: usize, j: usize| -> f64 {
        match (i + j).cmp(&(M - 1)) {
            std::cmp::Ordering::Less => 1.0,
            std::cmp::Ordering::Equal => 0.5,
            std::cmp::Ordering::Greater => 0.0,
        }
    };
    let (mut observed, mut expected) = (Vec::new(), Vec::new());
    for i in 0..M {
        for j in 0..M {
            let share = cell(i, j) / (M * M) as f64 / triangle_area;
            if share > 0.0 {
                observed.push(counts[i * M + j]);
                expected.push(share);
            } else {
                assert_eq!(counts[i * M + j], 0, "no sample outside the triangle");
            }
        }
    }
    assert!(
        (expected.iter().sum::<f64>() - 1.0).abs() < 1e-12,
        "density integrates to 1"
    );
    let p = chi_square_p_value(&observed, &expected);
    eprintln!(
        "uniform triangle: chi-square p = {p:.3} over {} cells",
        observed.len()
    );
    assert!(p > ALPHA, "chi-square rejects the warp: p = {p}");
}

/// The random numbers the warps consume: pairs of dimensions of one path, and one dimension
/// across neighbouring pixels and samples, are uniform on the unit square.
#[test]
fn counter_based_uniforms_pass_a_two_dimensional_chi_square() {
    use wavepath_stages::sampling::rng::dim;
    const B: usize = 32;
    let expected = vec![1.0 / (B * B) as f64; B * B];
    type PairOfUniforms = Box<dyn Fn(u32) -> (f32, f32)>;
    let pairs: [(&str, PairOfUniforms); 3] = [
        (
            "dimensions 0 and 1 of one path",
            Box::new(|i| {
                let k = path_key(42, i, 0);
                (uniform(k, 0), uniform(k, 1))
            }),
        ),
        (
            "direction dimensions at bounce 3",
            Box::new(|i| {
                let k = path_key(7, i % 4096, i / 4096);
                (
                    uniform(k, dim::at_bounce(3, dim::DIRECTION_U)),
                    uniform(k, dim::at_bounce(3, dim::DIRECTION_V)),
                )
            }),
        ),
        (
            "one dimension of neighbouring pixels",
            Box::new(|i| {
                (
                    uniform(path_key(1, 2 * i, 5), 9),
                    uniform(path_key(1, 2 * i + 1, 5), 9),
                )
            }),
        ),
    ];
    for (name, pair) in pairs {
        let mut counts = vec![0u64; B * B];
        for i in 0..SAMPLES {
            let (a, b) = pair(i);
            counts[(a * B as f32) as usize * B + (b * B as f32) as usize] += 1;
        }
        let p = chi_square_p_value(&counts, &expected);
        eprintln!("{name}: chi-square p = {p:.3}");
        assert!(p > ALPHA, "{name}: p = {p}");
    }
}
