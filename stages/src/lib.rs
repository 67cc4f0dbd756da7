//! wavepath's compute core: the structure-of-arrays path queues and the bulk stage kernels
//! that a path flows through, never recursing:
//!
//! ```text
//! generate → intersect → shade + NEE → occlude → RR-compact ─┐
//!               ▲                                              │ survivors
//!               └──────────────────────────────────────────────┘
//!                          accumulate ◀── ended paths' radiance
//! ```
//!
//! Two stages exist only where they are needed: escape (rays that left a scene with an
//! environment) after shade, and branch (the `branching` estimator's children) between
//! intersect and shade.
//!
//! Every stage is a plain function over whole queues, deterministic given its inputs, with
//! no hidden state, no allocation and no I/O. The driver (the `wavepath` crate's pipeline)
//! runs a cache-sized batch of paths through all stages on each worker thread.
//!
//! Each stage's per-item work is a function of its own (`camera_path`, `shade_vertex`,
//! `escaped_radiance`, `PathPolicy::goes_on`), which the bulk kernels loop over and which
//! [`megakernel`] calls one path at a time, for A/B and as a bit-exact oracle. Kernels are
//! compiled per [`features::FeatureSet`], so what a scene lacks is not in their code.

#![warn(missing_docs)]

pub mod accumulate;
pub mod alias_table;
pub mod branch;
pub mod bsdf;
pub mod bvh8;
pub mod camera;
pub mod camera_bins;
pub mod compact;
pub mod dielectric_shade;
pub mod diffuse_shade;
pub mod distribution;
pub mod environment;
pub mod escape;
pub mod estimator;
pub mod exact_sum;
pub mod features;
pub mod film;
pub mod generate;
pub mod hit_lanes;
pub mod intersect;
pub mod lambertian_bounce;
pub mod lambertian_nee;
mod lane_group;
pub mod lanes3;
pub mod lights;
pub mod megakernel;
pub mod microfacet;
pub mod occlude;
pub mod policy;
pub mod prefetch;
pub mod queue;
#[cfg(target_arch = "x86_64")]
pub mod rays_in_lanes;
#[cfg(not(target_arch = "x86_64"))]
#[path = "rays_in_lanes_unavailable.rs"]
pub mod rays_in_lanes;
pub mod rng;
pub mod shade;
#[cfg(test)]
mod shade_fixtures;
pub mod shadow_occluders;
pub mod sincos;
pub mod sobol_pair;
pub mod surface;
#[cfg(test)]
mod test_support;
pub mod texture;
pub mod traversal_stack;
pub mod triangle_packet;
pub mod warp;
pub mod watertight;
pub mod world;
