//! `map_Kd` textures: decoded from sRGB, multiplied into Kd, looked up at the OBJ's texture
//! coordinates, and never looked up at all in a scene without textures.

mod common;

use common::{pooled_mean, scene_path};
use std::path::Path;
use wavepath::pipeline::render;
use wavepath::render::{Overrides, prepare};
use wavepath::scene::obj::decode_srgb;
use wavepath_stages::estimator::EstimatorKind;

/// A `w` × `h` 8-bit sRGB PNG, every texel `rgb`.
fn write_png(path: &Path, w: u32, h: u32, rgb: [u8; 3]) {
    let file = std::fs::File::create(path).expect("create");
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), w, h);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().expect("header");
    writer
        .write_image_data(&rgb.repeat((w * h) as usize))
        .expect("data");
}

/// A textured floor (2 triangles with texture coordinates) under a constant environment.
fn textured_floor(dir: &Path, kd: [f32; 3], texel: [u8; 3]) {
    write_png(&dir.join("tex.png"), 4, 4, texel);
    std::fs::write(
        dir.join("floor.mtl"),
        format!(
            "newmtl t\nKd {} {} {}\nmap_Kd tex.png\n",
            kd[0], kd[1], kd[2]
        ),
    )
    .expect("write");
    std::fs::write(
        dir.join("floor.obj"),
        "mtllib floor.mtl\nv -1000 0 -1000\nv 1000 0 -1000\nv 1000 0 1000\nv -1000 0 1000\n\
         vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nusemtl t\nf 1/1 4/4 3/3\nf 1/1 3/3 2/2\n",
    )
    .expect("write");
    std::fs::write(
        dir.join("scene.toml"),
        "[camera]\norigin = [0, 1, 0]\ntarget = [0, 0, 0.001]\nup = [0, 0, 1]\nvfov = 30\n[film]\nwidth = 16\nheight = 16\n\
         [environment]\nradiance = [1, 1, 1]\n[[mesh]]\nobj = \"floor.obj\"\n",
    )
    .expect("write");
}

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
/// escape stage does not run, and no path scatters at a dielectric. (The dielectric branch
/// is still a match arm in the BSDF, not compiled out: that is the performance issue's
/// specialisation.)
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
}
