//! Sixteen rays at once against every triangle of a small scene, one ray per AVX-512 lane:
//! the intersect and occlude stages of scenes like the Cornell box (36 triangles) on CPUs
//! that have AVX-512.
//!
//! In a scene this small the BVH8 culls little and most of a traversal is bookkeeping
//! that does not vectorise: of the ≈ 525 instructions a Cornell-box secondary ray took
//! through it, ≈ 80 were triangle tests, the rest ray setup, node tests, child ordering and
//! the stack (callgrind, BENCHMARKS.md "BVH8 and the traversal"). Here the queue's rays are grouped by
//! the axis their direction is largest along (the axis Woop et al.'s test shears to),
//! sixteen of a group share a vector of lanes, and every triangle is broadcast to all of
//! them: straight-line SIMD arithmetic with the hit decisions in mask registers, and no
//! branch on the data but the rare exact-edge fallback. On the Cornell box the intersect
//! stage runs 2.2× as fast and the occlude stage 1.4× (BENCHMARKS.md, "Rays in lanes").
//! An earlier try of the same shape at 8 AVX2 lanes, dividing only where some lane was
//! inside, was slower than the BVH8: what makes it pay is sixteen lanes, mask registers,
//! and the division done unconditionally rather than behind a branch that mispredicts.
//! The kernels are `unsafe` for that measured reason: AVX-512 intrinsics, chosen at run
//! time where the CPU has them, with gathers and scatters through the queues' indices.
//!
//! Each lane does exactly the arithmetic of the scalar watertight test
//! ([`crate::geometry::watertight`]) and of the BVH8's packets ([`crate::geometry::triangle_packet`]): the
//! same subtractions and products in the same order, no fused multiply-add, the f64
//! fallback where an edge passes exactly through the ray. The one difference, the order of
//! the two axes across the ray, is chosen per group rather than per ray (Woop et al. swap
//! them when the largest component is negative, to keep the winding); swapping them negates
//! the three edge functions, the determinant and the scaled distance exactly, so every
//! decision and every distance is the scalar test's (a hit at the ray's very origin may
//! come out as −0 instead of +0, which both report as +0). The closest hit is the lowest
//! (distance, triangle index), as the BVH8's traversal reports it, so the two give the same
//! hits and the same images.

use crate::kernels::rays_in_lanes;
use crate::queue::NO_HIT;
use glam::Vec3;
use obvhs::triangle::Triangle;
use std::arch::x86_64::*;

/// Rays per lane vector.
const LANES: usize = 16;

/// Rays grouped at a time: each group's last vector is partly empty, so larger blocks
/// waste fewer lanes; 1024 wastes at most 3 × 15 of them (4 %).
const BLOCK: usize = 1024;

/// Every triangle of a small scene for rays in lanes, in the world's triangle order: the
/// nine coordinates of each, vertex by vertex (x, y, z of `v0`, then `v1`, then `v2`), so
/// that one base address and constant offsets reach them all.
#[derive(Clone, Debug)]
pub struct RaysInLanes {
    triangles: Vec<[f32; 9]>,
}

/// A block of a queue's rays (at most [`BLOCK`]): origins, directions and, for shadow rays,
/// the distances within which they are blocked.
struct Rays<'a> {
    origins: &'a [Vec3],
    directions: &'a [Vec3],
    distances: Option<&'a [f32]>,
}

/// A block's rays sorted into three groups by the axis their directions are largest along
/// (the `kz` of `watertight::shear_axes`): the rays' indices, in queue order within each.
struct Groups {
    rays: [[u32; BLOCK]; 3],
    lens: [usize; 3],
}

impl Groups {
    /// The groups of the rays along `directions` (at most [`BLOCK`]).
    #[inline(always)]
    fn of(directions: &[Vec3]) -> Self {
        let mut groups = Self {
            rays: [[0; BLOCK]; 3],
            lens: [0; 3],
        };
        let [mut x, mut y, mut z] = [0usize; 3];
        for (i, d) in directions.iter().take(BLOCK).enumerate() {
            // `shear_axes`'s choice without its branches, which a queue's random
            // directions mispredict: x where it beats both, else y where it beats z, else z.
            let a = d.abs();
            let x_wins = a.x > a.y && a.x > a.z;
            let y_wins = a.x <= a.y && a.y > a.z;
            // Every group takes the index; only the ray's own counts it.
            groups.rays[0][x] = i as u32;
            groups.rays[1][y] = i as u32;
            groups.rays[2][z] = i as u32;
            x += usize::from(x_wins);
            y += usize::from(y_wins);
            z += usize::from(!x_wins && !y_wins);
        }
        groups.lens = [x, y, z];
        groups
    }

    /// Each group with its axis.
    fn each(&self) -> impl Iterator<Item = (usize, &[u32])> {
        (0..3).map(|kz| (kz, &self.rays[kz][..self.lens[kz]]))
    }
}

/// Up to sixteen rays of one group in the lanes of vectors: origins and shear constants
/// with the axes permuted so that the last is the group's `KZ`.
struct LaneRays<const KZ: usize> {
    /// Each lane's ray's index into its block; lanes past the group's end repeat the first.
    index: __m512i,
    /// The lanes that hold a ray of the group.
    live: u16,
    origin: [__m512; 3],
    shear: [__m512; 3],
    /// The distance within which a shadow ray is blocked (∞ for closest-hit rays).
    distance: __m512,
}

/// The watertight test of triangle `$j` of `$triangles` (a [`RaysInLanes`]) against every
/// lane's ray of `$lanes` (a [`LaneRays`] of axis `$kz`): the distance to it, the lanes
/// whose rays pass inside its edges (the distances of the others unspecified), and the
/// determinant, which the scalar test also requires to be non-zero. Computed for every
/// lane whether or not any is inside: behind a branch on that, the division cost the
/// intersect stage a fifth of its speed in mispredictions. A macro rather than a function:
/// target-feature functions cannot be forced inline, and out of line the call per triangle
/// and ray vector cost more than the test.
macro_rules! distance_to {
    ($triangles:expr, $lanes:expr, $kz:expr, $j:expr) => {{
        let (triangles, lanes, j): (&RaysInLanes, &LaneRays<_>, usize) = ($triangles, $lanes, $j);
        let kz: usize = $kz;
        let (kx, ky) = ((kz + 1) % 3, (kz + 2) % 3);
        let [ox, oy, oz] = lanes.origin;
        let [sx, sy, sz] = lanes.shear;
        let zero = _mm512_setzero_ps();
        // Vertex k relative to the origin, sheared: (x, y) across the ray, z along it.
        let triangle = &triangles.triangles[j];
        let sheared = |k: usize| {
            let v = |axis: usize| _mm512_set1_ps(triangle[3 * k + axis]);
            let rel_z = _mm512_sub_ps(v(kz), oz);
            (
                _mm512_sub_ps(_mm512_sub_ps(v(kx), ox), _mm512_mul_ps(sx, rel_z)),
                _mm512_sub_ps(_mm512_sub_ps(v(ky), oy), _mm512_mul_ps(sy, rel_z)),
                rel_z,
            )
        };
        let (ax, ay, az) = sheared(0);
        let (bx, by, bz) = sheared(1);
        let (cx, cy, cz) = sheared(2);
        let mut u = _mm512_sub_ps(_mm512_mul_ps(cx, by), _mm512_mul_ps(cy, bx));
        let mut v = _mm512_sub_ps(_mm512_mul_ps(ax, cy), _mm512_mul_ps(ay, cx));
        let mut w = _mm512_sub_ps(_mm512_mul_ps(bx, ay), _mm512_mul_ps(by, ax));
        let on_edge = _mm512_cmp_ps_mask::<_CMP_EQ_OQ>(u, zero)
            | _mm512_cmp_ps_mask::<_CMP_EQ_OQ>(v, zero)
            | _mm512_cmp_ps_mask::<_CMP_EQ_OQ>(w, zero);
        if on_edge != 0 {
            [u, v, w] = in_double_where(on_edge, [ax, ay, bx, by, cx, cy], [u, v, w]);
        }
        // Some edge function negative and some positive, from the lowest and the highest of
        // the three: four instructions fewer than six comparisons. Where one is NaN the
        // minimum or maximum may skip it, but then so is the determinant and the distance,
        // which no comparison below accepts, as in the scalar test.
        let negative =
            _mm512_cmp_ps_mask::<_CMP_LT_OQ>(_mm512_min_ps(_mm512_min_ps(u, v), w), zero);
        let positive =
            _mm512_cmp_ps_mask::<_CMP_GT_OQ>(_mm512_max_ps(_mm512_max_ps(u, v), w), zero);
        let det = _mm512_add_ps(_mm512_add_ps(u, v), w);
        let inside = !(negative & positive);
        let scaled_t = _mm512_add_ps(
            _mm512_add_ps(
                _mm512_mul_ps(u, _mm512_mul_ps(sz, az)),
                _mm512_mul_ps(v, _mm512_mul_ps(sz, bz)),
            ),
            _mm512_mul_ps(w, _mm512_mul_ps(sz, cz)),
        );
        (_mm512_div_ps(scaled_t, det), inside, det)
    }};
}

impl RaysInLanes {
    /// The triangles of `triangles` for rays in lanes, where [`rays_in_lanes`] chooses it;
    /// `None` otherwise (the BVH8 traces them).
    pub fn new(triangles: &[Triangle]) -> Option<Self> {
        if triangles.is_empty() || rays_in_lanes(triangles.len(), has_avx512()).is_err() {
            return None;
        }
        let coordinates = |t: &Triangle| {
            let v = [t.v0, t.v1, t.v2];
            std::array::from_fn(|i| v[i / 3][i % 3])
        };
        Some(Self {
            triangles: triangles.iter().map(coordinates).collect(),
        })
    }

    /// The closest hit of each ray (`origins[i]`, `directions[i]`) within [0, ∞), written
    /// to `t[i]` and `triangle[i]` (∞ and [`NO_HIT`] for a miss): bit for bit
    /// [`crate::accel::bvh8::Bvh8::closest_hits`]'s.
    pub fn closest_hits(
        &self,
        origins: &[Vec3],
        directions: &[Vec3],
        t: &mut [f32],
        triangle: &mut [u32],
    ) {
        let n = origins
            .len()
            .min(directions.len())
            .min(t.len())
            .min(triangle.len());
        for block in (0..n).step_by(BLOCK) {
            let end = n.min(block + BLOCK);
            let rays = Rays {
                origins: &origins[block..end],
                directions: &directions[block..end],
                distances: None,
            };
            let groups = Groups::of(rays.directions);
            for (kz, group) in groups.each() {
                // SAFETY: `Self::new` made `self` only where `has_avx512` found AVX-512;
                // `group` holds indices below `end - block`, the length of `rays` and of
                // the slices of `t` and `triangle` handed over.
                unsafe {
                    self.closest_of_group(
                        kz,
                        &rays,
                        group,
                        &mut t[block..end],
                        &mut triangle[block..end],
                    )
                }
            }
        }
    }

    /// Whether anything lies on each segment (`origins[i]`, `directions[i]`) within [0,
    /// `distances[i]`], handed to `blocked(i, …)` in the order of `i`: bit for bit
    /// [`crate::accel::bvh8::Bvh8::occluded_each`]'s answers.
    pub fn occluded_each(
        &self,
        origins: &[Vec3],
        directions: &[Vec3],
        distances: &[f32],
        mut blocked: impl FnMut(usize, bool),
    ) {
        let n = origins.len().min(directions.len()).min(distances.len());
        let mut answers = [false; BLOCK];
        for block in (0..n).step_by(BLOCK) {
            let end = n.min(block + BLOCK);
            let rays = Rays {
                origins: &origins[block..end],
                directions: &directions[block..end],
                distances: Some(&distances[block..end]),
            };
            let groups = Groups::of(rays.directions);
            for (kz, group) in groups.each() {
                // SAFETY: as in `closest_hits`, with `answers` (BLOCK long) for `t`.
                unsafe { self.occlusion_of_group(kz, &rays, group, &mut answers) }
            }
            for (i, &answer) in answers[..end - block].iter().enumerate() {
                blocked(block + i, answer);
            }
        }
    }

    /// [`Self::closest_in`] for the group of axis `kz`.
    ///
    /// # Safety
    /// The CPU must have AVX-512F, and every index of `group` must be below the lengths of
    /// `t`, `triangle` and `rays`.
    unsafe fn closest_of_group(
        &self,
        kz: usize,
        rays: &Rays,
        group: &[u32],
        t: &mut [f32],
        triangle: &mut [u32],
    ) {
        // SAFETY: the caller's guarantees.
        unsafe {
            match kz {
                0 => self.closest_in::<0>(rays, group, t, triangle),
                1 => self.closest_in::<1>(rays, group, t, triangle),
                _ => self.closest_in::<2>(rays, group, t, triangle),
            }
        }
    }

    /// [`Self::occluded_in`] for the group of axis `kz`.
    ///
    /// # Safety
    /// As [`Self::closest_of_group`], with `blocked` for `t` and `triangle`.
    unsafe fn occlusion_of_group(
        &self,
        kz: usize,
        rays: &Rays,
        group: &[u32],
        blocked: &mut [bool],
    ) {
        // SAFETY: the caller's guarantees.
        unsafe {
            match kz {
                0 => self.occluded_in::<0>(rays, group, blocked),
                1 => self.occluded_in::<1>(rays, group, blocked),
                _ => self.occluded_in::<2>(rays, group, blocked),
            }
        }
    }

    /// The closest hit of each ray of `group` (indices into `rays`, directions largest along
    /// axis `KZ`), sixteen at a time, written to `t` and `triangle` at the ray's index.
    #[target_feature(enable = "avx512f")]
    unsafe fn closest_in<const KZ: usize>(
        &self,
        rays: &Rays,
        group: &[u32],
        t: &mut [f32],
        triangle: &mut [u32],
    ) {
        for chunk in group.chunks(LANES) {
            // SAFETY: the caller's guarantees.
            let lanes = unsafe { LaneRays::<KZ>::gather(rays, chunk) };
            let (t_best, best) = self.nearest(&lanes);
            // SAFETY: the lanes' indices are below the lengths of `t` and `triangle`.
            unsafe {
                _mm512_mask_i32scatter_ps::<4>(t.as_mut_ptr(), lanes.live, lanes.index, t_best);
                _mm512_mask_i32scatter_epi32::<4>(
                    triangle.as_mut_ptr().cast(),
                    lanes.live,
                    lanes.index,
                    best,
                );
            }
        }
    }

    /// Whether each ray of `group` is blocked within its distance, written to `blocked`
    /// at the ray's index.
    #[target_feature(enable = "avx512f")]
    unsafe fn occluded_in<const KZ: usize>(
        &self,
        rays: &Rays,
        group: &[u32],
        blocked: &mut [bool],
    ) {
        for chunk in group.chunks(LANES) {
            // SAFETY: the caller's guarantees.
            let lanes = unsafe { LaneRays::<KZ>::gather(rays, chunk) };
            let hit = self.any_hit(&lanes);
            for (lane, &i) in chunk.iter().enumerate() {
                blocked[i as usize] = hit & (1 << lane) != 0;
            }
        }
    }
    /// The nearest triangle of each lane's ray: (distance, triangle), ∞ and [`NO_HIT`]
    /// where it misses every one. Triangles are tested in index order and only a strictly
    /// nearer hit replaces the best, so ties go to the lowest index. A hit at the ray's
    /// origin is at +0, as the BVH8 reports it (`t + 0` is `t` but for −0).
    #[inline]
    #[target_feature(enable = "avx512f")]
    fn nearest<const KZ: usize>(&self, lanes: &LaneRays<KZ>) -> (__m512, __m512i) {
        let zero = _mm512_setzero_ps();
        let mut t_best = _mm512_set1_ps(f32::INFINITY);
        let mut best = _mm512_set1_epi32(NO_HIT as i32);
        for j in 0..self.triangles.len() {
            // A zero determinant (the ray in the triangle's plane), which the scalar test
            // turns away, gives a distance of ±∞ or NaN here, and no such distance is both
            // at least 0 and below the best so far.
            let (t, inside, _) = distance_to!(self, lanes, KZ, j);
            let ahead = _mm512_mask_cmp_ps_mask::<_CMP_GE_OQ>(inside, t, zero);
            let nearer = _mm512_mask_cmp_ps_mask::<_CMP_LT_OQ>(ahead, t, t_best);
            t_best = _mm512_mask_mov_ps(t_best, nearer, t);
            best = _mm512_mask_mov_epi32(best, nearer, _mm512_set1_epi32(j as i32));
        }
        (_mm512_add_ps(t_best, zero), best)
    }

    /// The lanes whose rays meet a triangle within [0, their distance].
    #[inline]
    #[target_feature(enable = "avx512f")]
    fn any_hit<const KZ: usize>(&self, lanes: &LaneRays<KZ>) -> u16 {
        let zero = _mm512_setzero_ps();
        let mut blocked = 0;
        for j in 0..self.triangles.len() {
            // Here +∞ is within a shadow ray's distance (an environment light's), so a zero
            // determinant is turned away as the scalar test does.
            // Independent comparisons: chained as masks of each other they made the occlude
            // stage 1.4 % slower.
            let (t, inside, det) = distance_to!(self, lanes, KZ, j);
            blocked |= inside
                & _mm512_cmp_ps_mask::<_CMP_NEQ_UQ>(det, zero)
                & _mm512_cmp_ps_mask::<_CMP_GE_OQ>(t, zero)
                & _mm512_cmp_ps_mask::<_CMP_LE_OQ>(t, lanes.distance);
            if blocked & lanes.live == lanes.live {
                break;
            }
        }
        blocked
    }
}

/// The edge functions `[u, v, w]` with the lanes of `lanes` recomputed in double precision
/// from the sheared vertices `[ax, ay, bx, by, cx, cy]`, as the scalar test does where an
/// edge passes exactly through its ray. Out of line: rays meet edges exactly rarely.
#[cold]
#[inline(never)]
#[target_feature(enable = "avx512f")]
fn in_double_where(lanes: u16, sheared: [__m512; 6], [u, v, w]: [__m512; 3]) -> [__m512; 3] {
    let to_array = |x: __m512| {
        let mut a = [0f32; LANES];
        // SAFETY: writes sixteen f32 into an array of sixteen.
        unsafe { _mm512_storeu_ps(a.as_mut_ptr(), x) };
        a
    };
    let [ax, ay, bx, by, cx, cy] = sheared.map(to_array);
    let [mut us, mut vs, mut ws] = [u, v, w].map(to_array);
    let d = |p: f32, q: f32, r: f32, t: f32| {
        (f64::from(p) * f64::from(q) - f64::from(r) * f64::from(t)) as f32
    };
    for lane in 0..LANES {
        if lanes & (1 << lane) != 0 {
            us[lane] = d(cx[lane], by[lane], cy[lane], bx[lane]);
            vs[lane] = d(ax[lane], cy[lane], ay[lane], cx[lane]);
            ws[lane] = d(bx[lane], ay[lane], by[lane], ax[lane]);
        }
    }
    // SAFETY: reads sixteen f32 from arrays of sixteen.
    [us, vs, ws].map(|a| unsafe { _mm512_loadu_ps(a.as_ptr()) })
}

impl<const KZ: usize> LaneRays<KZ> {
    /// The rays `chunk` (1 to 16 indices) of `rays`, whose directions are largest along
    /// axis `KZ`. The shear constants are `watertight::shear`'s, with the two axes across
    /// the ray in the group's order.
    ///
    /// # Safety
    /// The CPU must have AVX-512F, and every index of `chunk` must be below the length of
    /// `rays`' slices.
    #[inline]
    #[target_feature(enable = "avx512f")]
    unsafe fn gather(rays: &Rays, chunk: &[u32]) -> Self {
        let (kx, ky) = ((KZ + 1) % 3, (KZ + 2) % 3);
        let live = ((1u32 << chunk.len()) - 1) as u16;
        // SAFETY: the load reads only the lanes of `live`, the entries of `chunk`.
        let index = unsafe {
            _mm512_mask_loadu_epi32(
                _mm512_set1_epi32(chunk[0] as i32),
                live,
                chunk.as_ptr().cast(),
            )
        };
        let component = _mm512_mullo_epi32(index, _mm512_set1_epi32(3));
        let gather = |vectors: &[Vec3], axis: usize| {
            // SAFETY: a `Vec3` is three f32 (x, y, z), so f32 number 3i + axis of the
            // slice is component `axis` of vector i, and every lane's i is below its length.
            unsafe {
                _mm512_i32gather_ps::<4>(
                    _mm512_add_epi32(component, _mm512_set1_epi32(axis as i32)),
                    vectors.as_ptr().cast(),
                )
            }
        };
        let d = |axis| gather(rays.directions, axis);
        let sz = _mm512_div_ps(_mm512_set1_ps(1.0), d(KZ));
        let distance = match rays.distances {
            // SAFETY: every lane's index is below the distances' length.
            Some(distances) => unsafe { _mm512_i32gather_ps::<4>(index, distances.as_ptr()) },
            None => _mm512_set1_ps(f32::INFINITY),
        };
        Self {
            index,
            live,
            origin: [kx, ky, KZ].map(|axis| gather(rays.origins, axis)),
            shear: [_mm512_mul_ps(d(kx), sz), _mm512_mul_ps(d(ky), sz), sz],
            distance,
        }
    }
}

/// Whether this CPU has AVX-512F (`std` caches the answer).
fn has_avx512() -> bool {
    std::arch::is_x86_feature_detected!("avx512f")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accel::tracer::BvhKind;
    use crate::camera::Camera;
    use crate::stage::shade::fixtures;
    use crate::test_support::lcg;
    use crate::world::{InputTriangle, Material, SceneInput, World};

    /// The world of `positions` (one diffuse material), or `None` where this CPU has no
    /// AVX-512 and so no rays in lanes to test (said on stderr).
    fn world_of(positions: &[[Vec3; 3]]) -> World {
        let input = SceneInput {
            triangles: positions
                .iter()
                .map(|&positions| InputTriangle {
                    positions,
                    normals: None,
                    uvs: None,
                    material: 0,
                })
                .collect(),
            // Emitting, as a world needs a light.
            materials: vec![Material::diffuse(Vec3::splat(0.5), Vec3::ONE)],
            environment: None,
            textures: Vec::new(),
        };
        let camera = Camera::look_at(Vec3::ZERO, Vec3::Z, Vec3::Y, 60.0, 4, 4).expect("camera");
        World::build(&input, camera, BvhKind::Bvh8).expect("world")
    }

    /// Rays of every kind the stages trace in `world`: random ones from inside
    /// [-0.95, 0.95]³, ones aimed exactly at the triangles' vertices and edge midpoints
    /// (where a test that is not watertight lets rays through), and ones starting exactly
    /// on a vertex. 2 500 of them: more than one block, partial vectors in every group.
    fn rays(world: &World, seed: u64) -> (Vec<Vec3>, Vec<Vec3>) {
        let mut s = seed;
        let mut r = || lcg(&mut s);
        let mut targets = Vec::new();
        for t in &world.tracer.triangles {
            let [a, b, c] = [t.v0, t.v1, t.v2].map(Vec3::from);
            targets.extend([a, b, c, (a + b) * 0.5, (b + c) * 0.5, (c + a) * 0.5]);
        }
        let (mut origins, mut directions) = (Vec::new(), Vec::new());
        for i in 0..2500 {
            let origin = Vec3::new(r(), r(), r()) * 0.95;
            let direction = match i % 4 {
                0 | 1 => Vec3::new(r(), r(), r()).normalize_or(Vec3::X),
                _ => (targets[i % targets.len()] - origin).normalize_or(Vec3::Y),
            };
            let origin = if i % 7 == 3 {
                targets[(i * 5) % targets.len()]
            } else {
                origin
            };
            origins.push(origin);
            directions.push(direction);
        }
        (origins, directions)
    }

    /// The closest hits of the rays through `world`'s rays in lanes and through its BVH8.
    fn both_closest(world: &World, rays: &(Vec<Vec3>, Vec<Vec3>)) -> [Vec<(u32, u32)>; 2] {
        let (origins, directions) = rays;
        let n = origins.len();
        let lanes = world.tracer.all_triangles.as_ref().expect("rays in lanes");
        let (mut t, mut triangle) = (vec![0.0; n], vec![0; n]);
        lanes.closest_hits(origins, directions, &mut t, &mut triangle);
        let in_lanes = t.iter().zip(&triangle).map(|(t, &i)| (t.to_bits(), i));
        let mut through_bvh = vec![(0, 0); n];
        let bvh = world.tracer.bvh8().expect("a BVH8");
        bvh.closest_hits(origins, directions, |i, hit| {
            let (t, triangle) = hit.unwrap_or((f32::INFINITY, NO_HIT));
            through_bvh[i] = (t.to_bits(), triangle);
        });
        [in_lanes.collect(), through_bvh]
    }

    /// Whether this CPU can run the kernels; says so on stderr when it cannot.
    fn avx512_or_say_so() -> bool {
        let has = has_avx512();
        if !has {
            eprintln!("no AVX-512 on this CPU: rays in lanes are never built, nothing to compare");
        }
        has
    }

    /// Small random triangles in [-1, 1]³.
    fn soup(count: usize, seed: u64) -> Vec<[Vec3; 3]> {
        let mut s = seed;
        let mut r = || lcg(&mut s);
        (0..count)
            .map(|_| {
                let c = Vec3::new(r(), r(), r());
                [(); 3].map(|()| c + 0.3 * Vec3::new(r(), r(), r()))
            })
            .collect()
    }

    #[test]
    fn every_ray_gets_the_bvh8s_closest_hit_bit_for_bit() {
        if !avx512_or_say_so() {
            return;
        }
        let closed_box = fixtures::world();
        for (name, world) in [
            ("closed box", &closed_box),
            ("64-triangle soup", &world_of(&soup(64, 3))),
            ("one triangle", &world_of(&soup(1, 9))),
        ] {
            let rays = rays(world, 17);
            let [in_lanes, through_bvh] = both_closest(world, &rays);
            let differ = (0..in_lanes.len()).filter(|&i| in_lanes[i] != through_bvh[i]);
            assert_eq!(differ.count(), 0, "{name}: rays whose hits differ");
            let hits = in_lanes.iter().filter(|h| h.1 != NO_HIT).count();
            assert!(hits > 100, "{name}: {hits} hits, too few to compare");
        }
        // Inside the closed box every ray hits a wall, those aimed at its edges and
        // corners too: none slips between two triangles.
        let rays = rays(&closed_box, 23);
        let [in_lanes, _] = both_closest(&closed_box, &rays);
        assert!(
            in_lanes.iter().all(|h| h.1 != NO_HIT),
            "a ray left the closed box"
        );
    }

    #[test]
    fn a_tie_goes_to_the_lower_triangle_index_in_lanes_and_in_the_bvh8() {
        if !avx512_or_say_so() {
            return;
        }
        // The same triangle three times among others: every ray that hits it meets all
        // three copies at the same distance.
        let mut positions = soup(20, 5);
        let copy = [
            Vec3::new(-2.0, -2.0, 0.5),
            Vec3::new(2.0, -2.0, 0.5),
            Vec3::new(0.0, 2.0, 0.5),
        ];
        for at in [3, 11, 17] {
            positions.insert(at, copy);
        }
        let world = world_of(&positions);
        let copies: Vec<u32> = (0..world.tracer.triangles.len() as u32)
            .filter(|&i| world.vertices(i) == copy)
            .collect();
        assert_eq!(copies.len(), 3);
        let mut s = 1;
        let origins = vec![Vec3::new(0.0, 0.0, -1.0); 300];
        let directions: Vec<Vec3> = (0..300)
            .map(|_| Vec3::new(0.3 * lcg(&mut s), 0.3 * lcg(&mut s), 1.0).normalize())
            .collect();
        let [in_lanes, through_bvh] = both_closest(&world, &(origins, directions));
        assert_eq!(in_lanes, through_bvh);
        let on_copy = in_lanes.iter().filter(|h| copies.contains(&h.1)).count();
        assert!(on_copy > 100, "{on_copy} rays end on the copies");
        assert!(
            in_lanes
                .iter()
                .all(|h| h.1 == NO_HIT || !copies[1..].contains(&h.1)),
            "a higher copy won a tie"
        );
    }

    #[test]
    fn every_shadow_ray_gets_the_bvh8s_answer_in_queue_order() {
        if !avx512_or_say_so() {
            return;
        }
        for world in [fixtures::world(), world_of(&soup(64, 4))] {
            let (origins, directions) = rays(&world, 29);
            let mut s = 31;
            let distances: Vec<f32> = (0..origins.len())
                .map(|i| match i % 5 {
                    0 => f32::INFINITY,
                    _ => 1.5 * (lcg(&mut s) + 1.0),
                })
                .collect();
            let lanes = world.tracer.all_triangles.as_ref().expect("rays in lanes");
            let mut in_lanes = Vec::new();
            lanes.occluded_each(&origins, &directions, &distances, |i, b| {
                in_lanes.push((i, b))
            });
            let mut through_bvh = Vec::new();
            let bvh = world.tracer.bvh8().expect("a BVH8");
            bvh.occluded_each(&origins, &directions, &distances, |i, b| {
                through_bvh.push((i, b))
            });
            assert_eq!(in_lanes.len(), through_bvh.len());
            let differ = in_lanes.iter().zip(&through_bvh).filter(|(a, b)| a != b);
            assert_eq!(
                differ.count(),
                0,
                "answers that differ or come out of order"
            );
            let blocked = in_lanes.iter().filter(|(_, b)| *b).count();
            assert!(
                blocked > 100 && blocked < in_lanes.len() - 100,
                "{blocked} blocked"
            );
        }
    }

    #[test]
    fn only_scenes_of_at_most_most_triangles_are_traced_in_lanes() {
        let triangles = |n| world_of(&soup(n, 8)).tracer.triangles;
        assert_eq!(
            RaysInLanes::new(&triangles(crate::kernels::MOST_TRIANGLES)).is_some(),
            has_avx512()
        );
        assert!(RaysInLanes::new(&triangles(crate::kernels::MOST_TRIANGLES + 1)).is_none());
        assert!(RaysInLanes::new(&[]).is_none());
    }
}
