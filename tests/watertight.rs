//! Case 5 of the stress list: rays aimed exactly at the shared edges and vertices of a closed
//! mesh never pass through it. A ray from inside that finds no hit has left the mesh.

mod common;

use common::{inside_camera, inward_icosphere};
use glam::Vec3;
use wavepath_stages::rng::{path_key, uniform};
use wavepath_stages::world::{BvhKind, Material, NO_HIT, SceneInput, World};

#[test]
fn rays_aimed_at_shared_edges_and_vertices_never_leave_a_closed_mesh() {
    let triangles = inward_icosphere(4);
    let targets: Vec<Vec3> = triangles
        .iter()
        .flat_map(|t| {
            let [a, b, c] = t.positions;
            // Each vertex, and points on each edge (midpoint and two off-centre ones).
            [a, (a + b) * 0.5, a + (b - a) * 0.25, a + (c - a) * 0.75]
        })
        .collect();
    let scene = SceneInput {
        triangles,
        materials: vec![Material::diffuse(Vec3::splat(0.5), Vec3::ONE)],
        environment: None,
        textures: Vec::new(),
    };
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
            let (_, triangle) = world.closest_hit(origin, direction);
            rays += 1;
            escaped += u64::from(triangle == NO_HIT);
        }
        eprintln!("{kind:?}: {escaped} of {rays} rays through edges and vertices escaped");
        results.push((kind, escaped));
    }
    assert!(results.iter().all(|r| r.1 == 0), "{results:?}");
}
