//! `map_Kd` textures: decoded from sRGB, multiplied into Kd, looked up at the OBJ's texture
//! coordinates, and never looked up at all in a scene without textures.

mod common;

use common::{pooled_mean, scene_path, textured_floor};
use wavepath::pipeline::render;
use wavepath::prepare::{Overrides, prepare};
use wavepath::scene::obj::decode_srgb;
use wavepath_stages::estimator::EstimatorKind;

/// Under a constant environment L, a Lambertian plane's radiance is ρ·L; here ρ = Kd × the
/// texel decoded from sRGB.
#[test]
fn uniform_texture_under_a_constant_sky_gives_kd_times_the_decoded_texel() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (kd, texel) = ([0.9f32, 0.5, 1.0], [128u8, 64, 200]);
    textured_floor(dir.path(), kd, texel);
    let overrides = Overrides {
        spp: Some(256),
        threads: Some(2),
        estimator: Some(EstimatorKind::Mis),
        ..Default::default()
    };
    let prepared = prepare(&dir.path().join("scene.toml"), &overrides, |_| {}).expect("loads");
    assert!(
        prepared.world.texcoords.is_some(),
        "a textured scene carries texture coordinates"
    );
    let out = render(&prepared.world, &prepared.settings, |_| {}).expect("renders");
    assert!(out.profile.texture_lookups > 0);
    let (mean, se) = pooled_mean(&out.film);
    for c in 0..3 {
        let expected = f64::from(kd[c] * decode_srgb(f32::from(texel[c]) / 255.0));
        let z = (mean[c] - expected) / se[c];
        eprintln!(
            "channel {c}: {:.5} ± {:.1e}, expected {expected:.5}, z {z:+.2}",
            mean[c], se[c]
        );
        assert!(z.abs() < 4.0, "channel {c}: {} vs {expected}", mean[c]);
    }
}

#[test]
fn loader_reads_texture_coordinates_and_map_kd() {
    let dir = tempfile::tempdir().expect("tempdir");
    textured_floor(dir.path(), [1.0; 3], [10, 20, 30]);
    let mesh = wavepath::scene::obj::load(&dir.path().join("floor.obj"), 0, 0).expect("loads");
    assert_eq!(mesh.textures.len(), 1);
    assert_eq!(mesh.materials[0].texture, Some(0));
    let uvs = mesh.triangles[0].uvs.expect("texture coordinates kept");
    assert_eq!(uvs[0], glam::Vec2::ZERO);
    assert_eq!(uvs[1], glam::Vec2::new(0.0, 1.0));
}

#[test]
fn missing_texture_warns_and_renders_untextured() {
    let dir = tempfile::tempdir().expect("tempdir");
    textured_floor(dir.path(), [1.0; 3], [10, 20, 30]);
    std::fs::remove_file(dir.path().join("tex.png")).expect("remove");
    let mut warnings = Vec::new();
    let prepared = prepare(&dir.path().join("scene.toml"), &Overrides::default(), |w| {
        warnings.push(w.to_string())
    })
    .expect("loads");
    assert!(
        warnings
            .iter()
            .any(|w| w.contains("tex.png") && w.contains("untextured")),
        "{warnings:?}"
    );
    assert!(
        prepared.world.texcoords.is_none(),
        "no texture left, so no texture coordinates kept"
    );
}

/// The Cornell box has no textures, environment or glass: no texture coordinates are kept
/// and the shade kernel that runs has the lookup compiled out (the counter confirms it), the
/// escape stage does not run, and no path scatters at a dielectric: the kernels run are
/// compiled for diffuse materials only, so the dielectric code is not in them.
#[test]
fn a_scene_without_textures_environment_or_glass_runs_none_of_them() {
    let overrides = Overrides {
        spp: Some(4),
        width: Some(32),
        height: Some(32),
        ..Default::default()
    };
    let prepared =
        prepare(&scene_path("cornell-box/scene.toml"), &overrides, |_| {}).expect("loads");
    assert!(prepared.world.texcoords.is_none() && prepared.world.textures.is_empty());
    let out = render(&prepared.world, &prepared.settings, |_| {}).expect("renders");
    assert_eq!(out.profile.texture_lookups, 0);
    assert_eq!(
        out.profile.get(wavepath::profile::Stage::Escape).calls,
        0,
        "no environment, no escape stage"
    );
    assert_eq!(out.profile.dielectric_events, 0);
    let features = wavepath_stages::features::SceneFeatures::of(&prepared.world);
    assert_eq!(
        features.kind_mask(),
        wavepath_stages::material::bsdf::kinds::LAMBERTIAN,
        "the kernels are compiled for diffuse materials only"
    );
    assert!(!features.environment && !features.textures);
}
