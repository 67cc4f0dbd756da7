//! The command line as a newcomer uses it: render writes EXR + PNG and ends stdout with one
//! JSON summary; a bare OBJ renders with a default camera; compare measures error.

mod common;

use common::scene_path;
use std::process::Command;

fn wavepath(args: &[&str], cwd: &std::path::Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_wavepath"))
        .args(args)
        .current_dir(cwd)
        .output()
        .expect("runs")
}

/// `wavepath render` of the Cornell box at a small size, with `extra` flags, in `cwd`.
fn render_cornell(
    cwd: &std::path::Path,
    spp: &str,
    (w, h): (&str, &str),
    extra: &[&str],
) -> std::process::Output {
    let scene = scene_path("cornell-box/scene.toml");
    let mut args = vec![
        "render",
        scene.to_str().expect("utf-8"),
        "--spp",
        spp,
        "--width",
        w,
        "--height",
        h,
    ];
    args.extend_from_slice(extra);
    wavepath(&args, cwd)
}

#[test]
fn render_writes_exr_png_and_a_json_summary_named_after_the_scene_folder() {
    let dir = tempfile::tempdir().expect("tempdir");
    let o = render_cornell(dir.path(), "2", ("32", "24"), &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(dir.path().join("cornell-box.exr").is_file());
    assert!(dir.path().join("cornell-box.png").is_file());
    let stdout = String::from_utf8_lossy(&o.stdout);
    let last = stdout.lines().last().expect("a summary line");
    let summary: serde_json::Value = serde_json::from_str(last).expect("JSON");
    for key in [
        "spp",
        "seconds",
        "load_seconds",
        "write_seconds",
        "paths_per_second",
        "rays_per_second",
        "nan_or_inf_dropped",
    ] {
        assert!(summary.get(key).is_some(), "summary lacks {key}: {last}");
    }
    assert_eq!(summary["spp"], 2);
    assert_eq!(summary["nan_or_inf_dropped"], 0);

    let image =
        wavepath::image::Image::read_exr(&dir.path().join("cornell-box.exr")).expect("EXR reads");
    assert_eq!((image.width, image.height), (32, 24));
}

#[test]
fn bare_obj_renders_with_the_default_camera_and_is_named_after_the_file() {
    let dir = tempfile::tempdir().expect("tempdir");
    let obj = scene_path("cornell-box/cbox.obj");
    let o = wavepath(
        &[
            "render",
            obj.to_str().expect("utf-8"),
            "--spp",
            "1",
            "--width",
            "16",
            "--height",
            "16",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let image = wavepath::image::Image::read_exr(&dir.path().join("cbox.exr")).expect("EXR reads");
    assert!(
        image.mean().iter().all(|&m| m > 0.0),
        "the framed box is visible and lit"
    );
}

#[test]
fn compare_reports_zero_error_against_itself() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scene = scene_path("cornell-box/scene.toml");
    let out = dir.path().join("a.exr");
    let o = wavepath(
        &[
            "render",
            scene.to_str().expect("utf-8"),
            "--spp",
            "1",
            "--width",
            "8",
            "--height",
            "8",
            "--out",
            out.to_str().expect("utf-8"),
        ],
        dir.path(),
    );
    assert!(o.status.success());
    let o = wavepath(&["compare", "a.exr", "a.exr", "--json"], dir.path());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON");
    assert_eq!(v["all"]["rmse"], 0.0);
    assert_eq!(v["all"]["relmse"], 0.0);
}

#[test]
fn help_explains_every_render_flag() {
    let o = wavepath(&["render", "--help"], std::path::Path::new("."));
    let help = String::from_utf8_lossy(&o.stdout);
    for flag in [
        "--spp",
        "--seed",
        "--threads",
        "--out",
        "--estimator",
        "--width",
        "--height",
        "--profile",
        "--stats",
        "--pipeline",
        "--no-specialize",
        "--max-depth",
        "--branching",
        "--sample-range",
        "--sampler",
        "--reference",
    ] {
        assert!(help.contains(flag), "--help lacks {flag}");
    }
}

#[test]
fn stats_json_lists_stages_and_what_the_scene_left_out() {
    let dir = tempfile::tempdir().expect("tempdir");
    let o = render_cornell(dir.path(), "2", ("16", "16"), &["--stats", "s.json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stats: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("s.json")).expect("written"))
            .expect("JSON");
    let names: Vec<&str> = stats["stages"]
        .as_array()
        .expect("stages")
        .iter()
        .filter_map(|s| s["name"].as_str())
        .collect();
    // The batch's last few paths go through the per-path loop (`pipeline::tail_paths`).
    assert_eq!(
        names,
        [
            "generate",
            "intersect",
            "shade",
            "occlude",
            "compact",
            "accumulate",
            "path loop"
        ]
    );
    for s in stats["stages"].as_array().expect("stages") {
        for key in ["calls", "items_in", "items_out", "seconds", "bytes"] {
            assert!(s.get(key).is_some(), "stage lacks {key}");
        }
    }
    assert_eq!(
        stats["stages"][0]["items_in"],
        16 * 16 * 2,
        "generate takes one item per path"
    );
    let left: Vec<&str> = stats["left_out"]
        .as_array()
        .expect("left_out")
        .iter()
        .filter_map(|l| l["stage"].as_str())
        .collect();
    assert!(
        left.contains(&"escape") && left.contains(&"shade: texture lookups"),
        "{left:?}"
    );
    assert!(
        !left.contains(&"shade: NEE of diffuse vertices in 8 lanes")
            && !left.contains(&"shade: continuations of diffuse vertices in 8 lanes"),
        "the diffuse Cornell box runs NEE and continuations in lanes: {left:?}"
    );
    assert!(
        left.contains(&"shade: one vertex at a time")
            && !left.contains(&"shade: the whole stage 8 vertices at a time (all-diffuse scenes)"),
        "the diffuse Cornell box shades eight vertices at a time: {left:?}"
    );
    assert_eq!(stats["paths"], 16 * 16 * 2);
}

/// `--sample-range A..B` renders sample indices A..B of every pixel: 0..8 is `--spp 8`
/// byte for byte, 8..16 is another, independent image, and empty or doubly given ranges are
/// refused.
#[test]
fn sample_range_renders_those_sample_indices() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scene = scene_path("cornell-box/scene.toml");
    let scene = scene.to_str().expect("utf-8");
    let run = |range: &[&str], out: &str| {
        let mut args = vec![
            "render", scene, "--width", "16", "--height", "16", "--out", out,
        ];
        args.extend_from_slice(range);
        wavepath(&args, dir.path())
    };
    for (flags, out) in [
        (&["--spp", "8"][..], "whole.exr"),
        (&["--sample-range", "0..8"][..], "first.exr"),
        (&["--sample-range", "8..16"][..], "second.exr"),
    ] {
        let o = run(flags, out);
        assert!(
            o.status.success(),
            "{flags:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    let read = |name: &str| std::fs::read(dir.path().join(name)).expect("the EXR exists");
    assert_eq!(read("whole.exr"), read("first.exr"), "0..8 is --spp 8");
    assert_ne!(
        read("first.exr"),
        read("second.exr"),
        "8..16 is other samples"
    );
    for flags in [
        &["--sample-range", "8..8"][..],
        &["--sample-range", "9..3"][..],
        &["--sample-range", "0..4", "--spp", "4"][..],
    ] {
        let o = run(flags, "refused.exr");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            !o.status.success() && !err.contains("panicked"),
            "{flags:?}: {err}"
        );
    }
}

/// No output replaces a file the command reads, and the refusal comes before any work: the
/// render's `--out` over its `--reference`, the PNG beside `--out` over the scene's
/// texture, `--checkpoint` over the scene file, a merge's `--out` over one of its parts.
/// Each is an error naming the flag, and the input keeps its bytes.
#[test]
fn outputs_that_would_overwrite_an_input_are_refused_and_the_input_kept() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    assert!(
        render_cornell(d, "1", ("8", "8"), &["--out", "ref.exr"])
            .status
            .success()
    );
    let reference = std::fs::read(d.join("ref.exr")).expect("reads");
    let refused = |o: std::process::Output, flag: &str, file: &std::path::Path, before: &[u8]| {
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            !o.status.success() && err.contains(flag) && !err.contains("panicked"),
            "{flag}: {err}"
        );
        assert_eq!(
            std::fs::read(file).expect("reads"),
            before,
            "{flag}: input kept"
        );
    };
    let o = render_cornell(
        d,
        "1",
        ("8", "8"),
        &["--out", "ref.exr", "--reference", "ref.exr"],
    );
    refused(o, "--out", &d.join("ref.exr"), &reference);
    let o = wavepath(&["merge", "ref.exr", "--out", "ref.exr"], d);
    refused(o, "--out", &d.join("ref.exr"), &reference);

    common::textured_floor(d, [0.5, 0.5, 0.5], [200, 100, 50]);
    let texture = std::fs::read(d.join("tex.png")).expect("reads");
    let scene_file = std::fs::read(d.join("scene.toml")).expect("reads");
    let o = wavepath(
        &["render", "scene.toml", "--spp", "1", "--out", "tex.exr"],
        d,
    );
    refused(o, "PNG beside --out", &d.join("tex.png"), &texture);
    let o = wavepath(
        &[
            "render",
            "scene.toml",
            "--spp",
            "1",
            "--checkpoint",
            "scene.toml",
        ],
        d,
    );
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(!o.status.success() && !err.contains("panicked"), "{err}");
    assert_eq!(
        std::fs::read(d.join("scene.toml")).expect("reads"),
        scene_file
    );
}

/// A folder where an output file should go is found before the render, not after it.
#[test]
fn a_folder_at_an_output_path_is_refused_before_rendering() {
    let dir = tempfile::tempdir().expect("tempdir");
    std::fs::create_dir(dir.path().join("out.exr")).expect("mkdir");
    std::fs::create_dir(dir.path().join("stats.json")).expect("mkdir");
    for extra in [
        &["--out", "out.exr"][..],
        &["--out", "image.exr", "--stats", "stats.json"][..],
    ] {
        let o = render_cornell(dir.path(), "1", ("8", "8"), extra);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            !o.status.success() && err.contains("is a folder") && !err.contains("panicked"),
            "{extra:?}: {err}"
        );
        assert!(
            o.stdout.is_empty(),
            "{extra:?}: refused before the render's summary"
        );
    }
}

/// An OBJ whose `usemtl` names a material its MTL library lacks (here after a mangled
/// `newmtl`) would shade grey without a word: it is refused, naming the file, the line and
/// the materials the library does define.
#[test]
fn a_usemtl_of_an_undefined_material_is_refused_with_its_line() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    std::fs::write(
        d.join("m.mtl"),
        "newmtl white\nKd 0.8 0.8 0.8\nnewmt light\nKe 10 10 10\n",
    )
    .expect("write");
    std::fs::write(
        d.join("m.obj"),
        "mtllib m.mtl\nv -1 0 -1\nv 1 0 -1\nv 0 0 1\nv -1 1 -1\nv 1 1 -1\nv 0 1 1\n\
         usemtl white\nf 1 2 3\nusemtl light\nf 4 6 5\n",
    )
    .expect("write");
    let o = wavepath(
        &[
            "render", "m.obj", "--spp", "1", "--width", "8", "--height", "8",
        ],
        d,
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success()
            && err.contains("m.obj:10")
            && err.contains("usemtl light")
            && err.contains("white")
            && !err.contains("panicked"),
        "{err}"
    );
}
