//! [`crate::accel::all_triangles`] where the CPU architecture has no AVX-512: never built, so every
//! ray goes through the BVH.

use glam::Vec3;
use obvhs::triangle::Triangle;

/// Rays in lanes, which this architecture does not have: [`RaysInLanes::new`] is always
/// `None`, so no value exists.
#[derive(Clone, Debug)]
pub enum RaysInLanes {}

impl RaysInLanes {
    /// Always `None`: no AVX-512 on this architecture.
    pub fn new(_triangles: &[Triangle]) -> Option<Self> {
        None
    }

    /// Never called: no value exists.
    pub fn closest_hits(&self, _: &[Vec3], _: &[Vec3], _: &mut [f32], _: &mut [u32]) {
        match *self {}
    }

    /// Never called: no value exists.
    pub fn occluded_each(&self, _: &[Vec3], _: &[Vec3], _: &[f32], _: impl FnMut(usize, bool)) {
        match *self {}
    }
}
