//! Memory that does not grow with the work: a merge needs the memory of one film whatever
//! the number of its parts, and resuming a checkpoint no more than rendering. Each is the
//! peak resident set of the real binary, run as a separate process (`wait4`'s rusage).
//!
//! The bounds separate the two ways of doing it rather than fix a size: holding every part
//! (or a decoded checkpoint beside the film) costs at least one more film, 148 bytes per
//! pixel, per part; reading a file a scan-line block at a time costs one block. Half a film
//! of slack lies between the two.
#![cfg(target_os = "linux")]

mod common;

use common::scene_path;
use std::path::Path;
use std::process::{Command, Stdio};

const SIDE: u32 = 384;
/// The bytes of a film of SIDE × SIDE pixels: three exact sums of 40 bytes, three f64 second
/// moments and a count per pixel.
const FILM_BYTES: u64 = (SIDE * SIDE) as u64 * 148;

/// Runs wavepath with `args` in `cwd`; returns its peak resident set in bytes and what it
/// said on stderr (a few lines: the pipe holds them until it is read), after checking that
/// it succeeded.
// The child is reaped by `wait4`, which std's `wait` would then fail to find.
#[allow(clippy::zombie_processes)]
fn peak_rss(args: &[&str], cwd: &Path) -> (u64, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_wavepath"))
        .args(args)
        .current_dir(cwd)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("starts");
    let mut status = 0;
    // SAFETY: an all-zero `rusage` is a valid value of this plain C struct.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: `child` is our own child, not yet waited for; both pointers are valid for
    // the call.
    let pid = unsafe { libc::wait4(child.id() as libc::pid_t, &mut status, 0, &mut usage) };
    assert_eq!(pid, child.id() as libc::pid_t, "wait4");
    assert!(
        libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0,
        "wavepath {args:?} failed ({status})"
    );
    let mut said = String::new();
    if let Some(mut stderr) = child.stderr.take() {
        std::io::Read::read_to_string(&mut stderr, &mut said).expect("reads stderr");
    }
    // ru_maxrss is in KiB on Linux.
    (usage.ru_maxrss as u64 * 1024, said)
}

/// The arguments of a SIDE × SIDE render of the Cornell box to `out`, one thread.
fn render<'a>(scene: &'a str, out: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut args = vec![
        "render",
        scene,
        "--width",
        "384",
        "--height",
        "384",
        "--threads",
        "1",
        "--out",
        out,
    ];
    args.extend_from_slice(extra);
    args
}

#[test]
fn a_merge_of_many_parts_needs_the_memory_of_one_film() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scene = scene_path("cornell-box/scene.toml");
    let scene = scene.to_str().expect("utf-8");
    const PARTS: usize = 12;
    let names: Vec<(String, String)> = (0..PARTS)
        .map(|i| (format!("part-{i:02}.exr"), format!("{i}..{}", i + 1)))
        .collect();
    for (out, range) in &names {
        peak_rss(&render(scene, out, &["--sample-range", range]), dir.path());
    }
    let merge = |count: usize, out: &str| {
        let mut args = vec!["merge"];
        args.extend(names[..count].iter().map(|(name, _)| name.as_str()));
        args.extend(["--out", out]);
        peak_rss(&args, dir.path()).0
    };
    let two = merge(2, "two.exr");
    let all = merge(PARTS, "all.exr");
    eprintln!("merge peak RSS: 2 parts {two} B, {PARTS} parts {all} B; a film {FILM_BYTES} B");
    assert!(
        all <= two + FILM_BYTES / 2,
        "{PARTS} parts took {all} bytes, 2 parts {two}: more than half a film ({FILM_BYTES}) apart"
    );
}

#[test]
fn resuming_a_checkpoint_needs_no_more_memory_than_rendering() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scene = scene_path("cornell-box/scene.toml");
    let scene = scene.to_str().expect("utf-8");
    let checkpointed = ["--checkpoint", "ck.exr", "--resume"];
    let mut first = render(scene, "out.exr", &["--spp", "2"]);
    first.extend(checkpointed);
    let (rendering, _) = peak_rss(&first, dir.path());
    let mut again = render(scene, "out.exr", &["--spp", "4"]);
    again.extend(checkpointed);
    let (resuming, said) = peak_rss(&again, dir.path());
    assert!(said.contains("resuming from"), "{said}");
    eprintln!("peak RSS: render {rendering} B, resume {resuming} B; a film {FILM_BYTES} B");
    assert!(
        resuming <= rendering + FILM_BYTES / 2,
        "resuming took {resuming} bytes, rendering {rendering}: more than half a film \
         ({FILM_BYTES}) apart"
    );
}
