//! The world's BVH build, as `bvh_build_seconds` reports it (the BVH8, the shadow tree and
//! the camera bins), on three kinds of mesh at two sizes each, so that the time per
//! triangle says whether the build is linear: the displaced sphere of `scenes/bigmesh/`
//! (an ordinary mesh), a disc of triangles fanned around a centre vertex, and a polygon
//! fanned from one corner (what the OBJ loader makes of an n-gon). On the two fans every
//! triangle's box overlaps one point, where PLOC alone merged about ten clusters a pass
//! and the build was quadratic (BENCHMARKS.md, "BVH build").
//!
//! Run: `cargo bench --bench build`

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use glam::Vec3A;
use obvhs::triangle::Triangle;
use std::f32::consts::TAU;
use std::path::Path;
use std::time::Duration;
use wavepath::prepare::{Overrides, prepare};
use wavepath::procedural::displaced_sphere;
use wavepath_stages::accel::tracer::{BvhKind, Tracer};

/// Where the meshes sit: in front of the Cornell box's camera, inside the box.
const CENTRE: Vec3A = Vec3A::new(0.0, 0.0, 0.0);
const RADIUS: f32 = 0.4;

/// A point of the circle the fans' rims lie on, facing the camera.
fn rim(index: usize, corners: usize) -> Vec3A {
    let angle = TAU * (index % corners) as f32 / corners as f32;
    CENTRE + RADIUS * Vec3A::new(angle.cos(), angle.sin(), 0.0)
}

/// `count` triangles around a centre vertex.
fn disc_fanned_from_its_centre(count: usize) -> Vec<Triangle> {
    (0..count)
        .map(|i| Triangle {
            v0: CENTRE,
            v1: rim(i, count),
            v2: rim(i + 1, count),
        })
        .collect()
}

/// The `count` triangles of a `count + 2`-gon fanned from its first corner.
fn polygon_fanned_from_a_corner(count: usize) -> Vec<Triangle> {
    (1..=count)
        .map(|i| Triangle {
            v0: rim(0, count + 2),
            v1: rim(i, count + 2),
            v2: rim(i + 1, count + 2),
        })
        .collect()
}

/// The displaced sphere with `u` segments and 196 rings: 390·`u` triangles.
fn displaced(u: u32) -> Vec<Triangle> {
    let sphere = displaced_sphere(u, 196, CENTRE.into(), 0.3);
    (sphere.into_iter())
        .map(|[a, b, c]| Triangle {
            v0: a.into(),
            v1: b.into(),
            v2: c.into(),
        })
        .collect()
}

/// A mesh of about the given number of triangles.
type Mesh = fn(usize) -> Vec<Triangle>;

fn build(c: &mut Criterion) {
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell-box/scene.toml");
    let Ok(prepared) = prepare(&scene, &Overrides::default(), |_| {}) else {
        panic!("the Cornell box scene must load");
    };
    let camera = prepared.world.camera;
    let mut group = c.benchmark_group("bvh_build");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(5));
    let meshes: [(&str, Mesh); 3] = [
        ("displaced_sphere", |count| displaced((count / 390) as u32)),
        ("disc_fanned_from_its_centre", disc_fanned_from_its_centre),
        ("polygon_fanned_from_a_corner", polygon_fanned_from_a_corner),
    ];
    for (name, mesh) in meshes {
        for count in [100_000, 200_000] {
            let triangles = mesh(count);
            group.throughput(Throughput::Elements(triangles.len() as u64));
            group.bench_function(format!("{name}_{}k", count / 1000), |b| {
                b.iter(|| Tracer::build(&triangles, &camera, false, BvhKind::Bvh8))
            });
        }
    }
    group.finish();
}

criterion_group!(benches, build);
criterion_main!(benches);
