//! One vertex of the shade stage, as the lecture's `shade(p, wo)` computes it: the emission
//! the ray sees, a light sample for NEE, and the continuation. [`shade_vertex`] is the
//! reference that every lane kernel of this folder matches bit for bit; the shade stage
//! runs it over a queue ([`super::shade`]) and the per-path loop one path at a time
//! ([`crate::megakernel`]).

use super::bounce_lanes::{BounceBatch, BounceJob};
use super::nee_lanes::{NeeBatch, NeeJob};
use crate::estimator::{Estimator, power_heuristic};
use crate::features::FeatureSet;
use crate::geometry::surface::{SHADOW_EPSILON, SurfacePoint, hit_point, offset_origin};
use crate::material::bsdf::{Bsdf, BsdfSample, kinds};
use crate::policy::Depth;
use crate::queue::NO_HIT;
use crate::queue::{HitQueue, PathItem, PathQueue, ShadowItem};
use crate::sampling::rng::{dim, uniform, uniform2};
use crate::sampling::warp::{UNIFORM_HEMISPHERE_PDF, orthonormal_basis, uniform_hemisphere};
use crate::world::{Material, Surface, World};
use glam::{Vec2, Vec3};

/// What one shade call did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ShadeCounts {
    /// Paths whose ray missed the scene (ended here).
    pub missed: usize,
    /// Shadow rays queued.
    pub shadow_rays: usize,
    /// Texture lookups made (0 in a scene without textures: the lookup is compiled out).
    pub texture_lookups: usize,
    /// Scattering events at a dielectric (glass) surface.
    pub dielectric_events: usize,
}

/// [`shade_vertex`] of path `i` of `paths`, whose ray's hit is `hits`' entry `i`, adding to
/// its slot of `radiance`; the shadow ray, if any, carries that slot.
#[inline(always)]
pub(crate) fn shade_queued<E: Estimator, F: FeatureSet>(
    world: &World,
    depth: Depth,
    paths: &mut PathQueue,
    hits: &HitQueue,
    i: usize,
    radiance: &mut [Vec3],
) -> Vertex {
    let mut path = paths.get(i);
    let slot = path.slot;
    let mut vertex = shade_vertex::<E, F>(
        world,
        depth,
        &mut path,
        &mut radiance[slot as usize],
        hits.triangle[i],
        hits.t[i],
    );
    paths.set(i, path);
    vertex.shadow = vertex.shadow.map(|shadow| ShadowItem { slot, ..shadow });
    vertex
}

/// What shading one vertex produced besides the updated path.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Vertex {
    /// The ray hit nothing: the path has ended (and may gather the environment).
    pub missed: bool,
    /// The NEE shadow ray, if one is worth tracing (its `slot` field is 0: the caller's
    /// goes there).
    pub shadow: Option<ShadowItem>,
    /// A texture was looked up.
    pub texture_lookup: bool,
    /// The surface was a dielectric.
    pub dielectric: bool,
}

/// Shades one path's vertex `depth.bounce`, whose ray hit `triangle` at distance `t` (or
/// [`NO_HIT`]): adds the emission seen to `radiance`, prepares the NEE shadow ray, and turns
/// `path` into its continuation (or marks it ended). At the last vertex the path may have
/// (`depth.last`) no continuation is sampled, and NEE, the only strategy left for direct light there,
/// takes its full weight under MIS: a depth cap then cuts only light from farther vertices. The shade stage runs this over a whole queue; the
/// per-path loop ([`crate::megakernel`]) runs it one path at a time, so both pipelines do
/// the same arithmetic.
#[inline(always)]
pub fn shade_vertex<E: Estimator, F: FeatureSet>(
    world: &World,
    depth: Depth,
    path: &mut PathItem,
    radiance: &mut Vec3,
    triangle: u32,
    t: f32,
) -> Vertex {
    let batches = Batches {
        hit: None,
        nee: None,
        bounce: None,
        path: 0,
    };
    shade_vertex_with::<E, F>(world, depth, path, radiance, triangle, t, batches)
}

/// What the shade stage computes for many vertices at once instead of one at a time: every
/// vertex's hit point, and the NEE and the continuation of diffuse ones. Each gives the
/// scalar code's bits. The per-path loop passes none of them.
pub(super) struct Batches<'a> {
    /// The hit point, computed ahead with those of its neighbours in the queue.
    pub(super) hit: Option<SurfacePoint>,
    /// Takes the NEE of a Lambertian vertex lit by triangles.
    pub(super) nee: Option<&'a mut NeeBatch>,
    /// Takes the continuation of a Lambertian vertex and writes it into the path queue.
    pub(super) bounce: Option<&'a mut BounceBatch>,
    /// The path's index in the path queue.
    pub(super) path: u32,
}

/// [`shade_vertex`], with parts of a Lambertian vertex's shading handed to `batches`
/// (where given) instead of computed here.
#[inline(always)]
pub(super) fn shade_vertex_with<E: Estimator, F: FeatureSet>(
    world: &World,
    depth: Depth,
    path: &mut PathItem,
    radiance: &mut Vec3,
    triangle: u32,
    t: f32,
    batches: Batches<'_>,
) -> Vertex {
    let mut vertex = Vertex::default();
    if triangle == NO_HIT {
        path.alive = false;
        vertex.missed = true;
        return vertex;
    }
    let surface = world.surfaces[triangle as usize];
    let material = world.materials[surface.material as usize];
    let hit = batches
        .hit
        .unwrap_or_else(|| hit_point(world.vertices(triangle), path.origin, path.direction));
    let (bsdf, texture_lookup) = textured_bsdf::<F>(world, &material, triangle, &hit);
    vertex.texture_lookup = texture_lookup;

    // Emission seen by this ray. Emitters are one-sided: they emit towards their
    // counter-clockwise normal.
    let front = path.direction.dot(surface.normal) < 0.0;
    if front && material.is_emissive() {
        let weight =
            emission_weight::<E>(depth.bounce, path.prev_pdf, t, -path.direction, &surface);
        if weight > 0.0 {
            *radiance += path.throughput * material.emission * weight;
        }
    }

    let frame = shading_frame::<F>(world, &bsdf, &surface, front, triangle, &hit);
    let wo = frame.local_direction(-path.direction);

    // Contribution from the light source.
    if E::NEE && !bsdf.is_delta_among::<F>() {
        vertex.shadow =
            sample_light::<E, F>(world, depth, path, &hit, &frame, &bsdf, wo, batches.nee);
    }

    // Contribution from other reflectors: one continuation direction.
    vertex.dielectric =
        kinds::has(F::KINDS, kinds::DIELECTRIC) && matches!(bsdf, Bsdf::Dielectric { .. });
    if depth.last {
        path.alive = false;
        return vertex;
    }
    continue_path::<E, F>(
        depth,
        path,
        &hit,
        &frame,
        &bsdf,
        wo,
        batches.bounce,
        batches.path,
    );
    vertex
}

/// The BSDF of `material` at `hit` on `triangle`, its texture applied where the scene has
/// textures; and whether a texture was looked up.
#[inline(always)]
fn textured_bsdf<F: FeatureSet>(
    world: &World,
    material: &Material,
    triangle: u32,
    hit: &SurfacePoint,
) -> (Bsdf, bool) {
    match (F::TEXTURES, material.texture, &world.texcoords) {
        (true, Some(texture), Some(uvs)) => {
            let [a, b, c] = uvs[triangle as usize];
            let uv = hit.barycentric.x * a + hit.barycentric.y * b + hit.barycentric.z * c;
            let texel = world.textures[texture as usize].bilinear(uv);
            let bsdf = match material.bsdf {
                Bsdf::Lambertian { reflectance } => Bsdf::Lambertian {
                    reflectance: reflectance * texel,
                },
                Bsdf::Plastic {
                    diffuse,
                    specular,
                    alpha,
                } => Bsdf::Plastic {
                    diffuse: diffuse * texel,
                    specular,
                    alpha,
                },
                other => other,
            };
            (bsdf, true)
        }
        _ => (material.bsdf, false),
    }
}

/// The shading frame at a hit: the geometric normal on the side the BSDF shades, the
/// shading normal, and a tangent basis around it.
#[derive(Clone, Copy)]
struct Frame {
    /// The geometric normal, flipped to the side the ray arrived from for reflectors.
    geometric: Vec3,
    /// The shading normal (interpolated from vertex normals where the scene has them).
    normal: Vec3,
    /// The first tangent.
    tangent: Vec3,
    /// The second tangent.
    bitangent: Vec3,
}

impl Frame {
    /// World direction `v` in the frame's coordinates (the shading normal is z).
    #[inline(always)]
    fn local_direction(&self, v: Vec3) -> Vec3 {
        Vec3::new(
            v.dot(self.tangent),
            v.dot(self.bitangent),
            v.dot(self.normal),
        )
    }

    /// Local direction `v` in world coordinates.
    #[inline(always)]
    fn world_direction(&self, v: Vec3) -> Vec3 {
        self.tangent * v.x + self.bitangent * v.y + self.normal * v.z
    }
}

/// The [`Frame`] at `hit` on `triangle`, hit from the front (counter-clockwise side) or not.
/// Reflectors shade on the side the ray arrived from; a dielectric keeps its outside
/// (counter-clockwise) normal, so wo.z < 0 means "inside".
#[inline(always)]
fn shading_frame<F: FeatureSet>(
    world: &World,
    bsdf: &Bsdf,
    surface: &Surface,
    front: bool,
    triangle: u32,
    hit: &SurfacePoint,
) -> Frame {
    let geometric = if bsdf.is_two_sided_reflector_among::<F>() && !front {
        -surface.normal
    } else {
        surface.normal
    };
    let normal = if F::SMOOTH {
        let n = world.shading_normals.as_ref().map_or(geometric, |all| {
            let [n0, n1, n2] = all[triangle as usize];
            (hit.barycentric.x * n0 + hit.barycentric.y * n1 + hit.barycentric.z * n2)
                .normalize_or_zero()
        });
        if n.dot(geometric) < 0.0 { -n } else { n }
    } else {
        geometric
    };
    let (tangent, bitangent) = orthonormal_basis(normal);
    Frame {
        geometric,
        normal,
        tangent,
        bitangent,
    }
}

/// NEE at a non-delta vertex: a point x' on the lights with density pdf_area per unit
/// area, which dω = cos θ' dA / |x' − p|² turns into light_pdf per solid angle, and the
/// shadow ray that would carry its contribution (its `slot` 0: the caller's goes there).
/// A diffuse vertex lit by triangles hands its sample to `nee` instead, where given.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn sample_light<E: Estimator, F: FeatureSet>(
    world: &World,
    depth: Depth,
    path: &PathItem,
    hit: &SurfacePoint,
    frame: &Frame,
    bsdf: &Bsdf,
    wo: Vec3,
    nee: Option<&mut NeeBatch>,
) -> Option<ShadowItem> {
    let environment_selection = world.environment_selection;
    let lights = &world.lights;
    let (key, throughput) = (path.key, path.throughput);
    let d = |which| dim::at_bounce(depth.bounce, which);
    let Frame {
        geometric, normal, ..
    } = *frame;
    // One patch and no environment leave nothing to choose: skip that number's hash.
    let u_select = if F::ENVIRONMENT || lights.needs_selection() {
        uniform(key, d(dim::LIGHT_SELECT))
    } else {
        0.0
    };
    let u_point = Vec2::from(uniform2(key, d(dim::LIGHT_U)));
    if let (Some(batch), Bsdf::Lambertian { reflectance }) = (nee, *bsdf)
        && !F::ENVIRONMENT
    {
        batch.push(NeeJob {
            position: hit.position,
            error: hit.error,
            extent: hit.extent,
            geometric,
            normal,
            wo_z: wo.z,
            reflectance,
            throughput,
            light: lights.select(u_select.min(1.0 - f32::EPSILON)) as u32,
            u_point,
            slot: path.slot,
        });
        return None;
    }
    let light = if F::ENVIRONMENT && (u_select < environment_selection || lights.is_empty()) {
        world.environment.as_ref().map(|environment| {
            let s = environment.sample(u_point);
            LightPoint {
                direction: s.direction,
                radiance: s.radiance,
                pdf: s.pdf * environment_selection,
                target: None,
            }
        })
    } else {
        let u = if F::ENVIRONMENT {
            (u_select - environment_selection) / (1.0 - environment_selection)
        } else {
            u_select
        };
        let l = lights.sample(u.min(1.0 - f32::EPSILON), u_point);
        let to_light = l.position - hit.position;
        let distance_sq = to_light.length_squared();
        let direction = to_light / distance_sq.sqrt();
        let cos_theta_light = -l.normal.dot(direction);
        (cos_theta_light > 0.0 && distance_sq > 0.0).then(|| LightPoint {
            direction,
            radiance: l.emission,
            pdf: l.pdf_area * (1.0 - environment_selection) * distance_sq / cos_theta_light,
            target: Some((l.point, l.normal)),
        })
    };
    let light = light.filter(|l| l.pdf > 0.0 && geometric.dot(l.direction) > 0.0)?;
    let wi = frame.local_direction(light.direction);
    let f_cos = bsdf.eval_among::<F>(wo, wi);
    // Tested for "positive", so that a NaN queues nothing.
    let reflects = f_cos.max_element() > 0.0;
    if !reflects {
        return None;
    }
    let weight = if E::MIS && !depth.last {
        power_heuristic(light.pdf, bsdf.pdf_among::<F>(wo, wi))
    } else {
        1.0
    };
    let contribution = throughput * f_cos * light.radiance * (weight / light.pdf);
    let contributes = contribution.max_element() > 0.0;
    if !contributes {
        return None;
    }
    let origin = offset_origin(hit, geometric, light.direction);
    let (direction, distance) = match light.target {
        // Both ends leave their surfaces (pbrt's SpawnRayTo): a grazing ray aimed at a
        // point exactly on the emitter's plane would otherwise cross that plane within
        // rounding of the point and be counted as blocked.
        Some((point, normal)) => {
            let span = offset_origin(&point, normal, -light.direction) - origin;
            let length = span.length();
            (span / length, length * (1.0 - SHADOW_EPSILON))
        }
        None => (light.direction, f32::INFINITY),
    };
    Some(ShadowItem {
        origin,
        direction,
        distance,
        contribution,
        slot: 0,
    })
}

/// The continuation of a path at a vertex that is not its last: a direction from the BSDF
/// (or the uniform hemisphere, for the estimators that sample it), written into `path`,
/// or the path ended where the sample carries nothing. A diffuse vertex hands its
/// continuation to `bounce` instead, where given, as path `index` of the queue.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn continue_path<E: Estimator, F: FeatureSet>(
    depth: Depth,
    path: &mut PathItem,
    hit: &SurfacePoint,
    frame: &Frame,
    bsdf: &Bsdf,
    wo: Vec3,
    bounce: Option<&mut BounceBatch>,
    index: u32,
) {
    let key = path.key;
    let throughput = path.throughput;
    let d = |which| dim::at_bounce(depth.bounce, which);
    let u = Vec2::from(uniform2(key, d(dim::DIRECTION_U)));
    if let (Some(batch), Bsdf::Lambertian { reflectance }) = (bounce, *bsdf) {
        batch.push(BounceJob {
            path: index,
            position: hit.position,
            error: hit.error,
            extent: hit.extent,
            normal: frame.normal,
            wo_z: wo.z,
            reflectance,
            throughput,
            u,
        });
        return;
    }
    let sample = if E::UNIFORM_HEMISPHERE && !bsdf.is_delta_among::<F>() {
        let mut wi = uniform_hemisphere(u);
        if wo.z < 0.0 {
            wi.z = -wi.z;
        }
        let weight = bsdf.eval_among::<F>(wo, wi) / UNIFORM_HEMISPHERE_PDF;
        Some(BsdfSample {
            wi,
            weight,
            pdf: UNIFORM_HEMISPHERE_PDF,
            delta: false,
            eta: 1.0,
        })
    } else {
        bsdf.sample_among::<F>(wo, u, uniform(key, d(dim::LOBE)))
    };
    let Some(sample) = sample.filter(|s| s.weight.max_element() > 0.0) else {
        path.alive = false;
        return;
    };
    let next = frame.world_direction(sample.wi);
    let geometric = frame.geometric;
    if F::SMOOTH {
        // With shading normals a lobe can point to the wrong side of the true surface
        // (a reflection below it, a refraction that does not cross it): end such paths
        // rather than leak light through the surface.
        let reflected = sample.wi.z * wo.z > 0.0;
        if (geometric.dot(next) * geometric.dot(-path.direction) > 0.0) != reflected {
            path.alive = false;
            return;
        }
    }
    path.throughput = throughput * sample.weight;
    path.eta_scale *= sample.eta * sample.eta;
    path.prev_pdf = if sample.delta { 0.0 } else { sample.pdf };
    path.origin = offset_origin(hit, geometric, next);
    path.direction = next;
}

/// Adds the emission `emission` of `surface`, which path `i`'s ray (vertex `bounce`) hit
/// from the front, to the path's slot of `radiance`, with its [`emission_weight`]: what the
/// per-path code does at an emitter, for the lane kernels' rare emitter lanes.
#[inline(always)]
pub(crate) fn add_emission_seen<E: Estimator>(
    bounce: u32,
    paths: &PathQueue,
    hits: &HitQueue,
    i: usize,
    surface: &Surface,
    emission: Vec3,
    radiance: &mut [Vec3],
) {
    let weight = emission_weight::<E>(
        bounce,
        paths.prev_pdf[i],
        hits.t[i],
        -paths.direction[i],
        surface,
    );
    if weight > 0.0 {
        let slot = paths.slot[i] as usize;
        radiance[slot] += paths.throughput[i] * emission * weight;
    }
}

/// The estimator's weight on the emission of `surface` that vertex `bounce`'s ray (towards
/// `-wo_world`, from a BSDF sample of density `prev_pdf`, 0 after a delta bounce) sees at
/// distance `distance`: all of it where NEE could not have sampled it, its MIS weight
/// under `mis`, none under pure NEE ([`crate::estimator`]).
#[inline(always)]
pub(crate) fn emission_weight<E: Estimator>(
    bounce: u32,
    prev_pdf: f32,
    distance: f32,
    wo_world: Vec3,
    surface: &Surface,
) -> f32 {
    if bounce == 0 || prev_pdf == 0.0 || !E::NEE {
        1.0
    } else if E::MIS {
        let light_pdf = surface.emitter_pdf * distance * distance / wo_world.dot(surface.normal);
        power_heuristic(prev_pdf, light_pdf)
    } else {
        0.0
    }
}

/// A light sample as NEE uses it: where it is, what it sends, and how likely it was.
struct LightPoint {
    /// Unit direction from the shading point towards the light.
    direction: Vec3,
    /// Radiance arriving along it.
    radiance: Vec3,
    /// Density per solid angle of having sampled that direction (selection included).
    pdf: f32,
    /// The point and normal on an emitting triangle; `None` for the environment (infinitely far).
    target: Option<(SurfacePoint, Vec3)>,
}
