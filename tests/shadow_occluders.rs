//! Shadow rays traced against the triangles that can block them (a room's walls left out,
//! `wavepath_stages::accel::shadow_occluders`) find exactly the blockers the whole scene gives.

mod common;

use common::cornell_box;
use glam::Vec3;
use wavepath_stages::accel::tracer::{BvhKind, ShadowTree};
use wavepath_stages::geometry::surface::SHADOW_EPSILON;
use wavepath_stages::geometry::surface::{offset_origin, point_from_barycentric};
use wavepath_stages::light::environment::Environment;
use wavepath_stages::sampling::rng::uniform;
use wavepath_stages::world::World;

/// The Cornell box's world, built as `wavepath render` builds it.
fn cornell_world() -> World {
    cornell_box().world
}

#[test]
fn the_cornell_box_leaves_its_walls_and_the_boxes_bottoms_out_of_shadow_rays() {
    let world = cornell_world();
    // Ceiling, back, left and right wall (two triangles each) and the tall box's bottom,
    // which pokes 0.01 through the floor: 10 of 36. The floor stays, as it must: that
    // bottom's corners lie below it, so it has scene on both sides.
    assert!(
        matches!(world.tracer.shadow_tree, ShadowTree::Occluders(_, 10)),
        "expected 10 triangles left out, got {}",
        match &world.tracer.shadow_tree {
            ShadowTree::Occluders(_, n) => n.to_string(),
            ShadowTree::Whole(reason) => reason.to_string(),
            ShadowTree::Nothing => "all".to_string(),
        }
    );
}

/// Shadow rays from points all over the box's triangles to points on its light, built as the
/// shade stage builds them (both ends offset off their surfaces, the far end short by
/// `SHADOW_EPSILON`), blocked through the occluder tree exactly when through the whole BVH.
#[test]
fn shadow_rays_without_the_walls_find_the_same_blockers() {
    let world = cornell_world();
    let rays = 400_000u32;
    let (mut blocked, mut traced) = (0u32, 0u32);
    for i in 0..rays {
        let key = u64::from(i) << 32 | 0x5eed;
        let triangle = ((uniform(key, 0) * world.tracer.triangles.len() as f32) as usize)
            .min(world.tracer.triangles.len() - 1);
        let (u, v) = (uniform(key, 1), uniform(key, 2));
        let (b1, b2) = if u + v > 1.0 {
            (1.0 - u, 1.0 - v)
        } else {
            (u, v)
        };
        let point = point_from_barycentric(world.vertices(triangle as u32), b1, b2);
        let light = world.lights.sample(
            uniform(key, 3).min(1.0 - f32::EPSILON),
            glam::Vec2::new(uniform(key, 4), uniform(key, 5)),
        );
        let to_light = light.position - point.position;
        if to_light.length_squared() == 0.0 || light.normal.dot(to_light) >= 0.0 {
            continue;
        }
        let direction = to_light.normalize();
        let normal = world.surfaces[triangle].normal;
        let origin = offset_origin(&point, normal, direction);
        let span = offset_origin(&light.point, light.normal, -direction) - origin;
        let length = span.length();
        let (direction, distance) = (span / length, length * (1.0 - SHADOW_EPSILON));
        let whole = world.tracer.occluded(origin, direction, distance);
        let occluders = world.tracer.shadow_blocked(origin, direction, distance);
        assert_eq!(
            whole, occluders,
            "ray {i} from triangle {triangle}: {origin} along {direction} for {distance}"
        );
        traced += 1;
        blocked += u32::from(whole);
    }
    // Both outcomes are well represented (points inside the boxes are blocked by them).
    assert!(traced > rays / 2, "{traced} traced");
    assert!(
        blocked > traced / 20 && blocked < traced - traced / 20,
        "{blocked} of {traced} blocked"
    );
}

#[test]
fn a_scene_with_an_environment_traces_shadow_rays_against_every_triangle() {
    let prepared = cornell_box();
    let mut input = prepared.scene.input.clone();
    input.environment = Some(Environment::Constant(Vec3::ONE));
    let world = World::build(&input, prepared.world.camera, BvhKind::Bvh8).expect("world builds");
    assert!(matches!(world.tracer.shadow_tree, ShadowTree::Whole(_)));
}
