//! Random numbers and what turns them into directions: the samplers ([`rng`], with Owen-
//! scrambled Sobol' pairs in [`sobol_pair`]), the warps from the unit square to the
//! hemisphere and the disc ([`warp`]), and the polynomial sine and cosine they use
//! ([`sincos`]).

pub mod rng;
pub mod sincos;
pub mod sobol_pair;
pub mod warp;
