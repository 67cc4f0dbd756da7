//! The continuation of paths at diffuse vertices, eight at a time.
//!
//! After NEE ([`crate::stage::shade::nee_lanes`]), the other chain of dependent arithmetic in a
//! diffuse vertex's shade is its continuation: the concentric disk (a division and two
//! polynomials), the square root that lifts it onto the hemisphere, the shading frame
//! (another division), the direction in world space and the new ray's origin offset out of
//! the hit point's error box. In scenes with Lambertian materials and without vertex
//! normals, the shade stage collects each diffuse vertex's inputs ([`BounceJob`]) and this
//! kernel runs that chain for eight vertices in the lanes of one set of registers, writing
//! the continuations into the path queue. A per-path loop cannot: it has one vertex at a
//! time.
//!
//! Every lane repeats the scalar code (`Bsdf::sample_among` for a Lambertian reflector,
//! [`crate::sampling::warp::cosine_hemisphere`], [`crate::sampling::warp::orthonormal_basis`] and the shade
//! stage's update of the path) operation for operation, so the paths, and the images, are
//! bit-identical to the per-path loop's (`tests/pipelines.rs`).

use crate::geometry::surface::{PointLanes, offset_origin_lanes};
use crate::queue::PathQueue;
use crate::queue::soa_batch;
use crate::sampling::sincos::sin_cos_quarter_lanes;
use crate::sampling::warp::orthonormal_basis_lanes;
use crate::simd::vec3x8::{Lanes3, load_lanes, load_lanes3};
use glam::{Vec2, Vec3};
use std::f32::consts::{FRAC_1_PI, FRAC_PI_4};
use wide::f32x8;

/// Vertices collected before a pass of the kernel, as for NEE: small enough to stay in the
/// L1 cache.
pub const CAPACITY: usize = 64;

const LANES: usize = 8;

soa_batch! {
    /// Diffuse vertices waiting for their continuations, structure-of-arrays: one
    /// [`BounceJob`] (what the continuation of one diffuse vertex needs) per push.
    pub struct BounceBatch / BounceJob [CAPACITY] {
        /// The path's index in the path queue, where its continuation goes.
        pub path: u32,
        /// The shading point ([`crate::geometry::surface::SurfacePoint`]).
        pub position: Vec3,
        /// Per-coordinate bound on the position's rounding error.
        pub error: Vec3,
        /// The point's triangle's extent.
        pub extent: f32,
        /// The geometric normal on the side the ray arrived from, which is also the shading
        /// normal (no vertex normals).
        pub normal: Vec3,
        /// cos θ of the outgoing direction in the shading frame.
        pub wo_z: f32,
        /// The Lambertian reflectance (after any texture).
        pub reflectance: Vec3,
        /// The path's throughput before this vertex.
        pub throughput: Vec3,
        /// The uniform numbers that choose the direction.
        pub u: Vec2,
    }
}

impl BounceBatch {
    /// Writes every vertex's continuation (origin, direction, throughput, BSDF density) into
    /// its path in `paths`, or marks the path ended where the sample carries nothing, and
    /// empties the batch.
    pub fn flush(&mut self, paths: &mut PathQueue) {
        for start in (0..self.len).step_by(LANES) {
            self.run_lanes(start, paths);
        }
        self.len = 0;
    }

    /// One group of up to eight vertices from `start`; lanes past the batch's end repeat
    /// its last vertex and write nothing.
    #[inline(always)]
    fn run_lanes(&self, start: usize, paths: &mut PathQueue) {
        let live = (self.len - start).min(LANES);
        let lanes = |a: &[f32; CAPACITY]| load_lanes(a, start, live);
        let vec3x8 = |a: &[[f32; CAPACITY]; 3]| load_lanes3(a, start, live);
        let group = BounceLanes {
            active: (1u32 << live) - 1,
            path: std::array::from_fn(|lane| self.path[start + lane.min(live - 1)]),
            position: vec3x8(&self.position),
            error: vec3x8(&self.error),
            extent: lanes(&self.extent),
            normal: vec3x8(&self.normal),
            wo_z: lanes(&self.wo_z),
            reflectance: vec3x8(&self.reflectance),
            throughput: vec3x8(&self.throughput),
            u: [lanes(&self.u[0]), lanes(&self.u[1])],
        };
        group.continue_paths(paths);
    }
}

/// Eight diffuse vertices' continuation inputs, one per lane: what [`BounceJob`] holds for
/// one vertex.
pub struct BounceLanes {
    /// Bit `lane` set for the lanes that hold a vertex; the others write nothing.
    pub active: u32,
    /// The paths' indices in the path queue.
    pub path: [u32; LANES],
    /// The shading points.
    pub position: Lanes3,
    /// Per-coordinate bounds on the positions' rounding error.
    pub error: Lanes3,
    /// The points' triangles' extents.
    pub extent: f32x8,
    /// The normals on the side the rays arrived from.
    pub normal: Lanes3,
    /// cos θ of the outgoing directions in the shading frames.
    pub wo_z: f32x8,
    /// The Lambertian reflectances.
    pub reflectance: Lanes3,
    /// The paths' throughputs.
    pub throughput: Lanes3,
    /// The uniform numbers that choose the directions.
    pub u: [f32x8; 2],
}

impl BounceLanes {
    /// Samples the active lanes' continuations and writes them into `paths` (or ends the
    /// paths whose continuation carries nothing), as [`BounceBatch::flush`] does.
    #[inline(always)]
    pub fn continue_paths(&self, paths: &mut PathQueue) {
        // cosine_hemisphere(u): concentric_disk, then z = √(1 − |d|²).
        let (one, zero) = (f32x8::ONE, f32x8::ZERO);
        let ox = f32x8::splat(2.0) * self.u[0] - one;
        let oy = f32x8::splat(2.0) * self.u[1] - one;
        let centre = ox.simd_eq(zero) & oy.simd_eq(zero);
        let x_major = ox.abs().simd_gt(oy.abs());
        let major = x_major.select(ox, oy);
        let minor = x_major.select(oy, ox);
        let (s, c) = sin_cos_quarter_lanes(f32x8::splat(FRAC_PI_4) * (minor / major));
        let (along, across) = (major * c, major * s);
        let dx = centre.select(zero, x_major.select(along, across));
        let dy = centre.select(zero, x_major.select(across, along));
        let lifted = (one - (dx * dx + dy * dy)).max(zero).sqrt();
        // Bsdf::sample_among: the direction on the outgoing side, density cos θ / π.
        let wi_z = self.wo_z.simd_lt(zero).select(-lifted, lifted);
        let pdf = wi_z.abs().max(zero) * f32x8::splat(FRAC_1_PI);
        let reflectance = self.reflectance;
        let carries = pdf.simd_gt(zero) & reflectance.max_element().simd_gt(zero);
        let carries = carries.to_bitmask();

        // The direction in world space.
        let normal = self.normal;
        let (tangent, bitangent) = orthonormal_basis_lanes(normal);
        let next = tangent.scale(dx) + bitangent.scale(dy) + normal.scale(wi_z);

        let point = PointLanes {
            position: self.position,
            error: self.error,
            extent: self.extent,
        };
        let origin = offset_origin_lanes(&point, normal, next);
        let throughput = self.throughput * reflectance;
        let pdf = pdf.to_array();
        let first = self.path[0] as usize;
        let whole_group = self.active == 0xff
            && carries == 0xff
            && (0..8).all(|lane| self.path[lane] as usize == first + lane);
        if whole_group {
            // Eight neighbouring paths that all go on (most groups of the diffuse shade
            // stage): whole-group copies instead of a store per lane and component.
            let group = first..first + 8;
            paths.throughput[group.clone()].copy_from_slice(&throughput.to_vec3s());
            paths.prev_pdf[group.clone()].copy_from_slice(&pdf);
            paths.origin[group.clone()].copy_from_slice(&origin.to_vec3s());
            paths.direction[group].copy_from_slice(&next.to_vec3s());
            return;
        }
        let mut active = self.active;
        while active != 0 {
            let lane = active.trailing_zeros() as usize;
            active &= active - 1;
            let i = self.path[lane] as usize;
            if carries & (1 << lane) == 0 {
                paths.alive[i] = false;
            } else {
                paths.throughput[i] = throughput.lane(lane);
                paths.prev_pdf[i] = pdf[lane];
                paths.origin[i] = origin.lane(lane);
                paths.direction[i] = next.lane(lane);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::features::Features;
    use crate::geometry::surface::{SurfacePoint, offset_origin as scalar_offset_origin};
    use crate::material::bsdf::{Bsdf, kinds};
    use crate::queue::PathItem;
    use crate::sampling::warp::orthonormal_basis;
    use crate::test_support::lcg;

    type Diffuse = Features<false, false, false, { kinds::LAMBERTIAN }>;

    /// Vertices on planes of every orientation, some with a black reflectance, some seen
    /// from below, and the disk's centre and axes among the random numbers.
    fn jobs(n: usize) -> Vec<BounceJob> {
        let mut state = 11;
        (0..n)
            .map(|i| {
                let mut r = || lcg(&mut state);
                let normal = Vec3::new(r() - 0.5, r() - 0.5, r() - 0.5).normalize();
                let position = Vec3::new(r(), r(), r()) * 10.0;
                let u = match i % 5 {
                    0 => Vec2::splat(0.5),
                    1 => Vec2::new(0.5, r()),
                    _ => Vec2::new(r(), r()),
                };
                BounceJob {
                    path: (n - 1 - i) as u32,
                    position,
                    error: position.abs() * 1e-7,
                    extent: 1.0 + r(),
                    normal,
                    wo_z: if i % 3 == 0 { -0.5 } else { 0.25 + 0.5 * r() },
                    reflectance: if i % 7 == 0 {
                        Vec3::ZERO
                    } else {
                        Vec3::new(r(), r(), r())
                    },
                    throughput: Vec3::splat(0.5 + r()),
                    u,
                }
            })
            .collect()
    }

    fn fresh_paths(n: usize) -> PathQueue {
        let mut paths = PathQueue::with_capacity(n);
        paths.set_len(n);
        for i in 0..n {
            paths.set(
                i,
                PathItem {
                    origin: Vec3::ZERO,
                    direction: Vec3::Z,
                    throughput: Vec3::ONE,
                    eta_scale: 1.0,
                    prev_pdf: 0.0,
                    key: i as u64,
                    slot: i as u32,
                    alive: true,
                },
            );
        }
        paths
    }

    /// The shade stage's scalar continuation of `job`'s path.
    fn scalar(job: &BounceJob, paths: &mut PathQueue) {
        let i = job.path as usize;
        let bsdf = Bsdf::Lambertian {
            reflectance: job.reflectance,
        };
        let sample = bsdf
            .sample_among::<Diffuse>(Vec3::new(0.0, 0.0, job.wo_z), job.u, 0.0)
            .filter(|s| s.weight.max_element() > 0.0);
        let Some(sample) = sample else {
            paths.alive[i] = false;
            return;
        };
        let (tangent, bitangent) = orthonormal_basis(job.normal);
        let next = tangent * sample.wi.x + bitangent * sample.wi.y + job.normal * sample.wi.z;
        let point = SurfacePoint {
            position: job.position,
            error: job.error,
            barycentric: Vec3::ZERO,
            extent: job.extent,
        };
        paths.throughput[i] = job.throughput * sample.weight;
        paths.prev_pdf[i] = sample.pdf;
        paths.origin[i] = scalar_offset_origin(&point, job.normal, next);
        paths.direction[i] = next;
    }

    fn items(paths: &PathQueue) -> Vec<PathItem> {
        (0..paths.len()).map(|i| paths.get(i)).collect()
    }

    #[test]
    fn lanes_write_the_scalar_continuations_bit_for_bit() {
        // 150 vertices: full groups, a partial group of 6, and batches flushed when full
        // or every 5 vertices.
        let jobs = jobs(150);
        let mut expected = fresh_paths(jobs.len());
        for job in &jobs {
            scalar(job, &mut expected);
        }
        assert!(items(&expected).iter().any(|p| !p.alive));
        for flush_every in [CAPACITY, 5] {
            let mut paths = fresh_paths(jobs.len());
            let mut batch = BounceBatch::new();
            for job in &jobs {
                batch.push(*job);
                if batch.len == flush_every || batch.is_full() {
                    batch.flush(&mut paths);
                }
            }
            batch.flush(&mut paths);
            let (got, want) = (items(&paths), items(&expected));
            for (g, w) in got.iter().zip(&want) {
                // PathItem's f32 fields compared through their bits: -0.0 and NaN included.
                assert_eq!(format!("{g:?}"), format!("{w:?}"));
                assert_eq!(
                    g.origin.to_array().map(f32::to_bits),
                    w.origin.to_array().map(f32::to_bits)
                );
                assert_eq!(
                    g.direction.to_array().map(f32::to_bits),
                    w.direction.to_array().map(f32::to_bits)
                );
            }
        }
    }
}
