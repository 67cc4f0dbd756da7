//! What a scene needs from the kernels, as types: each stage is compiled once per feature
//! set, so a feature the scene lacks is absent from the machine code rather than tested on
//! every ray.
//!
//! The scene is analysed once ([`SceneFeatures::of`]); [`dispatch`] turns the answer into a
//! [`Features`] type and runs the caller's generic code with it. With specialisation off
//! (`--no-specialize`) every scene runs [`General`], the kernel that handles everything
//! with run-time tests, for A/B measurements.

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

/// Generic code run with the feature set a scene needs (a generic closure, which Rust
/// spells as a trait).
pub trait Specialized {
    /// What the code returns.
    type Output;
    /// Runs the code compiled for `F`.
    fn run<F: FeatureSet>(self) -> Self::Output;
}

/// Runs `code` with the feature set of `scene`, or with [`General`] when `specialize` is
/// false.
pub fn dispatch<S: Specialized>(scene: SceneFeatures, specialize: bool, code: S) -> S::Output {
    if !specialize {
        return code.run::<General>();
    }
    if scene.smooth {
        with_smooth::<S, true>(scene, code)
    } else {
        with_smooth::<S, false>(scene, code)
    }
}

fn with_smooth<S: Specialized, const SMOOTH: bool>(scene: SceneFeatures, code: S) -> S::Output {
    if scene.environment {
        with_environment::<S, SMOOTH, true>(scene, code)
    } else {
        with_environment::<S, SMOOTH, false>(scene, code)
    }
}

fn with_environment<S: Specialized, const SMOOTH: bool, const ENV: bool>(
    scene: SceneFeatures,
    code: S,
) -> S::Output {
    if scene.textures {
        with_textures::<S, SMOOTH, ENV, true>(scene, code)
    } else {
        with_textures::<S, SMOOTH, ENV, false>(scene, code)
    }
}

fn with_textures<S: Specialized, const SMOOTH: bool, const ENV: bool, const TEX: bool>(
    scene: SceneFeatures,
    code: S,
) -> S::Output {
    const DIFFUSE: u8 = KIND_MASKS[0];
    const OPAQUE: u8 = KIND_MASKS[1];
    match scene.kind_mask() {
        DIFFUSE => code.run::<Features<SMOOTH, ENV, TEX, DIFFUSE>>(),
        OPAQUE => code.run::<Features<SMOOTH, ENV, TEX, OPAQUE>>(),
        _ => code.run::<Features<SMOOTH, ENV, TEX, { kinds::ALL }>>(),
    }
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
