//! Where a ray meets a triangle: the watertight ray–triangle test ([`watertight`]), eight
//! triangles against one ray ([`triangle_packet`]), and the hit point with its normals and
//! the offset that starts the next ray off the surface ([`surface`]).

pub mod surface;
pub mod triangle_packet;
pub mod watertight;
