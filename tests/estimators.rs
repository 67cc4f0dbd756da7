//! The estimators are different estimators of one integral: on the same scene their images
//! must agree within their combined standard error, block by block.

mod common;

use common::{assert_blocks_agree, render_scene};
use wavepath_stages::estimator::EstimatorKind;

#[test]
fn cornell_box_lecture_and_cosine_agree_within_combined_standard_error() {
    let film_of =
        |estimator, seed| render_scene("cornell-box/scene.toml", estimator, seed, 512, (32, 32));
    // 16 blocks × 3 channels = 48 comparisons at 4σ: under agreement the chance that any
    // one exceeds it is about 48 × 6.3e-5 = 0.3 %.
    let lecture = film_of(EstimatorKind::Lecture, 1);
    let cosine = film_of(EstimatorKind::Cosine, 2);
    assert_blocks_agree(&lecture, &cosine, "cornell-box: lecture vs cosine");
}

/// MIS, NEE-only (`cosine`) and BSDF-only on the glossy Cornell box: a rough conductor (where
/// NEE and BSDF sampling split the work) and a glass sphere (delta: only BSDF sampling
/// reaches the light through it, and every estimator counts that light in full).
#[test]
fn glossy_cornell_box_mis_nee_only_and_bsdf_only_agree() {
    let film_of = |estimator, seed| {
        render_scene(
            "cornell-box-glossy/scene.toml",
            estimator,
            seed,
            1024,
            (32, 32),
        )
    };
    let mis = film_of(EstimatorKind::Mis, 1);
    let nee = film_of(EstimatorKind::Cosine, 2);
    let bsdf = film_of(EstimatorKind::Bsdf, 3);
    assert_blocks_agree(&mis, &nee, "mis vs cosine");
    assert_blocks_agree(&mis, &bsdf, "mis vs bsdf");
    assert_blocks_agree(&nee, &bsdf, "cosine vs bsdf");
}

/// MIS, NEE-only and BSDF-only on veach-mis, where each single strategy is heavy-tailed
/// somewhere (NEE on the sharp plates under the large lights, BSDF sampling on the rough
/// plates under the small lights). A σ-based comparison is valid only once a block holds
/// enough of the rare large samples that its sample variance stops understating the spread.
/// At 16384 spp the NEE-only block means of one block spread from 0.54 to 0.83 over eight
/// seeds while each render's own standard error said 0.046, and |z| reached 4.1–6.3 for
/// some seeds; with the two single strategies at 65536 spp the largest |z| over seed sets
/// 1–4 was 3.1 (3 pairs × 24 blocks each), as normal deviates give (VALIDATION.md,
/// "veach-mis"). MIS is not heavy-tailed there and keeps 16384 spp. 48×32 film, 8×8-pixel
/// blocks.
#[test]
fn veach_mis_mis_nee_only_and_bsdf_only_agree() {
    let film_of =
        |estimator, seed, spp| render_scene("veach-mis/scene.toml", estimator, seed, spp, (48, 32));
    let mis = film_of(EstimatorKind::Mis, 1, 16384);
    let nee = film_of(EstimatorKind::Cosine, 11, 65536);
    let bsdf = film_of(EstimatorKind::Bsdf, 21, 65536);
    assert_blocks_agree(&mis, &nee, "veach-mis: mis vs cosine");
    assert_blocks_agree(&mis, &bsdf, "veach-mis: mis vs bsdf");
    assert_blocks_agree(&nee, &bsdf, "veach-mis: cosine vs bsdf");
}
