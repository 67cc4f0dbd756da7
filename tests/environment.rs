//! The environment map: its importance sampling is distributed as its density says, the
//! density integrates to 1 over the sphere, and a white floor under a sky loaded from an
//! EXR through a scene file has exactly the radiance ρ/π · E its irradiance predicts, for
//! every estimator.

mod common;

use common::pooled_mean;
use glam::{Vec2, Vec3};
use statrs::distribution::{ChiSquared, ContinuousCDF};
use std::f64::consts::PI;
use wavepath::image::Image;
use wavepath::pipeline::render;
use wavepath::prepare::{Overrides, prepare};
use wavepath_stages::estimator::EstimatorKind;
use wavepath_stages::light::environment::{Environment, EnvironmentMap};
use wavepath_stages::sampling::rng::{path_key, uniform};

const W: usize = 32;
const H: usize = 16;

/// A sky: a bright sun, a gradient above the horizon, a dim ground below it.
fn sky() -> Vec<Vec3> {
    (0..W * H)
        .map(|i| {
            let (x, y) = (i % W, i / W);
            if (x, y) == (5, 3) || (x, y) == (6, 3) {
                Vec3::new(200.0, 180.0, 150.0)
            } else if y < H / 2 {
                Vec3::new(0.3, 0.5, 1.0) * (1.0 + y as f32 * 0.2)
            } else {
                Vec3::new(0.1, 0.08, 0.05)
            }
        })
        .collect()
}

fn luminance(c: Vec3) -> f64 {
    f64::from(0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z)
}

#[test]
fn map_sampling_matches_its_density_and_the_density_integrates_to_one() {
    let texels = sky();
    let env = Environment::Map(EnvironmentMap::new(W, H, texels.clone()).expect("valid map"));
    // Each texel is picked with probability luminance · sin θ / Σ: exact expected counts.
    let weights: Vec<f64> = texels
        .iter()
        .enumerate()
        .map(|(i, t)| luminance(*t) * (PI * ((i / W) as f64 + 0.5) / H as f64).sin())
        .collect();
    let total: f64 = weights.iter().sum();
    let n = 400_000u32;
    let mut counts = vec![0u64; W * H];
    for i in 0..n {
        let k = path_key(12, i, 0);
        let s = env.sample(Vec2::new(uniform(k, 0), uniform(k, 1)));
        assert!((s.direction.length() - 1.0).abs() < 1e-5 && s.pdf > 0.0);
        let theta = f64::from(s.direction.y).clamp(-1.0, 1.0).acos();
        let phi = f64::from(s.direction.z)
            .atan2(f64::from(s.direction.x))
            .rem_euclid(2.0 * PI);
        let (x, y) = (
            ((phi / (2.0 * PI)) * W as f64) as usize,
            ((theta / PI) * H as f64) as usize,
        );
        counts[y.min(H - 1) * W + x.min(W - 1)] += 1;
    }
    let (mut stat, mut bins) = (0.0, 0);
    for (o, w) in counts.iter().zip(&weights) {
        let e = w / total * f64::from(n);
        if e >= 5.0 {
            stat += (*o as f64 - e).powi(2) / e;
            bins += 1;
        }
    }
    let p = 1.0 - ChiSquared::new(f64::from(bins - 1)).expect("dof").cdf(stat);
    eprintln!(
        "environment map sampling: chi-square {stat:.1} on {} dof, p = {p:.3}",
        bins - 1
    );
    assert!(p > 1e-3, "p = {p}");

    // ∫ pdf dω over the sphere.
    let integral = sphere_quadrature(PI, 800, |d| f64::from(env.pdf(d)));
    eprintln!("environment map: ∫pdf dω = {integral:.5}");
    assert!((integral - 1.0).abs() < 2e-3, "∫pdf dω = {integral}");
}

/// ∫ f(ω) dω over directions with θ (from +y) in [0, theta_max], by the midpoint rule on
/// `n` × 2n cells in (θ, φ), dω = sin θ dθ dφ.
fn sphere_quadrature(theta_max: f64, n: usize, f: impl Fn(Vec3) -> f64) -> f64 {
    let (dt, dp) = (theta_max / n as f64, 2.0 * PI / (2 * n) as f64);
    let mut sum = 0.0;
    for i in 0..n {
        let theta = (i as f64 + 0.5) * dt;
        for j in 0..2 * n {
            let phi = (j as f64 + 0.5) * dp;
            let d = Vec3::new(
                (theta.sin() * phi.cos()) as f32,
                theta.cos() as f32,
                (theta.sin() * phi.sin()) as f32,
            );
            sum += f(d) * theta.sin() * dt * dp;
        }
    }
    sum
}

/// E = ∫ over the upper hemisphere of L(ω) cos θ dω (fine enough that each texel holds
/// thousands of cells).
fn irradiance_from_above(env: &Environment) -> f64 {
    sphere_quadrature(PI / 2.0, 1600, |d| {
        f64::from(env.eval(d).x) * f64::from(d.y)
    })
}

#[test]
fn white_floor_under_an_exr_sky_has_radiance_rho_over_pi_times_irradiance() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut map = Image::black(W as u32, H as u32);
    for (i, t) in sky().iter().enumerate() {
        map.set((i % W) as u32, (i / W) as u32, t.to_array());
    }
    map.write_exr(&dir.path().join("sky.exr"))
        .expect("writes EXR");
    let rho = 0.8f64;
    std::fs::write(
        dir.path().join("floor.mtl"),
        format!("newmtl white\nKd {rho} {rho} {rho}\n"),
    )
    .expect("write");
    std::fs::write(
        dir.path().join("floor.obj"),
        "mtllib floor.mtl\nv -1000 0 -1000\nv 1000 0 -1000\nv 1000 0 1000\nv -1000 0 1000\nusemtl white\nf 1 4 3\nf 1 3 2\n",
    )
    .expect("write");
    std::fs::write(
        dir.path().join("scene.toml"),
        "[camera]\norigin = [0, 1, 0]\ntarget = [0, 0, 0.001]\nup = [0, 0, 1]\nvfov = 30\n[film]\nwidth = 16\nheight = 16\n\
         [environment]\nfile = \"sky.exr\"\n[[mesh]]\nobj = \"floor.obj\"\n",
    )
    .expect("write");
    let mut results = Vec::new();
    for estimator in EstimatorKind::SINGLE_PATH {
        let overrides = Overrides {
            spp: Some(512),
            threads: Some(2),
            estimator: Some(estimator),
            ..Default::default()
        };
        let prepared =
            prepare(&dir.path().join("scene.toml"), &overrides, |_| {}).expect("scene loads");
        let env = prepared
            .world
            .environment
            .as_ref()
            .expect("the scene has an environment");
        let expected = rho / PI * irradiance_from_above(env);
        let out = render(&prepared.world, &prepared.settings, |_| {}).expect("renders");
        let (mean, se) = pooled_mean(&out.film);
        let z = (mean[0] - expected) / se[0];
        eprintln!(
            "{estimator:?}: floor radiance {:.5} ± {:.1e}, exact {expected:.5}, z {z:+.2}",
            mean[0], se[0]
        );
        results.push((estimator, mean[0], expected, z));
    }
    for (estimator, mean, expected, z) in results {
        assert!(
            z.abs() < 4.0,
            "{estimator:?}: {mean} vs {expected} (z {z:.2})"
        );
    }
}
