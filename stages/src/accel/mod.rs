//! The ray engines, behind one face ([`tracer::Tracer`]): how the closest hit of a queue's rays, and whether each shadow ray is
//! blocked, are found. wavepath's own 8-wide BVH ([`bvh8`]) is the default; obvhs's trees
//! are there for A/B; the camera's first hits are found per pixel block where few triangles
//! cover it ([`camera_bins`]); shadow rays test only the triangles that can block them
//! ([`shadow_occluders`]); scenes of a few dozen triangles skip the tree on AVX-512 CPUs
//! ([`all_triangles`]). Every tree starts from the same PLOC clustering ([`clustering`]).

#[cfg(target_arch = "x86_64")]
pub mod all_triangles;
#[cfg(not(target_arch = "x86_64"))]
#[path = "all_triangles_unavailable.rs"]
pub mod all_triangles;
pub mod bvh8;
pub mod camera_bins;
pub mod clustering;
pub mod prefetch;
pub mod shadow_occluders;
pub mod tracer;
