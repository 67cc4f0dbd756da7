//! Where radiance lands: a worker's tile of per-pixel sums ([`tile`]) and the exact
//! (error-free) summation that makes the image independent of thread count and order
//! ([`exact_sum`]).

pub mod exact_sum;
pub mod pixel_filter;
pub mod tile;
