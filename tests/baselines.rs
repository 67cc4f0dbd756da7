//! The lecture's rejected estimators (`whitted`, `direct`, fixed depth, `branching`,
//! `hemisphere-only`), as the path policy runs them on the shared kernels: each is what it
//! claims to be, by bit identities where two estimators must make the same arithmetic and
//! by block agreement within the combined standard error where they only share an
//! expectation. (`whitted` and `direct` against Lambert's formula under one polygonal
//! light are in `tests/stress.rs`, case 1; `hemisphere-only` against the white furnace's
//! exact value in `tests/furnace.rs`. It is not compared with `lecture` on the Cornell box:
//! there the white walls' red albedo, 0.886, is above the 0.775 where uniform-hemisphere
//! sampling with P_RR = 0.8 has infinite variance, so no σ-based bound holds for either.)

mod common;

use common::{assert_blocks_agree, film_bits as bits, scene_path};
use wavepath::film::Film;
use wavepath::pipeline::render;
use wavepath::prepare::{Overrides, prepare};
use wavepath_stages::estimator::EstimatorKind;

/// The Cornell box, `width` × `width`, under `overrides` (threads, seed 7 unless given).
fn cornell(overrides: Overrides, width: u32) -> Film {
    let overrides = Overrides {
        width: Some(width),
        height: Some(width),
        threads: Some(2),
        seed: overrides.seed.or(Some(7)),
        ..overrides
    };
    let prepared =
        prepare(&scene_path("cornell-box/scene.toml"), &overrides, |_| {}).expect("loads");
    render(&prepared.world, &prepared.settings, |_| {})
        .expect("renders")
        .film
}

/// One vertex is the emission a camera ray sees plus direct light by NEE, whatever the
/// estimator that gets there: `lecture`, `cosine` and `mis` capped at one vertex make the
/// arithmetic of `direct` (MIS gives NEE its full weight at the last vertex, where BSDF
/// sampling has no ray left), and so does `whitted` in the all-diffuse Cornell box. `bsdf`
/// capped at one vertex sees emitters only: every sample is 0 or the light's radiance.
#[test]
fn max_depth_1_is_the_emission_seen_plus_direct_light() {
    let spp = Some(64);
    let of = |estimator, max_depth| {
        cornell(
            Overrides {
                spp,
                estimator: Some(estimator),
                max_depth,
                ..Default::default()
            },
            24,
        )
    };
    let direct = bits(&of(EstimatorKind::Direct, None));
    for estimator in [
        EstimatorKind::Lecture,
        EstimatorKind::Cosine,
        EstimatorKind::Mis,
    ] {
        assert_eq!(
            bits(&of(estimator, Some(1))),
            direct,
            "{estimator:?} at depth 1"
        );
    }
    assert_eq!(bits(&of(EstimatorKind::Whitted, None)), direct, "whitted");

    // The Cornell box's light, from its MTL.
    let le = [18.387f64, 13.9873, 6.75357];
    let emitters_only = of(EstimatorKind::Bsdf, Some(1));
    let mut lit_pixels = 0;
    emitters_only.for_each_pixel(|x, y, sum, sum_sq, _| {
        for c in 0..3 {
            // x² = Le·x for every sample x exactly when each is 0 or Le.
            let le_f32 = f64::from(le[c] as f32);
            assert!(
                (sum_sq[c] - le_f32 * sum[c]).abs() <= 1e-9 * sum_sq[c].max(1.0),
                "pixel ({x}, {y}) channel {c}: a sample other than 0 or Le"
            );
        }
        lit_pixels += usize::from(sum[0] > 0.0);
    });
    assert!(lit_pixels > 0, "the light is in view");
}

/// `branching` with one child per vertex is `lecture` without Russian roulette at the same
/// depth, bit for bit (the branch stage does not run). With three children per vertex it
/// has the same expectation: 8×8-pixel blocks agree within 4σ of their combined standard
/// error, each camera sample's sum over its 9 leaves being one independent sample.
#[test]
fn branching_has_the_expectation_of_lecture_at_the_same_depth() {
    let of = |estimator, branching, spp, seed| {
        cornell(
            Overrides {
                spp: Some(spp),
                seed: Some(seed),
                estimator: Some(estimator),
                max_depth: Some(3),
                branching,
                ..Default::default()
            },
            32,
        )
    };
    assert_eq!(
        bits(&of(EstimatorKind::Branching, Some(1), 16, 1)),
        bits(&of(EstimatorKind::Lecture, None, 16, 1)),
        "branching N = 1"
    );
    let lecture = of(EstimatorKind::Lecture, None, 512, 1);
    let branching = of(EstimatorKind::Branching, Some(3), 128, 2);
    assert_blocks_agree(&lecture, &branching, "lecture:3 vs branching3:3");
}
