//! What a scene's pipeline leaves out, and why: the stages that do not run and the kernel
//! code compiled out for the features the scene lacks ([`wavepath_stages::features`]).
//! Each entry says how it is left out: not run, compiled out, or skipped by one test.

use crate::pipeline::RenderSettings;
use serde::Serialize;
use wavepath_stages::accel::{all_triangles, camera_bins};
use wavepath_stages::estimator::EstimatorKind;
use wavepath_stages::features::SceneFeatures;
use wavepath_stages::material::bsdf::kinds;
use wavepath_stages::stage::shade::lambertian_lanes::DiffuseLanes;
use wavepath_stages::stage::shade::{bounce_lanes, lambertian_lanes, nee_lanes};
use wavepath_stages::world::{ShadowTree, World};

// The camera-bins reasons below name the block size and the triangle limit, and the
// rays-in-lanes reason the scene limit.
const _: () = assert!(camera_bins::BLOCK_PIXELS == 8 && camera_bins::MAX_TRIANGLES == 16);
const _: () = assert!(all_triangles::MOST_TRIANGLES == 64);

/// The shade kernel of all-diffuse scenes lit by triangles ([`lambertian_lanes`]).
const DIFFUSE_STAGE: &str = "shade: the whole stage 8 vertices at a time (all-diffuse scenes)";

/// The same kernel for the diffuse vertices of a scene with other materials too.
const DIFFUSE_VERTICES: &str = "shade: diffuse vertices 8 at a time beside other materials";

/// Why [`DIFFUSE_STAGE`] is left out of a scene whose diffuse vertices are shaded eight at a
/// time beside its other materials ([`DiffuseLanes::BesideOthers`]).
const DIFFUSE_APART: &str = "a material that is not diffuse: its diffuse (and glass) vertices run 8 at a time, the others one at a time";

/// Why rays skip the BVH where they are traced in lanes ([`all_triangles`]).
const RAY_LANES: &str = "at most 64 triangles, on a CPU with AVX-512: 16 rays at a time test every triangle (rays in lanes)";

/// A stage or kernel feature the scene's pipeline does without.
#[derive(Clone, Debug, Serialize, PartialEq, Eq)]
pub struct LeftOut {
    /// The stage or feature.
    pub stage: &'static str,
    /// Why the scene does not need it.
    pub reason: &'static str,
}

/// Everything `world`'s pipeline leaves out under `settings`; with `settings.specialize`
/// false (the general kernels) only the stages that do not run.
pub fn left_out(world: &World, settings: &RenderSettings) -> Vec<LeftOut> {
    let scene = SceneFeatures::of(world);
    let mut out = Vec::new();
    let mut push = |stage, reason| out.push(LeftOut { stage, reason });
    if settings.estimator != EstimatorKind::Branching {
        push(
            "branch",
            "one continuation per vertex (not the branching estimator)",
        );
    }
    if !scene.environment {
        push(
            "escape",
            "no environment light: rays that leave the scene just end",
        );
    }
    if !world.lights.needs_selection() {
        push(
            "shade: light selection",
            "at most one light patch (a triangle, or two forming a parallelogram): nothing to choose",
        );
    }
    if let Some(bins) = &world.camera_bins {
        let reason = if bins.counts().over == 0 {
            "every 8x8 pixel block sees at most 16 triangles: its camera rays test those (camera bins)"
        } else {
            "in the pixel blocks that see at most 16 triangles (camera bins); the others traverse it"
        };
        push("intersect: BVH traversal of camera rays", reason);
    }
    if world.all_triangles.is_some() {
        push("intersect: BVH traversal of secondary rays", RAY_LANES);
    }
    if world.shadow_rays_in_lanes().is_some() {
        push("occlude: BVH traversal of shadow rays", RAY_LANES);
    }
    match &world.shadow_tree {
        ShadowTree::Occluders(..) => push(
            "occlude: triangles no shadow ray can meet",
            "the whole scene and the camera lie on one side of them (a room's walls): shadow rays are tested against the others only",
        ),
        ShadowTree::Nothing => push(
            "occlude: shadow-ray traversal",
            "every triangle has the whole scene and the camera on one side: nothing can block a shadow ray",
        ),
        ShadowTree::Whole(_) => {}
    }
    let lanes_nee = "shade: NEE of diffuse vertices in 8 lanes";
    let lanes_bounce = "shade: continuations of diffuse vertices in 8 lanes";
    if !settings.specialize {
        push(
            DIFFUSE_STAGE,
            "general kernels (--no-specialize): vertices are walked one at a time",
        );
        push(
            lanes_nee,
            "general kernels (--no-specialize): NEE is scalar",
        );
        push(
            lanes_bounce,
            "general kernels (--no-specialize): continuations are scalar",
        );
        return out;
    }
    let uniform_hemisphere = settings.estimator.samples_uniform_hemisphere();
    let mask = scene.kind_mask();
    match lambertian_lanes::lanes(
        mask,
        scene.smooth,
        scene.environment,
        scene.textures,
        uniform_hemisphere,
    ) {
        DiffuseLanes::All => push(
            "shade: one vertex at a time",
            "every material diffuse, lit by triangles: the whole stage runs 8 vertices at a time",
        ),
        DiffuseLanes::BesideOthers => push(DIFFUSE_STAGE, DIFFUSE_APART),
        DiffuseLanes::None(reason) if mask != kinds::LAMBERTIAN => {
            push(DIFFUSE_STAGE, "a material that is not diffuse");
            if kinds::has(mask, kinds::LAMBERTIAN) {
                push(DIFFUSE_VERTICES, reason);
            }
        }
        DiffuseLanes::None(reason) => push(DIFFUSE_STAGE, reason),
    }
    if let Some(reason) = bounce_lanes::why_not(mask, scene.smooth, uniform_hemisphere) {
        push(lanes_bounce, reason);
    }
    if !settings.estimator.has_nee() {
        push(lanes_nee, "the estimator has no NEE");
    } else if let Some(reason) = nee_lanes::why_not(mask, scene.environment) {
        push(lanes_nee, reason);
    }
    if !scene.environment {
        push(
            "shade: environment light samples",
            "no environment light (compiled out)",
        );
    }
    if !scene.textures {
        push(
            "shade: texture lookups",
            "no textured material (compiled out)",
        );
    }
    if !scene.smooth {
        push("shade: smooth shading", "no vertex normals (compiled out)");
    }
    if !kinds::has(mask, kinds::DIELECTRIC) {
        push(
            "shade: dielectric (glass) scattering",
            "no glass material (compiled out)",
        );
    }
    if mask == kinds::LAMBERTIAN {
        push(
            "shade: mirror, conductor and plastic BSDFs",
            "only diffuse materials (compiled out)",
        );
    }
    out
}
