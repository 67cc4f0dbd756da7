//! wavepath: a CPU path tracer built as a wavefront, data-oriented pipeline.
//!
//! This crate holds everything around the compute core ([`wavepath_stages`]): scene files
//! in, images out, the loop that drives the stages, and the profile of what each costs.

#![warn(missing_docs)]

pub mod checkpoint;
pub mod compare;
pub mod converge;
pub mod film;
pub mod image;
pub mod merge;
pub mod pipeline;
pub mod plot;
pub mod prepare;
pub mod procedural;
pub mod profile;
pub mod raybench;
pub mod scene;
pub mod sys;
