//! The stages a path flows through, one file each, in pipeline order: [`generate`] →
//! [`intersect`] → ([`branch`]) → [`shade`] + NEE → ([`escape`]) → [`occlude`] →
//! [`compact`] → [`accumulate`]. Each is a bulk kernel over whole queues, with the per-item
//! function that [`crate::megakernel`] calls one path at a time.

pub mod accumulate;
pub mod branch;
pub mod compact;
pub mod escape;
pub mod generate;
pub mod intersect;
pub mod occlude;
pub mod shade;
