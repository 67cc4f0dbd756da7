//! Which triangles can block a shadow ray, found once per scene.
//!
//! A triangle whose plane has the whole scene on one side, with the camera strictly on that
//! side too, never lies between two points of the scene: the floor, ceiling and walls of a
//! room (10 of the Cornell box's 36 triangles: ceiling, back and side walls, and the tall
//! box's bottom, which pokes 0.01 through the floor and so keeps the floor in). A
//! shadow ray is a segment from a shading point to a point on an emitting triangle, both on
//! the inner side of every such plane, so by convexity it meets the plane only at its ends,
//! which the occlude stage excludes (spawn offsets and the shortened distance). Every path
//! vertex is on the inner side: the camera is, and a ray from the inner side meets the
//! plane's triangles from that side. So shadow rays may skip those triangles: tracing them
//! could only find a false blocker at the segment's ends, by rounding. Rays to an
//! environment are not segments between points of the scene (the floor blocks those going
//! down); scenes with one keep every triangle.
//!
//! The test is exact up to 2⁻³⁰ of the scene's extent, far below f32 resolution: a vertex
//! nearer its plane than that counts as on it.

use glam::{DVec3, Vec3};
use obvhs::triangle::Triangle;

/// Scenes with more triangles are not analysed, and every triangle may block: the test
/// takes each triangle's plane against every vertex, up to 3 · 4096² of them (tens of
/// milliseconds; most planes fail at the first few vertices). Scenes that large are rarely
/// rooms whose walls are a fair share of their triangles.
pub const MAX_TRIANGLES: usize = 4096;

/// What the analysis found.
#[derive(Clone, Debug, PartialEq)]
pub enum ShadowOccluders {
    /// Every triangle may block a shadow ray (or the scene was not analysed); the reason.
    All(&'static str),
    /// Only the triangles whose indices are listed may.
    Some(Vec<u32>),
}

/// The triangles of `triangles` that may block a shadow ray in a scene seen from
/// `camera`, with or without an `environment` light.
pub fn shadow_occluders(
    triangles: &[Triangle],
    camera: Vec3,
    environment: bool,
) -> ShadowOccluders {
    if environment {
        return ShadowOccluders::All("an environment light: its shadow rays leave the scene");
    }
    if triangles.len() > MAX_TRIANGLES {
        return ShadowOccluders::All("too many triangles to look for walls");
    }
    let vertices: Vec<DVec3> = triangles
        .iter()
        .flat_map(|t| [t.v0, t.v1, t.v2])
        .map(|v| Vec3::from(v).as_dvec3())
        .collect();
    let camera = camera.as_dvec3();
    let extent = vertices
        .iter()
        .chain(std::iter::once(&camera))
        .fold(0.0f64, |m, v| m.max(v.abs().max_element()));
    let tolerance = extent * f64::from(2.0f32.powi(-30));
    let occluders: Vec<u32> = (0..triangles.len() as u32)
        .filter(|&i| !bounds_scene(&triangles[i as usize], &vertices, camera, tolerance))
        .collect();
    if occluders.len() == triangles.len() {
        ShadowOccluders::All("no triangle has the whole scene on one side")
    } else {
        ShadowOccluders::Some(occluders)
    }
}

/// Whether every vertex lies on one side of `triangle`'s plane (within `tolerance`) and
/// the camera strictly on that side.
fn bounds_scene(triangle: &Triangle, vertices: &[DVec3], camera: DVec3, tolerance: f64) -> bool {
    let [a, b, c] = [triangle.v0, triangle.v1, triangle.v2].map(|v| Vec3::from(v).as_dvec3());
    let normal = (b - a).cross(c - a);
    let length = normal.length();
    if length == 0.0 || !length.is_finite() {
        return false;
    }
    let normal = normal / length;
    let side = |p: DVec3| normal.dot(p - a);
    let camera_side = side(camera);
    if camera_side.abs() <= tolerance {
        return false;
    }
    let inner = camera_side.signum();
    vertices.iter().all(|&v| inner * side(v) >= -tolerance)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3A;

    fn triangle(a: [f32; 3], b: [f32; 3], c: [f32; 3]) -> Triangle {
        Triangle {
            v0: Vec3A::from(a),
            v1: Vec3A::from(b),
            v2: Vec3A::from(c),
        }
    }

    /// An open box [-1, 1]³ (floor, ceiling, back and side walls; no front), a tilted
    /// triangle inside it, and a small light under the ceiling.
    fn room() -> Vec<Triangle> {
        let quad = |a, b, c, d| [triangle(a, b, c), triangle(a, c, d)];
        let mut t = Vec::new();
        t.extend(quad(
            [-1.0, -1.0, 1.0],
            [1.0, -1.0, 1.0],
            [1.0, -1.0, -1.0],
            [-1.0, -1.0, -1.0],
        ));
        t.extend(quad(
            [-1.0, 1.0, -1.0],
            [1.0, 1.0, -1.0],
            [1.0, 1.0, 1.0],
            [-1.0, 1.0, 1.0],
        ));
        t.extend(quad(
            [-1.0, -1.0, -1.0],
            [1.0, -1.0, -1.0],
            [1.0, 1.0, -1.0],
            [-1.0, 1.0, -1.0],
        ));
        t.extend(quad(
            [1.0, -1.0, -1.0],
            [1.0, -1.0, 1.0],
            [1.0, 1.0, 1.0],
            [1.0, 1.0, -1.0],
        ));
        t.extend(quad(
            [-1.0, -1.0, 1.0],
            [-1.0, -1.0, -1.0],
            [-1.0, 1.0, -1.0],
            [-1.0, 1.0, 1.0],
        ));
        t.push(triangle(
            [-0.5, -1.0, 0.0],
            [0.5, -1.0, 0.0],
            [0.0, 0.2, -0.5],
        ));
        t.extend(quad(
            [-0.2, 0.99, -0.2],
            [0.2, 0.99, -0.2],
            [0.2, 0.99, 0.2],
            [-0.2, 0.99, 0.2],
        ));
        t
    }

    #[test]
    fn a_rooms_walls_are_left_out_and_what_stands_inside_is_kept() {
        let found = shadow_occluders(&room(), Vec3::new(0.0, 0.0, 3.9), false);
        // The ten wall triangles go; the tilted one and the light's two stay.
        assert_eq!(found, ShadowOccluders::Some(vec![10, 11, 12]));
    }

    #[test]
    fn a_camera_behind_a_wall_keeps_that_wall() {
        // Behind the back wall (z < -1): rays reach the back wall's far side, where its
        // shadow rays must be blocked by it.
        let found = shadow_occluders(&room(), Vec3::new(0.0, 0.0, -3.0), false);
        let ShadowOccluders::Some(kept) = found else {
            panic!("{found:?}");
        };
        assert!(kept.contains(&4) && kept.contains(&5), "{kept:?}");
        assert!(!kept.contains(&0) && !kept.contains(&2), "{kept:?}");
    }

    #[test]
    fn an_environment_keeps_every_triangle() {
        let found = shadow_occluders(&room(), Vec3::new(0.0, 0.0, 3.9), true);
        assert!(matches!(found, ShadowOccluders::All(_)));
    }

    #[test]
    fn a_degenerate_triangle_is_kept() {
        let mut scene = room();
        scene.push(triangle(
            [0.0, -1.0, 0.0],
            [0.0, -1.0, 0.0],
            [0.0, -1.0, 0.0],
        ));
        let ShadowOccluders::Some(kept) = shadow_occluders(&scene, Vec3::new(0.0, 0.0, 3.9), false)
        else {
            panic!("expected some triangles left out");
        };
        assert!(kept.contains(&13));
    }
}
