//! The shade kernels' unit-test fixtures: a small closed box of diffuse walls and emitters
//! (one wall and the middle emitter replaceable by other materials), a queue of paths that
//! hit it every way, and the per-path loop's shading of that queue to compare with.

use crate::accel::tracer::BvhKind;
use crate::camera::Camera;
use crate::estimator::Estimator;
use crate::features::FeatureSet;
use crate::material::bsdf::Bsdf;
use crate::policy::Depth;
use crate::queue::{HitQueue, PathItem, PathQueue, ShadowItem};
use crate::stage::shade::vertex::shade_queued;
use crate::test_support::lcg;
use crate::world::{InputTriangle, Material, SceneInput, World};
use glam::Vec3;

/// A closed box with diffuse walls (one black), a light filling the ceiling facing in,
/// and a second light of another colour across the middle facing the floor, so that rays
/// hit emitters from the front and from behind.
pub fn world() -> World {
    world_with(
        Material::diffuse(Vec3::ZERO, Vec3::ZERO),
        Material::diffuse(Vec3::splat(0.2), Vec3::new(1.0, 9.0, 1.0)),
    )
}

/// [`world`] with its black wall made of `wall` and its middle emitter of `middle`
/// instead.
pub fn world_with(wall: Material, middle: Material) -> World {
    let materials = vec![
        Material::diffuse(Vec3::new(0.7, 0.6, 0.5), Vec3::ZERO),
        wall,
        Material::diffuse(Vec3::splat(0.4), Vec3::new(5.0, 4.0, 3.0)),
        middle,
    ];
    let corner = |i: usize| {
        Vec3::new(
            (i & 1) as f32 * 2.0 - 1.0,
            (i >> 1 & 1) as f32 * 2.0 - 1.0,
            (i >> 2 & 1) as f32 * 2.0 - 1.0,
        )
    };
    // Each face as (corners counter-clockwise seen from inside, material).
    let faces = [
        ([0, 1, 3, 2], 0),
        ([4, 6, 7, 5], 0),
        ([0, 4, 5, 1], 1),
        ([2, 3, 7, 6], 2),
        ([0, 2, 6, 4], 0),
        ([1, 5, 7, 3], 0),
    ];
    let mut triangles = Vec::new();
    for (c, material) in faces {
        for [a, b, d] in [[c[0], c[1], c[2]], [c[0], c[2], c[3]]] {
            triangles.push(InputTriangle {
                positions: [corner(a), corner(b), corner(d)],
                normals: None,
                uvs: None,
                material,
            });
        }
    }
    // Inside, parallel to the floor, emitting towards it (-y).
    triangles.push(InputTriangle {
        positions: [
            Vec3::new(-0.9, -0.2, -0.9),
            Vec3::new(0.9, -0.2, -0.9),
            Vec3::new(0.0, -0.2, 0.9),
        ],
        normals: None,
        uvs: None,
        material: 3,
    });
    let input = SceneInput {
        triangles,
        materials,
        environment: None,
        textures: Vec::new(),
    };
    let camera = Camera::look_at(Vec3::ZERO, Vec3::Z, Vec3::Y, 60.0, 4, 4).expect("camera");
    World::build(&input, camera, BvhKind::Bvh8).expect("world")
}

/// 61 paths (a partial last group): most start inside the box, some outside aiming away
/// (misses), several share a radiance slot (as the branching estimator's siblings do),
/// and some arrive by a delta bounce or as camera rays (`prev_pdf` 0).
pub fn paths(world: &World) -> (PathQueue, HitQueue) {
    let n = 61;
    let mut state = 5;
    let mut paths = PathQueue::with_capacity(n);
    let mut hits = HitQueue::with_capacity(n);
    for i in 0..n {
        let mut r = || lcg(&mut state);
        let outside = i % 9 == 4;
        let origin = if outside {
            Vec3::new(0.0, 0.0, 3.0)
        } else {
            Vec3::new(r(), r(), r()) * 0.9
        };
        let mut direction = Vec3::new(r(), r(), r()).normalize();
        if outside {
            direction.z = direction.z.abs() + 0.1;
            direction = direction.normalize();
        }
        paths.push(PathItem {
            origin,
            direction,
            throughput: Vec3::new(1.0 + r(), 1.5, 0.5 - 0.25 * r()),
            eta_scale: 1.0,
            prev_pdf: if i % 4 == 0 { 0.0 } else { 0.5 + r() * 0.4 },
            key: crate::sampling::rng::path_key(3, i as u32, 7),
            slot: (i / 3) as u32,
            alive: true,
        });
    }
    crate::stage::intersect::intersect(world, &paths, &mut hits);
    (paths, hits)
}

/// [`world`] with a tinted glass wall (η 1.5) and a glowing glass triangle (η 1.3) in the
/// middle.
pub fn glass_world() -> World {
    let glass = |ior: f32, emission: Vec3| Material {
        bsdf: Bsdf::Dielectric {
            ior,
            transmission: Vec3::new(0.9, 0.8, 0.7),
        },
        emission,
        texture: None,
    };
    world_with(glass(1.5, Vec3::ZERO), glass(1.3, Vec3::new(1.0, 9.0, 1.0)))
}

/// A vector's bits, for exact comparisons.
pub fn bits(v: Vec3) -> [u32; 3] {
    v.to_array().map(f32::to_bits)
}

/// The per-path loop's shading of the same queue: paths, shadow rays and radiance.
pub fn scalar<E: Estimator, F: FeatureSet>(
    world: &World,
    depth: Depth,
    mut paths: PathQueue,
    hits: &HitQueue,
) -> (PathQueue, Vec<ShadowItem>, Vec<Vec3>) {
    let mut radiance = vec![Vec3::splat(0.125); paths.len()];
    let mut shadows = Vec::new();
    for i in 0..paths.len() {
        let vertex = shade_queued::<E, F>(world, depth, &mut paths, hits, i, &mut radiance);
        shadows.extend(vertex.shadow);
    }
    (paths, shadows, radiance)
}

/// What shading a queue left: its paths, the shadow rays queued, the radiance slots.
pub type Shaded = (PathQueue, Vec<ShadowItem>, Vec<Vec3>);

/// Asserts that `got` and `want` hold the same bits: every shadow ray (in order), every
/// radiance slot, and every live path's ray, throughput and BSDF density.
pub fn assert_same_shading(case: &str, got: Shaded, want: Shaded) {
    let ((got_paths, got_shadows, got_radiance), (want_paths, want_shadows, want_radiance)) =
        (got, want);
    assert_eq!(got_shadows.len(), want_shadows.len(), "{case}");
    for (got, want) in got_shadows.iter().zip(&want_shadows) {
        assert_eq!(got.slot, want.slot, "{case}");
        for (g, w) in [
            (got.origin, want.origin),
            (got.direction, want.direction),
            (got.contribution, want.contribution),
        ] {
            assert_eq!(bits(g), bits(w), "{case}");
        }
        assert_eq!(got.distance.to_bits(), want.distance.to_bits(), "{case}");
    }
    for (g, w) in got_radiance.iter().zip(&want_radiance) {
        assert_eq!(bits(*g), bits(*w), "{case}");
    }
    for i in 0..got_paths.len() {
        let (g, w) = (got_paths.get(i), want_paths.get(i));
        assert_eq!(g.alive, w.alive, "{case}: path {i}");
        if w.alive {
            for (a, b) in [
                (g.origin, w.origin),
                (g.direction, w.direction),
                (g.throughput, w.throughput),
            ] {
                assert_eq!(bits(a), bits(b), "{case}: path {i}");
            }
            assert_eq!(
                g.prev_pdf.to_bits(),
                w.prev_pdf.to_bits(),
                "{case}: path {i}"
            );
        }
    }
}
