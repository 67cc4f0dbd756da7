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

// The compiled scene and what the kernels are specialised on, then the stages and the
// per-path loop over them; below them the concepts they are made of, from the ground up.
pub mod camera;
pub mod estimator;
pub mod features;
pub mod kernels;
pub mod megakernel;
pub mod named;
pub mod policy;
pub mod queue;
pub mod stage;
pub mod world;

pub mod accel;
pub mod film;
pub mod geometry;
pub mod light;
pub mod material;
pub mod sampling;
pub mod simd;

#[cfg(test)]
mod test_support;
