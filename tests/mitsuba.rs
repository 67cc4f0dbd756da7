//! `wavepath render scene.xml`: a Mitsuba scene of its own (no `../shared` needed) renders
//! through the real binary, and a plugin wavepath does not render is refused with its place.

use std::path::Path;
use std::process::{Command, Output};
use wavepath::film::file::FilmState;

const SCENE: &str = r#"<scene version="3.0.0">
  <default name="spp" value="8"/>
  <integrator type="path"><integer name="max_depth" value="4"/></integrator>
  <sensor type="perspective">
    <float name="fov" value="60"/>
    <transform name="to_world"><lookat origin="0, 4, 6" target="0, 0, 0" up="0, 1, 0"/></transform>
    <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
    <film type="hdrfilm"><integer name="width" value="24"/><integer name="height" value="16"/>
      <rfilter type="tent"/></film>
  </sensor>
  <shape type="rectangle">
    <transform name="to_world"><rotate x="1" angle="90"/><translate y="3"/></transform>
    <emitter type="area"><rgb name="radiance" value="4"/></emitter>
  </shape>
  <shape type="cube"><bsdf type="twosided"><bsdf type="diffuse"/></bsdf></shape>
</scene>
"#;

fn render(dir: &Path, scene: &str, extra: &[&str]) -> Output {
    std::fs::write(dir.join("scene.xml"), scene).expect("writes");
    Command::new(env!("CARGO_BIN_EXE_wavepath"))
        .args(["render", "scene.xml", "--threads", "2", "--out", "out.exr"])
        .args(extra)
        .current_dir(dir)
        .output()
        .expect("runs")
}

#[test]
fn a_mitsuba_scene_renders_with_its_own_spp_size_and_defines() {
    let dir = tempfile::tempdir().expect("tempdir");
    let o = render(dir.path(), SCENE, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let film = FilmState::read(&dir.path().join("out.exr")).expect("reads");
    assert_eq!((film.width, film.height), (24, 16));
    assert_eq!(film.ranges, vec![0..8], "the sampler's sample_count");
    // A parameter from the command line wins over the scene's <default>.
    let o = render(dir.path(), SCENE, &["--define", "spp=3"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let defined = FilmState::read(&dir.path().join("out.exr")).expect("reads");
    assert_eq!(defined.ranges, vec![0..3]);
    // The light above the cube faces down onto its top, which the camera sees.
    let mean = film.mean();
    assert!(mean.pixels.iter().any(|p| p[0] > 0.0));
}

#[test]
fn a_plugin_wavepath_does_not_render_is_refused_with_its_place() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scene = SCENE.replace(
        r#"<bsdf type="diffuse"/>"#,
        r#"<bsdf type="roughplastic"/>"#,
    );
    let o = render(dir.path(), &scene, &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("scene.xml:15:") && err.contains("`roughplastic`"),
        "{err}"
    );
    assert!(!dir.path().join("out.exr").exists());
}
