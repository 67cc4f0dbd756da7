//! `lecture` and `cosine` are two estimators of one integral: on the Cornell box their
//! images must agree within their combined standard error, block by block.

mod common;

use common::{block_means, scene_path};
use wavepath::pipeline::render;
use wavepath::render::{Overrides, prepare};
use wavepath_stages::estimator::EstimatorKind;

#[test]
fn cornell_box_lecture_and_cosine_agree_within_combined_standard_error() {
    let film_of = |estimator, seed| {
        let overrides = Overrides {
            spp: Some(512),
            seed: Some(seed),
            width: Some(32),
            height: Some(32),
            threads: Some(2),
            estimator: Some(estimator),
            ..Default::default()
        };
        let prepared = prepare(&scene_path("cornell-box/scene.toml"), &overrides, |_| {})
            .expect("scene loads");
        render(&prepared.world, &prepared.settings, |_| {})
            .expect("renders")
            .film
    };
    let lecture = block_means(&film_of(EstimatorKind::Lecture, 1), 8);
    let cosine = block_means(&film_of(EstimatorKind::Cosine, 2), 8);
    // 16 blocks × 3 channels = 48 comparisons at 4σ: under agreement the chance that any
    // one exceeds it is about 48 × 6.3e-5 = 0.3 %.
    let mut worst = 0.0f64;
    for (block, ((ma, sa), (mb, sb))) in lecture.iter().zip(&cosine).enumerate() {
        for c in 0..3 {
            let se = (sa[c] * sa[c] + sb[c] * sb[c]).sqrt();
            assert!(se > 0.0);
            let z = (ma[c] - mb[c]) / se;
            worst = worst.max(z.abs());
            assert!(
                z.abs() < 4.0,
                "block {block} channel {c}: lecture {} vs cosine {} (se {se}, z {z:.2})",
                ma[c],
                mb[c]
            );
        }
    }
    eprintln!("largest |z| over 48 block-channel comparisons: {worst:.2}");
}
