//! The white furnace: inside a closed surface whose every point has albedo ρ and emits Le,
//! the radiance is Le + ρ·Le + ρ²·Le + … = Le / (1 − ρ) in every direction, exactly. Any
//! energy lost or gained (a biased roulette, a leak, a wrong pdf) shows.
//!
//! Which closed surface matters for a statistical test. In a box, every emitting face meets
//! another at a right angle: for a shading point at height h above the adjacent face, the
//! area-sampled NEE weight G·A = A·q_y·h / r⁴ has a second moment ∝ 1/h², and ∫ dh / h²
//! diverges. The estimate's variance is infinite (tail P(X > x) ∝ x^(−3/2)), so no
//! standard-error bound is valid there, and typical finite-sample means fall below the
//! truth. Inside a sphere, cos θ = cos θ' = r / 2R and G·A = π exactly: NEE has no
//! variance. The value tests therefore run in a geodesic sphere of 20 480 triangles, whose
//! folds of about 1.3° leave a faint edge tail: measured over 5·10⁷ NEE samples, weights
//! above 3× the mean carry 1.5·10⁻⁴ of it (2.3·10⁻³ on the 1 280-triangle sphere, where
//! that tail visibly pulled 65 536-sample means low). Each test compares the mean of all
//! samples with the exact value within 4 of its own standard errors. The box furnace is
//! kept for what it tests exactly: a closed convex surface lets no ray escape and blocks
//! no shadow ray, at its edges and corners too.

mod common;

use common::{furnace_of, inside_camera, inward_cube, inward_icosphere, pooled_mean, render_input};
use wavepath::pipeline::RenderSettings;
use wavepath_stages::estimator::{EstimatorKind, LECTURE_P_RR};

const LE: f32 = 0.5;
/// Subdivisions of the icosahedron: 20 · 4⁵ = 20 480 triangles.
const SPHERE_LEVELS: u32 = 5;

fn check_furnace(estimator: EstimatorKind, rho: f32, max_depth: u32, spp: u32, expected: f64) {
    let settings = RenderSettings {
        spp,
        seed: 11,
        threads: 2,
        estimator,
        max_depth,
        ..Default::default()
    };
    let scene = furnace_of(inward_icosphere(SPHERE_LEVELS), rho, LE);
    let out = render_input(&scene, inside_camera(16, 16), &settings);
    assert_eq!(out.film.dropped(), 0, "no NaN/Inf in a furnace");
    let (mean, se) = pooled_mean(&out.film);
    eprintln!(
        "{estimator:?} rho={rho} max_depth={max_depth} spp={spp}: mean {:.6} se {:.2e} exact {expected:.6} z {:+.2}",
        mean[0],
        se[0],
        (mean[0] - expected) / se[0]
    );
    for c in 0..3 {
        assert!(se[c] > 0.0, "a Monte Carlo estimate has some noise");
        let z = (mean[c] - expected) / se[c];
        assert!(
            z.abs() < 4.0,
            "{estimator:?} ρ={rho} depth≤{max_depth}: channel {c} mean {} vs exact {expected} (se {}, z {z:.2})",
            mean[c],
            se[c]
        );
    }
}

fn exact_unbounded(rho: f32) -> f64 {
    f64::from(LE) / (1.0 - f64::from(rho))
}

/// Le · (1 + ρ + … + ρ^D): emission seen, plus D vertices' next-event estimates.
fn exact_depth(rho: f32, depth: u32) -> f64 {
    (0..=depth)
        .map(|k| f64::from(LE) * f64::from(rho).powi(k as i32))
        .sum()
}

#[test]
fn furnace_cosine_rho_0_5_equals_le_over_one_minus_rho() {
    check_furnace(
        EstimatorKind::Cosine,
        0.5,
        u32::MAX,
        256,
        exact_unbounded(0.5),
    );
}

#[test]
fn furnace_cosine_rho_0_9_equals_le_over_one_minus_rho() {
    check_furnace(
        EstimatorKind::Cosine,
        0.9,
        u32::MAX,
        256,
        exact_unbounded(0.9),
    );
}

#[test]
fn furnace_mis_rho_0_9_equals_le_over_one_minus_rho() {
    check_furnace(EstimatorKind::Mis, 0.9, u32::MAX, 256, exact_unbounded(0.9));
}

#[test]
fn furnace_bsdf_only_rho_0_9_equals_le_over_one_minus_rho() {
    check_furnace(
        EstimatorKind::Bsdf,
        0.9,
        u32::MAX,
        256,
        exact_unbounded(0.9),
    );
}

/// The lecture's first path tracer: no NEE, so only emission hit by a uniform-hemisphere
/// ray counts. ρ = 0.5 keeps its second moment per bounce, 4ρ²/(3 P_RR) = 0.42, below 1.
#[test]
fn furnace_hemisphere_only_rho_0_5_equals_le_over_one_minus_rho() {
    check_furnace(
        EstimatorKind::HemisphereOnly,
        0.5,
        u32::MAX,
        256,
        exact_unbounded(0.5),
    );
}

#[test]
fn furnace_lecture_rho_0_5_equals_le_over_one_minus_rho() {
    check_furnace(
        EstimatorKind::Lecture,
        0.5,
        u32::MAX,
        256,
        exact_unbounded(0.5),
    );
}

/// At ρ = 0.9 the lecture estimator's variance is infinite (see the test below), so no
/// standard error exists for its unbounded estimate. Capping the path at D vertices keeps
/// every moment finite and the expectation exact, Le · Σ_{k≤D} ρ^k, so the same estimator
/// (its P_RR = 0.8 roulette included) is checked depth by depth towards Le / (1 − ρ).
#[test]
fn furnace_lecture_rho_0_9_equals_its_exact_value_at_every_depth_cap() {
    for depth in [1, 3, 6, 10] {
        check_furnace(
            EstimatorKind::Lecture,
            0.9,
            depth,
            256,
            exact_depth(0.9, depth),
        );
    }
}

#[test]
fn furnace_cosine_depth_caps_equal_partial_sums() {
    for depth in [1, 2, 5] {
        check_furnace(
            EstimatorKind::Cosine,
            0.9,
            depth,
            128,
            exact_depth(0.9, depth),
        );
    }
}

/// Why the test above caps depth: with uniform hemisphere sampling the per-bounce weight is
/// w = 2ρ·cos θ / P_RR with probability P_RR, so E[w²] = 4ρ² / (3 P_RR). Above 1 the
/// second moment of the path's product of weights grows geometrically with depth: the
/// variance is infinite. For ρ = 0.9 and P_RR = 0.8 it is 1.35; the threshold albedo is
/// √(3 P_RR / 4) ≈ 0.775. The closed form is checked against a Monte Carlo estimate of
/// E[w²] from the estimator's own warp.
#[test]
fn lecture_per_bounce_second_moment_exceeds_one_at_rho_0_9() {
    use glam::Vec2;
    use wavepath_stages::sampling::rng::{path_key, uniform};
    use wavepath_stages::sampling::warp::uniform_hemisphere;
    let (rho, p) = (0.9f64, f64::from(LECTURE_P_RR));
    let n = 400_000u32;
    let (mut sum, mut sum_sq) = (0.0f64, 0.0f64);
    for i in 0..n {
        let key = path_key(5, i, 0);
        // The lecture's continuation: uniform hemisphere, f_r · cos / pdf = ρ · 2 cos θ.
        let factor = 2.0 * uniform_hemisphere(Vec2::new(uniform(key, 0), uniform(key, 1))).z;
        // Survives with probability P_RR, then carries ρ · factor / P_RR.
        let w2 = p * (rho * f64::from(factor) / p).powi(2);
        sum += w2;
        sum_sq += w2 * w2;
    }
    let mean = sum / f64::from(n);
    let se = ((sum_sq / f64::from(n) - mean * mean) / f64::from(n)).sqrt();
    let closed_form = 4.0 * rho * rho / (3.0 * p);
    eprintln!(
        "lecture E[w^2] at rho=0.9: Monte Carlo {mean:.5} ± {se:.5}, closed form {closed_form:.5}"
    );
    assert!(
        (mean - closed_form).abs() < 4.0 * se,
        "E[w²] {mean} vs {closed_form} ± {se}"
    );
    assert!(closed_form > 1.0 && mean - 4.0 * se > 1.0);
}

/// Inside a closed convex surface every ray hits it and every point sees every other: a
/// continuation ray that misses leaked through an edge or corner, and a blocked shadow ray
/// hit the surface it left. Both counts must be exactly zero, over millions of rays.
#[test]
fn closed_box_and_sphere_leak_no_ray_and_block_no_shadow_ray() {
    for (name, triangles) in [
        ("box", inward_cube()),
        ("sphere", inward_icosphere(SPHERE_LEVELS)),
    ] {
        for estimator in EstimatorKind::UNBIASED {
            let settings = RenderSettings {
                spp: 256,
                seed: 3,
                threads: 2,
                estimator,
                ..Default::default()
            };
            let out = render_input(
                &furnace_of(triangles.clone(), 0.9, LE),
                inside_camera(32, 32),
                &settings,
            );
            let p = &out.profile;
            let (rays, shadow, unblocked) =
                (p.closest_rays, p.shadow_rays, p.unblocked_shadow_rays);
            let missed = p.missed_rays;
            eprintln!(
                "{name} {estimator:?}: {rays} rays, {missed} missed; {shadow} shadow rays, {} blocked",
                shadow - unblocked
            );
            assert!(rays > 1_000_000);
            if !matches!(
                estimator,
                EstimatorKind::Bsdf | EstimatorKind::HemisphereOnly
            ) {
                assert!(shadow > 500_000, "NEE estimators trace shadow rays");
            }
            assert_eq!(
                missed, 0,
                "{name} {estimator:?}: rays escaped the closed {name}"
            );
            assert_eq!(
                unblocked, shadow,
                "{name} {estimator:?}: shadow rays blocked inside a convex {name}"
            );
        }
    }
}

#[test]
fn inward_cube_and_sphere_normals_point_inwards() {
    for t in inward_cube().into_iter().chain(inward_icosphere(2)) {
        let n = wavepath_stages::world::geometric_normal(t.positions);
        let centroid = (t.positions[0] + t.positions[1] + t.positions[2]) / 3.0;
        assert!(
            n.dot(-centroid) > 0.0,
            "normal {n} at {centroid} points out"
        );
    }
}
