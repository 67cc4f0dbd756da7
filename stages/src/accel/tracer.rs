//! The ray engines behind one face: the closest hit of a ray or a queue of rays, the camera's
//! first hits, and whether shadow rays are blocked. [`Tracer`] owns the triangles in its BVH's
//! order and every structure built over them, and sends each query to the engine the kernel
//! choices picked for the scene ([`crate::kernels`]): wavepath's BVH8 by default, obvhs's trees
//! for A/B (`--bvh`), camera bins for camera rays, the shadow occluders' tree for shadow rays,
//! and rays in lanes in scenes of a few dozen triangles on AVX-512 CPUs.

use crate::accel::all_triangles::RaysInLanes;
use crate::accel::bvh8::Bvh8;
use crate::accel::camera_bins::CameraBins;
use crate::accel::clustering::{binary_bvh, compressed_wide_bvh};
use crate::accel::shadow_occluders::{ShadowOccluders, shadow_occluders};
use crate::camera::Camera;
use crate::geometry::watertight::ShearedRay;
use crate::kernels::{self, ShadowTreeKind};
use crate::named::Named;
use crate::queue::NO_HIT;
use glam::{Vec3, Vec3A};
use obvhs::aabb::Aabb;
use obvhs::bvh2::Bvh2;
use obvhs::cwbvh::CwBvh;
use obvhs::ray::{Ray, RayHit};
use obvhs::triangle::Triangle;
use obvhs::{Boundable, BvhBuildParams};
use std::time::{Duration, Instant};

/// Which BVH layout the intersect and occlude stages traverse.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum BvhKind {
    /// wavepath's own 8-wide BVH with 8-lane node tests and leaves of up to 8 triangles
    /// in 4-lane packets ([`crate::accel::bvh8`]).
    #[default]
    Bvh8,
    /// obvhs's compressed 8-wide BVH (Ylitie et al. 2017), traversed with SIMD node tests and
    /// one triangle test at a time.
    Cwbvh,
    /// obvhs's binary BVH.
    Binary,
}

impl BvhKind {
    /// Every layout, in the order the CLI lists them.
    pub const ALL: [BvhKind; 3] = [BvhKind::Bvh8, BvhKind::Cwbvh, BvhKind::Binary];

    /// The name used on the command line and in the stats.
    pub fn name(self) -> &'static str {
        match self {
            BvhKind::Bvh8 => "bvh8",
            BvhKind::Cwbvh => "cwbvh",
            BvhKind::Binary => "binary",
        }
    }
}

impl Named for BvhKind {
    const WHAT: &'static str = "BVH layout";
    const ALL: &'static [Self] = &BvhKind::ALL;

    fn name(self) -> &'static str {
        BvhKind::name(self)
    }
}

impl std::str::FromStr for BvhKind {
    type Err = String;

    /// The value of that name ([`Named::from_name`]).
    fn from_str(name: &str) -> Result<Self, String> {
        Self::from_name(name)
    }
}

/// The acceleration structure, in one of the layouts of [`BvhKind`].
#[derive(Clone)]
pub enum Accel {
    /// wavepath's 8-wide BVH.
    Bvh8(Bvh8),
    /// obvhs's 8-wide compressed BVH.
    Cwbvh(CwBvh),
    /// obvhs's binary BVH.
    Binary(Bvh2),
}

/// What the occlude stage traces shadow rays against.
#[derive(Clone)]
pub enum ShadowTree {
    /// The world's BVH, every triangle; the reason no triangle is left out.
    Whole(&'static str),
    /// A BVH8 over the triangles that can block a shadow ray (the others have the whole
    /// scene and the camera on one side), and how many were left out.
    Occluders(Bvh8, usize),
    /// No triangle can block a shadow ray (an empty room lit by its own walls).
    Nothing,
}

impl ShadowTree {
    /// Which of the three it is, for the kernel choices ([`kernels::ShadowTreeKind`]).
    pub fn kind(&self) -> ShadowTreeKind {
        match self {
            ShadowTree::Whole(_) => ShadowTreeKind::Whole,
            ShadowTree::Occluders(..) => ShadowTreeKind::Occluders,
            ShadowTree::Nothing => ShadowTreeKind::Nothing,
        }
    }
}

/// The scene's ray engines, built over its triangles.
#[derive(Clone)]
pub struct Tracer {
    /// The BVH over `triangles`.
    pub accel: Accel,
    /// Triangles in BVH order: a traversal's primitive id indexes them directly.
    pub triangles: Vec<Triangle>,
    /// Each pixel block's candidate triangles for camera rays, with the BVH8 layout in
    /// scenes small enough ([`crate::accel::camera_bins`]).
    pub camera_bins: Option<CameraBins>,
    /// Every triangle for rays traced sixteen at a time, in scenes small enough on CPUs
    /// with AVX-512 ([`crate::accel::all_triangles`]).
    pub all_triangles: Option<RaysInLanes>,
    /// The triangles of [`ShadowTree::Occluders`] for shadow rays traced sixteen at a
    /// time, where they are few enough on a CPU with AVX-512.
    pub shadow_lanes: Option<RaysInLanes>,
    /// What shadow rays traverse: the BVH8 over the triangles that can block one, where
    /// the scene has walls that cannot ([`crate::accel::shadow_occluders`]).
    pub shadow_tree: ShadowTree,
    /// Where camera rays start, for the camera rays the bins do not answer.
    camera_origin: Vec3,
}

impl Tracer {
    /// Builds every engine of layout `kind` over `triangles` (in the scene's order), seen
    /// from `camera`, in a scene with an environment light or not; returns it with the
    /// BVH's order of the triangles (`order[i]` is the scene index of the tracer's
    /// triangle `i`) and the build's wall time.
    pub fn build(
        triangles: &[Triangle],
        camera: &Camera,
        environment: bool,
        kind: BvhKind,
    ) -> (Self, Vec<u32>, Duration) {
        let start = Instant::now();
        // References, not copies: at a million triangles a copy is 48 MB to write (and to
        // fault in) where the references are 8 MB.
        let padded: Vec<PaddedTriangle> = triangles.iter().map(PaddedTriangle).collect();
        let params = build_params(kind);
        let (accel, order) = match kind {
            BvhKind::Bvh8 => {
                let (bvh, order) = Bvh8::build(&padded, triangles, &params);
                (Accel::Bvh8(bvh), order)
            }
            BvhKind::Cwbvh => {
                let bvh = compressed_wide_bvh(&padded, &params);
                let order = bvh.primitive_indices.clone();
                (Accel::Cwbvh(bvh), order)
            }
            BvhKind::Binary => {
                let bvh = binary_bvh(&padded, &params);
                let order = bvh.primitive_indices.clone();
                (Accel::Binary(bvh), order)
            }
        };
        // A BVH build too; in the input's order, as a shadow ray asks only whether it is
        // blocked.
        let (shadow_tree, shadow_lanes) = match kind {
            BvhKind::Bvh8 => shadow_tree(triangles, camera.origin(), environment, params),
            BvhKind::Cwbvh | BvhKind::Binary => (
                ShadowTree::Whole("not with this BVH layout (bvh8 only)"),
                None,
            ),
        };
        let build_time = start.elapsed();

        let in_bvh_order: Vec<Triangle> = order.iter().map(|&i| triangles[i as usize]).collect();
        let camera_bins = match kind {
            BvhKind::Bvh8 if camera.filter().is_box() => CameraBins::new(camera, &in_bvh_order),
            // A wider pixel filter sends a block's samples past the margin its bins cover.
            BvhKind::Bvh8 => None,
            // The other layouts back their hits off the surface (TRAVERSAL_BACKOFF): bins
            // would not return the same distances.
            BvhKind::Cwbvh | BvhKind::Binary => None,
        };
        let all_triangles = match kind {
            BvhKind::Bvh8 => RaysInLanes::new(&in_bvh_order),
            BvhKind::Cwbvh | BvhKind::Binary => None,
        };
        let tracer = Self {
            accel,
            triangles: in_bvh_order,
            camera_bins,
            all_triangles,
            shadow_lanes,
            shadow_tree,
            camera_origin: camera.origin(),
        };
        (tracer, order, build_time)
    }

    /// Closest hit of the ray from `origin` along the unit `direction`: (distance,
    /// triangle), or (∞, [`NO_HIT`]). Triangles are tested watertight
    /// ([`crate::geometry::watertight`]), so no ray slips between two of them.
    #[inline(always)]
    pub fn closest_hit(&self, origin: Vec3, direction: Vec3) -> (f32, u32) {
        match &self.accel {
            Accel::Bvh8(bvh) => bvh8_closest_hit(bvh, origin, direction),
            _ => self.closest_hit_obvhs(origin, direction),
        }
    }

    /// [`Self::closest_hit`] through one of obvhs's trees (`--bvh cwbvh|binary`, kept for
    /// A/B). Out of line, once in the binary: inlined, obvhs's two traversals were copied
    /// into every specialised per-path kernel (120 of them), for layouts no default render
    /// uses.
    #[cold]
    #[inline(never)]
    fn closest_hit_obvhs(&self, origin: Vec3, direction: Vec3) -> (f32, u32) {
        let q = || ObvhsQuery::new(&self.triangles, origin, direction, f32::INFINITY);
        let mut hit = RayHit::none();
        let found = match &self.accel {
            Accel::Bvh8(bvh) => return bvh8_closest_hit(bvh, origin, direction),
            Accel::Cwbvh(bvh) => {
                let q = q();
                bvh.ray_traverse(q.ray, &mut hit, q.test())
            }
            Accel::Binary(bvh) => {
                let q = q();
                bvh.ray_traverse(q.ray, &mut hit, q.test())
            }
        };
        if found {
            (hit.t - TRAVERSAL_BACKOFF, hit.primitive_id)
        } else {
            (f32::INFINITY, NO_HIT)
        }
    }

    /// [`Self::closest_hit`] of each ray (`origins[i]`, `directions[i]`), written to
    /// `t[i]` and `triangle[i]`. Bit for bit the same hits, but a scene of a few triangles
    /// on a CPU with AVX-512 tests them all against sixteen rays at a time
    /// ([`Self::all_triangles`]), and an 8-wide BVH too large for the caches traverses
    /// several rays in turn to hide its loads ([`Bvh8::closest_hits`]).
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
        if let Some(lanes) = &self.all_triangles {
            return lanes.closest_hits(&origins[..n], &directions[..n], t, triangle);
        }
        match &self.accel {
            Accel::Bvh8(bvh) => bvh.closest_hits(&origins[..n], &directions[..n], |i, hit| {
                (t[i], triangle[i]) = hit.unwrap_or((f32::INFINITY, NO_HIT));
            }),
            _ => {
                for i in 0..n {
                    (t[i], triangle[i]) = self.closest_hit(origins[i], directions[i]);
                }
            }
        }
    }

    /// The closest hit of the camera ray of pixel (`x`, `y`) along the unit `direction`
    /// from the camera's origin: through the pixel's block of [`Self::camera_bins`] where
    /// it has one, else [`Self::closest_hit`].
    #[inline(always)]
    pub fn camera_hit(&self, x: u32, y: u32, direction: Vec3) -> (f32, u32) {
        self.camera_hit_through(x, y, direction, |o, d| self.closest_hit(o, d))
    }

    /// [`Self::camera_hit`], with `closest_hit` standing in for [`Self::closest_hit`] where
    /// the camera bins do not answer.
    #[inline(always)]
    pub fn camera_hit_through(
        &self,
        x: u32,
        y: u32,
        direction: Vec3,
        closest_hit: impl Fn(Vec3, Vec3) -> (f32, u32),
    ) -> (f32, u32) {
        match self
            .camera_bins
            .as_ref()
            .and_then(|bins| bins.closest_hit(x, y, direction))
        {
            Some(hit) => hit.unwrap_or((f32::INFINITY, NO_HIT)),
            None => closest_hit(self.camera_origin, direction),
        }
    }

    /// The world's BVH8, or `None` when it was built with one of obvhs's trees (`--bvh`).
    pub fn bvh8(&self) -> Option<&Bvh8> {
        match &self.accel {
            Accel::Bvh8(bvh) => Some(bvh),
            _ => None,
        }
    }

    /// [`Self::occluded`] of each segment (`origins[i]`, `directions[i]`, `distances[i]`),
    /// handed to `blocked(i, …)` in the order of `i`: sixteen at a time against every
    /// triangle where [`Self::all_triangles`] exists; an 8-wide BVH too large for the caches
    /// traverses several segments in turn ([`Bvh8::occluded_each`]).
    pub fn occluded_each(
        &self,
        origins: &[Vec3],
        directions: &[Vec3],
        distances: &[f32],
        mut blocked: impl FnMut(usize, bool),
    ) {
        if let Some(lanes) = &self.all_triangles {
            return lanes.occluded_each(origins, directions, distances, blocked);
        }
        match &self.accel {
            Accel::Bvh8(bvh) => bvh.occluded_each(origins, directions, distances, blocked),
            _ => {
                let n = origins.len().min(directions.len()).min(distances.len());
                for i in 0..n {
                    blocked(i, self.occluded(origins[i], directions[i], distances[i]));
                }
            }
        }
    }

    /// Whether anything lies on the segment from `origin` along the unit `direction` up to
    /// `distance`.
    #[inline(always)]
    pub fn occluded(&self, origin: Vec3, direction: Vec3, distance: f32) -> bool {
        match &self.accel {
            Accel::Bvh8(bvh) => bvh.occluded(origin, direction, distance),
            _ => self.occluded_obvhs(origin, direction, distance),
        }
    }

    /// [`Self::occluded`] through one of obvhs's trees, out of line for the reason
    /// [`Self::closest_hit_obvhs`] is.
    #[cold]
    #[inline(never)]
    fn occluded_obvhs(&self, origin: Vec3, direction: Vec3, distance: f32) -> bool {
        let q = || ObvhsQuery::new(&self.triangles, origin, direction, distance);
        match &self.accel {
            Accel::Bvh8(bvh) => bvh.occluded(origin, direction, distance),
            Accel::Cwbvh(bvh) => {
                let q = q();
                !bvh.ray_traverse_miss(q.ray, q.test())
            }
            Accel::Binary(bvh) => {
                let q = q();
                !bvh.ray_traverse_miss(q.ray, q.test())
            }
        }
    }

    /// [`Self::occluded_each`] for shadow rays: segments between two points of the scene
    /// (a shading point and a point on an emitting triangle, or the environment's rays, which
    /// only scenes that trace [`ShadowTree::Whole`] have), against [`Self::shadow_tree`].
    pub fn shadows_blocked_each(
        &self,
        origins: &[Vec3],
        directions: &[Vec3],
        distances: &[f32],
        mut blocked: impl FnMut(usize, bool),
    ) {
        if let Some(lanes) = self.shadow_rays_in_lanes() {
            return lanes.occluded_each(origins, directions, distances, blocked);
        }
        match &self.shadow_tree {
            ShadowTree::Whole(_) => self.occluded_each(origins, directions, distances, blocked),
            ShadowTree::Occluders(bvh, _) => {
                bvh.occluded_each(origins, directions, distances, blocked)
            }
            ShadowTree::Nothing => {
                let n = origins.len().min(directions.len()).min(distances.len());
                (0..n).for_each(|i| blocked(i, false));
            }
        }
    }

    /// The triangles the occlude stage tests sixteen shadow rays at a time against, if it
    /// does ([`kernels::shadow_rays_in_lanes`]).
    pub fn shadow_rays_in_lanes(&self) -> Option<&RaysInLanes> {
        kernels::shadow_rays_in_lanes(
            self.shadow_tree.kind(),
            self.all_triangles.as_ref(),
            self.shadow_lanes.as_ref(),
        )
    }

    /// How many triangles shadow rays leave out ([`Self::shadow_tree`]).
    pub fn shadow_occluders_left_out(&self) -> usize {
        match &self.shadow_tree {
            ShadowTree::Whole(_) => 0,
            ShadowTree::Occluders(_, left_out) => *left_out,
            ShadowTree::Nothing => self.triangles.len(),
        }
    }

    /// [`Self::occluded`] for one shadow ray, as [`Self::shadows_blocked_each`] traces it.
    #[inline(always)]
    pub fn shadow_blocked(&self, origin: Vec3, direction: Vec3, distance: f32) -> bool {
        self.shadow_blocked_through(origin, direction, distance, |o, d, t| {
            self.occluded(o, d, t)
        })
    }

    /// [`Self::shadow_blocked`], with `occluded` standing in for [`Self::occluded`] where
    /// shadow rays trace the whole scene.
    #[inline(always)]
    pub fn shadow_blocked_through(
        &self,
        origin: Vec3,
        direction: Vec3,
        distance: f32,
        occluded: impl Fn(Vec3, Vec3, f32) -> bool,
    ) -> bool {
        match &self.shadow_tree {
            ShadowTree::Whole(_) => occluded(origin, direction, distance),
            ShadowTree::Occluders(bvh, _) => bvh.occluded(origin, direction, distance),
            ShadowTree::Nothing => false,
        }
    }
}

/// The closest hit through `bvh` as [`Tracer::closest_hit`] reports it: (distance,
/// triangle), or (∞, [`NO_HIT`]).
#[inline(always)]
pub fn bvh8_closest_hit(bvh: &Bvh8, origin: Vec3, direction: Vec3) -> (f32, u32) {
    bvh.closest_hit(origin, direction, f32::INFINITY)
        .unwrap_or((f32::INFINITY, NO_HIT))
}

/// obvhs's build parameters for layout `kind`. For bvh8, obvhs's `fast_build` (less PLOC
/// search, less reinsertion): it built the million-triangle mesh in 0.48-0.50 s against
/// 0.57-0.65 s for `medium_build`, and bvh8 traced it as fast or faster (shadow rays +10 %;
/// BENCHMARKS.md, "BVH8 and the traversal").
fn build_params(kind: BvhKind) -> BvhBuildParams {
    match kind {
        BvhKind::Bvh8 => BvhBuildParams {
            // bvh8 tests a leaf's (up to 8) triangles in one or two packets, so a triangle
            // costs less against a node visit than obvhs's default of 3 assumes. 2 was
            // the best of 0.5, 1, 2, 3 and 6 on both the Cornell box and the big mesh.
            collapse_traversal_cost: 2.0,
            // A leaf must fit two packets.
            max_prims_per_leaf: crate::accel::bvh8::LEAF_TRIANGLES as u32,
            // PLOC's first three merge rounds (not two) pair each node with the cheaper
            // of its two neighbours instead of searching six: those rounds see the most
            // nodes, and the million-triangle builds took 10 % less time (two meshes),
            // while traversal instructions moved by -1.5 % to +1.8 % over six scenes,
            // about nothing on average (BENCHMARKS.md, "BVH build").
            search_depth_threshold: 3,
            ..BvhBuildParams::fast_build()
        },
        BvhKind::Cwbvh | BvhKind::Binary => BvhBuildParams::medium_build(),
    }
}

/// The [`ShadowTree`] of `triangles` seen from `camera`, built with
/// `params` like the world's BVH8.
fn shadow_tree(
    triangles: &[Triangle],
    camera: Vec3,
    environment: bool,
    params: BvhBuildParams,
) -> (ShadowTree, Option<RaysInLanes>) {
    let kept = match shadow_occluders(triangles, camera, environment) {
        ShadowOccluders::All(reason) => return (ShadowTree::Whole(reason), None),
        ShadowOccluders::Some(kept) => kept,
    };
    if kept.is_empty() {
        return (ShadowTree::Nothing, None);
    }
    let subset: Vec<Triangle> = kept.iter().map(|&i| triangles[i as usize]).collect();
    let padded: Vec<PaddedTriangle> = subset.iter().map(PaddedTriangle).collect();
    let (bvh, _) = Bvh8::build(&padded, &subset, &params);
    let lanes = RaysInLanes::new(&subset);
    (
        ShadowTree::Occluders(bvh, triangles.len() - kept.len()),
        lanes,
    )
}

/// A ray as obvhs's traversals take it (started `TRAVERSAL_BACKOFF` behind its origin),
/// with the watertight test they call for each candidate triangle.
struct ObvhsQuery<'a> {
    triangles: &'a [Triangle],
    ray: Ray,
    sheared: ShearedRay,
}

impl<'a> ObvhsQuery<'a> {
    #[inline(always)]
    fn new(triangles: &'a [Triangle], origin: Vec3, direction: Vec3, distance: f32) -> Self {
        let ray = traversal_ray(origin, direction, distance);
        Self {
            triangles,
            ray,
            sheared: ShearedRay::new(ray.origin, ray.direction),
        }
    }

    /// The triangle test obvhs's traversals call for each candidate triangle.
    #[inline(always)]
    fn test(&self) -> impl Fn(&Ray, usize) -> f32 + '_ {
        |r: &Ray, id: usize| self.sheared.intersect(&self.triangles[id], r.tmin, r.tmax)
    }
}

/// A triangle whose bounding box is padded for the BVH by a few ulps of its own size and
/// position.
///
/// A ray aimed exactly at a vertex or an edge meets the boxes of the triangles that share it
/// on their boundary, in a single point or a zero-length interval, and the slab test's
/// rounding then drops it: with obvhs's exact boxes, 123 (CWBVH) and 2029 (BVH2) of 5·10⁶
/// such rays left a closed sphere (`tests/watertight.rs`), although the triangle test is
/// watertight. Padding by 4 ε of max(coordinate magnitude, box extent) covers the slab
/// test's relative error (Ize, "Robust BVH Ray Traversal", JCGT 2013) without a fixed
/// epsilon.
#[derive(Clone, Copy, Debug)]
struct PaddedTriangle<'a>(&'a Triangle);

impl Boundable for PaddedTriangle<'_> {
    fn aabb(&self) -> Aabb {
        let tight = self.0.aabb();
        let magnitude = tight.min.abs().max(tight.max.abs()).max_element();
        let extent = (tight.max - tight.min).max_element();
        let pad = Vec3A::splat(4.0 * f32::EPSILON * magnitude.max(extent));
        Aabb {
            min: tight.min - pad,
            max: tight.max + pad,
        }
    }
}

/// How far behind its origin a ray handed to obvhs starts.
///
/// obvhs 0.4's CWBVH node test clamps a child box's entry distance to an absolute 1e-4
/// rather than to the ray's `tmin` (`cwbvh/node.rs:142`, `cwbvh/simd.rs:83`), so it culls
/// every surface closer than 1e-4 to the ray's origin: rays spawned near a corner or a
/// contact walked through the adjacent wall (51 of 2·10⁶ bounces in the closed box, see
/// `tests/furnace.rs`). Starting the traversal ray this far back along its direction, with
/// `tmin` equal to it, keeps every box entry beyond the clamp while `tmin` still excludes
/// everything behind the true origin, the surface the ray leaves included.
pub const TRAVERSAL_BACKOFF: f32 = 2e-4;

/// The obvhs ray for the segment [origin, origin + distance · direction].
#[inline(always)]
fn traversal_ray(origin: Vec3, direction: Vec3, distance: f32) -> Ray {
    let start = origin - TRAVERSAL_BACKOFF * direction;
    Ray::new(
        start.into(),
        direction.into(),
        TRAVERSAL_BACKOFF,
        distance + TRAVERSAL_BACKOFF,
    )
}
