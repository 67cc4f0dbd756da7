//! Scaling curves: render time against triangles (the Cornell box with a displaced sphere
//! of 1k to 4M triangles inside), against pixels, and against threads (1, 2). Each point is
//! the median of 3 renders; the CSV and a three-panel log–log PNG go to `docs/`.
//!
//! Run: `cargo bench --bench scaling` (a few minutes; not a criterion harness, because the
//! points are whole renders of different sizes, not one routine timed many times).

use anyhow::{Context, Result};
use glam::Vec3;
use std::fmt::Write as _;
use std::path::Path;
use wavepath::pipeline::{RenderSettings, render};
use wavepath::plot::{Panel, plot_panels};
use wavepath::prepare::{Overrides, prepare};
use wavepath::procedural::{displaced_sphere, flat_input_triangles};
use wavepath_stages::accel::tracer::BvhKind;
use wavepath_stages::world::{SceneInput, World};

const REPEATS: usize = 3;

/// One measured point: median render seconds, BVH build seconds and paths per second.
struct Point {
    seconds: f64,
    build_seconds: f64,
    paths_per_second: f64,
}

/// Builds `input` for a `width`² camera and renders it `REPEATS` times with `settings`.
fn measure(
    input: &SceneInput,
    scene: &wavepath::scene::Scene,
    width: u32,
    settings: &RenderSettings,
) -> Result<Point> {
    let mut runs = Vec::new();
    let mut builds = Vec::new();
    for _ in 0..REPEATS {
        let world = World::build(input, scene.camera(width, width)?, BvhKind::Bvh8)
            .context("the world builds")?;
        builds.push(world.build_time.as_secs_f64());
        let out = render(&world, settings, |_| {})?;
        runs.push((out.seconds, out.paths as f64 / out.seconds));
    }
    runs.sort_by(|a, b| a.0.total_cmp(&b.0));
    builds.sort_by(f64::total_cmp);
    let (seconds, paths_per_second) = runs[REPEATS / 2];
    Ok(Point {
        seconds,
        build_seconds: builds[REPEATS / 2],
        paths_per_second,
    })
}

fn main() -> Result<()> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let prepared = prepare(
        &root.join("scenes/cornell-box/scene.toml"),
        &Overrides::default(),
        |_| {},
    )?;
    let scene = &prepared.scene;
    // The sphere takes the floor's material (the box's white).
    let white = scene
        .input
        .triangles
        .iter()
        .find(|t| t.positions.iter().all(|p| p.y == -1.0 && p.x.abs() > 0.99))
        .map(|t| t.material)
        .context("the Cornell box has a floor at y = -1 spanning x = ±1")?;
    let base = RenderSettings {
        spp: 4,
        threads: 2,
        ..prepared.settings
    };
    let mut csv = String::from("series,x,seconds,build_seconds,paths_per_second\n");
    let mut record = |series: &str, x: f64, p: &Point| {
        let _ = writeln!(
            csv,
            "{series},{x},{},{},{}",
            p.seconds, p.build_seconds, p.paths_per_second
        );
        eprintln!(
            "{series} {x}: {:.3} s render, {:.3} s BVH build, {:.2} Mpaths/s",
            p.seconds,
            p.build_seconds,
            p.paths_per_second * 1e-6
        );
    };

    // Triangles: a sphere of 2·U·(V−1) triangles, U = 2V, inside the box.
    let (mut render_series, mut build_series) = (Vec::new(), Vec::new());
    for v in [16u32, 32, 64, 128, 256, 512, 1024] {
        let mut input = scene.input.clone();
        let sphere = displaced_sphere(2 * v, v, Vec3::new(0.25, 0.45, 0.25), 0.3);
        input.triangles.extend(flat_input_triangles(sphere, white));
        let triangles = input.triangles.len() as f64;
        let p = measure(&input, scene, 128, &base)?;
        record("triangles", triangles, &p);
        render_series.push((triangles, p.seconds));
        build_series.push((triangles, p.build_seconds));
    }

    // Pixels: the Cornell box from 64² to 1024².
    let mut pixel_series = Vec::new();
    for width in [64u32, 128, 256, 512, 1024] {
        let p = measure(&scene.input, scene, width, &base)?;
        let pixels = f64::from(width * width);
        record("pixels", pixels, &p);
        pixel_series.push((pixels, p.seconds));
    }

    // Threads: the Cornell box at 256², 16 spp.
    let mut thread_series = Vec::new();
    for threads in [1usize, 2] {
        let settings = RenderSettings {
            spp: 16,
            threads,
            ..base
        };
        let p = measure(&scene.input, scene, 256, &settings)?;
        record("threads", threads as f64, &p);
        thread_series.push((threads as f64, p.paths_per_second * 1e-6));
    }

    let docs = root.join("docs");
    std::fs::write(docs.join("scaling.csv"), &csv).context("cannot write docs/scaling.csv")?;
    plot_panels(
        &[
            Panel {
                x_label: "triangles (128x128, 4 spp, 2 threads)".into(),
                y_label: "seconds".into(),
                series: vec![
                    ("render".into(), render_series),
                    ("BVH build".into(), build_series),
                ],
                guide_slope: None,
            },
            Panel {
                x_label: "pixels (Cornell box, 4 spp, 2 threads)".into(),
                y_label: "render seconds".into(),
                series: vec![("render".into(), pixel_series)],
                guide_slope: Some(1.0),
            },
            Panel {
                x_label: "threads (256x256, 16 spp)".into(),
                y_label: "M paths/s".into(),
                series: vec![("throughput".into(), thread_series)],
                guide_slope: Some(1.0),
            },
        ],
        &docs.join("scaling.png"),
    )?;
    eprintln!("wrote docs/scaling.csv and docs/scaling.png");
    Ok(())
}
