//! Vertex normals: the OBJ loader reads them, and the smooth-shading kernel they select agrees
//! with flat shading where it must (every vertex normal equal to its face's normal).

mod common;

use common::{block_means, scene_path};
use wavepath::pipeline::render;
use wavepath::prepare::{Overrides, prepare};
use wavepath_stages::accel::tracer::BvhKind;
use wavepath_stages::world::{World, geometric_normal};

#[test]
fn obj_vertex_normals_are_read_and_normalised() {
    let dir = tempfile::tempdir().expect("tempdir");
    let obj = dir.path().join("n.obj");
    std::fs::write(
        &obj,
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 2\nvn 0 0 1\nvn 0 0 1\nf 1//1 2//2 3//3\n",
    )
    .expect("write");
    let mesh = wavepath::scene::obj::load(&obj, 0, 0).expect("loads");
    let normals = mesh.triangles[0].normals.expect("vertex normals kept");
    assert!(
        normals
            .iter()
            .all(|n| (n.length() - 1.0).abs() < 1e-6 && n.z > 0.99)
    );

    std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").expect("write");
    assert!(
        wavepath::scene::obj::load(&obj, 0, 0)
            .expect("loads")
            .triangles[0]
            .normals
            .is_none()
    );
}

#[test]
fn smooth_shading_with_face_normals_agrees_with_flat_shading() {
    let overrides = Overrides {
        spp: Some(256),
        width: Some(32),
        height: Some(32),
        threads: Some(2),
        ..Default::default()
    };
    let flat = prepare(&scene_path("cornell-box/scene.toml"), &overrides, |_| {}).expect("loads");
    let mut input = flat.scene.input.clone();
    for t in &mut input.triangles {
        t.normals = Some([geometric_normal(t.positions); 3]);
    }
    let smooth_world = World::build(&input, flat.world.camera, BvhKind::Bvh8).expect("builds");
    assert!(
        smooth_world.shading_normals.is_some(),
        "the smooth kernel is the one under test"
    );

    let flat_film = render(&flat.world, &flat.settings, |_| {})
        .expect("renders")
        .film;
    let settings = wavepath::pipeline::RenderSettings {
        seed: 77,
        ..flat.settings
    };
    let smooth_film = render(&smooth_world, &settings, |_| {})
        .expect("renders")
        .film;
    // 16 blocks × 3 channels at 4σ: under agreement any exceedance has probability ≈ 0.3 %.
    for (block, ((ma, sa), (mb, sb))) in block_means(&flat_film, 8)
        .iter()
        .zip(&block_means(&smooth_film, 8))
        .enumerate()
    {
        for c in 0..3 {
            let se = (sa[c] * sa[c] + sb[c] * sb[c]).sqrt();
            let z = (ma[c] - mb[c]) / se;
            assert!(
                z.abs() < 4.0,
                "block {block} channel {c}: flat {} smooth {} (z {z:.2})",
                ma[c],
                mb[c]
            );
        }
    }
}
