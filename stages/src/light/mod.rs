//! Where light comes from and how NEE picks it: emitting triangles ([`lights`]) chosen by an
//! alias table ([`alias_table`]), and the environment map ([`environment`]) sampled by its
//! luminance ([`distribution`]).

pub mod alias_table;
pub mod distribution;
pub mod environment;
pub mod lights;
