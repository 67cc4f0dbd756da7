//! Next-event estimation at diffuse vertices, eight at a time.
//!
//! Per vertex, NEE is a chain of dependent square roots and divisions (the point on the
//! light, the direction to it, its density, the two offset ends of the shadow ray and their
//! distance): on the Cornell box, 39 ns per shaded vertex, half of the shade stage
//! (`--estimator bsdf` against `mis` on the same paths, BENCHMARKS.md), most of it
//! plausibly waiting on that chain: a vertex's whole shade is too long for the CPU to
//! overlap the next one's. The wavefront has the vertices side by side, so in scenes whose
//! lights are all triangles, the shade stage only collects each Lambertian vertex's inputs
//! ([`NeeJob`]) and this kernel runs the chain for eight vertices in the lanes of one set
//! of registers: on the all-diffuse Cornell box the shade stage took 20 % less time
//! (1 thread), the render 4–7 % (BENCHMARKS.md, "The shade stage's lane kernels").
//!
//! Every lane repeats the scalar code of [`crate::stage::shade::vertex::shade_vertex`] operation for
//! operation (the same products, sums and comparisons in the same order, no fused
//! multiply-add), so the shadow rays, and the images, are bit-identical to the per-path loop's
//! (`tests/pipelines.rs`). Shadow rays are queued in the order of the vertices, as the
//! scalar code queues them: the branching estimator's children share their parent's
//! radiance slot, so the order in which the occlude stage adds their light is part of the
//! image's bits.

use crate::geometry::surface::{
    PointLanes, SHADOW_EPSILON, offset_origin_lanes, point_from_barycentric_lanes,
};
use crate::light::lights::{LightPatch, Lights};
use crate::queue::{ShadowItem, ShadowQueue, soa_batch};
use crate::simd::vec3x8::{Lanes3, load_lanes, load_lanes3};
use glam::{Vec2, Vec3};
use std::f32::consts::FRAC_1_PI;
use wide::f32x8;

/// Vertices collected before a pass of the kernel: eight batches of eight lanes, small
/// enough to stay in the L1 cache.
pub const CAPACITY: usize = 64;

const LANES: usize = 8;

soa_batch! {
    /// Diffuse vertices waiting for NEE, structure-of-arrays in lane-sized groups: one
    /// [`NeeJob`] (what NEE needs from one diffuse vertex) per push.
    pub struct NeeBatch / NeeJob [CAPACITY] {
        /// The shading point ([`crate::geometry::surface::SurfacePoint`]).
        pub position: Vec3,
        /// Per-coordinate bound on the position's rounding error.
        pub error: Vec3,
        /// The point's triangle's extent.
        pub extent: f32,
        /// The geometric normal on the side the ray arrived from.
        pub geometric: Vec3,
        /// The shading normal (the geometric one without vertex normals).
        pub normal: Vec3,
        /// cos θ of the outgoing direction in the shading frame.
        pub wo_z: f32,
        /// The Lambertian reflectance (after any texture).
        pub reflectance: Vec3,
        /// The path's throughput.
        pub throughput: Vec3,
        /// The light patch chosen (an index into [`Lights::patches`]).
        pub light: u32,
        /// The uniform numbers that place the point on it.
        pub u_point: Vec2,
        /// The path's slot in the sample-radiance buffer.
        pub slot: u32,
    }
}

impl NeeBatch {
    /// Computes every vertex's shadow ray, queues those worth tracing into `shadows` in the
    /// vertices' order, and empties the batch. `mis` weighs each light sample against the
    /// BSDF's density (the estimator's rule at this vertex); `light_share` is the share of
    /// light samples that go to the triangles (1 without an environment).
    pub fn flush(
        &mut self,
        lights: &Lights,
        mis: bool,
        light_share: f32,
        shadows: &mut ShadowQueue,
    ) {
        for start in (0..self.len).step_by(LANES) {
            self.run_lanes(start, lights, mis, light_share, shadows);
        }
        self.len = 0;
    }

    /// One group of up to eight vertices from `start`; lanes past the batch's end repeat
    /// its last vertex and queue nothing.
    #[inline(always)]
    fn run_lanes(
        &self,
        start: usize,
        lights: &Lights,
        mis: bool,
        light_share: f32,
        shadows: &mut ShadowQueue,
    ) {
        let live = (self.len - start).min(LANES);
        let lanes = |a: &[f32; CAPACITY]| load_lanes(a, start, live);
        let vec3x8 = |a: &[[f32; CAPACITY]; 3]| load_lanes3(a, start, live);
        let vertex = |lane: usize| start + lane.min(live - 1);
        let group = NeeLanes {
            active: (1u32 << live) - 1,
            position: vec3x8(&self.position),
            error: vec3x8(&self.error),
            extent: lanes(&self.extent),
            geometric: vec3x8(&self.geometric),
            normal: vec3x8(&self.normal),
            wo_z: lanes(&self.wo_z),
            reflectance: vec3x8(&self.reflectance),
            throughput: vec3x8(&self.throughput),
            light: std::array::from_fn(|lane| self.light[vertex(lane)]),
            u_point: [lanes(&self.u_point[0]), lanes(&self.u_point[1])],
            slot: std::array::from_fn(|lane| self.slot[vertex(lane)]),
        };
        group.queue_shadow_rays(lights, mis, light_share, shadows);
    }
}

/// Eight diffuse vertices' NEE inputs, one per lane: what [`NeeJob`] holds for one vertex.
pub struct NeeLanes {
    /// Bit `lane` set for the lanes that hold a vertex; the others queue nothing (their
    /// inputs only need to be finite or NaN, and `light` a valid index).
    pub active: u32,
    /// The shading points.
    pub position: Lanes3,
    /// Per-coordinate bounds on the positions' rounding error.
    pub error: Lanes3,
    /// The points' triangles' extents.
    pub extent: f32x8,
    /// The geometric normals on the side the rays arrived from.
    pub geometric: Lanes3,
    /// The shading normals.
    pub normal: Lanes3,
    /// cos θ of the outgoing directions in the shading frames.
    pub wo_z: f32x8,
    /// The Lambertian reflectances.
    pub reflectance: Lanes3,
    /// The paths' throughputs.
    pub throughput: Lanes3,
    /// The light patches chosen (indices into [`Lights::patches`]).
    pub light: [u32; LANES],
    /// The uniform numbers that place the points on them.
    pub u_point: [f32x8; 2],
    /// The paths' slots in the sample-radiance buffer.
    pub slot: [u32; LANES],
}

impl NeeLanes {
    /// Computes the active lanes' shadow rays and queues those worth tracing into
    /// `shadows`, in lane order ([`NeeBatch::flush`]'s rules).
    #[inline(always)]
    pub fn queue_shadow_rays(
        &self,
        lights: &Lights,
        mis: bool,
        light_share: f32,
        shadows: &mut ShadowQueue,
    ) {
        let patches = lights.patches();
        let chosen: [&LightPatch; LANES] =
            std::array::from_fn(|lane| &patches[self.light[lane] as usize]);
        // With one patch (the Cornell box's light) every lane chose it: its fields are
        // broadcast rather than gathered lane by lane, some 150 instructions per group.
        let only = match patches {
            [only] => Some(only),
            _ => None,
        };
        let light_lanes = |field: fn(&LightPatch) -> Vec3| match only {
            Some(patch) => Lanes3::splat(field(patch)),
            None => Lanes3::from_fn(|lane| field(chosen[lane])),
        };
        let v0 = light_lanes(|t| t.vertices[0]);
        let v1 = light_lanes(|t| t.vertices[1]);
        let v2 = light_lanes(|t| t.vertices[2]);
        let light_normal = light_lanes(|t| t.normal);
        let emission = light_lanes(|t| t.emission);
        let parallelogram = match only {
            Some(patch) => f32x8::splat(f32::from(u8::from(patch.parallelogram))),
            None => f32x8::from(chosen.map(|t| f32::from(u8::from(t.parallelogram)))),
        }
        .simd_gt(f32x8::ZERO);

        // Lights::sample: LightPatch::barycentric, point_from_barycentric, area_pdf.
        let [u, v] = self.u_point;
        let su = u.sqrt();
        let b1 = parallelogram.select(u, v * su);
        let b2 = parallelogram.select(v, f32x8::ONE - su);
        let (mut light_point, _) = point_from_barycentric_lanes(v0, v1, v2, b1, b2);
        light_point.error = light_point.error + light_lanes(|t| t.mismatch);
        let light_position = light_point.position;
        let pdf_area = (f32x8::splat(0.2126) * emission.x
            + f32x8::splat(0.7152) * emission.y
            + f32x8::splat(0.0722) * emission.z)
            / f32x8::splat(lights.total_power());

        // The direction to the point and its density per solid angle.
        let position = self.position;
        let to_light = light_position - position;
        let distance_sq = to_light.dot(to_light);
        let direction = to_light / distance_sq.sqrt();
        let cos_theta_light = -light_normal.dot(direction);
        let pdf = pdf_area * f32x8::splat(light_share) * distance_sq / cos_theta_light;
        let geometric = self.geometric;
        let mut worth = cos_theta_light.simd_gt(f32x8::ZERO)
            & distance_sq.simd_gt(f32x8::ZERO)
            & pdf.simd_gt(f32x8::ZERO)
            & geometric.dot(direction).simd_gt(f32x8::ZERO);

        // Bsdf::eval_among and pdf_among for a Lambertian reflector.
        let wo_z = self.wo_z;
        let wi_z = direction.dot(self.normal);
        let same_side = !(wo_z * wi_z).simd_le(f32x8::ZERO);
        let cos = wi_z.abs();
        let f_cos = Lanes3::select(
            same_side,
            self.reflectance.scale(f32x8::splat(FRAC_1_PI) * cos),
            Lanes3::splat(Vec3::ZERO),
        );
        worth &= f_cos.max_element().simd_gt(f32x8::ZERO);
        let weight = if mis {
            // power_heuristic(pdf, bsdf_pdf).
            let bsdf_pdf =
                same_side.select(cos.max(f32x8::ZERO) * f32x8::splat(FRAC_1_PI), f32x8::ZERO);
            let (a, b) = (pdf * pdf, bsdf_pdf * bsdf_pdf);
            (a + b)
                .simd_gt(f32x8::ZERO)
                .select(a / (a + b), f32x8::ZERO)
        } else {
            f32x8::ONE
        };
        let contribution = (self.throughput * f_cos * emission).scale(weight / pdf);
        worth &= contribution.max_element().simd_gt(f32x8::ZERO);
        let mut worth = worth.to_bitmask() & self.active;
        if worth == 0 {
            return;
        }

        // Both ends leave their surfaces, as in the scalar code (pbrt's SpawnRayTo).
        let shading_point = PointLanes {
            position,
            error: self.error,
            extent: self.extent,
        };
        let origin = offset_origin_lanes(&shading_point, geometric, direction);
        let target = offset_origin_lanes(&light_point, light_normal, -direction);
        let span = target - origin;
        let length = span.dot(span).sqrt();
        let shadow_direction = span / length;
        let distance = (length * f32x8::splat(1.0 - SHADOW_EPSILON)).to_array();
        while worth != 0 {
            let lane = worth.trailing_zeros() as usize;
            worth &= worth - 1;
            shadows.push(ShadowItem {
                origin: origin.lane(lane),
                direction: shadow_direction.lane(lane),
                distance: distance[lane],
                contribution: contribution.lane(lane),
                slot: self.slot[lane],
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::light::lights::LightTriangle;
    use crate::test_support::lcg;

    /// Three emitters over the plane z = 0: a triangle facing it, one facing away, and a
    /// square (two triangles, sampled as one parallelogram) facing it.
    fn lights() -> Lights {
        let facing_down = LightTriangle {
            vertices: [
                Vec3::new(-1.0, -1.0, 2.0),
                Vec3::new(-1.0, 1.0, 2.0),
                Vec3::new(1.0, -1.0, 2.0),
            ],
            normal: Vec3::NEG_Z,
            emission: Vec3::new(4.0, 3.0, 2.0),
        };
        let facing_up = LightTriangle {
            normal: Vec3::Z,
            ..facing_down
        };
        let square = |a: [f32; 2], b: [f32; 2], c: [f32; 2]| LightTriangle {
            vertices: [a, b, c].map(|[x, y]| Vec3::new(x, y, 2.0)),
            normal: Vec3::NEG_Z,
            emission: Vec3::new(1.0, 2.0, 3.0),
        };
        let lights = Lights::new(vec![
            facing_down,
            facing_up,
            square([2.0, 2.0], [2.0, 3.0], [3.0, 3.0]),
            square([2.0, 2.0], [3.0, 3.0], [3.0, 2.0]),
        ]);
        assert_eq!(lights.len(), 3);
        assert!(lights.patches()[2].parallelogram);
        lights
    }

    fn jobs(n: usize) -> Vec<NeeJob> {
        let mut state = 7;
        (0..n)
            .map(|i| {
                let mut r = || lcg(&mut state);
                let position = Vec3::new(r(), r(), 0.0);
                NeeJob {
                    position,
                    error: position.abs() * 1e-7,
                    extent: 2.0,
                    geometric: Vec3::Z,
                    normal: Vec3::new(0.2 * r(), 0.2 * r(), 1.0).normalize(),
                    wo_z: 0.5 + 0.5 * r(),
                    reflectance: Vec3::splat(0.5 + 0.4 * r()),
                    throughput: Vec3::splat(1.0 + r()),
                    light: (i % 3) as u32,
                    u_point: Vec2::new(0.5 + 0.5 * r(), 0.5 + 0.5 * r()),
                    slot: i as u32,
                }
            })
            .collect()
    }

    fn run(jobs: &[NeeJob], flush_every: usize, mis: bool) -> Vec<ShadowItem> {
        let lights = lights();
        let mut shadows = ShadowQueue::with_capacity(jobs.len());
        let mut batch = NeeBatch::new();
        for job in jobs {
            batch.push(*job);
            if batch.len == flush_every || batch.is_full() {
                batch.flush(&lights, mis, 1.0, &mut shadows);
            }
        }
        batch.flush(&lights, mis, 1.0, &mut shadows);
        (0..shadows.len()).map(|i| shadows.get(i)).collect()
    }

    #[test]
    fn lanes_are_independent_and_rays_keep_the_vertices_order() {
        // 150 vertices: full groups, a partial group of 6, and batches flushed when full.
        let jobs = jobs(150);
        for mis in [false, true] {
            let one_at_a_time = run(&jobs, 1, mis);
            assert_eq!(run(&jobs, CAPACITY, mis), one_at_a_time);
            assert_eq!(run(&jobs, 5, mis), one_at_a_time);
            // Only the emitters facing the plane light it.
            assert_eq!(one_at_a_time.len(), 100);
            assert!(one_at_a_time.windows(2).all(|w| w[0].slot < w[1].slot));
            assert!(one_at_a_time.iter().all(|s| s.slot % 3 != 1));
        }
    }

    #[test]
    fn a_shadow_ray_runs_from_above_the_plane_to_just_below_the_light() {
        for shadow in run(&jobs(40), CAPACITY, true) {
            assert!(shadow.origin.z > 0.0 && shadow.direction.z > 0.0);
            let end = shadow.origin + shadow.direction * shadow.distance;
            assert!(end.z < 2.0 && end.z > 1.99, "{end}");
            assert!(shadow.contribution.min_element() > 0.0);
        }
    }
}
