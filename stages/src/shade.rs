//! Stage **shade + NEE**: at every hit, direct light by a shadow ray towards a point
//! sampled on the emitters, then one continuation direction.
//!
//! The lecture's final `shade(p, wo)`, as a bulk kernel:
//!
//! ```text
//! # Contribution from the light source.
//! Uniformly sample the light at x' (pdf_light = 1 / A)
//! Shoot a ray from p to x'; if it is not blocked:
//!     L_dir = L_i * f_r * cos θ * cos θ' / |x' - p|^2 / pdf_light
//! # Contribution from other reflectors.
//! Test Russian Roulette with probability P_RR
//! Sample the hemisphere toward wi
//! If the ray r hits a non-emitting object at q:
//!     L_indir = shade(q, -wi) * f_r * cos θ / pdf_hemi / P_RR
//! ```
//!
//! Here the shadow ray is queued for the occlude stage (carrying its would-be L_dir), the
//! roulette is the compact stage's, and "shade(q, −wi)" is the next wave. An emitter hit
//! by a continuation ray adds no emission (NEE already counted it), but it still reflects
//! with its own ρ, so the path goes on from it; only the camera ray adds the emission it
//! sees.

use crate::estimator::Estimator;
use crate::queue::{HitQueue, PathQueue, ShadowItem, ShadowQueue};
use crate::rng::{dim, uniform};
use crate::surface::{hit_point, offset_origin};
use crate::warp::to_world;
use crate::world::{NO_HIT, World};
use glam::Vec2;
use std::f32::consts::FRAC_1_PI;

/// Shadow rays stop this fraction short of the emitter, so that they do not hit the
/// emitter itself (pbrt's `ShadowEpsilon`).
pub const SHADOW_EPSILON: f32 = 1e-4;

/// What one shade call did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ShadeCounts {
    /// Paths whose ray missed the scene (ended here).
    pub missed: usize,
    /// Shadow rays queued.
    pub shadow_rays: usize,
}

/// Shades vertex `bounce` (0 = the camera ray's hit) of every path: emission seen by camera
/// rays, one NEE shadow ray per hit into `shadows`, and the continuation ray written back
/// into `paths`. Paths whose ray missed are marked not alive.
pub fn shade<E: Estimator>(
    world: &World,
    bounce: u32,
    paths: &mut PathQueue,
    hits: &HitQueue,
    shadows: &mut ShadowQueue,
) -> ShadeCounts {
    // Hoisted so that flat-shaded scenes never test for vertex normals per ray.
    match world.shading_normals {
        None => shade_with::<E, false>(world, bounce, paths, hits, shadows),
        Some(_) => shade_with::<E, true>(world, bounce, paths, hits, shadows),
    }
}

fn shade_with<E: Estimator, const SMOOTH: bool>(
    world: &World,
    bounce: u32,
    paths: &mut PathQueue,
    hits: &HitQueue,
    shadows: &mut ShadowQueue,
) -> ShadeCounts {
    shadows.clear();
    let mut missed = 0;
    let lights = &world.lights;
    let total_light_area = lights.total_area();
    let d = |which| dim::at_bounce(bounce, which);

    for i in 0..paths.len() {
        let triangle = hits.triangle[i];
        if triangle == NO_HIT {
            paths.alive[i] = false;
            missed += 1;
            continue;
        }
        let ray_direction = paths.direction[i];
        let key = paths.key[i];
        let throughput = paths.throughput[i];
        let surface = world.surfaces[triangle as usize];
        let material = world.materials[surface.material as usize];
        let vertices = world.vertices(triangle);
        let hit = hit_point(vertices, paths.origin[i], ray_direction);
        let p = hit.position;

        // Emitters are one-sided: they emit towards their counter-clockwise normal.
        let front = ray_direction.dot(surface.normal) < 0.0;
        if bounce == 0 && front && material.is_emissive() {
            paths.radiance[i] += throughput * material.emission;
        }

        // The Lambertian BRDF is two-sided: shade on the side the ray arrived from.
        let geometric = if front {
            surface.normal
        } else {
            -surface.normal
        };
        let normal = if SMOOTH {
            let n = world.shading_normals.as_ref().map_or(geometric, |all| {
                let [n0, n1, n2] = all[triangle as usize];
                (hit.barycentric.x * n0 + hit.barycentric.y * n1 + hit.barycentric.z * n2)
                    .normalize_or_zero()
            });
            if n.dot(geometric) < 0.0 { -n } else { n }
        } else {
            geometric
        };
        let albedo = material.reflectance;

        // Contribution from the light source: x' with pdf 1/A, dω = cos θ' dA / |x' − p|².
        let light = lights.sample(
            uniform(key, d(dim::LIGHT_SELECT)),
            Vec2::new(uniform(key, d(dim::LIGHT_U)), uniform(key, d(dim::LIGHT_V))),
        );
        let to_light = light.position - p;
        let distance_sq = to_light.length_squared();
        let wi = to_light / distance_sq.sqrt();
        let cos_theta = normal.dot(wi);
        let cos_theta_light = -light.normal.dot(wi);
        let above_geometry = !SMOOTH || geometric.dot(wi) > 0.0;
        if cos_theta > 0.0 && cos_theta_light > 0.0 && above_geometry && distance_sq > 0.0 {
            let geometry = cos_theta * cos_theta_light / distance_sq;
            let contribution =
                throughput * albedo * FRAC_1_PI * light.emission * (geometry * total_light_area);
            if contribution.max_element() > 0.0 {
                // Both ends leave their surfaces (pbrt's SpawnRayTo): a grazing ray aimed
                // at a point exactly on the emitter's plane would otherwise cross that plane
                // within rounding error of the point and be counted as blocked.
                let origin = offset_origin(p, geometric, wi);
                let target = offset_origin(light.position, light.normal, -wi);
                let span = target - origin;
                let distance = span.length();
                shadows.push(ShadowItem {
                    origin,
                    direction: span / distance,
                    distance: distance * (1.0 - SHADOW_EPSILON),
                    contribution,
                    path: i as u32,
                });
            }
        }

        // Contribution from other reflectors: one continuation direction.
        let (local, weight) = E::sample_continuation(Vec2::new(
            uniform(key, d(dim::DIRECTION_U)),
            uniform(key, d(dim::DIRECTION_V)),
        ));
        let next = to_world(local, normal);
        if SMOOTH && next.dot(geometric) <= 0.0 {
            // Below the true surface: the shading normal's hemisphere leaks here; end the path.
            paths.alive[i] = false;
            continue;
        }
        paths.throughput[i] = throughput * albedo * weight;
        paths.origin[i] = offset_origin(p, geometric, next);
        paths.direction[i] = next;
    }
    ShadeCounts {
        missed,
        shadow_rays: shadows.len(),
    }
}
