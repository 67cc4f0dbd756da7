//! The shade stage's glass vertices, eight at a time.
//!
//! A smooth dielectric is a delta BSDF: no NEE, one Fresnel-chosen reflection or refraction,
//! no trigonometry, so walked one vertex at a time its cost was mostly the general stage's
//! per-vertex bookkeeping (the path copied out of the queue's arrays and back, the BSDF
//! matched at run time). In scenes whose diffuse vertices run in lanes beside other
//! materials ([`crate::kernels::DiffuseLanes::BesideOthers`]) the general stage lists
//! its glass vertices too and hands them here: hit point, emission seen, frame, Fresnel
//! choice, new direction, throughput and offset origin in lanes, each with the scalar
//! code's operations in the same order ([`crate::stage::shade::vertex::shade_vertex`], [`crate::material::bsdf`]'s
//! `sample_dielectric`, [`crate::material::microfacet::fresnel_dielectric`]), so every bit is the
//! per-path loop's. On the glossy box: shade 1.06×, the render 1.02× (BENCHMARKS.md,
//! "The shade stage's lane kernels").

use crate::estimator::Estimator;
use crate::geometry::surface::{hit_point_lanes, offset_origin_lanes};
use crate::material::bsdf::Bsdf;
use crate::material::microfacet::fresnel_dielectric_lanes;
use crate::policy::Depth;
use crate::queue::{HitQueue, PathQueue};
use crate::sampling::rng::{dim, uniform};
use crate::sampling::warp::orthonormal_basis_lanes;
use crate::simd::vec3x8::Lanes3;
use crate::stage::shade::lane_group::{LaneGroup, Listed, listed_groups};
use crate::stage::shade::vertex::add_emission_seen;
use crate::world::World;
use glam::Vec3;
use wide::f32x8;

const LANES: usize = 8;

/// Shades the vertices of `paths` whose indices are `listed` (each a hit on a dielectric),
/// eight at a time: emission seen into `radiance`, and the continuation written into
/// `paths` (none at the policy's last vertex). Glass queues no shadow ray.
pub fn shade_listed<E: Estimator>(
    world: &World,
    depth: Depth,
    paths: &mut PathQueue,
    hits: &HitQueue,
    listed: &[u32],
    radiance: &mut [Vec3],
) {
    for group in listed_groups(world, hits, listed) {
        shade_lanes::<E>(world, depth, paths, hits, group, radiance);
    }
}

/// Shades the (up to eight) glass vertices of `group`.
#[inline(always)]
fn shade_lanes<E: Estimator>(
    world: &World,
    depth: Depth,
    paths: &mut PathQueue,
    hits: &HitQueue,
    group: Listed<'_>,
    radiance: &mut [Vec3],
) {
    let Depth { bounce, last } = depth;
    let live = group.live();
    let triangle = group.gather(&hits.triangle);
    // Loops, not `map`: array maps' closures are compiled out of line, a call per lane
    // (as `lambertian_lanes` found too).
    let mut surface = [world.surfaces[triangle[0] as usize]; LANES];
    let mut vertices = [world.vertices(triangle[0]); LANES];
    for lane in 1..LANES {
        surface[lane] = world.surfaces[triangle[lane] as usize];
        vertices[lane] = world.vertices(triangle[lane]);
    }
    // The hit points, written out in each lane kernel rather than shared through a
    // helper: behind one, the compiler left the lanes' gathers out of line (the shade
    // stage 11 % slower on the glossy box).
    let direction = group.gather(&paths.direction);
    let origin = group.gather(&paths.origin);
    let direction = Lanes3::from_fn(|lane| direction[lane]);
    let (point, _) = hit_point_lanes(
        Lanes3::from_fn(|lane| vertices[lane][0]),
        Lanes3::from_fn(|lane| vertices[lane][1]),
        Lanes3::from_fn(|lane| vertices[lane][2]),
        Lanes3::from_fn(|lane| origin[lane]),
        direction,
    );

    // Emission seen (glass that glows is rare: lane by lane). A dielectric keeps its
    // outside (counter-clockwise) normal as the frame's, whichever side the ray comes from.
    let normal = Lanes3::from_fn(|lane| surface[lane].normal);
    let front = direction.dot(normal).simd_lt(f32x8::ZERO).to_bitmask();
    let mut ior = [1.0f32; LANES];
    let mut transmission = [Vec3::ONE; LANES];
    for lane in 0..LANES {
        let material = &world.materials[surface[lane].material as usize];
        debug_assert!(matches!(material.bsdf, Bsdf::Dielectric { .. }));
        if let Bsdf::Dielectric {
            ior: eta,
            transmission: tint,
        } = material.bsdf
        {
            (ior[lane], transmission[lane]) = (eta, tint);
        }
        if lane < live && front & (1 << lane) != 0 && material.is_emissive() {
            add_emission_seen::<E>(
                bounce,
                paths,
                hits,
                group.index(lane),
                &surface[lane],
                material.emission,
                radiance,
            );
        }
    }
    if last {
        for lane in 0..live {
            paths.alive[group.index(lane)] = false;
        }
        return;
    }

    // The outgoing direction in the shading frame.
    let (tangent, bitangent) = orthonormal_basis_lanes(normal);
    let wo_world = -direction;
    let wo = Lanes3 {
        x: wo_world.dot(tangent),
        y: wo_world.dot(bitangent),
        z: wo_world.dot(normal),
    };
    let key = group.gather(&paths.key);
    let d = dim::at_bounce(bounce, dim::LOBE);
    let mut u_lobe = [0.0f32; LANES];
    for (u, &key) in u_lobe.iter_mut().zip(&key) {
        *u = uniform(key, d);
    }
    let u_lobe = f32x8::from(u_lobe);

    // sample_dielectric: η_t / η_i towards the side the light leaves by, the Fresnel
    // reflectance (1 under total internal reflection), then a mirror reflection with that
    // probability or else the refraction.
    let (one, zero) = (f32x8::ONE, f32x8::ZERO);
    let ior = f32x8::from(ior);
    let entering = wo.z.simd_gt(zero);
    let eta = entering.select(ior, one / ior);
    let cos_o = wo.z.abs();
    let sin2_t = (one - cos_o * cos_o).max(zero) / (eta * eta);
    let reflectance = fresnel_dielectric_lanes(cos_o, eta, sin2_t);
    let reflects = u_lobe.simd_lt(reflectance);
    let cos_t = (one - sin2_t).max(zero).sqrt();
    let side = entering.select(one, -one);
    let n_scale = cos_o / eta - cos_t;
    let refracted = Lanes3 {
        x: (-wo.x) / eta + zero * n_scale,
        y: (-wo.y) / eta + zero * n_scale,
        z: (-wo.z) / eta + side * n_scale,
    };
    let mirrored = Lanes3 {
        x: -wo.x,
        y: -wo.y,
        z: wo.z,
    };
    let wi = Lanes3::select(reflects, mirrored, refracted);
    let eta_sq = eta * eta;
    let tint = Lanes3::from_fn(|lane| transmission[lane]) / eta_sq;
    let weight = Lanes3::select(reflects, Lanes3::splat(Vec3::ONE), tint);
    let eta_out = reflects.select(one, eta);
    let carries = weight.max_element().simd_gt(zero).to_bitmask();

    let next = tangent.scale(wi.x) + bitangent.scale(wi.y) + normal.scale(wi.z);
    let origin = offset_origin_lanes(&point, normal, next);
    let throughput = group.gather(&paths.throughput);
    let throughput = Lanes3::from_fn(|lane| throughput[lane]) * weight;
    let eta_factor = (eta_out * eta_out).to_array();
    for (lane, &eta_factor) in eta_factor.iter().enumerate().take(live) {
        let i = group.index(lane);
        if carries & (1 << lane) == 0 {
            paths.alive[i] = false;
            continue;
        }
        paths.throughput[i] = throughput.lane(lane);
        paths.eta_scale[i] *= eta_factor;
        paths.prev_pdf[i] = 0.0;
        paths.origin[i] = origin.lane(lane);
        paths.direction[i] = next.lane(lane);
    }
}

#[cfg(test)]
mod tests {
    use crate::material::bsdf::Bsdf;
    use crate::stage::shade::fixtures::{glass_world, paths};

    /// The glass test box (`shade::tests`' second world) has rays that enter the glass,
    /// rays that leave it, rays that reflect totally inside it, and rays that see its glow.
    #[test]
    fn the_glass_test_box_refracts_both_ways_and_reflects_totally() {
        let world = glass_world();
        let (paths, hits) = paths(&world);
        let (mut entering, mut leaving, mut total, mut glow) = (0, 0, 0, 0);
        for i in 0..paths.len() {
            let triangle = hits.triangle[i];
            let Some(surface) = world.surfaces.get(triangle as usize) else {
                continue;
            };
            let Bsdf::Dielectric { ior, .. } = *world.bsdf_of(triangle) else {
                continue;
            };
            let cos = -paths.direction[i].dot(surface.normal);
            if cos > 0.0 {
                entering += 1;
                glow += usize::from(world.materials[surface.material as usize].is_emissive());
            } else {
                leaving += 1;
                // Leaving glass of index η, light totally reflects where sin θ > 1/η.
                total += usize::from((1.0 - cos * cos).sqrt() * ior > 1.0);
            }
        }
        assert!(
            entering > 0 && leaving > 0 && total > 0 && glow > 0,
            "{entering} {leaving} {total} {glow}"
        );
    }
}
