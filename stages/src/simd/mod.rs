//! Eight-lane arithmetic that the lane kernels share: 3-vectors of `f32x8` ([`vec3x8`]).

pub mod vec3x8;
