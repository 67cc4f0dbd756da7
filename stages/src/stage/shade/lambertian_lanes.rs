//! The shade stage of a scene whose every material is Lambertian, lit by triangles only
//! (the Cornell box), eight vertices at a time from the queues' arrays.
//!
//! The general shade stage ([`crate::stage::shade::shade`]) already runs a diffuse vertex's hit
//! point, NEE and continuation in lanes ([`crate::stage::shade::hit_lanes`], [`crate::stage::shade::nee_lanes`],
//! [`crate::stage::shade::bounce_lanes`]), but it walks the queue one vertex at a time to decide
//! what each vertex needs: it copies the path out of the queue's arrays and back, and each
//! vertex's inputs into the batches' arrays, about 400 bytes per vertex, and the loop's
//! bookkeeping was 20 % of a Cornell box render (perf, 1 thread). Where every vertex is a
//! diffuse reflector nothing needs deciding: this kernel loads eight vertices' rays, hits
//! and keys from the queues, computes their hit points, frames, random numbers, NEE and
//! continuations in lanes, and writes only what changed back. Only what is per vertex by
//! nature stays scalar: the triangle, material and light records the lanes gather, the
//! random numbers (counter-based hashes of each path's key) and the rare emitter hit.
//!
//! The arithmetic is the scalar code's ([`crate::stage::shade::vertex::shade_vertex`]), operation for
//! operation, so the images are bit-identical to the per-path loop's (`tests/pipelines.rs`)
//! and the shadow rays are queued in the vertices' order (which the branching estimator's
//! shared radiance slots need).
//!
//! In a scene that also holds glass, mirrors, metal or plastic (the glossy Cornell box,
//! otherwise flat-shaded, untextured and lit by triangles), the general stage lists the
//! wave's diffuse vertices and hands them here eight at a time ([`shade_listed`], the lanes
//! then gathering by index), its glass vertices to [`crate::stage::shade::dielectric_lanes`], and walks
//! only the others one at a time: the diffuse lanes made the glossy box's shade stage 1.15×
//! and its render 1.04–1.06× faster, the glass lanes 1.06× and 1.02× more (BENCHMARKS.md,
//! "The shade stage's lane kernels").

use crate::estimator::Estimator;
use crate::geometry::surface::hit_point_lanes;
use crate::material::bsdf::Bsdf;
use crate::policy::Depth;
use crate::queue::NO_HIT;
use crate::queue::{HitQueue, PathQueue, ShadowQueue};
use crate::sampling::rng::{dim, uniform, uniform2_lanes};
use crate::simd::vec3x8::Lanes3;
use crate::stage::shade::bounce_lanes::BounceLanes;
use crate::stage::shade::lane_group::{Consecutive, LaneGroup, listed_groups};
use crate::stage::shade::nee_lanes::NeeLanes;
use crate::stage::shade::vertex::{ShadeCounts, add_emission_seen};
use crate::world::{Surface, World};
use glam::Vec3;
use wide::f32x8;

const LANES: usize = 8;

/// [`crate::stage::shade::shade`] for a scene whose [`crate::kernels::diffuse_lanes`] are [`crate::kernels::DiffuseLanes::All`]: shades vertex
/// `depth.bounce` of every path in `paths` (whose rays' hits are `hits`), adding emission
/// to `radiance`, queueing NEE shadow rays into `shadows` and writing the continuations
/// into `paths`.
pub fn shade<E: Estimator>(
    world: &World,
    depth: Depth,
    paths: &mut PathQueue,
    hits: &HitQueue,
    shadows: &mut ShadowQueue,
    radiance: &mut [Vec3],
) -> ShadeCounts {
    shadows.clear();
    let mut counts = ShadeCounts::default();
    let n = paths.len();
    for start in (0..n).step_by(LANES) {
        // The next group's triangle records, which a large mesh would miss in the cache.
        for &triangle in hits
            .triangle
            .get(start + LANES..n.min(start + 2 * LANES))
            .into_iter()
            .flatten()
        {
            world.prefetch_hit(triangle);
        }
        let group = Consecutive {
            start,
            live: (n - start).min(LANES),
        };
        counts.missed += shade_lanes::<E>(world, depth, paths, hits, group, shadows, radiance);
    }
    counts.shadow_rays = shadows.len();
    counts
}

/// Shades, as [`shade`] does, the vertices of `paths` whose indices are `listed` (each a
/// diffuse reflector's, or a miss), eight at a time in the listed order, appending their
/// shadow rays to `shadows`; returns how many of their rays missed. For scenes where
/// [`crate::kernels::diffuse_lanes`] are [`crate::kernels::DiffuseLanes::BesideOthers`]: the general shade stage hands its diffuse vertices
/// here and shades the others one at a time.
pub fn shade_listed<E: Estimator>(
    world: &World,
    depth: Depth,
    paths: &mut PathQueue,
    hits: &HitQueue,
    listed: &[u32],
    shadows: &mut ShadowQueue,
    radiance: &mut [Vec3],
) -> usize {
    let mut missed = 0;
    for group in listed_groups(world, hits, listed) {
        missed += shade_lanes::<E>(world, depth, paths, hits, group, shadows, radiance);
    }
    missed
}

/// The surface a lane that missed computes with: finite, so its lanes stay quiet, and never
/// written back.
const NOWHERE: Surface = Surface {
    normal: Vec3::Z,
    material: 0,
    emitter_pdf: 0.0,
};

/// Shades the (up to eight) vertices of `group`; returns how many of their rays missed.
#[inline(always)]
fn shade_lanes<E: Estimator>(
    world: &World,
    depth: Depth,
    paths: &mut PathQueue,
    hits: &HitQueue,
    group: impl LaneGroup,
    shadows: &mut ShadowQueue,
    radiance: &mut [Vec3],
) -> usize {
    let Depth { bounce, last } = depth;
    let d = |which| dim::at_bounce(bounce, which);
    let live = group.live();
    // Lanes past the group's end repeat its last path and are not active.
    let path = |lane: usize| group.index(lane.min(live - 1));
    let triangle = group.gather(&hits.triangle);
    let mut active = 0u32;
    let mut missed = 0;
    for (lane, &triangle) in triangle.iter().enumerate().take(live) {
        if triangle == NO_HIT {
            paths.alive[group.index(lane)] = false;
            missed += 1;
        } else {
            active |= 1 << lane;
        }
    }
    if active == 0 {
        return missed;
    }
    let hit = |lane: usize| active & (1 << lane) != 0;
    let mut surface = [NOWHERE; LANES];
    let mut vertices = [[Vec3::ZERO, Vec3::X, Vec3::Y]; LANES];
    for lane in 0..LANES {
        if hit(lane) {
            surface[lane] = world.surfaces[triangle[lane] as usize];
            vertices[lane] = world.vertices(triangle[lane]);
        }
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
    let throughput = group.gather(&paths.throughput);
    let throughput = Lanes3::from_fn(|lane| throughput[lane]);

    // Emission seen, towards the emitters' counter-clockwise side. A diffuse reflector
    // shades on the side the ray arrived from.
    let surface_normal = Lanes3::from_fn(|lane| surface[lane].normal);
    let front = direction.dot(surface_normal).simd_lt(f32x8::ZERO);
    let geometric = Lanes3::select(front, surface_normal, -surface_normal);
    let wo_z = (-direction).dot(geometric);
    let front = front.to_bitmask();
    let mut reflectance = [Vec3::ZERO; LANES];
    for lane in 0..LANES {
        let material = &world.materials[surface[lane].material as usize];
        debug_assert!(!hit(lane) || matches!(material.bsdf, Bsdf::Lambertian { .. }));
        if let Bsdf::Lambertian { reflectance: r } = material.bsdf {
            reflectance[lane] = r;
        }
        if hit(lane) && front & (1 << lane) != 0 && material.is_emissive() {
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
    let reflectance = Lanes3::from_fn(|lane| reflectance[lane]);
    let key = group.gather(&paths.key);

    if E::NEE {
        let lights = &world.lights;
        let u_point = uniform2_lanes(&key, d(dim::LIGHT_U));
        let mut light = [0u32; LANES];
        if lights.needs_selection() {
            // A loop, not `key.map`: the map's closure was compiled out of line, a call per
            // lane (`objdump`).
            for (light, &key) in light.iter_mut().zip(&key) {
                let u_select = uniform(key, d(dim::LIGHT_SELECT));
                *light = lights.select(u_select.min(1.0 - f32::EPSILON)) as u32;
            }
        }
        NeeLanes {
            active,
            position: point.position,
            error: point.error,
            extent: point.extent,
            geometric,
            normal: geometric,
            wo_z,
            reflectance,
            throughput,
            light,
            u_point,
            slot: group.gather(&paths.slot),
        }
        .queue_shadow_rays(
            lights,
            E::MIS && !last,
            1.0 - world.environment_selection,
            shadows,
        );
    }

    if last {
        for lane in 0..live {
            paths.alive[group.index(lane)] = false;
        }
        return missed;
    }
    BounceLanes {
        active,
        path: std::array::from_fn(|lane| path(lane) as u32),
        position: point.position,
        error: point.error,
        extent: point.extent,
        normal: geometric,
        wo_z,
        reflectance,
        throughput,
        u: uniform2_lanes(&key, d(dim::DIRECTION_U)),
    }
    .continue_paths(paths);
    missed
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimator::{BsdfOnly, Cosine, Mis};
    use crate::features::Features;
    use crate::material::bsdf::kinds;
    use crate::stage::shade::fixtures::{assert_same_shading, paths, scalar, world};

    type Diffuse = Features<false, false, false, { kinds::LAMBERTIAN }>;

    fn check<E: Estimator>(world: &World, depth: Depth) {
        let (paths, hits) = self::paths(world);
        let want = scalar::<E, Diffuse>(world, depth, paths.clone(), &hits);
        let mut got_paths = paths;
        let mut radiance = vec![Vec3::splat(0.125); got_paths.len()];
        let mut shadows = ShadowQueue::with_capacity(got_paths.len());
        let counts = shade::<E>(
            world,
            depth,
            &mut got_paths,
            &hits,
            &mut shadows,
            &mut radiance,
        );
        let case = format!("{} at {depth:?}", E::NAME);
        let misses = (0..hits.len())
            .filter(|&i| hits.triangle[i] == NO_HIT)
            .count();
        assert!(misses > 0 && misses < hits.len(), "{case}: {misses} misses");
        assert_eq!(counts.missed, misses, "{case}");
        let got_shadows = (0..shadows.len()).map(|i| shadows.get(i)).collect();
        assert_same_shading(&case, (got_paths, got_shadows, radiance), want);
    }

    #[test]
    fn lanes_shade_as_the_per_path_loop_bit_for_bit() {
        let world = world();
        let patches = world.lights.patches();
        assert!(
            patches.iter().any(|p| p.parallelogram) && patches.iter().any(|p| !p.parallelogram),
            "a parallelogram light and a triangle light"
        );
        for bounce in [0, 3] {
            for last in [false, true] {
                let depth = Depth { bounce, last };
                check::<Mis>(&world, depth);
                check::<Cosine>(&world, depth);
                check::<BsdfOnly>(&world, depth);
            }
        }
    }

    #[test]
    fn the_test_box_has_emitters_seen_from_both_sides_and_black_walls() {
        // What the bit-for-bit test relies on to exercise every branch.
        let world = world();
        let (paths, hits) = paths(&world);
        let (mut front_emitter, mut back_emitter, mut black) = (0, 0, 0);
        for i in 0..paths.len() {
            let Some(surface) = world.surfaces.get(hits.triangle[i] as usize) else {
                continue;
            };
            let material = &world.materials[surface.material as usize];
            let front = paths.direction[i].dot(surface.normal) < 0.0;
            if material.is_emissive() {
                if front {
                    front_emitter += 1;
                } else {
                    back_emitter += 1;
                }
            }
            if let Bsdf::Lambertian { reflectance } = material.bsdf {
                black += usize::from(reflectance == Vec3::ZERO);
            }
        }
        assert!(
            front_emitter > 0 && back_emitter > 0 && black > 0,
            "{front_emitter} {back_emitter} {black}"
        );
    }
}
