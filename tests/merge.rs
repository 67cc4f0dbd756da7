//! Splitting a render across machines: shards rendered by separate processes with
//! `--sample-range` and added by `wavepath merge` equal one process rendering every sample.
//! The mean and count layers and the exact sums are bit-identical; the f64 second moments
//! agree to the bound f64 summation guarantees (src/merge.rs says why not to the bit).

mod common;

use common::scene_path;
use std::path::Path;
use std::process::{Command, Output, Stdio};
use wavepath::film::file::FilmState;

fn wavepath(args: &[&str], cwd: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_wavepath"))
        .args(args)
        .current_dir(cwd)
        .output()
        .expect("runs")
}

fn render_args<'a>(scene: &'a str, out: &'a str, range: &'a str) -> Vec<&'a str> {
    vec![
        "render",
        scene,
        "--width",
        "24",
        "--height",
        "20",
        "--threads",
        "1",
        "--sample-range",
        range,
        "--out",
        out,
    ]
}

fn assert_ok(o: &Output, what: &str) {
    assert!(
        o.status.success(),
        "{what}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn shards_from_separate_processes_merge_to_the_single_process_render() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scene = scene_path("cornell-box-glossy/scene.toml");
    let scene = scene.to_str().expect("utf-8");
    // Uneven shards that cut through the renderer's 16-sample passes, run at the same time
    // as a cluster's array job would.
    let shards = [("0..5", "a.exr"), ("5..21", "b.exr"), ("21..40", "c.exr")];
    let children: Vec<_> = shards
        .iter()
        .map(|(range, out)| {
            Command::new(env!("CARGO_BIN_EXE_wavepath"))
                .args(render_args(scene, out, range))
                .current_dir(dir.path())
                .stdout(Stdio::piped())
                .stderr(Stdio::piped())
                .spawn()
                .expect("starts")
        })
        .collect();
    for (child, (range, _)) in children.into_iter().zip(&shards) {
        assert_ok(&child.wait_with_output().expect("ends"), range);
    }
    // Parts given out of order: the merge sorts them.
    assert_ok(
        &wavepath(
            &["merge", "c.exr", "a.exr", "b.exr", "--out", "merged.exr"],
            dir.path(),
        ),
        "merge",
    );
    assert_ok(
        &wavepath(&render_args(scene, "single.exr", "0..40"), dir.path()),
        "single process",
    );
    let merged = FilmState::read(&dir.path().join("merged.exr")).expect("reads");
    let single = FilmState::read(&dir.path().join("single.exr")).expect("reads");
    assert_eq!(merged.ranges, vec![0..40]);
    assert_eq!(merged.count, single.count);
    assert_eq!(merged.sum, single.sum, "the exact sums");
    assert_eq!(merged.mean(), single.mean(), "the mean layer, bit for bit");
    assert_eq!(merged.identity, single.identity);
    // Each f64 running sum of n non-negative terms is within (n − 1)·u·Σx² of the exact
    // sum (Higham, Accuracy and Stability, eq. 4.4), u = 2^-53; so the two are within twice
    // that of each other.
    let mut differing = 0;
    for p in 0..single.count.len() {
        let n = f64::from(single.count[p]);
        for c in 0..3 {
            let (a, b) = (merged.sum_sq[p][c], single.sum_sq[p][c]);
            let bound = 2.0 * (n - 1.0) * f64::EPSILON / 2.0 * b;
            assert!((a - b).abs() <= bound, "pixel {p} channel {c}: {a} vs {b}");
            differing += usize::from(a != b);
        }
    }
    eprintln!(
        "second moments differing in their last bits: {differing} of {}",
        3 * single.count.len()
    );
}

#[test]
fn merge_refuses_overlaps_gaps_and_parts_of_other_settings() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scene = scene_path("cornell-box/scene.toml");
    let scene = scene.to_str().expect("utf-8");
    for (range, out) in [
        ("0..8", "a.exr"),
        ("4..12", "overlap.exr"),
        ("16..24", "later.exr"),
    ] {
        assert_ok(
            &wavepath(&render_args(scene, out, range), dir.path()),
            range,
        );
    }
    let mut other_seed = render_args(scene, "seed.exr", "8..16");
    other_seed.extend(["--seed", "5"]);
    assert_ok(&wavepath(&other_seed, dir.path()), "other seed");
    let mut other_size = render_args(scene, "size.exr", "8..16");
    other_size[3] = "16";
    assert_ok(&wavepath(&other_size, dir.path()), "other size");
    let glossy = scene_path("cornell-box-glossy/scene.toml");
    let other_scene = render_args(glossy.to_str().expect("utf-8"), "scene.exr", "8..16");
    assert_ok(&wavepath(&other_scene, dir.path()), "other scene");
    std::fs::write(dir.path().join("plain.exr"), b"not an EXR").expect("writes");

    for (parts, expected) in [
        (&["a.exr", "overlap.exr"][..], "overlap"),
        (
            &["a.exr", "later.exr"][..],
            "no part holds sample indices 8..16",
        ),
        (&["a.exr", "seed.exr"][..], "seed"),
        (&["a.exr", "scene.exr"][..], "scene_hash"),
        (&["a.exr", "size.exr"][..], "16x20"),
        (&["a.exr", "plain.exr"][..], "plain.exr"),
        (&["a.exr", "missing.exr"][..], "missing.exr"),
    ] {
        let mut args = vec!["merge"];
        args.extend_from_slice(parts);
        args.extend(["--out", "refused.exr"]);
        let o = wavepath(&args, dir.path());
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            !o.status.success() && err.contains(expected) && !err.contains("panicked"),
            "{parts:?}: expected an error about {expected}: {err}"
        );
        assert!(!dir.path().join("refused.exr").exists());
    }
    // With --allow-gaps the result says exactly which samples it holds.
    assert_ok(
        &wavepath(
            &[
                "merge",
                "a.exr",
                "later.exr",
                "--allow-gaps",
                "--out",
                "gappy.exr",
            ],
            dir.path(),
        ),
        "allow gaps",
    );
    let gappy = FilmState::read(&dir.path().join("gappy.exr")).expect("reads");
    assert_eq!(gappy.ranges, vec![0..8, 16..24]);
    assert_eq!(gappy.spp(), 16);
    assert!(gappy.count.iter().all(|&c| c == 16));
}
