//! The per-path loop (`--pipeline megakernel`) and the general kernels (`--no-specialize`)
//! are oracles for the wavefront: each makes the same calls per path on the same random
//! numbers, so the films must be equal bit for bit, for every estimator and every feature
//! set (diffuse only; glass, metal and vertex normals; an environment; textures).

mod common;

use common::{row_major_sums, scene_path, textured_floor};
use glam::Vec3;
use std::path::Path;
use wavepath::pipeline::{PipelineKind, render};
use wavepath::prepare::{Overrides, prepare};
use wavepath::procedural::{ObjOptions, icosphere, write_obj};
use wavepath::profile::Stage;
use wavepath_stages::accel::tracer::BvhKind;
use wavepath_stages::estimator::EstimatorKind;
use wavepath_stages::features::SceneFeatures;
use wavepath_stages::kernels;
use wavepath_stages::material::bsdf::kinds;

type Sums = Vec<([f64; 3], [f64; 3], u32)>;

fn render_with(
    scene: &Path,
    estimator: EstimatorKind,
    pipeline: PipelineKind,
    specialize: bool,
    max_depth: Option<u32>,
) -> (Sums, SceneFeatures) {
    let overrides = Overrides {
        spp: Some(3),
        width: Some(20),
        height: Some(16),
        threads: Some(2),
        estimator: Some(estimator),
        pipeline: Some(pipeline),
        specialize: Some(specialize),
        max_depth,
        ..Default::default()
    };
    film_of(scene, &overrides)
}

/// The film's per-pixel sums of `scene` rendered with `overrides`, and the scene's features.
fn film_of(scene: &Path, overrides: &Overrides) -> (Sums, SceneFeatures) {
    let prepared = prepare(scene, overrides, |_| {}).expect("scene loads");
    let out = render(&prepared.world, &prepared.settings, |_| {}).expect("renders");
    (
        row_major_sums(&out.film),
        SceneFeatures::of(&prepared.world),
    )
}

/// Renders `scene` every way and checks that all films equal the specialised wavefront's.
fn assert_pipelines_agree(scene: &Path, max_depth: Option<u32>) -> SceneFeatures {
    let mut features = None;
    // `direct` is one vertex deep whatever the cap; `branching` runs on the wavefront only.
    let estimators = EstimatorKind::SINGLE_PATH
        .into_iter()
        .filter(|e| !(*e == EstimatorKind::Direct && max_depth.is_some()));
    for estimator in estimators {
        let (wavefront, f) =
            render_with(scene, estimator, PipelineKind::Wavefront, true, max_depth);
        features = Some(f);
        for (pipeline, specialize) in [
            (PipelineKind::Wavefront, false),
            (PipelineKind::Megakernel, true),
            (PipelineKind::Megakernel, false),
        ] {
            let (other, _) = render_with(scene, estimator, pipeline, specialize, max_depth);
            assert!(
                other == wavefront,
                "{} with {} (specialised: {specialize}) differs from the wavefront on {}",
                estimator.name(),
                pipeline.name(),
                scene.display()
            );
        }
    }
    features.expect("at least one estimator")
}

#[test]
fn megakernel_and_general_kernels_match_the_wavefront_on_the_diffuse_cornell_box() {
    let features = assert_pipelines_agree(&scene_path("cornell-box/scene.toml"), None);
    assert_eq!(features.kind_mask(), kinds::LAMBERTIAN);
}

/// The branching estimator's children share their camera sample's radiance slot, so the
/// order in which a wave's shadow rays are queued is part of the film's bits. On the glossy
/// box the diffuse vertices' NEE runs in lanes and the conductor's is scalar; siblings that
/// hit one of each must still have their light added in the order the general kernels
/// (all NEE scalar, in queue order) add it.
#[test]
fn branching_keeps_the_shadow_order_with_diffuse_nee_in_lanes_beside_metal() {
    let scene = scene_path("cornell-box-glossy/scene.toml");
    let branching = |specialize| Overrides {
        spp: Some(2),
        width: Some(24),
        height: Some(20),
        threads: Some(2),
        estimator: Some(EstimatorKind::Branching),
        max_depth: Some(4),
        branching: Some(2),
        specialize: Some(specialize),
        ..Default::default()
    };
    let (lanes, features) = film_of(&scene, &branching(true));
    let (scalar, _) = film_of(&scene, &branching(false));
    assert!(
        kinds::has(features.kinds, kinds::LAMBERTIAN)
            && kinds::has(features.kinds, kinds::CONDUCTOR)
    );
    assert!(
        lanes == scalar,
        "the specialised wavefront's film differs from the general one's"
    );
}

#[test]
fn megakernel_and_general_kernels_match_the_wavefront_with_glass_and_metal() {
    let features = assert_pipelines_agree(&scene_path("cornell-box-glossy/scene.toml"), None);
    assert!(kinds::has(features.kinds, kinds::DIELECTRIC));
    assert!(kinds::has(features.kinds, kinds::CONDUCTOR));
    assert_eq!(features.kind_mask(), kinds::ALL);
    // The specialised wavefront compared above shaded the diffuse vertices in lanes and
    // the glass and metal ones one at a time.
    let lanes = kernels::diffuse_lanes(
        features.kind_mask(),
        features.smooth,
        features.environment,
        features.textures,
        false,
    );
    assert_eq!(lanes, kernels::DiffuseLanes::BesideOthers);
}

/// The glossy box with its glass sphere smooth-shaded from vertex normals.
#[test]
fn megakernel_and_general_kernels_match_the_wavefront_with_vertex_normals() {
    let dir = tempfile::tempdir().expect("tempdir");
    let source = scene_path("cornell-box-glossy");
    for file in ["scene.toml", "cbox-glossy.obj", "cornell-box-glossy.mtl"] {
        std::fs::copy(source.join(file), dir.path().join(file)).expect("copy");
    }
    let centre = Vec3::new(-0.42, -0.69, 0.5);
    let sphere: Vec<[Vec3; 3]> = icosphere(2)
        .into_iter()
        .map(|t| t.map(|p| centre + 0.3 * p))
        .collect();
    let options = ObjOptions {
        mtllib: Some("cornell-box-glossy.mtl".into()),
        material: Some("glass".into()),
        smooth_about: Some(centre),
    };
    let mut obj = Vec::new();
    write_obj(&sphere, &options, &mut obj).expect("OBJ");
    std::fs::write(dir.path().join("sphere.obj"), obj).expect("write");
    let features = assert_pipelines_agree(&dir.path().join("scene.toml"), None);
    assert!(features.smooth);
}

#[test]
fn megakernel_and_general_kernels_match_the_wavefront_under_an_environment() {
    let features = assert_pipelines_agree(&scene_path("furnace-sphere/scene.toml"), None);
    assert!(features.environment);
}

#[test]
fn megakernel_and_general_kernels_match_the_wavefront_with_textures() {
    let dir = tempfile::tempdir().expect("tempdir");
    textured_floor(dir.path(), [0.9, 0.5, 1.0], [128, 64, 200]);
    let features = assert_pipelines_agree(&dir.path().join("scene.toml"), None);
    assert!(features.textures && features.environment);
}

#[test]
fn megakernel_matches_the_wavefront_with_a_depth_cap() {
    assert_pipelines_agree(&scene_path("cornell-box/scene.toml"), Some(2));
}

#[test]
fn the_per_path_loop_refuses_obvhs_trees_when_prepared_and_when_rendered() {
    let scene = scene_path("cornell-box/scene.toml");
    for bvh in [BvhKind::Cwbvh, BvhKind::Binary] {
        let overrides = Overrides {
            spp: Some(1),
            width: Some(8),
            height: Some(8),
            bvh: Some(bvh),
            pipeline: Some(PipelineKind::Megakernel),
            ..Default::default()
        };
        let Err(refused) = prepare(&scene, &overrides, |_| {}) else {
            panic!("{bvh:?}: the per-path loop was prepared");
        };
        assert!(refused.to_string().contains("BVH8"), "{bvh:?}: {refused}");
        // A caller that sets the pipeline after preparing is refused by the render itself.
        let wavefront = Overrides {
            pipeline: Some(PipelineKind::Wavefront),
            ..overrides
        };
        let mut prepared = prepare(&scene, &wavefront, |_| {}).expect("scene loads");
        prepared.settings.pipeline = PipelineKind::Megakernel;
        let Err(refused) = render(&prepared.world, &prepared.settings, |_| {}) else {
            panic!("{bvh:?}: the per-path loop rendered");
        };
        assert!(refused.to_string().contains("BVH8"), "{bvh:?}: {refused}");
    }
}

#[test]
fn the_wavefront_ends_batches_in_the_per_path_loop_on_the_bvh8_only() {
    let scene = scene_path("cornell-box/scene.toml");
    for bvh in [BvhKind::Bvh8, BvhKind::Cwbvh, BvhKind::Binary] {
        let overrides = Overrides {
            spp: Some(2),
            width: Some(20),
            height: Some(16),
            bvh: Some(bvh),
            ..Default::default()
        };
        let prepared = prepare(&scene, &overrides, |_| {}).expect("scene loads");
        let out = render(&prepared.world, &prepared.settings, |_| {}).expect("renders");
        assert_eq!(out.paths, 20 * 16 * 2);
        let handed_over = out.profile.get(Stage::PathLoop).items_in;
        if bvh == BvhKind::Bvh8 {
            assert!(
                handed_over > 0,
                "the batches' last paths go to the per-path loop"
            );
        } else {
            assert_eq!(
                handed_over, 0,
                "{bvh:?}: the per-path loop traces the BVH8 only"
            );
        }
    }
}

#[test]
fn rays_in_lanes_give_the_bvh8s_image_bit_for_bit() {
    let scene = scene_path("cornell-box/scene.toml");
    let film = |ray_lanes: bool| {
        let overrides = Overrides {
            spp: Some(4),
            width: Some(48),
            height: Some(48),
            threads: Some(2),
            ray_lanes: Some(ray_lanes),
            ..Default::default()
        };
        let prepared = prepare(&scene, &overrides, |_| {}).expect("scene loads");
        let in_lanes = prepared.world.tracer.all_triangles.is_some();
        let out = render(&prepared.world, &prepared.settings, |_| {}).expect("renders");
        (row_major_sums(&out.film), in_lanes)
    };
    let (with_lanes, used) = film(true);
    let (through_bvh, unused) = film(false);
    assert!(!unused, "--no-ray-lanes traces the BVH");
    let avx512 = cfg!(target_arch = "x86_64") && has_avx512();
    assert_eq!(
        used, avx512,
        "the Cornell box's 36 triangles go in lanes on AVX-512"
    );
    if !avx512 {
        eprintln!("no AVX-512 on this CPU: both films come from the BVH");
    }
    assert!(with_lanes == through_bvh, "the films differ");
}

/// Whether this CPU has AVX-512F, which rays in lanes need.
fn has_avx512() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx512f")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}
