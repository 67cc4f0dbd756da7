//! Helpers shared by the integration tests: scenes built in memory and statistics of films.
#![allow(dead_code)]

use glam::Vec3;
use std::path::{Path, PathBuf};
use wavepath::film::Film;
use wavepath::pipeline::{RenderOutput, RenderSettings, render};
use wavepath_stages::accel::tracer::BvhKind;
use wavepath_stages::camera::Camera;
use wavepath_stages::world::{InputTriangle, Material, SceneInput, World};

/// Path of a file under the repository's `scenes/`.
pub fn scene_path(relative: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(relative)
}

/// The reference Cornell box (`scenes/cornell-box/scene.toml`), prepared as `wavepath
/// render` prepares it with no options.
pub fn cornell_box() -> wavepath::prepare::Prepared {
    wavepath::prepare::prepare(
        &scene_path("cornell-box/scene.toml"),
        &wavepath::prepare::Overrides::default(),
        |_| {},
    )
    .expect("the Cornell box loads")
}

/// The six faces of the cube [-1, 1]³ as twelve triangles wound so that their
/// counter-clockwise normals point inwards, all with material 0.
///
/// The faces below are listed counter-clockwise seen from *outside*; each is emitted in
/// reverse order (a, d, c, b) so that its winding normal points into the cube.
pub fn inward_cube() -> Vec<InputTriangle> {
    let c = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
    let faces = [
        [
            c(-1., -1., -1.),
            c(1., -1., -1.),
            c(1., -1., 1.),
            c(-1., -1., 1.),
        ], // floor
        [
            c(-1., 1., -1.),
            c(-1., 1., 1.),
            c(1., 1., 1.),
            c(1., 1., -1.),
        ], // ceiling
        [
            c(-1., -1., -1.),
            c(-1., 1., -1.),
            c(1., 1., -1.),
            c(1., -1., -1.),
        ], // back, z = −1
        [
            c(-1., -1., 1.),
            c(1., -1., 1.),
            c(1., 1., 1.),
            c(-1., 1., 1.),
        ], // front, z = +1
        [
            c(-1., -1., -1.),
            c(-1., -1., 1.),
            c(-1., 1., 1.),
            c(-1., 1., -1.),
        ], // left, x = −1
        [
            c(1., -1., -1.),
            c(1., 1., -1.),
            c(1., 1., 1.),
            c(1., -1., 1.),
        ], // right, x = +1
    ];
    faces
        .iter()
        .flat_map(|[a, b, c, d]| {
            [
                InputTriangle {
                    positions: [*a, *d, *c],
                    normals: None,
                    uvs: None,
                    material: 0,
                },
                InputTriangle {
                    positions: [*a, *c, *b],
                    normals: None,
                    uvs: None,
                    material: 0,
                },
            ]
        })
        .collect()
}

/// The geodesic unit sphere of [`wavepath::procedural::icosphere`], wound so that every
/// normal points inwards.
pub fn inward_icosphere(levels: u32) -> Vec<InputTriangle> {
    wavepath::procedural::icosphere(levels)
        .into_iter()
        .map(|[a, b, c]| InputTriangle {
            positions: [a, c, b],
            normals: None,
            uvs: None,
            material: 0,
        })
        .collect()
}

/// One material of albedo `rho` emitting `le` over `triangles`: a white furnace when the
/// triangles close a volume around the camera.
pub fn furnace_of(triangles: Vec<InputTriangle>, rho: f32, le: f32) -> SceneInput {
    SceneInput {
        triangles,
        materials: vec![Material::diffuse(Vec3::splat(rho), Vec3::splat(le))],
        environment: None,
        textures: Vec::new(),
    }
}

/// A camera inside the unit cube (and the unit sphere), off-centre so that rays meet
/// faces, edges and corners at many angles.
pub fn inside_camera(width: u32, height: u32) -> Camera {
    Camera::look_at(
        Vec3::new(0.2, -0.1, 0.3),
        Vec3::new(-0.5, 0.3, -1.0),
        Vec3::Y,
        100.0,
        width,
        height,
    )
    .expect("valid camera")
}

/// Renders `input` through the full pipeline.
pub fn render_input(input: &SceneInput, camera: Camera, settings: &RenderSettings) -> RenderOutput {
    let world = World::build(input, camera, BvhKind::Bvh8).expect("world builds");
    render(&world, settings, |_| {}).expect("render runs")
}

/// The mean of every sample of a film and its standard error, per channel, treating all
/// samples as draws from one distribution (true when every pixel has the same expectation).
pub fn pooled_mean(film: &Film) -> ([f64; 3], [f64; 3]) {
    let (mut sum, mut sum_sq, mut n) = ([0.0f64; 3], [0.0f64; 3], 0.0f64);
    film.for_each_pixel(|_, _, s, s2, count| {
        for c in 0..3 {
            sum[c] += s[c];
            sum_sq[c] += s2[c];
        }
        n += f64::from(count);
    });
    let mean = sum.map(|s| s / n);
    // Rounding can make a near-zero variance slightly negative: clamp it.
    let se = [0, 1, 2]
        .map(|c| ((sum_sq[c] / n - mean[c] * mean[c]).max(0.0) * n / (n - 1.0) / n).sqrt());
    (mean, se)
}

/// Per block of `block` × `block` pixels and per channel: the mean of the block's pixel
/// means and its standard error (from each pixel's own sample variance).
pub fn block_means(film: &Film, block: u32) -> Vec<([f64; 3], [f64; 3])> {
    let bw = film.width.div_ceil(block);
    let bh = film.height.div_ceil(block);
    let mut acc = vec![([0.0f64; 3], [0.0f64; 3], 0.0f64); (bw * bh) as usize];
    film.for_each_pixel(|x, y, s, s2, count| {
        let n = f64::from(count);
        let entry = &mut acc[((y / block) * bw + x / block) as usize];
        for c in 0..3 {
            let mean = s[c] / n;
            let var = (s2[c] / n - mean * mean) * n / (n - 1.0);
            entry.0[c] += mean;
            entry.1[c] += var / n;
        }
        entry.2 += 1.0;
    });
    acc.into_iter()
        .map(|(mean_sum, var_sum, pixels)| {
            (
                mean_sum.map(|m| m / pixels),
                var_sum.map(|v| v.sqrt() / pixels),
            )
        })
        .collect()
}

/// Renders into row-major per-pixel (Σ, Σ², count) so films with different tilings compare.
pub fn row_major_sums(film: &Film) -> Vec<([f64; 3], [f64; 3], u32)> {
    let mut out = vec![([0.0; 3], [0.0; 3], 0); (film.width * film.height) as usize];
    film.for_each_pixel(|x, y, s, s2, n| out[(y * film.width + x) as usize] = (s, s2, n));
    out
}

/// The bits of per-pixel (Σ, Σ², count) triples, for comparing films exactly.
pub fn sum_bits(sums: &[([f64; 3], [f64; 3], u32)]) -> Vec<u64> {
    sums.iter()
        .flat_map(|(s, s2, n)| {
            s.iter()
                .chain(s2)
                .map(|x| x.to_bits())
                .chain([u64::from(*n)])
        })
        .collect()
}

/// The bits of every pixel's (Σ, Σ², count) of `film`, in row-major order.
pub fn film_bits(film: &Film) -> Vec<u64> {
    sum_bits(&row_major_sums(film))
}

/// Renders `relative` (under `scenes/`) at `width` × `height`, `spp`, with `estimator` and
/// `seed`, on 2 threads; returns the film.
pub fn render_scene(
    relative: &str,
    estimator: wavepath_stages::estimator::EstimatorKind,
    seed: u64,
    spp: u32,
    (width, height): (u32, u32),
) -> Film {
    let overrides = wavepath::prepare::Overrides {
        spp: Some(spp),
        seed: Some(seed),
        width: Some(width),
        height: Some(height),
        threads: Some(2),
        estimator: Some(estimator),
        ..Default::default()
    };
    let prepared =
        wavepath::prepare::prepare(&scene_path(relative), &overrides, |_| {}).expect("scene loads");
    render(&prepared.world, &prepared.settings, |_| {})
        .expect("renders")
        .film
}

/// A `w` × `h` 8-bit sRGB PNG, every texel `rgb`.
pub fn write_png(path: &Path, w: u32, h: u32, rgb: [u8; 3]) {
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
pub fn textured_floor(dir: &Path, kd: [f32; 3], texel: [u8; 3]) {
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

/// Block means (8×8 pixels) of two films compared per channel at 4σ; returns the largest |z|.
pub fn assert_blocks_agree(a: &Film, b: &Film, label: &str) -> f64 {
    let mut worst = 0.0f64;
    for (block, ((ma, sa), (mb, sb))) in
        block_means(a, 8).iter().zip(&block_means(b, 8)).enumerate()
    {
        for c in 0..3 {
            let se = (sa[c] * sa[c] + sb[c] * sb[c]).sqrt();
            if se == 0.0 {
                // Both blocks without variance (e.g. only background): they must be equal.
                assert_eq!(
                    ma[c], mb[c],
                    "{label}, block {block} channel {c}: deterministic blocks differ"
                );
                continue;
            }
            let z = (ma[c] - mb[c]) / se;
            worst = worst.max(z.abs());
            assert!(
                z.abs() < 4.0,
                "{label}, block {block} channel {c}: {} vs {} (se {se}, z {z:.2})",
                ma[c],
                mb[c]
            );
        }
    }
    eprintln!(
        "{label}: largest |z| over {} block-channel comparisons: {worst:.2}",
        3 * block_means(a, 8).len()
    );
    worst
}
