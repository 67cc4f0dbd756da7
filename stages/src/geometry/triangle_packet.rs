//! Four or eight triangles tested against one ray at once: the watertight test of
//! [`crate::geometry::watertight`] (Woop, Benthin and Wald, JCGT 2013) with one triangle per SIMD lane.
//!
//! A BVH leaf holds up to eight triangles as one packet, so a leaf costs one pass of 4- or
//! 8-lane arithmetic instead of one scalar test per triangle: 4 lanes for a leaf of at most
//! four triangles (most leaves of a large mesh; half the memory), 8 for the others, as
//! [`Lanes`] says. Every lane does exactly the scalar
//! test's arithmetic (the same subtractions and products, in the same order, no fused
//! multiply-add), so a vertex or an edge shared by two triangles is evaluated identically
//! whichever leaves and lanes they sit in, which is what watertightness needs.

use crate::geometry::watertight::{shear, shear_axes};
use glam::Vec3A;
use obvhs::triangle::Triangle;
use std::ops::{Add, BitAnd, BitOr, Div, Mul, Not, Sub};
use wide::{f32x4, f32x8};

/// A vector of f32 lanes as the packet test uses it: `wide`'s `f32x4` and `f32x8`, whose
/// operations are inherent methods of each type rather than a shared trait.
pub trait Lanes:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + BitAnd<Output = Self>
    + BitOr<Output = Self>
    + Not<Output = Self>
{
    /// How many lanes.
    const LANES: usize;
    /// The lanes as an array.
    type Array: Copy + Default + AsRef<[f32]> + AsMut<[f32]>;
    /// Every lane `x`.
    fn splat(x: f32) -> Self;
    /// The vector of `lanes`.
    fn from_array(lanes: Self::Array) -> Self;
    /// The lanes.
    fn to_array(self) -> Self::Array;
    /// Lane-wise `==` as a mask (all bits set where true).
    fn simd_eq(self, rhs: Self) -> Self;
    /// Lane-wise `<` as a mask.
    fn simd_lt(self, rhs: Self) -> Self;
    /// Lane-wise `>` as a mask.
    fn simd_gt(self, rhs: Self) -> Self;
    /// Lane-wise `>=` as a mask.
    fn simd_ge(self, rhs: Self) -> Self;
    /// Lane-wise `<=` as a mask.
    fn simd_le(self, rhs: Self) -> Self;
    /// Whether any lane of a mask is set.
    fn any(self) -> bool;
    /// Bit `i` set where lane `i` of a mask is.
    fn to_bitmask(self) -> u32;
}

macro_rules! lanes_of_wide {
    ($vector:ty, $lanes:literal; $($comparison:ident),*) => {
        impl Lanes for $vector {
            const LANES: usize = $lanes;
            type Array = [f32; $lanes];
            #[inline(always)]
            fn splat(x: f32) -> Self {
                <$vector>::splat(x)
            }
            #[inline(always)]
            fn from_array(lanes: Self::Array) -> Self {
                <$vector>::from(lanes)
            }
            #[inline(always)]
            fn to_array(self) -> Self::Array {
                <$vector>::to_array(self)
            }
            $(
                #[inline(always)]
                fn $comparison(self, rhs: Self) -> Self {
                    <$vector>::$comparison(self, rhs)
                }
            )*
            #[inline(always)]
            fn any(self) -> bool {
                <$vector>::any(self)
            }
            #[inline(always)]
            fn to_bitmask(self) -> u32 {
                u32::from(<$vector>::to_bitmask(self))
            }
        }
    };
}
lanes_of_wide!(f32x4, 4; simd_eq, simd_lt, simd_gt, simd_ge, simd_le);
lanes_of_wide!(f32x8, 8; simd_eq, simd_lt, simd_gt, simd_ge, simd_le);

/// Up to `V::LANES` triangles, structure-of-arrays: `vertex[k][axis]` holds coordinate
/// `axis` of vertex `k` of every lane's triangle. The default is a placeholder that holds
/// none (`count` 0), for arrays filled afterwards.
#[derive(Clone, Copy, Debug, Default)]
pub struct TrianglePacket<V> {
    vertex: [[V; 3]; 3],
    /// Index of lane 0's triangle; lane `i` holds triangle `first + i`.
    pub first: u32,
    /// How many lanes hold a triangle (1 to `V::LANES`); the others never hit.
    pub count: u32,
}

impl<V: Lanes> TrianglePacket<V> {
    /// Packs `triangles` (1 to `V::LANES` of them), which are triangles `first..` in the
    /// world's order.
    pub fn new(first: u32, triangles: &[Triangle]) -> Self {
        assert!(
            (1..=V::LANES).contains(&triangles.len()),
            "a packet holds 1 to {} triangles, not {}",
            V::LANES,
            triangles.len()
        );
        // Empty lanes repeat the last triangle rather than hold zeros: a degenerate lane
        // would take the exact-zero fallback below on every test.
        let last = triangles[triangles.len() - 1];
        let mut vertex = [[V::Array::default(); 3]; 3];
        for (lane, t) in triangles
            .iter()
            .chain(std::iter::repeat(&last))
            .take(V::LANES)
            .enumerate()
        {
            for (k, v) in [t.v0, t.v1, t.v2].into_iter().enumerate() {
                for axis in 0..3 {
                    vertex[k][axis].as_mut()[lane] = v[axis];
                }
            }
        }
        Self {
            vertex: vertex.map(|v| v.map(V::from_array)),
            first,
            count: triangles.len() as u32,
        }
    }
}

/// A ray prepared for packets of `V::LANES` triangles: the axis permutation and shear of
/// Woop et al., which take its direction to +z.
#[derive(Clone, Copy, Debug)]
pub struct PacketRay<V> {
    origin: [V; 3],
    /// Axes (kx, ky, kz): kz the direction's largest component, kx and ky swapped when it is
    /// negative so that the winding is kept.
    axes: [usize; 3],
    shear: [V; 3],
}

impl<V: Lanes> PacketRay<V> {
    /// Prepares the ray from `origin` along `direction` (need not be normalised, must not be
    /// zero).
    #[inline(always)]
    pub fn new(origin: Vec3A, direction: Vec3A) -> Self {
        let axes = shear_axes(direction);
        let [sx, sy, sz] = shear(direction, axes);
        Self {
            origin: [V::splat(origin.x), V::splat(origin.y), V::splat(origin.z)],
            axes,
            shear: [V::splat(sx), V::splat(sy), V::splat(sz)],
        }
    }

    /// The distance to each lane's triangle where it is hit within [`t_min`, `t_max`], and
    /// the mask of lanes hit (bit `i` for lane `i`). Either side of a triangle counts. The
    /// distances of lanes not hit are unspecified.
    #[inline(always)]
    pub fn intersect(&self, packet: &TrianglePacket<V>, t_min: f32, t_max: f32) -> (V, u32) {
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
        let zero = V::splat(0.0);
        let on_edge = u.simd_eq(zero) | v.simd_eq(zero) | w.simd_eq(zero);
        if on_edge.any() {
            // An edge passes exactly through the ray: decide those lanes in double
            // precision, so that both triangles sharing the edge see the same sign.
            let d = |p: f32, q: f32, r: f32, t: f32| {
                (f64::from(p) * f64::from(q) - f64::from(r) * f64::from(t)) as f32
            };
            let [ax, ay, bx, by, cx, cy] = [ax, ay, bx, by, cx, cy].map(V::to_array);
            let [ax, ay, bx, by, cx, cy] = [&ax, &ay, &bx, &by, &cx, &cy].map(|a| a.as_ref());
            let (mut us, mut vs, mut ws) = (u.to_array(), v.to_array(), w.to_array());
            let edge_lanes = on_edge.to_bitmask();
            for lane in 0..V::LANES {
                if edge_lanes & (1 << lane) != 0 {
                    us.as_mut()[lane] = d(cx[lane], by[lane], cy[lane], bx[lane]);
                    vs.as_mut()[lane] = d(ax[lane], cy[lane], ay[lane], cx[lane]);
                    ws.as_mut()[lane] = d(bx[lane], ay[lane], by[lane], ax[lane]);
                }
            }
            (u, v, w) = (V::from_array(us), V::from_array(vs), V::from_array(ws));
        }
        let some_negative = u.simd_lt(zero) | v.simd_lt(zero) | w.simd_lt(zero);
        let some_positive = u.simd_gt(zero) | v.simd_gt(zero) | w.simd_gt(zero);
        let det = u + v + w;
        let inside = !(some_negative & some_positive) & !det.simd_eq(zero);
        let filled = (1u32 << packet.count) - 1;
        if inside.to_bitmask() & filled == 0 {
            // The ray passes outside every triangle: no distance to divide out. The
            // division is the test's longest latency; skipping it made occlusion 6 % faster
            // on Zen 1 (BENCHMARKS.md, "BVH8 and the traversal"), with the same hits.
            return (det, 0);
        }
        let scaled_t = u * (sz * az) + v * (sz * bz) + w * (sz * cz);
        let t = scaled_t / det;
        let hit = inside & t.simd_ge(V::splat(t_min)) & t.simd_le(V::splat(t_max));
        (t, hit.to_bitmask() & filled)
    }

    /// The nearest hit in `packet` within [`t_min`, `t_max`]: (distance, triangle index), the
    /// lowest lane winning a tie.
    #[inline(always)]
    pub fn closest(
        &self,
        packet: &TrianglePacket<V>,
        t_min: f32,
        t_max: f32,
    ) -> Option<(f32, u32)> {
        let (t, mut hits) = self.intersect(packet, t_min, t_max);
        if hits == 0 {
            return None;
        }
        let t = t.to_array();
        let t = t.as_ref();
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
    pub fn any(&self, packet: &TrianglePacket<V>, t_min: f32, t_max: f32) -> bool {
        self.intersect(packet, t_min, t_max).1 != 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::watertight::ShearedRay;
    use crate::test_support::{lcg, tri};

    #[test]
    fn every_lane_gives_the_scalar_tests_bits() {
        every_lane_gives_the_scalar_tests_bits_at::<f32x4>();
        every_lane_gives_the_scalar_tests_bits_at::<f32x8>();
    }

    fn every_lane_gives_the_scalar_tests_bits_at<V: Lanes>() {
        let mut s = 7u64;
        for _ in 0..2000 {
            let mut p = || Vec3A::new(lcg(&mut s), lcg(&mut s), lcg(&mut s));
            let tris: Vec<Triangle> = (0..V::LANES)
                .map(|_| Triangle {
                    v0: p(),
                    v1: p(),
                    v2: p(),
                })
                .collect();
            let origin = 3.0 * p();
            let direction = p() - origin;
            let packet = TrianglePacket::<V>::new(40, &tris);
            let (t, hits) = PacketRay::new(origin, direction).intersect(&packet, 0.0, 1e30);
            let scalar = ShearedRay::new(origin, direction);
            for (lane, tri) in tris.iter().enumerate() {
                let expected = scalar.intersect(tri, 0.0, 1e30);
                let hit = hits & (1 << lane) != 0;
                assert_eq!(hit, expected.is_finite(), "lane {lane}");
                if hit {
                    assert_eq!(t.to_array().as_ref()[lane].to_bits(), expected.to_bits());
                }
            }
        }
    }

    #[test]
    fn empty_lanes_never_hit_and_the_nearest_lane_wins() {
        empty_lanes_never_hit_and_the_nearest_lane_wins_at::<f32x4>();
        empty_lanes_never_hit_and_the_nearest_lane_wins_at::<f32x8>();
    }

    fn empty_lanes_never_hit_and_the_nearest_lane_wins_at<V: Lanes>() {
        let far = tri([-1.0, -1.0, -5.0], [1.0, -1.0, -5.0], [0.0, 1.0, -5.0]);
        let near = tri([-1.0, -1.0, -2.0], [0.0, 1.0, -2.0], [1.0, -1.0, -2.0]);
        let ray = PacketRay::<V>::new(Vec3A::ZERO, Vec3A::NEG_Z);
        let packet = TrianglePacket::<V>::new(10, &[far, near, far]);
        assert_eq!(ray.closest(&packet, 0.0, f32::INFINITY), Some((2.0, 11)));
        assert_eq!(ray.closest(&packet, 0.0, 1.5), None);
        assert!(ray.any(&packet, 0.0, 6.0));
        let (_, hits) = ray.intersect(&packet, 0.0, f32::INFINITY);
        assert_eq!(hits, 0b111, "lanes 3.. are empty and must not hit");
    }
}
