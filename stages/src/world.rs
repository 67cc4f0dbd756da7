//! The compiled scene the kernels read: triangles in BVH order, the BVH, surfaces,
//! materials, emitters and the camera.

use crate::accel::all_triangles::RaysInLanes;
use crate::accel::bvh8::Bvh8;
use crate::accel::camera_bins::CameraBins;
use crate::accel::prefetch::{WORTH_ABOVE_BYTES, prefetch_lines};
use crate::accel::shadow_occluders::{ShadowOccluders, shadow_occluders};
use crate::camera::Camera;
use crate::geometry::watertight::ShearedRay;
use crate::kernels::{self, ShadowTreeKind};
use crate::light::environment::Environment;
use crate::light::lights::{LightTriangle, Lights, triangle_area};
use crate::material::bsdf::Bsdf;
use crate::material::texture::Texture;
use crate::queue::NO_HIT;
use glam::{Vec2, Vec3, Vec3A};
use obvhs::aabb::Aabb;
use obvhs::bvh2::Bvh2;
use obvhs::bvh2::builder::build_bvh2;
use obvhs::cwbvh::CwBvh;
use obvhs::cwbvh::builder::build_cwbvh;
use obvhs::ray::{Ray, RayHit};
use obvhs::triangle::Triangle;
use obvhs::{Boundable, BvhBuildParams};
use std::time::{Duration, Instant};

/// A surface's material: how it scatters light, and what it emits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    /// The scattering model.
    pub bsdf: Bsdf,
    /// Emitted radiance (the MTL's `Ke`), from the triangle's counter-clockwise side only.
    pub emission: Vec3,
    /// Index into the scene's textures: multiplies a Lambertian reflectance (`map_Kd`).
    pub texture: Option<u32>,
}

impl Material {
    /// A Lambertian material of reflectance ρ (the MTL's `Kd`; the BRDF is ρ/π) emitting `emission`.
    pub fn diffuse(reflectance: Vec3, emission: Vec3) -> Self {
        Self {
            bsdf: Bsdf::Lambertian { reflectance },
            emission,
            texture: None,
        }
    }

    /// Whether any channel of the emission is positive: such triangles are area lights.
    pub fn is_emissive(&self) -> bool {
        self.emission.max_element() > 0.0
    }
}

/// One triangle of the input scene.
#[derive(Clone, Copy, Debug)]
pub struct InputTriangle {
    /// Vertex positions, counter-clockwise seen from the front.
    pub positions: [Vec3; 3],
    /// Vertex normals, when the mesh has them (smooth shading).
    pub normals: Option<[Vec3; 3]>,
    /// Texture coordinates, when the mesh has them.
    pub uvs: Option<[Vec2; 3]>,
    /// Index into the scene's materials.
    pub material: u32,
}

/// What the world is built from: validated triangles (finite, non-degenerate) and materials.
#[derive(Clone, Debug, Default)]
pub struct SceneInput {
    /// The triangles.
    pub triangles: Vec<InputTriangle>,
    /// The materials the triangles index.
    pub materials: Vec<Material>,
    /// Radiance from infinitely far away, if the scene has any.
    pub environment: Option<Environment>,
    /// The images materials' `texture` indices refer to.
    pub textures: Vec<Texture>,
}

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

impl std::str::FromStr for BvhKind {
    type Err = String;

    /// The layout of that [`BvhKind::name`]; the error lists every name.
    fn from_str(name: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|k| k.name() == name)
            .ok_or_else(|| {
                let names = Self::ALL.map(Self::name).join(", ");
                format!("unknown BVH layout `{name}` (one of {names})")
            })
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

/// Per-triangle shading data, in BVH order.
#[derive(Clone, Copy, Debug)]
pub struct Surface {
    /// Unit geometric normal of the counter-clockwise side.
    pub normal: Vec3,
    /// Index into the world's materials.
    pub material: u32,
    /// For an emitting triangle, the density per unit area with which next-event estimation
    /// samples a point on it (0 for the others): what MIS needs when a BSDF-sampled ray
    /// hits it.
    pub emitter_pdf: f32,
}

/// Why a world cannot be built.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum WorldError {
    /// No triangle's material emits and there is no environment: the image would be black.
    #[error("the scene has no emitters (no material with a positive Ke, and no [environment])")]
    NoEmitters,
    /// The scene has no triangles at all.
    #[error("the scene has no triangles")]
    Empty,
    /// A triangle names a material that does not exist.
    #[error("triangle {0} names material {1}, but there are only {2}")]
    BadMaterial(usize, u32, usize),
    /// A material names a texture that does not exist.
    #[error("material {0} names texture {1}, but there are only {2}")]
    BadTexture(u32, u32, usize),
}

/// The compiled scene.
#[derive(Clone)]
pub struct World {
    /// The camera that generates primary rays.
    pub camera: Camera,
    /// The BVH over `triangles`.
    pub accel: Accel,
    /// Triangles in BVH order: a traversal's primitive id indexes them directly.
    pub triangles: Vec<Triangle>,
    /// Normal and material of each triangle, in BVH order.
    pub surfaces: Vec<Surface>,
    /// Vertex normals of each triangle in BVH order, when the scene has any.
    pub shading_normals: Option<Vec<[Vec3; 3]>>,
    /// Texture coordinates of each triangle in BVH order, only when a material is textured.
    pub texcoords: Option<Vec<[Vec2; 3]>>,
    /// The textures.
    pub textures: Vec<Texture>,
    /// The materials.
    pub materials: Vec<Material>,
    /// The emitting triangles, for next-event estimation.
    pub lights: Lights,
    /// The environment, if any.
    pub environment: Option<Environment>,
    /// The probability that next-event estimation samples the environment rather than an
    /// emitting triangle (0 without an environment, 1 without emitting triangles).
    pub environment_selection: f32,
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
    /// Wall time of the BVH build.
    pub build_time: Duration,
    /// Whether the shade stage prefetches the triangles of hits it will shade next: only
    /// when triangles and surfaces together exceed [`WORTH_ABOVE_BYTES`].
    prefetch_hits: bool,
}

impl World {
    /// Builds the BVH and the per-triangle tables.
    pub fn build(scene: &SceneInput, camera: Camera, kind: BvhKind) -> Result<Self, WorldError> {
        if scene.triangles.is_empty() {
            return Err(WorldError::Empty);
        }
        for (i, t) in scene.triangles.iter().enumerate() {
            if t.material as usize >= scene.materials.len() {
                return Err(WorldError::BadMaterial(
                    i,
                    t.material,
                    scene.materials.len(),
                ));
            }
        }
        let lights = Lights::new(
            scene
                .triangles
                .iter()
                .filter(|t| scene.materials[t.material as usize].is_emissive())
                .filter(|t| triangle_area(t.positions) > 0.0)
                .map(|t| LightTriangle {
                    vertices: t.positions,
                    normal: geometric_normal(t.positions),
                    emission: scene.materials[t.material as usize].emission,
                })
                .collect(),
        );
        if lights.is_empty() && scene.environment.is_none() {
            return Err(WorldError::NoEmitters);
        }
        // Light samples are shared between the environment and the triangles; half each is
        // simple and never starves either (a power-based split needs the scene's extent).
        let environment_selection = match (&scene.environment, lights.is_empty()) {
            (None, _) => 0.0,
            (Some(_), true) => 1.0,
            (Some(_), false) => 0.5,
        };

        let tris: Vec<Triangle> = scene
            .triangles
            .iter()
            .map(|t| Triangle {
                v0: Vec3A::from(t.positions[0]),
                v1: Vec3A::from(t.positions[1]),
                v2: Vec3A::from(t.positions[2]),
            })
            .collect();
        let start = Instant::now();
        // References, not copies: at a million triangles a copy is 48 MB to write (and to
        // fault in) where the references are 8 MB.
        let padded: Vec<PaddedTriangle> = tris.iter().map(PaddedTriangle).collect();
        let mut core = Duration::ZERO;
        // For bvh8, obvhs's `fast_build` (less PLOC search, less reinsertion): it built the
        // million-triangle mesh in 0.48-0.50 s against 0.57-0.65 s for `medium_build`, and
        // bvh8 traced it as fast or faster (shadow rays +10 %; BENCHMARKS.md, "wavepath's
        // own BVH8").
        let params = match kind {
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
        };
        let (accel, order) = match kind {
            BvhKind::Bvh8 => {
                let (bvh, order) = Bvh8::build(&padded, &tris, &params);
                (Accel::Bvh8(bvh), order)
            }
            BvhKind::Cwbvh => {
                let bvh = build_cwbvh(&padded, params, &mut core);
                let order = bvh.primitive_indices.clone();
                (Accel::Cwbvh(bvh), order)
            }
            BvhKind::Binary => {
                let bvh = build_bvh2(&padded, params, &mut core);
                let order = bvh.primitive_indices.clone();
                (Accel::Binary(bvh), order)
            }
        };
        // A BVH build too; in the input's order, as a shadow ray asks only whether it is
        // blocked.
        let (shadow_tree, shadow_lanes) = match kind {
            BvhKind::Bvh8 => {
                shadow_tree(&tris, camera.origin(), scene.environment.is_some(), params)
            }
            BvhKind::Cwbvh | BvhKind::Binary => (
                ShadowTree::Whole("not with this BVH layout (bvh8 only)"),
                None,
            ),
        };
        let build_time = start.elapsed();

        let in_order = |i: &u32| &scene.triangles[*i as usize];
        let triangles: Vec<Triangle> = order.iter().map(|&i| tris[i as usize]).collect();
        let camera_bins = match kind {
            BvhKind::Bvh8 => CameraBins::new(&camera, &triangles),
            // The other layouts back their hits off the surface (TRAVERSAL_BACKOFF): bins
            // would not return the same distances.
            BvhKind::Cwbvh | BvhKind::Binary => None,
        };
        let all_triangles = match kind {
            BvhKind::Bvh8 => RaysInLanes::new(&triangles),
            BvhKind::Cwbvh | BvhKind::Binary => None,
        };
        let surfaces = order
            .iter()
            .map(in_order)
            .map(|t| {
                let material = &scene.materials[t.material as usize];
                let emitter_pdf = if material.is_emissive() && triangle_area(t.positions) > 0.0 {
                    lights.area_pdf(material.emission) * (1.0 - environment_selection)
                } else {
                    0.0
                };
                Surface {
                    normal: geometric_normal(t.positions),
                    material: t.material,
                    emitter_pdf,
                }
            })
            .collect();
        let shading_normals = scene
            .triangles
            .iter()
            .any(|t| t.normals.is_some())
            .then(|| {
                order
                    .iter()
                    .map(in_order)
                    .map(|t| t.normals.unwrap_or([geometric_normal(t.positions); 3]))
                    .collect()
            });
        let textured = scene.materials.iter().any(|m| m.texture.is_some());
        let texcoords = textured.then(|| {
            order
                .iter()
                .map(in_order)
                .map(|t| t.uvs.unwrap_or([Vec2::ZERO; 3]))
                .collect()
        });
        Ok(Self {
            camera,
            texcoords,
            textures: scene.textures.clone(),
            accel,
            triangles,
            surfaces,
            shading_normals,
            materials: scene.materials.clone(),
            lights,
            environment: scene.environment.clone(),
            environment_selection,
            camera_bins,
            all_triangles,
            shadow_lanes,
            shadow_tree,
            build_time,
            prefetch_hits: tris.len() * (size_of::<Triangle>() + size_of::<Surface>())
                > WORTH_ABOVE_BYTES,
        })
    }

    /// How `triangle`'s material scatters light (its texture not applied).
    #[inline(always)]
    pub fn bsdf_of(&self, triangle: u32) -> &crate::material::bsdf::Bsdf {
        &self.materials[self.surfaces[triangle as usize].material as usize].bsdf
    }

    /// Asks the cache for what shading a hit on `triangle` reads (its vertices and its
    /// surface record), in worlds large enough for that to pay. A hint only.
    #[inline(always)]
    pub fn prefetch_hit(&self, triangle: u32) {
        if !self.prefetch_hits {
            return;
        }
        let i = triangle as usize;
        if let (Some(t), Some(s)) = (self.triangles.get(i..=i), self.surfaces.get(i..=i)) {
            prefetch_lines(t);
            prefetch_lines(s);
        }
    }

    /// The vertices of triangle `index` (BVH order).
    #[inline(always)]
    pub fn vertices(&self, index: u32) -> [Vec3; 3] {
        let t = &self.triangles[index as usize];
        [t.v0.into(), t.v1.into(), t.v2.into()]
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
    /// ([`Self::rays_in_lanes`]), and an 8-wide BVH too large for the caches traverses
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
            None => closest_hit(self.camera.origin(), direction),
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
    /// triangle where [`Self::rays_in_lanes`] exists; an 8-wide BVH too large for the caches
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
}

/// The closest hit through `bvh` as [`World::closest_hit`] reports it: (distance,
/// triangle), or (∞, [`NO_HIT`]).
#[inline(always)]
pub fn bvh8_closest_hit(bvh: &Bvh8, origin: Vec3, direction: Vec3) -> (f32, u32) {
    bvh.closest_hit(origin, direction, f32::INFINITY)
        .unwrap_or((f32::INFINITY, NO_HIT))
}

impl World {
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

/// Unit normal of the counter-clockwise side of triangle `v`.
pub fn geometric_normal(v: [Vec3; 3]) -> Vec3 {
    (v[1] - v[0]).cross(v[2] - v[0]).normalize_or_zero()
}
