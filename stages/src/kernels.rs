//! Which kernel each stage runs for a scene, and why: every choice between a stage's
//! kernels is made here, from the scene's features and the estimator, and each returns the
//! reason it gives to `--profile`'s list of what the scene left out
//! ([`crate::features::left_out`]). The stages match on these answers; nothing else
//! re-derives them.
//!
//! | stage | kernels | chosen by |
//! |---|---|---|
//! | shade | the whole stage 8 vertices at a time; diffuse (and glass) vertices 8 at a time beside the others; one vertex at a time | [`diffuse_lanes`] |
//! | shade: NEE | diffuse vertices' shadow rays 8 at a time, or scalar | [`nee_in_lanes`] |
//! | shade: continuation | diffuse vertices' continuations 8 at a time, or scalar | [`bounce_in_lanes`] |
//! | intersect, occlude | 16 rays against every triangle (AVX-512, at most [`MOST_TRIANGLES`]), or the BVH8 | [`rays_in_lanes`], [`shadow_rays_in_lanes`] |
//! | intersect: camera rays | per 8×8 pixel block, the few triangles it sees, or the BVH8 | [`camera_bins`] |
//! | wave loop | hand a batch's last paths to the per-path loop at [`tail_paths`] | [`tail_paths`] |

use crate::material::bsdf::kinds;

/// The most triangles a scene may have for its rays to be traced in lanes: each ray tests
/// every triangle, so the cost grows with the scene where a BVH's barely does.
pub const MOST_TRIANGLES: usize = 64;

/// Which vertices a shade stage compiled for a scene's features shades in the diffuse lane kernel's
/// lanes ([`crate::stage::shade::lambertian_lanes`]) ([`diffuse_lanes`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DiffuseLanes {
    /// Every vertex, straight from the queues ([`crate::stage::shade::lambertian_lanes::shade`]): every material is diffuse.
    All,
    /// The diffuse vertices, listed ([`crate::stage::shade::lambertian_lanes::shade_listed`]); the general stage walks the
    /// vertices of the scene's other materials one at a time.
    BesideOthers,
    /// None, for the reason given: the general stage walks every vertex.
    None(&'static str),
}

/// Which vertices the shade stage compiled for the BSDF kinds `kinds`, vertex normals or
/// not (`smooth`), an environment light or not, textures or not, and an estimator that
/// samples the hemisphere uniformly or not, shades in this kernel's lanes: the diffuse
/// ones where shading is flat, the lights are triangles, nothing is textured and
/// continuations are cosine-weighted; all of them if no other material is present.
pub const fn diffuse_lanes(
    kinds: u8,
    smooth: bool,
    environment: bool,
    textures: bool,
    uniform_hemisphere: bool,
) -> DiffuseLanes {
    if !kinds::has(kinds, kinds::LAMBERTIAN) {
        DiffuseLanes::None("no diffuse material")
    } else if environment {
        DiffuseLanes::None("an environment light")
    } else if textures {
        DiffuseLanes::None("a textured material")
    } else if smooth {
        DiffuseLanes::None("vertex normals")
    } else if uniform_hemisphere {
        DiffuseLanes::None("the estimator samples the uniform hemisphere")
    } else if kinds != kinds::LAMBERTIAN {
        DiffuseLanes::BesideOthers
    } else {
        DiffuseLanes::All
    }
}

/// Whether shade kernels compiled for the BSDF kinds `kinds` (a [`crate::material::bsdf::kinds`] mask)
/// and for an environment light or not hand the NEE of their Lambertian vertices to this
/// kernel: wherever there are Lambertian materials and every light is a triangle. In scenes
/// with other materials too, the other vertices' NEE stays scalar, and the shade stage
/// flushes the batch before it queues one of their shadow rays, so the queue keeps the
/// vertices' order.
pub const fn nee_in_lanes(kinds: u8, environment: bool) -> bool {
    why_nee_is_scalar(kinds, environment).is_none()
}

/// Why [`nee_in_lanes`] does not hold for these inputs (`None` where it does), as `--profile`
/// reports it.
pub const fn why_nee_is_scalar(kinds: u8, environment: bool) -> Option<&'static str> {
    if environment {
        Some("an environment light: NEE is scalar")
    } else if !kinds::has(kinds, kinds::LAMBERTIAN) {
        Some("no diffuse material")
    } else {
        None
    }
}

/// Whether shade kernels compiled for the BSDF kinds `kinds` (a [`crate::material::bsdf::kinds`]
/// mask), with or without vertex normals (`smooth`), and for an estimator that samples the
/// BSDF or the uniform hemisphere (`uniform_hemisphere`), hand the continuations of their
/// Lambertian vertices to the continuation lane kernel ([`crate::stage::shade::bounce_lanes`]): wherever there are Lambertian materials, no vertex
/// normals (whose check against the true surface stays in the scalar code) and directions
/// follow the BSDF. In scenes with other materials too, only the Lambertian vertices come
/// here; the order in which paths get their continuations does not matter, since each
/// vertex writes only its own path.
pub const fn bounce_in_lanes(kinds: u8, smooth: bool, uniform_hemisphere: bool) -> bool {
    why_bounce_is_scalar(kinds, smooth, uniform_hemisphere).is_none()
}

/// Why [`bounce_in_lanes`] does not hold for these inputs (`None` where it does), as `--profile`
/// reports it.
pub const fn why_bounce_is_scalar(
    kinds: u8,
    smooth: bool,
    uniform_hemisphere: bool,
) -> Option<&'static str> {
    if !kinds::has(kinds, kinds::LAMBERTIAN) {
        Some("no diffuse material")
    } else if smooth {
        Some("vertex normals: continuations are scalar")
    } else if uniform_hemisphere {
        Some("the estimator samples the uniform hemisphere: continuations are scalar")
    } else {
        None
    }
}

/// Whether a scene of `triangles` triangles traces its rays sixteen at a time against every
/// triangle instead of through the BVH8 ([`crate::accel::all_triangles`]): where the CPU
/// has AVX-512 (`avx512`) and the scene is small enough that every triangle fits the
/// lanes' loop. `Err` gives the reason it does not.
pub const fn rays_in_lanes(triangles: usize, avx512: bool) -> Result<(), &'static str> {
    if !avx512 {
        Err("no AVX-512 on this CPU")
    } else if triangles > MOST_TRIANGLES {
        Err("more triangles than the lanes' loop holds")
    } else {
        Ok(())
    }
}

/// The reason `--profile` gives for rays skipping the BVH where [`rays_in_lanes`] holds.
pub fn rays_in_lanes_reason() -> String {
    format!(
        "at most {MOST_TRIANGLES} triangles, on a CPU with AVX-512: 16 rays at a time test every triangle (rays in lanes)"
    )
}

/// Which triangles the occlude stage tests sixteen shadow rays at a time against: those
/// of the whole scene (`whole`, where shadow rays meet every triangle), those of the
/// shadow occluders (`occluders`, where the walls are left out), or none where no shadow
/// ray can be blocked ([`crate::accel::tracer::ShadowTree`]).
pub fn shadow_rays_in_lanes<'a, T>(
    tree: ShadowTreeKind,
    whole: Option<&'a T>,
    occluders: Option<&'a T>,
) -> Option<&'a T> {
    match tree {
        ShadowTreeKind::Whole => whole,
        ShadowTreeKind::Occluders => occluders,
        ShadowTreeKind::Nothing => None,
    }
}

/// What shadow rays are tested against, as [`shadow_rays_in_lanes`] chooses by it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShadowTreeKind {
    /// Every triangle.
    Whole,
    /// The triangles that can block a shadow ray (a room's walls left out).
    Occluders,
    /// Nothing can block a shadow ray.
    Nothing,
}

/// Pixels per side of a camera-bins block ([`crate::accel::camera_bins`]).
pub const BIN_BLOCK_PIXELS: u32 = 8;

/// A camera-bins block with more candidate triangles than this traces its camera rays
/// through the BVH: two packets are about what one traversal of a small scene costs.
pub const BIN_MOST_TRIANGLES: usize = 16;

/// The reason `--profile` gives for camera rays skipping the BVH in the pixel blocks that
/// see few triangles ([`crate::accel::camera_bins`]); `everywhere` where every block does.
pub fn camera_bins_reason(everywhere: bool) -> String {
    let side = BIN_BLOCK_PIXELS;
    if everywhere {
        format!(
            "every {side}x{side} pixel block sees at most {BIN_MOST_TRIANGLES} triangles: its camera rays test those (camera bins)"
        )
    } else {
        format!(
            "in the pixel blocks that see at most {BIN_MOST_TRIANGLES} triangles (camera bins); the others traverse it"
        )
    }
}

/// A batch's paths go on through the per-path loop once this few are left: a wave costs
/// every stage a call whatever its size, and a batch that ends in long specular chains
/// spends a tenth of its time on waves of a few paths (BENCHMARKS.md, "Batch tail handover").
pub const TAIL_PATHS: usize = 128;

/// [`TAIL_PATHS`] where the wavefront traces rays in lanes and the per-path loop, which
/// traces one ray at a time, cannot: a wave's rays then cost well under half what the
/// loop's do, so the wavefront keeps the paths longer (BENCHMARKS.md, "Batch tail handover").
pub const TAIL_PATHS_IN_LANES: usize = 32;

/// How few paths a batch has left when the per-path loop takes them over, for a scene
/// whose rays are traced in lanes or not ([`rays_in_lanes`]).
pub const fn tail_paths(rays_in_lanes: bool) -> usize {
    if rays_in_lanes {
        TAIL_PATHS_IN_LANES
    } else {
        TAIL_PATHS
    }
}
