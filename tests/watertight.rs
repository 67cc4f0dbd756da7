//! Case 5 of the stress list: rays aimed exactly at the shared edges and vertices of a closed
//! mesh never pass through it. A ray from inside that finds no hit has left the mesh.

mod common;

use common::{inside_camera, inward_icosphere};
use glam::Vec3;
use wavepath_stages::accel::tracer::BvhKind;
use wavepath_stages::camera::Camera;
use wavepath_stages::queue::NO_HIT;
use wavepath_stages::sampling::rng::{path_key, uniform};
use wavepath_stages::world::{Material, SceneInput, World};

/// The closed mesh: a 5120-triangle geodesic sphere, lit from inside.
fn closed_sphere() -> SceneInput {
    SceneInput {
        triangles: inward_icosphere(4),
        materials: vec![Material::diffuse(Vec3::splat(0.5), Vec3::ONE)],
        environment: None,
        textures: Vec::new(),
    }
}

#[test]
fn rays_aimed_at_shared_edges_and_vertices_never_leave_a_closed_mesh() {
    let scene = closed_sphere();
    let targets: Vec<Vec3> = scene
        .triangles
        .iter()
        .flat_map(|t| {
            let [a, b, c] = t.positions;
            // Each vertex, and points on each edge (midpoint and two off-centre ones).
            [a, (a + b) * 0.5, a + (b - a) * 0.25, a + (c - a) * 0.75]
        })
        .collect();
    let mut results = Vec::new();
    for kind in [BvhKind::Bvh8, BvhKind::Cwbvh, BvhKind::Binary] {
        let world = World::build(&scene, inside_camera(4, 4), kind).expect("world builds");
        let (mut rays, mut escaped) = (0u64, 0u64);
        // Origins spread through the inside (radius < 0.9), each aimed at a target exactly.
        for i in 0..5_000_000u32 {
            let key = path_key(77, i, 0);
            let origin =
                0.9 * Vec3::new(
                    2.0 * uniform(key, 0) - 1.0,
                    2.0 * uniform(key, 1) - 1.0,
                    2.0 * uniform(key, 2) - 1.0,
                ) / 3f32.sqrt();
            let target = targets[i as usize % targets.len()];
            let direction = (target - origin).normalize();
            let (_, triangle) = world.tracer.closest_hit(origin, direction);
            rays += 1;
            escaped += u64::from(triangle == NO_HIT);
        }
        eprintln!("{kind:?}: {escaped} of {rays} rays through edges and vertices escaped");
        results.push((kind, escaped));
    }
    assert!(results.iter().all(|r| r.1 == 0), "{results:?}");
}

/// The same for camera rays, which in a scene this small test the few triangles of their
/// pixel block as cones from the pinhole instead of traversing the BVH
/// ([`wavepath_stages::accel::camera_bins`]): cameras all through the inside of the sphere, each
/// with rays aimed exactly at vertices and at points on edges of the triangles in view.
#[test]
fn camera_rays_aimed_at_shared_edges_and_vertices_never_leave_a_closed_mesh() {
    let scene = closed_sphere();
    let edges: Vec<(Vec3, Vec3)> = scene
        .triangles
        .iter()
        .flat_map(|t| {
            let [a, b, c] = t.positions;
            [(a, b), (b, c), (c, a)]
        })
        .collect();
    let (mut binned, mut escaped) = (0u64, 0u64);
    let rays_per_camera = 52_000u32;
    for c in 0..200u32 {
        let key = path_key(91, c, 0);
        let u = |d: u32| 2.0 * uniform(key, d) - 1.0;
        let origin = 0.5 * Vec3::new(u(0), u(1), u(2));
        let target = Vec3::new(u(3), u(4), u(5));
        let camera = Camera::look_at(origin, target, Vec3::Y, 90.0, 256, 256).expect("camera");
        let world = World::build(&scene, camera, BvhKind::Bvh8).expect("world builds");
        let bins = world
            .tracer
            .camera_bins
            .as_ref()
            .expect("the sphere is small enough to bin");
        let mut shot = 0;
        let mut i = 0u32;
        while shot < rays_per_camera {
            let key = path_key(92, c, i);
            i += 1;
            // A vertex (one in four) or a point on an edge, exactly as the mesh stores it.
            let (a, b) = edges[(uniform(key, 0) * edges.len() as f32) as usize % edges.len()];
            let aim = if i.is_multiple_of(4) {
                a
            } else {
                a + (b - a) * uniform(key, 1)
            };
            let p = camera.camera_coordinates(aim.as_dvec3());
            if p.x <= 0.0 {
                continue;
            }
            let film = camera.film_position(p);
            let inside = |v: f64, size: u32| (0.0..f64::from(size)).contains(&v);
            if !inside(film.x, camera.width()) || !inside(film.y, camera.height()) {
                continue;
            }
            shot += 1;
            let direction = (aim - origin).normalize();
            if let Some(hit) = bins.closest_hit(film.x as u32, film.y as u32, direction) {
                binned += 1;
                escaped += u64::from(hit.is_none());
            }
        }
    }
    eprintln!("camera bins: {escaped} of {binned} rays through edges and vertices escaped");
    assert!(
        binned >= 10_000_000 * 9 / 10,
        "{binned} of 10^7 rays went through the bins"
    );
    assert_eq!(escaped, 0);
}
