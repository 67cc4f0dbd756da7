//! Helpers shared by the unit tests of the triangle tests and the BVH.

use glam::Vec3A;
use obvhs::triangle::Triangle;

/// The triangle with vertices `a`, `b`, `c`.
pub fn tri(a: [f32; 3], b: [f32; 3], c: [f32; 3]) -> Triangle {
    Triangle {
        v0: Vec3A::from(a),
        v1: Vec3A::from(b),
        v2: Vec3A::from(c),
    }
}

/// A small deterministic generator (a 64-bit LCG, top 24 bits): uniform in [-1, 1), so
/// that a test covers many configurations with a fixed seed.
pub fn lcg(state: &mut u64) -> f32 {
    *state = state
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((*state >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
}

/// A soup of `count` small random triangles in [-1, 1]³.
pub fn soup_triangles(count: usize, seed: u64) -> Vec<Triangle> {
    let mut s = seed;
    (0..count)
        .map(|_| {
            let c = Vec3A::new(lcg(&mut s), lcg(&mut s), lcg(&mut s));
            let mut v = || c + 0.1 * Vec3A::new(lcg(&mut s), lcg(&mut s), lcg(&mut s));
            Triangle {
                v0: v(),
                v1: v(),
                v2: v(),
            }
        })
        .collect()
}
