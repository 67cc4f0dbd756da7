//! What a scene needs from the kernels, as types: each stage is compiled once per feature
//! set, so a feature the scene lacks is absent from the machine code rather than tested on
//! every ray.
//!
//! The scene is analysed once ([`SceneFeatures::of`]); [`dispatch`] turns the answer and the
//! estimator into types ([`Features`], an [`Estimator`]) and runs the caller's [`Kernel`]
//! with them. With specialisation off
//! (`--no-specialize`) every scene runs [`General`], the kernel that handles everything
//! with run-time tests, for A/B measurements.

use crate::accel::tracer::ShadowTree;
use crate::estimator::{Estimator, EstimatorKind, KernelVisitor};
use crate::kernels::{self, DiffuseLanes};
use crate::material::bsdf::{KindSet, kinds};
use crate::world::World;

/// A feature set, known at compile time.
/// The [`kinds`] of BSDF present are its [`KindSet`] mask.
pub trait FeatureSet: KindSet + Copy + Send + Sync + 'static {
    /// Vertex normals interpolated into shading normals.
    const SMOOTH: bool;
    /// An environment light: escaped rays are queued and lit, NEE may sample it.
    const ENVIRONMENT: bool;
    /// Textured materials: a texture lookup per hit.
    const TEXTURES: bool;
}

/// The feature set with the given constants.
#[derive(Clone, Copy, Debug, Default)]
pub struct Features<const SMOOTH: bool, const ENV: bool, const TEX: bool, const KINDS: u8>;

impl<const SMOOTH: bool, const ENV: bool, const TEX: bool, const KINDS: u8> FeatureSet
    for Features<SMOOTH, ENV, TEX, KINDS>
{
    const SMOOTH: bool = SMOOTH;
    const ENVIRONMENT: bool = ENV;
    const TEXTURES: bool = TEX;
}

impl<const SMOOTH: bool, const ENV: bool, const TEX: bool, const KINDS: u8> KindSet
    for Features<SMOOTH, ENV, TEX, KINDS>
{
    const KINDS: u8 = KINDS;
}

/// Everything on: correct for any scene (absent features cost a run-time test each).
pub type General = Features<true, true, true, { kinds::ALL }>;

/// The kind masks kernels are compiled for. A scene runs the first that covers its kinds:
/// diffuse only (the Cornell box), anything but glass, or everything. Fewer masks than
/// the 31 possible keep the number of compiled kernels (and the build time) in check.
pub const KIND_MASKS: [u8; 3] = [
    kinds::LAMBERTIAN,
    kinds::ALL & !kinds::DIELECTRIC,
    kinds::ALL,
];

/// What one scene needs, found once before rendering.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SceneFeatures {
    /// The scene has vertex normals.
    pub smooth: bool,
    /// The scene has an environment light.
    pub environment: bool,
    /// Some material has a texture.
    pub textures: bool,
    /// The [`kinds`] of BSDF some triangle uses.
    pub kinds: u8,
}

impl SceneFeatures {
    /// Analyses `world`.
    pub fn of(world: &World) -> Self {
        // Only the materials some triangle uses count: an unused glass MTL entry must not
        // pull in the dielectric kernels.
        let mut used = vec![false; world.materials.len()];
        for surface in &world.surfaces {
            if let Some(u) = used.get_mut(surface.material as usize) {
                *u = true;
            }
        }
        let materials = || {
            world
                .materials
                .iter()
                .zip(&used)
                .filter(|(_, used)| **used)
                .map(|(material, _)| material)
        };
        Self {
            smooth: world.shading_normals.is_some(),
            environment: world.environment.is_some(),
            textures: world.texcoords.is_some() && materials().any(|m| m.texture.is_some()),
            kinds: materials().fold(0, |mask, m| mask | m.bsdf.kind()),
        }
    }

    /// The kind mask the kernels are compiled for: the narrowest of [`KIND_MASKS`] that
    /// covers the scene's kinds.
    pub fn kind_mask(&self) -> u8 {
        KIND_MASKS
            .into_iter()
            .find(|mask| self.kinds & !mask == 0)
            .unwrap_or(kinds::ALL)
    }
}

/// Code generic over the estimator kernel and the feature set it runs with: one render
/// batch, compiled once per pair (a generic closure, which Rust spells as a trait).
pub trait Kernel {
    /// What the code returns.
    type Output;
    /// Runs the code compiled for estimator kernel `E` and feature set `F`.
    fn run<E: Estimator, F: FeatureSet>(self) -> Self::Output;
}

/// Runs `kernel` with the estimator kernel `estimator` stands for
/// ([`EstimatorKind::with_kernel`]) and the feature set of `scene`, or with [`General`]
/// when `specialize` is false: the one place where run-time choices become types.
pub fn dispatch<K: Kernel>(
    estimator: EstimatorKind,
    scene: SceneFeatures,
    specialize: bool,
    kernel: K,
) -> K::Output {
    estimator.with_kernel(WithFeatures {
        kernel,
        scene,
        specialize,
    })
}

/// A kernel waiting for its estimator type, then its feature set.
struct WithFeatures<K> {
    kernel: K,
    scene: SceneFeatures,
    specialize: bool,
}

impl<K: Kernel> KernelVisitor for WithFeatures<K> {
    type Output = K::Output;

    fn visit<E: Estimator>(self) -> K::Output {
        let Self {
            kernel,
            scene,
            specialize,
        } = self;
        if !specialize {
            return kernel.run::<E, General>();
        }
        if scene.smooth {
            with_smooth::<K, E, true>(scene, kernel)
        } else {
            with_smooth::<K, E, false>(scene, kernel)
        }
    }
}

fn with_smooth<K: Kernel, E: Estimator, const SMOOTH: bool>(
    scene: SceneFeatures,
    kernel: K,
) -> K::Output {
    if scene.environment {
        with_environment::<K, E, SMOOTH, true>(scene, kernel)
    } else {
        with_environment::<K, E, SMOOTH, false>(scene, kernel)
    }
}

fn with_environment<K: Kernel, E: Estimator, const SMOOTH: bool, const ENV: bool>(
    scene: SceneFeatures,
    kernel: K,
) -> K::Output {
    if scene.textures {
        with_textures::<K, E, SMOOTH, ENV, true>(scene, kernel)
    } else {
        with_textures::<K, E, SMOOTH, ENV, false>(scene, kernel)
    }
}

fn with_textures<K: Kernel, E: Estimator, const SMOOTH: bool, const ENV: bool, const TEX: bool>(
    scene: SceneFeatures,
    kernel: K,
) -> K::Output {
    const DIFFUSE: u8 = KIND_MASKS[0];
    const OPAQUE: u8 = KIND_MASKS[1];
    match scene.kind_mask() {
        DIFFUSE => kernel.run::<E, Features<SMOOTH, ENV, TEX, DIFFUSE>>(),
        OPAQUE => kernel.run::<E, Features<SMOOTH, ENV, TEX, OPAQUE>>(),
        _ => kernel.run::<E, Features<SMOOTH, ENV, TEX, { kinds::ALL }>>(),
    }
}

/// A stage or kernel feature a scene's pipeline does without, and why; `--profile` and
/// the stats JSON list them.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LeftOut {
    /// The stage or feature.
    pub stage: &'static str,
    /// Why the scene does not need it.
    pub reason: String,
}

/// The shade kernel of all-diffuse scenes lit by triangles.
const DIFFUSE_STAGE: &str = "shade: the whole stage 8 vertices at a time (all-diffuse scenes)";
/// The same kernel for the diffuse vertices of a scene with other materials too.
const DIFFUSE_VERTICES: &str = "shade: diffuse vertices 8 at a time beside other materials";
/// The NEE lane kernel.
const NEE_LANES: &str = "shade: NEE of diffuse vertices in 8 lanes";
/// The continuation lane kernel.
const BOUNCE_LANES: &str = "shade: continuations of diffuse vertices in 8 lanes";

/// Everything `world`'s pipeline leaves out under `estimator`, each with the reason its
/// kernel choice gives ([`crate::kernels`]); with `specialize` false (the general
/// kernels, `--no-specialize`) only the stages that do not run.
pub fn left_out(world: &World, estimator: EstimatorKind, specialize: bool) -> Vec<LeftOut> {
    let scene = SceneFeatures::of(world);
    let mut out = Vec::new();
    let mut push = |stage, reason: &str| {
        out.push(LeftOut {
            stage,
            reason: reason.to_owned(),
        })
    };
    if estimator != EstimatorKind::Branching {
        push(
            "branch",
            "one continuation per vertex (not the branching estimator)",
        );
    }
    if !scene.environment {
        push(
            "escape",
            "no environment light: rays that leave the scene just end",
        );
    }
    if !world.lights.needs_selection() {
        push(
            "shade: light selection",
            "at most one light patch (a triangle, or two forming a parallelogram): nothing to choose",
        );
    }
    if let Some(bins) = &world.tracer.camera_bins {
        let reason = kernels::camera_bins_reason(bins.counts().over == 0);
        push("intersect: BVH traversal of camera rays", &reason);
    }
    if world.tracer.all_triangles.is_some() {
        push(
            "intersect: BVH traversal of secondary rays",
            &kernels::rays_in_lanes_reason(),
        );
    }
    if world.tracer.shadow_rays_in_lanes().is_some() {
        push(
            "occlude: BVH traversal of shadow rays",
            &kernels::rays_in_lanes_reason(),
        );
    }
    match &world.tracer.shadow_tree {
        ShadowTree::Occluders(..) => push(
            "occlude: triangles no shadow ray can meet",
            "the whole scene and the camera lie on one side of them (a room's walls): shadow rays are tested against the others only",
        ),
        ShadowTree::Nothing => push(
            "occlude: shadow-ray traversal",
            "every triangle has the whole scene and the camera on one side: nothing can block a shadow ray",
        ),
        ShadowTree::Whole(_) => {}
    }
    if !specialize {
        push(
            DIFFUSE_STAGE,
            "general kernels (--no-specialize): vertices are walked one at a time",
        );
        push(
            NEE_LANES,
            "general kernels (--no-specialize): NEE is scalar",
        );
        push(
            BOUNCE_LANES,
            "general kernels (--no-specialize): continuations are scalar",
        );
        return out;
    }
    let uniform_hemisphere = estimator.samples_uniform_hemisphere();
    let mask = scene.kind_mask();
    match kernels::diffuse_lanes(
        mask,
        scene.smooth,
        scene.environment,
        scene.textures,
        uniform_hemisphere,
    ) {
        DiffuseLanes::All => push(
            "shade: one vertex at a time",
            "every material diffuse, lit by triangles: the whole stage runs 8 vertices at a time",
        ),
        DiffuseLanes::BesideOthers => push(
            DIFFUSE_STAGE,
            "a material that is not diffuse: its diffuse (and glass) vertices run 8 at a time, the others one at a time",
        ),
        DiffuseLanes::None(reason) if mask != kinds::LAMBERTIAN => {
            push(DIFFUSE_STAGE, "a material that is not diffuse");
            if kinds::has(mask, kinds::LAMBERTIAN) {
                push(DIFFUSE_VERTICES, reason);
            }
        }
        DiffuseLanes::None(reason) => push(DIFFUSE_STAGE, reason),
    }
    if let Some(reason) = kernels::why_bounce_is_scalar(mask, scene.smooth, uniform_hemisphere) {
        push(BOUNCE_LANES, reason);
    }
    if !estimator.has_nee() {
        push(NEE_LANES, "the estimator has no NEE");
    } else if let Some(reason) = kernels::why_nee_is_scalar(mask, scene.environment) {
        push(NEE_LANES, reason);
    }
    if !scene.environment {
        push(
            "shade: environment light samples",
            "no environment light (compiled out)",
        );
    }
    if !scene.textures {
        push(
            "shade: texture lookups",
            "no textured material (compiled out)",
        );
    }
    if !scene.smooth {
        push("shade: smooth shading", "no vertex normals (compiled out)");
    }
    if !kinds::has(mask, kinds::DIELECTRIC) {
        push(
            "shade: dielectric (glass) scattering",
            "no glass material (compiled out)",
        );
    }
    if mask == kinds::LAMBERTIAN {
        push(
            "shade: mirror, conductor and plastic BSDFs",
            "only diffuse materials (compiled out)",
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kind_mask_is_the_narrowest_covering_one() {
        let scene = |kinds| SceneFeatures {
            smooth: false,
            environment: false,
            textures: false,
            kinds,
        };
        assert_eq!(scene(kinds::LAMBERTIAN).kind_mask(), kinds::LAMBERTIAN);
        assert_eq!(scene(0).kind_mask(), kinds::LAMBERTIAN);
        let opaque = kinds::LAMBERTIAN | kinds::CONDUCTOR | kinds::MIRROR;
        assert_eq!(scene(opaque).kind_mask(), kinds::ALL & !kinds::DIELECTRIC);
        assert_eq!(scene(kinds::DIELECTRIC).kind_mask(), kinds::ALL);
    }
}
