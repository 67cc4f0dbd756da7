//! The image's bits depend only on (scene, spp, seed): not on the thread count, not on the
//! batch size; one seed twice gives the same bits, two seeds different ones.

mod common;

use common::{row_major_sums, scene_path, sum_bits as bits};
use wavepath::pipeline::{film_for, render, render_samples};
use wavepath::prepare::{Overrides, prepare};
use wavepath_stages::estimator::EstimatorKind;

fn sums(
    threads: usize,
    batch: usize,
    seed: u64,
    estimator: EstimatorKind,
) -> Vec<([f64; 3], [f64; 3], u32)> {
    let overrides = Overrides {
        spp: Some(24),
        seed: Some(seed),
        width: Some(40),
        height: Some(30),
        threads: Some(threads),
        batch_paths: Some(batch),
        estimator: Some(estimator),
        ..Default::default()
    };
    let prepared =
        prepare(&scene_path("cornell-box/scene.toml"), &overrides, |_| {}).expect("scene loads");
    row_major_sums(
        &render(&prepared.world, &prepared.settings, |_| {})
            .expect("renders")
            .film,
    )
}

#[test]
fn one_and_two_threads_give_identical_pixels() {
    for e in EstimatorKind::SINGLE_PATH {
        assert_eq!(
            bits(&sums(1, 4096, 3, e)),
            bits(&sums(2, 4096, 3, e)),
            "{e:?}"
        );
    }
}

#[test]
fn batch_size_does_not_change_the_pixels() {
    let reference = bits(&sums(2, 4096, 3, EstimatorKind::Cosine));
    for batch in [1, 100, 777, 65536] {
        assert_eq!(
            bits(&sums(2, batch, 3, EstimatorKind::Cosine)),
            reference,
            "batch {batch}"
        );
    }
}

#[test]
fn same_seed_twice_is_identical_and_different_seeds_differ() {
    let a = bits(&sums(2, 4096, 9, EstimatorKind::Cosine));
    assert_eq!(a, bits(&sums(2, 4096, 9, EstimatorKind::Cosine)));
    let b = bits(&sums(2, 4096, 10, EstimatorKind::Cosine));
    let differing = a.iter().zip(&b).filter(|(x, y)| x != y).count();
    assert!(
        differing > a.len() / 2,
        "only {differing} of {} values differ",
        a.len()
    );
}

/// Rendering samples 0..5 and then 5..24 into one film gives the same bits as 0..24 at once:
/// progressive passes (`wavepath converge`) change nothing.
#[test]
fn rendering_in_two_sample_ranges_equals_one_render() {
    let overrides = Overrides {
        spp: Some(24),
        width: Some(40),
        height: Some(30),
        threads: Some(2),
        ..Default::default()
    };
    let prepared =
        prepare(&scene_path("cornell-box/scene.toml"), &overrides, |_| {}).expect("scene loads");
    let (world, settings) = (&prepared.world, &prepared.settings);
    let whole = render(world, settings, |_| {}).expect("renders").film;
    let mut split = film_for(world, settings, false);
    for range in [0..5, 5..24] {
        render_samples(world, settings, &mut split, range, |_, _| {
            std::ops::ControlFlow::Continue(())
        })
        .expect("renders");
    }
    assert_eq!(bits(&row_major_sums(&whole)), bits(&row_major_sums(&split)));
}
