//! Every kind of bad input ends in a clear one-line error naming the file and the problem,
//! with a nonzero exit: never a panic, never a hang. Warnings do not stop the render.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const MTL: &str = "newmtl white\nKd 0.8 0.8 0.8\nnewmtl light\nKd 0.5 0.5 0.5\nKe 10 10 10\n";
/// A floor and a small light above it, facing down.
const OBJ: &str = "mtllib scene.mtl
v -1 0 -1\nv 1 0 -1\nv 1 0 1\nv -1 0 1
v -0.2 1 -0.2\nv 0.2 1 -0.2\nv 0.2 1 0.2\nv -0.2 1 0.2
usemtl white\nf 1 4 3\nf 1 3 2
usemtl light\nf 5 6 7\nf 5 7 8
";
const TOML: &str = "[camera]\norigin = [0, 0.5, 3]\ntarget = [0, 0.3, 0]\n[film]\nwidth = 4\nheight = 4\n[render]\nspp = 1\n[[mesh]]\nobj = \"scene.obj\"\n";

struct Case {
    dir: tempfile::TempDir,
}

impl Case {
    /// A scene directory with the good files, then `changes` applied (name, contents).
    fn new(changes: &[(&str, Option<&str>)]) -> Self {
        let dir = tempfile::tempdir().expect("tempdir");
        for (name, text) in [("scene.mtl", MTL), ("scene.obj", OBJ), ("scene.toml", TOML)] {
            std::fs::write(dir.path().join(name), text).expect("write");
        }
        for (name, text) in changes {
            let path = dir.path().join(name);
            match text {
                Some(t) => std::fs::write(&path, t).expect("write"),
                None => std::fs::remove_file(&path).expect("remove"),
            }
        }
        Self { dir }
    }

    fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    fn render(&self, scene: &str, extra: &[&str]) -> Output {
        run(&self.path(scene), self.dir.path(), extra)
    }
}

fn run(scene: &Path, cwd: &Path, extra: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_wavepath"))
        .arg("render")
        .arg(scene)
        .args(extra)
        .current_dir(cwd)
        .output()
        .expect("the binary runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Fails unless the run failed cleanly with an `error:` line containing every needle.
fn assert_clean_error(o: &Output, needles: &[&str]) {
    let err = stderr(o);
    assert!(!o.status.success(), "should fail; stderr: {err}");
    assert!(!err.contains("panicked"), "panicked: {err}");
    let line = err
        .lines()
        .find(|l| l.starts_with("error:"))
        .unwrap_or_else(|| panic!("no error line in: {err}"));
    for needle in needles {
        assert!(line.contains(needle), "error line lacks `{needle}`: {line}");
    }
}

#[test]
fn good_scene_renders() {
    let case = Case::new(&[]);
    let o = case.render("scene.toml", &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    // `…/NAME/scene.toml` renders to NAME.exr and NAME.png in the current directory.
    let name = case
        .dir
        .path()
        .file_name()
        .expect("named")
        .to_string_lossy()
        .into_owned();
    assert!(
        case.path(&format!("{name}.exr")).is_file() && case.path(&format!("{name}.png")).is_file()
    );
}

#[test]
fn missing_scene_file() {
    let case = Case::new(&[]);
    assert_clean_error(
        &case.render("nope.toml", &[]),
        &["nope.toml", "cannot read"],
    );
}

#[test]
fn missing_obj_file() {
    let case = Case::new(&[("scene.obj", None)]);
    assert_clean_error(
        &case.render("scene.toml", &[]),
        &["scene.obj", "cannot read"],
    );
}

/// tobj says what it could not parse but not where; the error names the line.
#[test]
fn obj_parse_error() {
    let case = Case::new(&[("scene.obj", Some("v 0 0 0\nv 1 2 banana\nf 1 2 3\n"))]);
    assert_clean_error(
        &case.render("scene.toml", &[]),
        &["scene.obj:2:", "parse error"],
    );
}

#[test]
fn face_index_out_of_range() {
    let case = Case::new(&[("scene.obj", Some("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n"))]);
    assert_clean_error(&case.render("scene.toml", &[]), &["scene.obj:4:", "out of"]);
}

#[test]
fn nan_and_infinite_vertex_data() {
    for bad in ["nan", "inf", "-inf"] {
        let obj = format!("v 0 0 0\nv 1 {bad} 0\nv 0 1 0\nf 1 2 3\n");
        let case = Case::new(&[("scene.obj", Some(&obj))]);
        assert_clean_error(
            &case.render("scene.toml", &[]),
            &["scene.obj", "NaN or infinite"],
        );
    }
}

#[test]
fn missing_mtl_warns_and_falls_back_to_grey() {
    // Without its MTL the scene has no emitter left: the warning comes first, then the error.
    let case = Case::new(&[("scene.mtl", None)]);
    let o = case.render("scene.toml", &[]);
    let err = stderr(&o);
    assert!(
        err.contains("warning:") && err.contains("scene.mtl") && err.contains("grey"),
        "{err}"
    );
    assert_clean_error(&o, &["no emitters"]);
}

#[test]
fn malformed_mtl_is_an_error_not_a_tobj_panic() {
    for bad in [
        "newmtl a\nKd 0.5\n",
        "newmtl a\nKe 1 x 2\n",
        "newmtl a\nKd 1 1 1\nNs\n",
    ] {
        let case = Case::new(&[("scene.mtl", Some(bad))]);
        assert_clean_error(&case.render("scene.toml", &[]), &["scene.mtl", "line"]);
    }
}

#[test]
fn scene_without_emitters() {
    let case = Case::new(&[(
        "scene.mtl",
        Some("newmtl white\nKd 0.8 0.8 0.8\nnewmtl light\nKd 0.5 0.5 0.5\n"),
    )]);
    assert_clean_error(&case.render("scene.toml", &[]), &["no emitters"]);
}

#[test]
fn zero_or_negative_resolution_and_spp() {
    for (key, value) in [
        ("width = 4", "width = 0"),
        ("height = 4", "height = -3"),
        ("spp = 1", "spp = 0"),
        ("spp = 1", "spp = -8"),
    ] {
        let toml = TOML.replace(key, value);
        let case = Case::new(&[("scene.toml", Some(&toml))]);
        assert_clean_error(&case.render("scene.toml", &[]), &["scene.toml", "positive"]);
    }
    let case = Case::new(&[]);
    for flag in [["--spp", "0"], ["--width", "0"], ["--height", "0"]] {
        let o = case.render("scene.toml", &flag);
        assert!(
            !o.status.success() && !stderr(&o).contains("panicked"),
            "{flag:?}: {}",
            stderr(&o)
        );
    }
    for flag in [
        ["--threads", "0"],
        ["--threads", "100000"],
        ["--max-depth", "0"],
        ["--batch", "0"],
    ] {
        assert_clean_error(&case.render("scene.toml", &flag), &[&flag[0][2..]]);
    }
    for flag in [["--spp", "-1"], ["--width", "-5"]] {
        let o = case.render("scene.toml", &flag);
        assert!(
            !o.status.success() && !stderr(&o).contains("panicked"),
            "{flag:?}: {}",
            stderr(&o)
        );
    }
}

/// A resolution whose film could not be allocated is an error before anything is built,
/// not an aborted allocation: more pixels than a u32 counts, or (at 2^31 pixels, about
/// 400 GiB) more memory than a test machine has.
#[test]
fn resolutions_too_large_for_memory_are_refused() {
    let case = Case::new(&[]);
    let too_many = ["--width", "100000", "--height", "100000"];
    assert_clean_error(
        &case.render("scene.toml", &too_many),
        &["100000x100000", "pixels"],
    );
    let too_big = ["--width", "65536", "--height", "32768"];
    assert_clean_error(
        &case.render("scene.toml", &too_big),
        &["65536x32768", "GiB", "memory"],
    );
}

/// Under an address-space limit (`ulimit -v`, as some batch systems set), a film that does
/// not fit it is refused with an error naming the limit, not an aborted allocation; the
/// same film fits the machine's memory, so only the limit can refuse it.
#[cfg(target_os = "linux")]
#[test]
fn a_film_larger_than_the_address_space_limit_is_refused_naming_it() {
    let case = Case::new(&[]);
    // 8192² pixels at about 188 bytes each: 11.8 GiB against a 3 GiB limit.
    let command = format!(
        "ulimit -v {}; exec '{}' render scene.toml --width 8192 --height 8192 --out o.exr",
        3 << 20,
        env!("CARGO_BIN_EXE_wavepath")
    );
    let o = Command::new("sh")
        .arg("-c")
        .arg(command)
        .current_dir(case.path("."))
        .output()
        .expect("sh runs");
    assert_clean_error(&o, &["8192x8192", "GiB", "ulimit -v"]);
}

/// Outputs are EXR files: a name without `.exr` is refused rather than written (with
/// `--out image.png` the preview, named by swapping the extension, overwrote the EXR).
#[test]
fn outputs_must_be_exr_files() {
    let case = Case::new(&[]);
    for out in ["image.png", "image", "image.txt"] {
        let o = case.render("scene.toml", &["--out", out]);
        assert_clean_error(&o, &["--out", out, ".exr"]);
        assert!(!case.path(out).exists(), "{out} was written");
    }
    let o = case.render("scene.toml", &["--out", "a.EXR", "--checkpoint", "a.ckpt"]);
    assert_clean_error(&o, &["--checkpoint", "a.ckpt", ".exr"]);
}

/// An output in a folder that does not exist is an error before the render, not after it
/// (where it used to cost the render): `--out`, `--stats`, `--checkpoint`, and converge's
/// `--csv` and `--plot`.
#[test]
fn outputs_in_missing_folders_are_refused_before_rendering() {
    let case = Case::new(&[]);
    let missing = case.path("no-such-folder");
    let in_missing = |name: &str| missing.join(name).to_str().expect("utf-8").to_string();
    for flags in [
        vec!["--out".to_string(), in_missing("a.exr")],
        vec![
            "--out".into(),
            "a.exr".into(),
            "--stats".into(),
            in_missing("s.json"),
        ],
        vec![
            "--out".into(),
            "a.exr".into(),
            "--checkpoint".into(),
            in_missing("c.exr"),
        ],
    ] {
        let flags: Vec<&str> = flags.iter().map(String::as_str).collect();
        let o = case.render("scene.toml", &flags);
        assert_clean_error(&o, &["no-such-folder", "cannot write"]);
        assert!(!case.path("a.exr").exists(), "{flags:?}: the render ran");
    }
    for flag in ["--csv", "--plot"] {
        let o = Command::new(env!("CARGO_BIN_EXE_wavepath"))
            .args(["converge", "scene.toml", "--max-spp", "2", flag])
            .arg(in_missing("x"))
            .current_dir(case.dir.path())
            .output()
            .expect("the binary runs");
        assert_clean_error(&o, &["no-such-folder", "cannot write"]);
        assert!(o.stdout.is_empty(), "{flag}: the convergence ran");
    }
}

/// A reference of another size is refused before the render, not after it.
#[test]
fn a_reference_of_another_size_is_refused_before_rendering() {
    let case = Case::new(&[]);
    let o = case.render(
        "scene.toml",
        &["--out", "small.exr", "--width", "2", "--height", "2"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let o = case.render(
        "scene.toml",
        &["--out", "full.exr", "--reference", "small.exr"],
    );
    assert_clean_error(&o, &["reference is 2x2", "4x4"]);
    assert!(!case.path("full.exr").exists(), "the render ran");
}

#[test]
fn malformed_toml() {
    let case = Case::new(&[("scene.toml", Some("[camera\norigin = [0, 0"))]);
    assert_clean_error(&case.render("scene.toml", &[]), &["scene.toml"]);
    let case = Case::new(&[(
        "scene.toml",
        Some("[film]\nwidth = \"wide\"\n[[mesh]]\nobj = \"scene.obj\"\n"),
    )]);
    assert_clean_error(&case.render("scene.toml", &[]), &["scene.toml"]);
}

#[test]
fn unknown_toml_keys_warn_and_render() {
    let toml = TOML.replace("[film]", "colour = 3\n[film]\nwidht = 9");
    let case = Case::new(&[("scene.toml", Some(&toml))]);
    let o = case.render("scene.toml", &[]);
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("warning:") && err.contains("camera.colour") && err.contains("film.widht"),
        "{err}"
    );
}

#[test]
fn degenerate_triangles_are_skipped_and_counted() {
    let obj = format!("{OBJ}v 5 5 5\nf 9 9 9\nf 1 2 1\n");
    let case = Case::new(&[("scene.obj", Some(&obj))]);
    let o = case.render("scene.toml", &[]);
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("skipped 2 degenerate"), "{err}");
}

#[test]
fn camera_looking_nowhere() {
    let toml = TOML.replace("target = [0, 0.3, 0]", "target = [0, 0.5, 3]");
    let case = Case::new(&[("scene.toml", Some(&toml))]);
    assert_clean_error(&case.render("scene.toml", &[]), &["camera"]);
}

#[test]
fn environment_sections_that_cannot_be_used() {
    let both = format!("{TOML}[environment]\nradiance = [1, 1, 1]\nfile = \"sky.exr\"\n");
    let case = Case::new(&[("scene.toml", Some(&both))]);
    assert_clean_error(
        &case.render("scene.toml", &[]),
        &["scene.toml", "exactly one"],
    );
    let missing = format!("{TOML}[environment]\nfile = \"nowhere.exr\"\n");
    let case = Case::new(&[("scene.toml", Some(&missing))]);
    assert_clean_error(&case.render("scene.toml", &[]), &["nowhere.exr"]);
    let negative = format!("{TOML}[environment]\nradiance = [1, -1, 1]\n");
    let case = Case::new(&[("scene.toml", Some(&negative))]);
    assert_clean_error(&case.render("scene.toml", &[]), &["environment.radiance"]);
}

/// The path policy's refusals: a branching tree without a depth cap or beyond the path
/// budget, branching on the per-path loop, `--branching` for another estimator, a depth
/// cap for `direct`. Each is an error before the render starts, never an exhausted memory.
#[test]
fn impossible_estimator_and_pipeline_settings_are_refused() {
    let case = Case::new(&[]);
    let refused: [(&[&str], &[&str]); 7] = [
        (&["--estimator", "branching"], &["--max-depth"]),
        (
            &[
                "--estimator",
                "branching",
                "--branching",
                "4",
                "--max-depth",
                "10",
            ],
            &["4^9", "65536"],
        ),
        (
            &[
                "--estimator",
                "branching",
                "--max-depth",
                "3",
                "--pipeline",
                "megakernel",
            ],
            &["wavefront"],
        ),
        (&["--branching", "3"], &["--estimator branching"]),
        (&["--estimator", "direct", "--max-depth", "3"], &["direct"]),
        (
            &["--pipeline", "megakernel", "--bvh", "cwbvh"],
            &["BVH8", "--pipeline wavefront"],
        ),
        (
            &["--pipeline", "megakernel", "--bvh", "binary"],
            &["BVH8", "--pipeline wavefront"],
        ),
    ];
    for (flags, expected) in refused {
        let o = case.render("scene.toml", flags);
        assert!(!o.status.success(), "{flags:?} was accepted");
        let err = stderr(&o);
        assert!(!err.contains("panicked"), "{flags:?}: {err}");
        for e in expected {
            assert!(err.contains(e), "{flags:?}: `{e}` not in {err}");
        }
    }
}

/// The corpus in tests/bad-input/ (malformed scene files, OBJs, MTLs and film EXRs, and
/// whatever fuzzing under fuzz/ finds): each loads to an error naming the file, never a
/// panic, and never a scene. `good.obj`/`good.mtl` are the valid mesh the scene files use;
/// `*.mtl` files are read through the OBJs that name them.
#[test]
fn every_file_of_the_bad_input_corpus_is_refused_with_an_error() {
    let corpus = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad-input");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&corpus)
        .expect("the corpus folder")
        .map(|e| e.expect("an entry").path())
        .collect();
    files.sort();
    let mut tried = 0;
    for path in &files {
        let name = path
            .file_name()
            .and_then(|n| n.to_str())
            .expect("utf-8 name");
        let outcome = std::panic::catch_unwind(|| -> Option<String> {
            match path.extension().and_then(|e| e.to_str()) {
                Some("toml" | "obj") if !name.starts_with("good.") => Some(
                    match wavepath::prepare::prepare(path, &Default::default(), |_| {}) {
                        Ok(_) => "accepted".to_string(),
                        Err(e) => format!("{e:#}"),
                    },
                ),
                Some("exr") => Some(match wavepath::film::file::FilmState::read(path) {
                    Ok(_) => "accepted".to_string(),
                    Err(e) => format!("{e:#}"),
                }),
                _ => None,
            }
        });
        let Some(message) = outcome.unwrap_or_else(|_| panic!("{name}: panicked")) else {
            continue;
        };
        tried += 1;
        assert_ne!(message, "accepted", "{name} was accepted");
        // The file itself, or the file it refers to that is at fault (an MTL, a missing
        // OBJ): a path in the corpus folder.
        assert!(
            message.contains(name) || message.contains("bad-input/"),
            "{name}: the error does not name the file: {message}"
        );
    }
    assert!(tried >= 25, "only {tried} corpus files");
}
