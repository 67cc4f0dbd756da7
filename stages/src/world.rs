//! The compiled scene the kernels read: the camera, the ray engines with the triangles in
//! their BVH order ([`Tracer`]), and per triangle in that order its surface, normals and
//! texture coordinates; the materials, textures, emitters and the environment.

use crate::accel::prefetch::{WORTH_ABOVE_BYTES, prefetch_lines};
use crate::accel::tracer::{BvhKind, Tracer};
use crate::camera::Camera;
use crate::light::environment::Environment;
use crate::light::lights::{LightTriangle, Lights, triangle_area};
use crate::material::bsdf::Bsdf;
use crate::material::texture::Texture;
use glam::{Vec2, Vec3, Vec3A};
use obvhs::triangle::Triangle;
use std::time::Duration;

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
    /// The ray engines, with the triangles in their BVH order, which every per-triangle
    /// table below follows.
    pub tracer: Tracer,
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
    /// Wall time of the BVH build.
    pub build_time: Duration,
    /// Whether the shade stage prefetches the triangles of hits it will shade next: only
    /// when triangles and surfaces together exceed [`WORTH_ABOVE_BYTES`].
    prefetch_hits: bool,
}

impl World {
    /// Builds the BVH and the per-triangle tables.
    pub fn build(scene: &SceneInput, camera: Camera, kind: BvhKind) -> Result<Self, WorldError> {
        check(scene)?;
        let lights = emitters(scene);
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
        let (tracer, order, build_time) =
            Tracer::build(&tris, &camera, scene.environment.is_some(), kind);

        // Every per-triangle table follows the tracer's order, so a hit's index reads them.
        let in_order = || order.iter().map(|&i| &scene.triangles[i as usize]);
        let surfaces = in_order()
            .map(|t| surface(scene, t, &lights, environment_selection))
            .collect();
        let shading_normals = scene
            .triangles
            .iter()
            .any(|t| t.normals.is_some())
            .then(|| {
                in_order()
                    .map(|t| t.normals.unwrap_or([geometric_normal(t.positions); 3]))
                    .collect()
            });
        let textured = scene.materials.iter().any(|m| m.texture.is_some());
        let texcoords = textured.then(|| {
            in_order()
                .map(|t| t.uvs.unwrap_or([Vec2::ZERO; 3]))
                .collect()
        });
        Ok(Self {
            camera,
            texcoords,
            textures: scene.textures.clone(),
            tracer,
            surfaces,
            shading_normals,
            materials: scene.materials.clone(),
            lights,
            environment: scene.environment.clone(),
            environment_selection,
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
        if let (Some(t), Some(s)) = (self.tracer.triangles.get(i..=i), self.surfaces.get(i..=i)) {
            prefetch_lines(t);
            prefetch_lines(s);
        }
    }

    /// The vertices of triangle `index` (BVH order).
    #[inline(always)]
    pub fn vertices(&self, index: u32) -> [Vec3; 3] {
        let t = &self.tracer.triangles[index as usize];
        [t.v0.into(), t.v1.into(), t.v2.into()]
    }
}

/// Refuses a scene without triangles, with a triangle whose material does not exist, or
/// with a material whose texture does not: shading would index past their tables.
fn check(scene: &SceneInput) -> Result<(), WorldError> {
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
    for (i, m) in scene.materials.iter().enumerate() {
        if let Some(texture) = m.texture.filter(|&t| t as usize >= scene.textures.len()) {
            return Err(WorldError::BadTexture(
                i as u32,
                texture,
                scene.textures.len(),
            ));
        }
    }
    Ok(())
}

/// The scene's emitting triangles (of positive area), for next-event estimation.
fn emitters(scene: &SceneInput) -> Lights {
    Lights::new(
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
    )
}

/// The shading record of triangle `t`: its normal, its material, and the density with
/// which NEE samples a point on it if it emits (the triangles' share of light samples is
/// 1 − `environment_selection`).
fn surface(
    scene: &SceneInput,
    t: &InputTriangle,
    lights: &Lights,
    environment_selection: f32,
) -> Surface {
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
}

/// Unit normal of the counter-clockwise side of triangle `v`.
pub fn geometric_normal(v: [Vec3; 3]) -> Vec3 {
    (v[1] - v[0]).cross(v[2] - v[0]).normalize_or_zero()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A one-triangle scene whose only material emits, named by `material`.
    fn scene(material: u32, texture: Option<u32>) -> SceneInput {
        SceneInput {
            triangles: vec![InputTriangle {
                positions: [Vec3::ZERO, Vec3::X, Vec3::Y],
                normals: None,
                uvs: None,
                material,
            }],
            materials: vec![Material {
                texture,
                ..Material::diffuse(Vec3::splat(0.5), Vec3::ONE)
            }],
            ..SceneInput::default()
        }
    }

    fn build(scene: &SceneInput) -> Result<World, WorldError> {
        let camera = Camera::look_at(Vec3::Z, Vec3::ZERO, Vec3::Y, 60.0, 4, 4).expect("camera");
        World::build(scene, camera, BvhKind::Bvh8)
    }

    /// Indices past the material and texture tables are refused before anything could
    /// read past them; the valid scene builds.
    #[test]
    fn dangling_material_and_texture_indices_are_refused() {
        assert!(build(&scene(0, None)).is_ok());
        assert_eq!(
            build(&scene(1, None)).err(),
            Some(WorldError::BadMaterial(0, 1, 1))
        );
        assert_eq!(
            build(&scene(0, Some(2))).err(),
            Some(WorldError::BadTexture(0, 2, 0))
        );
        assert_eq!(build(&SceneInput::default()).err(), Some(WorldError::Empty));
    }
}
