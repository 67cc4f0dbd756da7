//! Stage **shade + NEE**: at every hit, the emission the ray sees, direct light by a shadow
//! ray towards a point sampled on the emitters, then one continuation direction.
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
//! roulette is the compact stage's, and "shade(q, −wi)" is the next wave. An emitter that a
//! continuation ray hits adds its emission as the estimator's table says
//! ([`crate::estimator`]): nothing under pure NEE (the lecture's "non-emitting object"
//! rule, since NEE already counted it), its MIS weight under `mis`, all of it after a delta
//! bounce, which NEE cannot sample. It still reflects with its own BSDF, so the path goes
//! on from it.

pub mod bounce_lanes;
pub mod dielectric_lanes;
#[cfg(test)]
pub(crate) mod fixtures;
pub mod hit_lanes;
pub mod lambertian_lanes;
mod lane_group;
pub mod nee_lanes;

pub mod vertex;

use vertex::{Batches, ShadeCounts, shade_queued, shade_vertex_with};

use crate::estimator::Estimator;
use crate::features::FeatureSet;
use crate::kernels::{DiffuseLanes, bounce_in_lanes, diffuse_lanes, nee_in_lanes};
use crate::material::bsdf::{Bsdf, kinds};
use crate::policy::Depth;
use crate::queue::NO_HIT;
use crate::queue::{EscapedItem, EscapedQueue, HitQueue, PathQueue, ShadowItem, ShadowQueue};
use crate::world::World;
use bounce_lanes::BounceBatch;
use glam::Vec3;
use hit_lanes::HitPoints;
use nee_lanes::NeeBatch;

/// How many hits ahead the shade stage prefetches triangle records ([`World::prefetch_hit`]):
/// far enough for a load from memory to arrive before the vertex is shaded.
const HIT_LOOKAHEAD: usize = 8;

/// Shades vertex `depth.bounce` (0 = the camera ray's hit) of every path: emission (added to the
/// path's slot of the sample-radiance buffer `radiance`), one NEE shadow ray per non-delta
/// hit into `shadows`, and the continuation ray written back into `paths` (none at the path
/// policy's last vertex, `depth.last`). Paths whose ray missed end here; when the scene has an
/// environment their indices go to `escaped` for the escape stage. Paths whose
/// continuation carries nothing are marked not alive too. Compiled for the scene's feature
/// set `F` ([`crate::features`]).
pub fn shade<E: Estimator, F: FeatureSet>(
    world: &World,
    depth: Depth,
    paths: &mut PathQueue,
    hits: &HitQueue,
    shadows: &mut ShadowQueue,
    escaped: &mut EscapedQueue,
    radiance: &mut [Vec3],
) -> ShadeCounts {
    let lanes = diffuse_lanes(
        F::KINDS,
        F::SMOOTH,
        F::ENVIRONMENT,
        F::TEXTURES,
        E::UNIFORM_HEMISPHERE,
    );
    match lanes {
        DiffuseLanes::All => {
            escaped.clear();
            return lambertian_lanes::shade::<E>(world, depth, paths, hits, shadows, radiance);
        }
        DiffuseLanes::BesideOthers => {
            escaped.clear();
            return shade_diffuse_apart::<E, F>(world, depth, paths, hits, shadows, radiance);
        }
        DiffuseLanes::None(_) => {}
    }
    shadows.clear();
    escaped.clear();
    let mut counts = ShadeCounts::default();
    // Under the general kernel a scene without an environment has no escape queue.
    let queue_escaped = F::ENVIRONMENT && world.environment.is_some();
    // With triangle lights only, the NEE of diffuse vertices runs eight at a time
    // ([`crate::stage::shade::nee_lanes`]).
    let mut nee_batch = (E::NEE && nee_in_lanes(F::KINDS, F::ENVIRONMENT)).then(NeeBatch::new);
    // The continuations of diffuse vertices (in any scene without vertex normals) too.
    let mut bounce_batch = (!depth.last
        && bounce_in_lanes(F::KINDS, F::SMOOTH, E::UNIFORM_HEMISPHERE))
    .then(BounceBatch::new);
    let mis = E::MIS && !depth.last;
    let light_share = 1.0 - world.environment_selection;
    let mut hit_points = HitPoints::new();
    let n = paths.len();
    for i in 0..n {
        if i % hit_lanes::CHUNK == 0 {
            hit_points.compute(world, paths, hits, i, hit_lanes::CHUNK.min(n - i));
        }
        // The queue says which triangles come next, which a per-path loop cannot know: in
        // a large mesh their records are cache misses worth starting early.
        if i + HIT_LOOKAHEAD < n {
            world.prefetch_hit(hits.triangle[i + HIT_LOOKAHEAD]);
        }
        let mut path = paths.get(i);
        let slot = path.slot;
        let (triangle, t) = (hits.triangle[i], hits.t[i]);
        let gathered = &mut radiance[slot as usize];
        let batches = Batches {
            hit: Some(hit_points.get(i)),
            nee: nee_batch.as_mut(),
            bounce: bounce_batch.as_mut(),
            path: i as u32,
        };
        let vertex =
            shade_vertex_with::<E, F>(world, depth, &mut path, gathered, triangle, t, batches);
        if let Some(batch) = nee_batch.as_mut().filter(|b| b.is_full()) {
            batch.flush(&world.lights, mis, light_share, shadows);
        }
        paths.set(i, path);
        // After the path's own write, which the continuation overwrites.
        if let Some(batch) = bounce_batch.as_mut().filter(|b| b.is_full()) {
            batch.flush(paths);
        }
        counts.missed += usize::from(vertex.missed);
        counts.texture_lookups += usize::from(vertex.texture_lookup);
        counts.dielectric_events += usize::from(vertex.dielectric);
        if vertex.missed && queue_escaped {
            escaped.push(EscapedItem { path: i as u32 });
        }
        if let Some(shadow) = vertex.shadow {
            // A vertex whose NEE was scalar (not Lambertian) queues its shadow ray after
            // those of the diffuse vertices before it, as the per-path loop would.
            if let Some(batch) = nee_batch.as_mut().filter(|b| !b.is_empty()) {
                batch.flush(&world.lights, mis, light_share, shadows);
            }
            shadows.push(ShadowItem { slot, ..shadow });
        }
    }
    if let Some(batch) = nee_batch.as_mut() {
        batch.flush(&world.lights, mis, light_share, shadows);
    }
    if let Some(batch) = bounce_batch.as_mut() {
        batch.flush(paths);
    }
    counts.shadow_rays = shadows.len();
    counts
}

/// [`shade`] in a scene whose [`diffuse_lanes`] are [`DiffuseLanes::BesideOthers`]: the diffuse
/// vertices (and the misses) eight at a time ([`lambertian_lanes::shade_listed`]), then the
/// glass ones eight at a time ([`dielectric_lanes::shade_listed`]), then the others one at
/// a time. Their shadow rays are queued in that order, not the vertices':
/// without the branching estimator (whose `lecture` kernel samples the uniform hemisphere,
/// so never comes here) no two shadow rays of a wave share a radiance slot, so the order
/// cannot change the film's bits.
fn shade_diffuse_apart<E: Estimator, F: FeatureSet>(
    world: &World,
    depth: Depth,
    paths: &mut PathQueue,
    hits: &HitQueue,
    shadows: &mut ShadowQueue,
    radiance: &mut [Vec3],
) -> ShadeCounts {
    shadows.clear();
    let n = paths.len();
    let glass_apart = kinds::has(F::KINDS, kinds::DIELECTRIC);
    let (mut diffuse, mut glass, mut others) = (Vec::with_capacity(n), Vec::new(), Vec::new());
    for (i, &triangle) in hits.triangle.iter().enumerate().take(n) {
        if triangle == NO_HIT {
            diffuse.push(i as u32);
            continue;
        }
        match world.bsdf_of(triangle) {
            Bsdf::Lambertian { .. } => diffuse.push(i as u32),
            Bsdf::Dielectric { .. } if glass_apart => glass.push(i as u32),
            _ => others.push(i as u32),
        }
    }
    let mut counts = ShadeCounts {
        missed: lambertian_lanes::shade_listed::<E>(
            world, depth, paths, hits, &diffuse, shadows, radiance,
        ),
        dielectric_events: glass.len(),
        ..ShadeCounts::default()
    };
    dielectric_lanes::shade_listed::<E>(world, depth, paths, hits, &glass, radiance);
    for (k, &i) in others.iter().enumerate() {
        if let Some(&ahead) = others.get(k + HIT_LOOKAHEAD) {
            world.prefetch_hit(hits.triangle[ahead as usize]);
        }
        let vertex = shade_queued::<E, F>(world, depth, paths, hits, i as usize, radiance);
        counts.texture_lookups += usize::from(vertex.texture_lookup);
        counts.dielectric_events += usize::from(vertex.dielectric);
        if let Some(shadow) = vertex.shadow {
            shadows.push(shadow);
        }
    }
    counts.shadow_rays = shadows.len();
    counts
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimator::{BsdfOnly, Cosine, Mis};
    use crate::features::Features;
    use crate::stage::shade::fixtures::{
        assert_same_shading, bits, glass_world, paths, scalar, world_with,
    };
    use crate::world::Material;

    /// Every material kind, flat shading, no environment, no texture: the glossy box's
    /// kernel.
    type Mixed = Features<false, false, false, { kinds::ALL }>;

    /// Beside other materials, the general shade stage hands its diffuse vertices to the
    /// lanes ([`lambertian_lanes::shade_listed`]), its glass ones to [`crate::stage::shade::dielectric_lanes`]'s, and shades
    /// the others one at a time: every path and every radiance slot as the per-path loop
    /// leaves them, bit for bit, and the same shadow rays (queued diffuse first, so
    /// compared in a fixed order). Once with a GGX conductor wall, once with a glass wall
    /// and a glowing glass triangle in the middle, hit from both sides (refraction into and
    /// out of the glass, total internal reflection, emission seen).
    #[test]
    fn beside_metal_and_glass_the_diffuse_and_glass_vertices_shade_in_lanes_as_the_per_path_loop() {
        assert_eq!(
            diffuse_lanes(
                <Mixed as crate::material::bsdf::KindSet>::KINDS,
                false,
                false,
                false,
                false
            ),
            DiffuseLanes::BesideOthers
        );
        let conductor = Material {
            bsdf: Bsdf::Conductor {
                reflectance: Vec3::new(0.9, 0.8, 0.6),
                alpha: 0.3,
            },
            emission: Vec3::ZERO,
            texture: None,
        };
        let middle = Material::diffuse(Vec3::splat(0.2), Vec3::new(1.0, 9.0, 1.0));
        for world in [world_with(conductor, middle), glass_world()] {
            let (paths, hits) = paths(&world);
            let not_diffuse = |kind: fn(&Bsdf) -> bool| {
                (0..hits.len())
                    .filter(|&i| {
                        hits.triangle[i] != NO_HIT && kind(world.bsdf_of(hits.triangle[i]))
                    })
                    .count()
            };
            let metal = not_diffuse(|b| matches!(b, Bsdf::Conductor { .. }));
            let glass = not_diffuse(|b| matches!(b, Bsdf::Dielectric { .. }));
            assert!(metal + glass > 0, "some rays hit the metal or the glass");
            let key = |s: &ShadowItem| (s.slot, bits(s.origin), bits(s.direction));
            for bounce in [0, 3] {
                for last in [false, true] {
                    let depth = Depth { bounce, last };
                    check_mixed::<Mis>(&world, depth, &paths, &hits, key, glass);
                    check_mixed::<Cosine>(&world, depth, &paths, &hits, key, glass);
                    check_mixed::<BsdfOnly>(&world, depth, &paths, &hits, key, glass);
                }
            }
        }
    }

    fn check_mixed<E: Estimator>(
        world: &World,
        depth: Depth,
        paths: &PathQueue,
        hits: &HitQueue,
        key: impl Fn(&ShadowItem) -> (u32, [u32; 3], [u32; 3]),
        glass: usize,
    ) {
        let case = format!("{} at {depth:?}", E::NAME);
        let (want_paths, mut want_shadows, want_radiance) =
            scalar::<E, Mixed>(world, depth, paths.clone(), hits);
        let mut got_paths = paths.clone();
        let mut radiance = vec![Vec3::splat(0.125); got_paths.len()];
        let mut shadows = ShadowQueue::with_capacity(got_paths.len());
        let mut escaped = crate::queue::EscapedQueue::with_capacity(got_paths.len());
        let counts = crate::stage::shade::shade::<E, Mixed>(
            world,
            depth,
            &mut got_paths,
            hits,
            &mut shadows,
            &mut escaped,
            &mut radiance,
        );
        let misses = (0..hits.len())
            .filter(|&i| hits.triangle[i] == NO_HIT)
            .count();
        assert_eq!(counts.missed, misses, "{case}");
        assert_eq!(counts.dielectric_events, glass, "{case}");
        assert_eq!(counts.shadow_rays, want_shadows.len(), "{case}");
        let mut got_shadows: Vec<ShadowItem> = (0..shadows.len()).map(|i| shadows.get(i)).collect();
        got_shadows.sort_by_key(&key);
        want_shadows.sort_by_key(&key);
        assert_same_shading(
            &case,
            (got_paths, got_shadows, radiance),
            (want_paths, want_shadows, want_radiance),
        );
    }
}
