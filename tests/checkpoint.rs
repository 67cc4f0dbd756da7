//! Long renders lose nothing: a render killed with SIGKILL at any moment resumes from its
//! last checkpoint to the bits of an uninterrupted render; SIGTERM stops one cleanly; a
//! checkpoint that is corrupted, truncated, of another scene or other settings is refused
//! with a clear error and left as it was; a write that fails (the file-size limit reached,
//! as on a full disk) ends the render with an error and keeps the last good checkpoint.
//!
//! These run the real binary as separate processes, as a batch system would.

mod common;

use common::scene_path;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};
use wavepath::film::file::FilmState;

/// 16×16 pixels × 8192 samples: about a second of rendering, so that a signal sent once
/// the first checkpoint exists lands long before the end.
const SPP: &str = "8192";

fn render_args(out: &Path, extra: &[&str]) -> Vec<String> {
    let scene = scene_path("cornell-box/scene.toml");
    let mut args: Vec<String> = [
        "render",
        scene.to_str().expect("utf-8"),
        "--width",
        "16",
        "--height",
        "16",
        "--threads",
        "2",
        "--out",
        out.to_str().expect("utf-8"),
    ]
    .map(String::from)
    .to_vec();
    args.extend(extra.iter().map(|s| s.to_string()));
    args
}

/// A render of `spp` that checkpoints to `ck` after every pass and resumes from it.
fn checkpointed_args(out: &Path, ck: &str, spp: &str) -> Vec<String> {
    render_args(
        out,
        &[
            "--spp",
            spp,
            "--checkpoint",
            ck,
            "--checkpoint-every",
            "0",
            "--resume",
        ],
    )
}

fn run(args: &[String], cwd: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_wavepath"))
        .args(args)
        .current_dir(cwd)
        .output()
        .expect("runs")
}

fn spawn(args: &[String], cwd: &Path) -> Child {
    Command::new(env!("CARGO_BIN_EXE_wavepath"))
        .args(args)
        .current_dir(cwd)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("starts")
}

fn assert_ok(o: &Output, what: &str) {
    assert!(
        o.status.success(),
        "{what}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// Waits until `path` exists (the first checkpoint is written), failing after a minute.
fn wait_for(path: &Path, child: &mut Child) {
    let start = Instant::now();
    while !path.exists() {
        if let Some(status) = child.try_wait().expect("waits") {
            panic!(
                "the render ended ({status}) before writing {}",
                path.display()
            );
        }
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "no checkpoint after a minute"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// The uninterrupted render's film, rendered once per test in `dir`.
fn uninterrupted(dir: &Path) -> FilmState {
    let out = dir.join("uninterrupted.exr");
    assert_ok(
        &run(&render_args(&out, &["--spp", SPP]), dir),
        "uninterrupted render",
    );
    FilmState::read(&out).expect("reads")
}

/// A folder holding `ck.exr`, the checkpoint of a finished `spp`-sample render (and its
/// output `out.exr`), with the checkpoint's bytes.
fn finished_checkpoint(spp: u32) -> (tempfile::TempDir, PathBuf, PathBuf, Vec<u8>) {
    let dir = tempfile::tempdir().expect("tempdir");
    let (ck, out) = (dir.path().join("ck.exr"), dir.path().join("out.exr"));
    let args = render_args(
        &out,
        &[
            "--spp",
            &spp.to_string(),
            "--checkpoint",
            ck.to_str().expect("utf-8"),
        ],
    );
    assert_ok(&run(&args, dir.path()), "the checkpoint's render");
    let good = std::fs::read(&ck).expect("reads");
    (dir, ck, out, good)
}

fn held_end(state: &FilmState) -> u32 {
    assert_eq!(state.ranges.len(), 1, "{:?}", state.ranges);
    assert_eq!(state.ranges[0].start, 0);
    state.ranges[0].end
}

#[test]
fn a_render_killed_at_any_moment_resumes_to_the_uninterrupted_bits() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (out, ck) = (dir.path().join("out.exr"), dir.path().join("ck.exr"));
    let ck_arg = ck.to_str().expect("utf-8");
    let args = checkpointed_args(&out, ck_arg, SPP);
    // Checkpoints are written after every pass, so a kill often lands in the middle of a
    // write: the rename makes that harmless. Killed four times, at different moments of
    // its life (0 ms: while it is still loading or reading the checkpoint), it goes on.
    let mut killed_at = 0;
    for delay_ms in [20, 0, 7, 50] {
        let mut child = spawn(&args, dir.path());
        wait_for(&ck, &mut child);
        std::thread::sleep(Duration::from_millis(delay_ms));
        child.kill().expect("SIGKILL");
        child.wait().expect("reaped");
        let held = held_end(&FilmState::read(&ck).expect("the checkpoint is whole"));
        eprintln!("SIGKILL after {delay_ms} ms: the checkpoint holds samples 0..{held}");
        assert!(
            held >= killed_at,
            "a checkpoint went back from {killed_at} to {held}"
        );
        killed_at = held;
    }
    assert!(
        killed_at > 0 && killed_at < 8192,
        "killed at sample {killed_at}: the render was not interrupted"
    );

    let resumed = run(&args, dir.path());
    assert_ok(&resumed, "resumed render");
    let stderr = String::from_utf8_lossy(&resumed.stderr);
    assert!(stderr.contains("resuming from"), "{stderr}");
    let summary: serde_json::Value = serde_json::from_str(
        String::from_utf8_lossy(&resumed.stdout)
            .lines()
            .last()
            .expect("summary"),
    )
    .expect("JSON");
    assert_eq!(summary["resumed_from"], killed_at);

    let reference = uninterrupted(dir.path());
    assert_eq!(
        FilmState::read(&out).expect("reads"),
        reference,
        "resumed at {killed_at}: sums, second moments, counts and ranges must be the same bits"
    );
    assert_eq!(
        std::fs::read(&out).expect("reads"),
        std::fs::read(dir.path().join("uninterrupted.exr")).expect("reads"),
        "and so must the file"
    );
}

#[test]
fn sigterm_stops_cleanly_with_an_image_and_a_checkpoint_that_resumes() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (out, ck) = (dir.path().join("out.exr"), dir.path().join("ck.exr"));
    let ck_arg = ck.to_str().expect("utf-8");
    let args = checkpointed_args(&out, ck_arg, SPP);
    let mut child = spawn(&args, dir.path());
    wait_for(&ck, &mut child);
    sigterm(&child);
    let stopped = child.wait_with_output().expect("ends");
    let stderr = String::from_utf8_lossy(&stopped.stderr);
    // A stopped render tells a batch system that it did not finish: EX_TEMPFAIL.
    assert_eq!(stopped.status.code(), Some(75), "{stderr}");
    assert!(stderr.contains("stopped by a signal"), "{stderr}");
    let image = FilmState::read(&out).expect("the image of what was rendered");
    let checkpoint = FilmState::read(&ck).expect("the checkpoint");
    let stopped_at = held_end(&checkpoint);
    eprintln!("SIGTERM stopped the render at sample {stopped_at} of 8192");
    assert!(stopped_at < 8192, "the render was not stopped");
    assert_eq!(
        image, checkpoint,
        "the image holds what the checkpoint holds"
    );

    assert_ok(&run(&args, dir.path()), "resumed render");
    assert_eq!(
        FilmState::read(&out).expect("reads"),
        uninterrupted(dir.path())
    );

    // The status of a stopped render can be chosen (0 for a supervisor that restarts
    // whatever fails).
    let ck2 = dir.path().join("ck2.exr");
    let mut args = checkpointed_args(&out, ck2.to_str().expect("utf-8"), SPP);
    args.extend(["--stopped-exit-code".to_string(), "0".to_string()]);
    let mut child = spawn(&args, dir.path());
    wait_for(&ck2, &mut child);
    sigterm(&child);
    assert_eq!(child.wait().expect("ends").code(), Some(0));
}

/// Signals as supervisors send them: GNU `timeout` sends SIGTERM to the process and then
/// to its group, a user presses Ctrl-C and then asks the scheduler to cancel, a terminal
/// closes (SIGHUP). However many stop requests arrive, the render writes its image and its
/// checkpoint, and the two agree.
#[test]
fn repeated_stop_signals_still_leave_the_image_and_the_checkpoint() {
    for (name, signals) in [
        ("TERM twice", "TERM TERM"),
        ("INT then TERM", "INT TERM"),
        ("HUP", "HUP"),
    ] {
        let dir = tempfile::tempdir().expect("tempdir");
        let (out, ck) = (dir.path().join("out.exr"), dir.path().join("ck.exr"));
        let args = checkpointed_args(&out, ck.to_str().expect("utf-8"), SPP);
        let mut child = spawn(&args, dir.path());
        wait_for(&ck, &mut child);
        let kills: Vec<String> = signals
            .split(' ')
            .map(|signal| format!("kill -{signal} {}", child.id()))
            .collect();
        let status = Command::new("sh")
            .arg("-c")
            .arg(kills.join("; "))
            .status()
            .expect("sh runs");
        assert!(status.success());
        let stopped = child.wait_with_output().expect("ends");
        let stderr = String::from_utf8_lossy(&stopped.stderr);
        assert_eq!(stopped.status.code(), Some(75), "{name}: {stderr}");
        assert!(stderr.contains("stopped by a signal"), "{name}: {stderr}");
        let image = FilmState::read(&out).expect("the image of what was rendered");
        let checkpoint = FilmState::read(&ck).expect("the checkpoint");
        assert!(
            held_end(&checkpoint) < 8192,
            "{name}: the render was not stopped"
        );
        assert_eq!(
            image, checkpoint,
            "{name}: the image holds what the checkpoint holds"
        );
    }
}

fn sigterm(child: &Child) {
    // The shell's builtin `kill`, so that no procps binary is needed.
    let status = Command::new("sh")
        .arg("-c")
        .arg(format!("kill -TERM {}", child.id()))
        .status()
        .expect("sh runs");
    assert!(status.success());
}

/// Re-running a checkpointed render without `--resume` would replace its checkpoint after
/// one interval: it is refused, saying how to continue, and the checkpoint keeps its bytes;
/// `--restart` starts over on purpose.
#[test]
fn a_checkpoint_is_not_replaced_unless_asked() {
    let (dir, ck, out, good) = finished_checkpoint(32);
    let ck_arg = ck.to_str().expect("utf-8");
    for spp in ["32", "64"] {
        let o = run(
            &render_args(&out, &["--spp", spp, "--checkpoint", ck_arg]),
            dir.path(),
        );
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            !o.status.success() && err.contains("--resume") && err.contains("--restart"),
            "{spp} spp: {err}"
        );
        assert_eq!(std::fs::read(&ck).expect("reads"), good, "{spp} spp: kept");
    }
    let other = run(
        &render_args(
            &out,
            &["--spp", "32", "--seed", "3", "--checkpoint", ck_arg],
        ),
        dir.path(),
    );
    let err = String::from_utf8_lossy(&other.stderr);
    assert!(
        !other.status.success() && err.contains("not a checkpoint this render can continue"),
        "{err}"
    );
    assert_eq!(
        std::fs::read(&ck).expect("reads"),
        good,
        "another render's: kept"
    );
    let restarted = run(
        &render_args(&out, &["--spp", "16", "--checkpoint", ck_arg, "--restart"]),
        dir.path(),
    );
    assert_ok(&restarted, "--restart");
    assert_eq!(
        held_end(&FilmState::read(&ck).expect("reads")),
        16,
        "replaced on purpose"
    );
}

#[test]
fn resume_refuses_checkpoints_of_other_scenes_settings_or_ranges_and_keeps_them() {
    let (dir, ck, out, good) = finished_checkpoint(32);
    let ck_arg = ck.to_str().expect("utf-8");
    let refused = |extra: &[&str], expected: &str| {
        let mut flags = vec!["--checkpoint", ck_arg, "--resume"];
        flags.extend_from_slice(extra);
        let o = run(&render_args(&out, &flags), dir.path());
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            !o.status.success() && err.contains(expected) && !err.contains("panicked"),
            "{extra:?}: expected an error about {expected}: {err}"
        );
        assert_eq!(
            std::fs::read(&ck).expect("reads"),
            good,
            "{extra:?}: the checkpoint is kept"
        );
    };
    refused(&["--spp", "64", "--seed", "7"], "seed");
    refused(&["--spp", "64", "--estimator", "cosine"], "estimator");
    refused(&["--spp", "64", "--sampler", "sobol"], "sampler");
    refused(&["--spp", "64", "--no-camera-bins"], "camera_bins");
    // Each with its real cause: more samples than asked for, another start.
    refused(
        &["--spp", "16"],
        "holds sample indices 0..32, more than this render's 0..16",
    );
    refused(
        &["--sample-range", "8..64"],
        "starts at sample index 0 but this render at 8",
    );
    let mut narrower = render_args(&out, &["--spp", "64", "--checkpoint", ck_arg, "--resume"]);
    narrower[3] = "8".to_string();
    let o = run(&narrower, dir.path());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("16x16"), "{err}");
    assert_eq!(std::fs::read(&ck).expect("reads"), good);

    // Another scene: the same box with one more triangle.
    let other = dir.path().join("other");
    std::fs::create_dir(&other).expect("mkdir");
    let source = scene_path("cornell-box");
    for name in ["scene.toml", "cbox.obj", "cbox.mtl"] {
        std::fs::copy(source.join(name), other.join(name)).expect("copies");
    }
    let mut obj = std::fs::read_to_string(other.join("cbox.obj")).expect("reads");
    obj.push_str("\nv 0 0 0\nv 0.01 0 0\nv 0 0.01 0\nf -3 -2 -1\n");
    std::fs::write(other.join("cbox.obj"), obj).expect("writes");
    let mut args = render_args(&out, &["--spp", "64", "--checkpoint", ck_arg, "--resume"]);
    args[1] = other
        .join("scene.toml")
        .to_str()
        .expect("utf-8")
        .to_string();
    let o = run(&args, dir.path());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("scene_hash"), "{err}");
    assert_eq!(std::fs::read(&ck).expect("reads"), good);

    // The same settings do continue it: 32 → 64 spp extends the checkpoint.
    assert_ok(
        &run(
            &render_args(&out, &["--spp", "64", "--checkpoint", ck_arg, "--resume"]),
            dir.path(),
        ),
        "extension",
    );
    assert_eq!(held_end(&FilmState::read(&out).expect("reads")), 64);
}

#[test]
fn truncated_or_corrupted_checkpoints_are_refused() {
    let (dir, ck, out, good) = finished_checkpoint(16);
    let ck_arg = ck.to_str().expect("utf-8");
    let mut damaged: Vec<(&str, Vec<u8>)> = vec![
        ("empty", Vec::new()),
        ("truncated", good[..good.len() / 2].to_vec()),
        ("header only", good[..400.min(good.len())].to_vec()),
    ];
    // One bit flipped in the pixel data (past the header), and in the header's text.
    let mut flipped = good.clone();
    let last = flipped.len() - 10;
    flipped[last] ^= 0x10;
    damaged.push(("a flipped bit in the pixels", flipped));
    let mut header_flip = good.clone();
    let at = find(&good, b"seed=").expect("the header text") + 5;
    header_flip[at] = b'9';
    damaged.push(("the header's seed edited", header_flip));
    for (what, bytes) in damaged {
        std::fs::write(&ck, &bytes).expect("writes");
        let o = run(
            &render_args(&out, &["--spp", "32", "--checkpoint", ck_arg, "--resume"]),
            dir.path(),
        );
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            !o.status.success() && err.contains("ck.exr") && !err.contains("panicked"),
            "{what}: {err}"
        );
        assert_eq!(std::fs::read(&ck).expect("reads"), bytes, "{what}: kept");
    }
}

fn find(haystack: &[u8], needle: &[u8]) -> Option<usize> {
    haystack.windows(needle.len()).position(|w| w == needle)
}

/// A write that fails part-way, as on a full disk: the file-size limit (`ulimit -f`, 4 KiB
/// under a POSIX shell's 512-byte blocks) is far below a checkpoint's size, so the first
/// checkpoint of the resumed render fails.
#[test]
fn a_failed_checkpoint_write_is_an_error_and_keeps_the_last_good_checkpoint() {
    let (dir, ck, out, good) = finished_checkpoint(32);
    let ck_arg = ck.to_str().expect("utf-8");
    assert!(good.len() > 8192, "a checkpoint of {} bytes", good.len());
    let args = checkpointed_args(&out, ck_arg, "256");
    let o = Command::new("sh")
        .arg("-c")
        .arg("ulimit -f 8 && exec \"$0\" \"$@\"")
        .arg(env!("CARGO_BIN_EXE_wavepath"))
        .args(&args)
        .current_dir(dir.path())
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("not written") && err.contains("kept"),
        "exit {}: {err}",
        o.status
    );
    assert_eq!(
        std::fs::read(&ck).expect("reads"),
        good,
        "the last good one"
    );
    let leftovers: Vec<PathBuf> = std::fs::read_dir(dir.path())
        .expect("lists")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.to_string_lossy().contains(".tmp-"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");

    // Without the limit, the same command finishes what the checkpoint started.
    assert_ok(&run(&args, dir.path()), "the render after the failure");
    assert_eq!(held_end(&FilmState::read(&out).expect("reads")), 256);
}

/// A shard stopped by a signal records the range it was asked for; `merge` refuses it
/// (naming it and both ranges) unless told `--allow-partial`, and merges it once resumed.
#[test]
fn a_stopped_shard_is_refused_by_merge_until_it_is_resumed() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (first, second) = (dir.path().join("a.exr"), dir.path().join("b.exr"));
    let ck = dir.path().join("a.ck.exr");
    let args = render_args(
        &first,
        &[
            "--sample-range",
            "0..8192",
            "--checkpoint",
            ck.to_str().expect("utf-8"),
            "--checkpoint-every",
            "0",
            "--resume",
        ],
    );
    let mut child = spawn(&args, dir.path());
    wait_for(&ck, &mut child);
    sigterm(&child);
    assert_eq!(child.wait().expect("ends").code(), Some(75));
    let stopped_at = held_end(&FilmState::read(&first).expect("the stopped shard"));
    assert!(stopped_at < 8192, "the shard was not stopped");
    let tail = render_args(&second, &["--sample-range", "8192..8200"]);
    assert_ok(&run(&tail, dir.path()), "second shard");

    let merge = |extra: &[&str]| {
        let mut merge_args: Vec<String> = ["merge", "a.exr", "b.exr", "--out", "m.exr"]
            .map(String::from)
            .to_vec();
        merge_args.extend(extra.iter().map(|s| s.to_string()));
        run(&merge_args, dir.path())
    };
    let refused = merge(&[]);
    let err = String::from_utf8_lossy(&refused.stderr);
    assert!(
        !refused.status.success()
            && err.contains("a.exr")
            && err.contains(&format!("0..{stopped_at}"))
            && err.contains("0..8192")
            && err.contains("--allow-partial"),
        "{err}"
    );
    assert!(!dir.path().join("m.exr").exists());

    let partial = merge(&["--allow-partial", "--allow-gaps"]);
    assert_ok(&partial, "merge --allow-partial");
    let merged = FilmState::read(&dir.path().join("m.exr")).expect("reads");
    assert_eq!(merged.ranges, vec![0..stopped_at, 8192..8200]);
    assert_eq!(merged.requested, vec![0..8200]);

    // Resumed (the same command), the shard is whole and merges without a word.
    assert_ok(&run(&args, dir.path()), "resumed shard");
    assert_ok(&merge(&[]), "merge of the finished shards");
    let merged = FilmState::read(&dir.path().join("m.exr")).expect("reads");
    assert_eq!(merged.ranges, vec![0..8200]);
    assert_eq!(merged.requested, vec![0..8200]);
}

/// A render whose stderr and stdout are pipes closed before it ends (`wavepath render …
/// 2>&1 | head -1`) still finishes, writes its image and exits 0: what it says at the end
/// is dropped, not a panic.
#[test]
fn a_closed_stderr_does_not_fail_a_finished_render() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("out.exr");
    let mut child = Command::new(env!("CARGO_BIN_EXE_wavepath"))
        .args(render_args(&out, &["--spp", "64"]))
        .current_dir(dir.path())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("starts");
    drop(child.stdout.take());
    drop(child.stderr.take());
    let status = child.wait().expect("ends");
    assert_eq!(status.code(), Some(0));
    assert_eq!(held_end(&FilmState::read(&out).expect("the image")), 64);
}
