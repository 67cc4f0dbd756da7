//! Eight triangles tested against one ray at once: the watertight test of
//! [`crate::watertight`] (Woop, Benthin and Wald, JCGT 2013) with one triangle per SIMD lane.
//!
//! A BVH leaf holds up to eight triangles as one packet, so a leaf costs one pass of 8-lane
//! arithmetic instead of one scalar test per triangle. Every lane does exactly the scalar
//! test's arithmetic (the same subtractions and products, in the same order, no fused
//! multiply-add), so a vertex or an edge shared by two triangles is evaluated identically
//! whichever leaves and lanes they sit in, which is what watertightness needs.

use crate::watertight::shear_axes;
use glam::Vec3A;
use obvhs::triangle::Triangle;
use wide::f32x8;

/// Triangles per packet: one per lane of an 8-wide vector.
pub const LANES: usize = 8;

/// Up to eight triangles, structure-of-arrays: `vertex[k][axis]` holds coordinate `axis` of
/// vertex `k` of every lane's triangle.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(32))]
pub struct TrianglePacket {
    vertex: [[f32x8; 3]; 3],
    /// Index of lane 0's triangle; lane `i` holds triangle `first + i`.
    pub first: u32,
    /// How many lanes hold a triangle (1 to 8); the others never hit.
    pub count: u32,
}

impl TrianglePacket {
    /// Packs `triangles` (1 to 8 of them), which are triangles `first..` in the world's order.
    pub fn new(first: u32, triangles: &[Triangle]) -> Self {
        assert!(
            (1..=LANES).contains(&triangles.len()),
            "a packet holds 1 to {LANES} triangles, not {}",
            triangles.len()
        );
        // Empty lanes repeat the last triangle rather than hold zeros: a degenerate lane
        // would take the exact-zero fallback below on every test.
        let last = triangles[triangles.len() - 1];
        let mut vertex = [[[0.0f32; LANES]; 3]; 3];
        for (lane, t) in triangles
            .iter()
            .chain(std::iter::repeat(&last))
            .take(LANES)
            .enumerate()
        {
            for (k, v) in [t.v0, t.v1, t.v2].into_iter().enumerate() {
                for axis in 0..3 {
                    vertex[k][axis][lane] = v[axis];
                }
            }
        }
        Self {
            vertex: vertex.map(|v| v.map(f32x8::from)),
            first,
            count: triangles.len() as u32,
        }
    }
}

/// A ray prepared for packet tests: the axis permutation and shear of Woop et al., which
/// take its direction to +z.
#[derive(Clone, Copy, Debug)]
pub struct PacketRay {
    origin: [f32x8; 3],
    /// Axes (kx, ky, kz): kz the direction's largest component, kx and ky swapped when it is
    /// negative so that the winding is kept.
    axes: [usize; 3],
    shear: [f32x8; 3],
}

impl PacketRay {
    /// Prepares the ray from `origin` along `direction` (need not be normalised, must not be
    /// zero).
    #[inline(always)]
    pub fn new(origin: Vec3A, direction: Vec3A) -> Self {
        let [kx, ky, kz] = shear_axes(direction);
        let dz = direction[kz];
        Self {
            origin: [
                f32x8::splat(origin.x),
                f32x8::splat(origin.y),
                f32x8::splat(origin.z),
            ],
            axes: [kx, ky, kz],
            shear: [
                f32x8::splat(direction[kx] / dz),
                f32x8::splat(direction[ky] / dz),
                f32x8::splat(1.0 / dz),
            ],
        }
    }

    /// The distance to each lane's triangle where it is hit within [`t_min`, `t_max`], and
    /// the mask of lanes hit (bit `i` for lane `i`). Either side of a triangle counts.
    #[inline(always)]
    pub fn intersect(&self, packet: &TrianglePacket, t_min: f32, t_max: f32) -> (f32x8, u32) {
        let [kx, ky, kz] = self.axes;
        let [sx, sy, sz] = self.shear;
        // Vertex k relative to the origin, sheared: (x, y) in the ray's plane, and z along it.
        let sheared = |k: usize| {
            let v = &packet.vertex[k];
            let rel_z = v[kz] - self.origin[kz];
            (
                (v[kx] - self.origin[kx]) - sx * rel_z,
                (v[ky] - self.origin[ky]) - sy * rel_z,
                rel_z,
            )
        };
        let (ax, ay, az) = sheared(0);
        let (bx, by, bz) = sheared(1);
        let (cx, cy, cz) = sheared(2);
        let mut u = cx * by - cy * bx;
        let mut v = ax * cy - ay * cx;
        let mut w = bx * ay - by * ax;
        let zero = f32x8::ZERO;
        let on_edge = u.simd_eq(zero) | v.simd_eq(zero) | w.simd_eq(zero);
        if on_edge.any() {
            // An edge passes exactly through the ray: decide those lanes in double
            // precision, so that both triangles sharing the edge see the same sign.
            let d = |p: f32, q: f32, r: f32, t: f32| {
                (f64::from(p) * f64::from(q) - f64::from(r) * f64::from(t)) as f32
            };
            let (ax, ay, bx, by, cx, cy) = (
                ax.to_array(),
                ay.to_array(),
                bx.to_array(),
                by.to_array(),
                cx.to_array(),
                cy.to_array(),
            );
            let (mut us, mut vs, mut ws) = (u.to_array(), v.to_array(), w.to_array());
            let edge_lanes = on_edge.to_bitmask();
            for lane in 0..LANES {
                if edge_lanes & (1 << lane) != 0 {
                    us[lane] = d(cx[lane], by[lane], cy[lane], bx[lane]);
                    vs[lane] = d(ax[lane], cy[lane], ay[lane], cx[lane]);
                    ws[lane] = d(bx[lane], ay[lane], by[lane], ax[lane]);
                }
            }
            (u, v, w) = (us.into(), vs.into(), ws.into());
        }
        let some_negative = u.simd_lt(zero) | v.simd_lt(zero) | w.simd_lt(zero);
        let some_positive = u.simd_gt(zero) | v.simd_gt(zero) | w.simd_gt(zero);
        let det = u + v + w;
        let scaled_t = u * (sz * az) + v * (sz * bz) + w * (sz * cz);
        let t = scaled_t / det;
        let hit = !(some_negative & some_positive)
            & !det.simd_eq(zero)
            & t.simd_ge(f32x8::splat(t_min))
            & t.simd_le(f32x8::splat(t_max));
        let filled = (1u32 << packet.count) - 1;
        (t, hit.to_bitmask() & filled)
    }

    /// The nearest hit in `packet` within [`t_min`, `t_max`]: (distance, triangle index), the
    /// lowest lane winning a tie.
    #[inline(always)]
    pub fn closest(&self, packet: &TrianglePacket, t_min: f32, t_max: f32) -> Option<(f32, u32)> {
        let (t, mut hits) = self.intersect(packet, t_min, t_max);
        if hits == 0 {
            return None;
        }
        let t = t.to_array();
        let mut best = hits.trailing_zeros();
        hits &= hits - 1;
        while hits != 0 {
            let lane = hits.trailing_zeros();
            if t[lane as usize] < t[best as usize] {
                best = lane;
            }
            hits &= hits - 1;
        }
        Some((t[best as usize], packet.first + best))
    }

    /// Whether any triangle of `packet` is hit within [`t_min`, `t_max`].
    #[inline(always)]
    pub fn any(&self, packet: &TrianglePacket, t_min: f32, t_max: f32) -> bool {
        self.intersect(packet, t_min, t_max).1 != 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::{lcg, tri};
    use crate::watertight::ShearedRay;

    #[test]
    fn every_lane_gives_the_scalar_tests_bits() {
        let mut s = 7u64;
        for _ in 0..2000 {
            let mut p = || Vec3A::new(lcg(&mut s), lcg(&mut s), lcg(&mut s));
            let tris: Vec<Triangle> = (0..LANES)
                .map(|_| Triangle {
                    v0: p(),
                    v1: p(),
                    v2: p(),
                })
                .collect();
            let origin = 3.0 * p();
            let direction = p() - origin;
            let packet = TrianglePacket::new(40, &tris);
            let (t, hits) = PacketRay::new(origin, direction).intersect(&packet, 0.0, 1e30);
            let scalar = ShearedRay::new(origin, direction);
            for (lane, tri) in tris.iter().enumerate() {
                let expected = scalar.intersect(tri, 0.0, 1e30);
                let hit = hits & (1 << lane) != 0;
                assert_eq!(hit, expected.is_finite(), "lane {lane}");
                if hit {
                    assert_eq!(t.to_array()[lane].to_bits(), expected.to_bits());
                }
            }
        }
    }

    #[test]
    fn empty_lanes_never_hit_and_the_nearest_lane_wins() {
        let far = tri([-1.0, -1.0, -5.0], [1.0, -1.0, -5.0], [0.0, 1.0, -5.0]);
        let near = tri([-1.0, -1.0, -2.0], [0.0, 1.0, -2.0], [1.0, -1.0, -2.0]);
        let ray = PacketRay::new(Vec3A::ZERO, Vec3A::NEG_Z);
        let packet = TrianglePacket::new(10, &[far, near, far]);
        assert_eq!(ray.closest(&packet, 0.0, f32::INFINITY), Some((2.0, 11)));
        assert_eq!(ray.closest(&packet, 0.0, 1.5), None);
        assert!(ray.any(&packet, 0.0, 6.0));
        let (_, hits) = ray.intersect(&packet, 0.0, f32::INFINITY);
        assert_eq!(hits, 0b111, "lanes 3..8 are empty and must not hit");
    }
}
