//! Camera rays without a BVH: for each 8 × 8 block of pixels, the few triangles whose
//! projection can cover it, tested in 8-lane packets.
//!
//! A camera ray through film position (x, y) can only hit a triangle whose perspective
//! projection contains (x, y), so the triangles that overlap a block's rectangle (widened by
//! [`MARGIN_PIXELS`]) are all its rays can hit. In a scene like the Cornell box a block sees
//! two to six triangles: one packet test instead of a traversal whose every node and leaf
//! decision is a data-dependent branch.
//!
//! Every camera ray starts at the pinhole, so each triangle is stored as the cone it subtends
//! there (`ConePacket`): a direction d hits triangle (v₀, v₁, v₂) where the three triple
//! products d · ((vᵢ − o) × (vᵢ₊₁ − o)) share a sign, at t = n · (v₀ − o) / (n · d). That
//! is three dot products per triangle, against the watertight test's shear, nine
//! subtractions and three 2 × 2 determinants, and no per-ray setup.
//!
//! Watertightness. Each edge's vector is computed once from its two vertices in a fixed
//! order (f64, rounded once) and negated for the triangle that runs the other way, so two
//! triangles sharing an edge see exactly opposite triple products. That alone is not enough
//! at a vertex: the rounded edge vectors of a fan no longer meet in one line, and a ray
//! aimed at the vertex can find every sign against it (767 of 2.5 million such rays escaped
//! a closed sphere). So a packet where any lane's triple product is within `NEAR_EDGE` of
//! zero, where its sign may not be the exact one, is decided by the BVH's watertight test
//! (Woop, Benthin and Wald) instead; elsewhere both tests give the exact signs, so together
//! they are as watertight as that test (`tests/watertight.rs`: 0 of 10⁷ camera rays aimed at
//! vertices and edges of a closed sphere escape). The triangle chosen is the BVH's except
//! where two candidates are within rounding of each other (a shared edge, a contact): the
//! unit test checks that every disagreement is one.
//!
//! Which triangles are binned, and why it is conservative:
//! - Projection is done in f64 against the camera's own (f32, not quite orthogonal) basis,
//!   solved as a 3 × 3 system, so the film position of a vertex is that of the ray the
//!   camera would generate through it up to f64 rounding. The ray the camera actually
//!   generates is off by f32 rounding (10⁻⁶ of the film's size at most), and either
//!   triangle test may accept a hit a few ulps outside an edge: both far inside the margin.
//! - A triangle is clipped (in f64, in the camera's coordinates) to the frustum of the film
//!   widened by the margin, and the clipped polygon projected: a ray whose film position is
//!   within the margin of a block can only meet the part of the triangle inside that
//!   frustum. Nothing is left of a triangle behind the camera or outside the view; a
//!   triangle that passes through the pinhole itself, where the projection is undefined,
//!   goes into every block.
//! - Blocks whose list would exceed [`MAX_TRIANGLES`] keep the BVH; if none is left, there
//!   are no bins at all.

use crate::camera::Camera;
use crate::geometry::triangle_packet::{PacketRay, TrianglePacket};
use glam::{DVec2, DVec3, Vec3};
use obvhs::triangle::Triangle;
use wide::f32x8;

pub use crate::kernels::{BIN_BLOCK_PIXELS as BLOCK_PIXELS, BIN_MOST_TRIANGLES as MAX_TRIANGLES};

/// Scenes with more triangles than this are not binned: most of their blocks would be over
/// [`MAX_TRIANGLES`], and binning them would cost more load time than it saves.
pub const MAX_SCENE_TRIANGLES: usize = 1 << 16;

/// How far, in pixels, a block's rectangle is widened before triangles are tested against
/// it: the rounding of the camera's rays and of the triangle test is below 10⁻² pixel.
pub const MARGIN_PIXELS: f64 = 2.0;

/// A clipped vertex this near the pinhole, relative to the triangle's distance from it,
/// is the pinhole: the triangle passes through it.
const AT_PINHOLE: f64 = 1e-9;

/// Lane of a packet that holds no triangle.
const NO_TRIANGLE: u32 = u32::MAX;

/// Marks a block whose rays use the BVH.
const USE_BVH: u32 = u32::MAX;

/// The candidate triangles of every block, as 8-lane packets.
#[derive(Clone, Debug)]
pub struct CameraBins {
    /// The pinhole every camera ray starts at.
    origin: Vec3,
    blocks_x: u32,
    /// Per block: the first packet, or [`USE_BVH`].
    first_packet: Vec<u32>,
    /// Per block: how many packets (0 for a block no triangle overlaps: its rays miss).
    packet_count: Vec<u8>,
    packets: Vec<ConePacket>,
}

/// How a scene's blocks came out: for the build summary and the profile's left-out list.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BinCounts {
    /// Blocks whose camera rays are tested against their own triangles.
    pub binned: usize,
    /// Blocks over [`MAX_TRIANGLES`], left to the BVH.
    pub over: usize,
    /// Candidate triangles over all binned blocks.
    pub triangles: usize,
}

impl CameraBins {
    /// Bins `triangles` (in BVH order) for `camera`; `None` when the scene is larger than
    /// [`MAX_SCENE_TRIANGLES`] or no block stays within [`MAX_TRIANGLES`].
    pub fn new(camera: &Camera, triangles: &[Triangle]) -> Option<Self> {
        if triangles.len() > MAX_SCENE_TRIANGLES {
            return None;
        }
        let blocks_x = camera.width().div_ceil(BLOCK_PIXELS);
        let blocks_y = camera.height().div_ceil(BLOCK_PIXELS);
        let blocks = (blocks_x * blocks_y) as usize;
        let mut lists: Vec<Vec<u32>> = vec![Vec::new(); blocks];
        let projection = Projection::new(camera);
        for (index, triangle) in triangles.iter().enumerate() {
            let index = index as u32;
            match projection.footprint(triangle) {
                Footprint::Hidden => {}
                Footprint::Anywhere => lists.iter_mut().for_each(|list| list.push(index)),
                Footprint::Film(polygon) => {
                    let block = f64::from(BLOCK_PIXELS);
                    let (min, max) = polygon.iter().fold(
                        (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)),
                        |(min, max), &p| (min.min(p), max.max(p)),
                    );
                    let range = |low: f64, high: f64, blocks: u32| {
                        let first = ((low - MARGIN_PIXELS) / block).floor().max(0.0);
                        let last = ((high + MARGIN_PIXELS) / block)
                            .floor()
                            .min(f64::from(blocks) - 1.0);
                        first as u32..=last as u32
                    };
                    for by in range(min.y, max.y, blocks_y) {
                        for bx in range(min.x, max.x, blocks_x) {
                            let lo =
                                DVec2::new(f64::from(bx), f64::from(by)) * block - MARGIN_PIXELS;
                            let hi = lo + block + 2.0 * MARGIN_PIXELS;
                            if overlaps(&polygon, lo, hi) {
                                lists[(by * blocks_x + bx) as usize].push(index);
                            }
                        }
                    }
                }
            }
        }
        let mut bins = Self {
            origin: camera.origin(),
            blocks_x,
            first_packet: Vec::with_capacity(blocks),
            packet_count: Vec::with_capacity(blocks),
            packets: Vec::new(),
        };
        for list in &lists {
            if list.len() > MAX_TRIANGLES {
                bins.first_packet.push(USE_BVH);
                bins.packet_count.push(0);
                continue;
            }
            bins.first_packet.push(bins.packets.len() as u32);
            bins.packet_count.push(list.len().div_ceil(8) as u8);
            for chunk in list.chunks(8) {
                bins.packets
                    .push(ConePacket::new(camera.origin(), chunk, triangles));
            }
        }
        (bins.counts().binned > 0).then_some(bins)
    }

    /// How the blocks came out.
    pub fn counts(&self) -> BinCounts {
        let mut counts = BinCounts::default();
        for (block, &first) in self.first_packet.iter().enumerate() {
            if first == USE_BVH {
                counts.over += 1;
                continue;
            }
            counts.binned += 1;
            let packets = first as usize..first as usize + self.packet_count[block] as usize;
            counts.triangles += self.packets[packets]
                .iter()
                .flat_map(|packet| packet.triangles)
                .filter(|&t| t != NO_TRIANGLE)
                .count();
        }
        counts
    }

    /// The closest hit of the camera ray of pixel (`x`, `y`) along the unit `direction`
    /// (from the camera's origin, which the bins were made for): `Some(None)` for a miss,
    /// `None` when the pixel's block uses the BVH.
    #[inline(always)]
    pub fn closest_hit(&self, x: u32, y: u32, direction: Vec3) -> Option<Option<(f32, u32)>> {
        let block = (y / BLOCK_PIXELS * self.blocks_x + x / BLOCK_PIXELS) as usize;
        let first = *self.first_packet.get(block)?;
        if first == USE_BVH {
            return None;
        }
        let count = self.packet_count[block] as usize;
        Some(self.packets_closest(first as usize..first as usize + count, direction))
    }

    /// The nearest hit among `packets`; of equally near ones the first found. Out of line:
    /// one copy for every kernel that traces camera rays.
    #[inline(never)]
    fn packets_closest(
        &self,
        packets: std::ops::Range<usize>,
        direction: Vec3,
    ) -> Option<(f32, u32)> {
        let d = [direction.x, direction.y, direction.z].map(f32x8::splat);
        let mut best: Option<(f32, u32)> = None;
        let mut t_best = f32::INFINITY;
        for packet in &self.packets[packets] {
            let (t, mut hits) = packet.intersect(self.origin, direction, &d, t_best);
            let t = t.to_array();
            while hits != 0 {
                let lane = hits.trailing_zeros() as usize;
                hits &= hits - 1;
                if t[lane] < t_best {
                    t_best = t[lane];
                    best = Some((t[lane], packet.triangles[lane]));
                }
            }
        }
        best
    }
}

/// Up to eight triangles as the cones they subtend at the camera's pinhole o, one per lane,
/// and as the BVH's watertight packet for the rays that pass within rounding of an edge.
#[derive(Clone, Copy, Debug)]
struct ConePacket {
    /// For each edge (vᵢ, vᵢ₊₁): (vᵢ − o) × (vᵢ₊₁ − o), x, y, z.
    edges: [[f32x8; 3]; 3],
    /// For each edge, how far from 0 its triple product must be for its sign to be the exact
    /// one in both this test and the watertight one ([`NEAR_EDGE`]); −1 in an empty lane.
    edge_bounds: [f32x8; 3],
    /// The plane's normal (v₁ − v₀) × (v₂ − v₀).
    normal: [f32x8; 3],
    /// n · (v₀ − o): the ray's t is this over n · d. NaN in an empty lane, which never hits.
    offset: f32x8,
    /// The same triangles for [`PacketRay`]'s watertight test.
    exact: TrianglePacket<f32x8>,
    /// Each lane's triangle index (BVH order); [`NO_TRIANGLE`] in an empty lane.
    triangles: [u32; 8],
}

/// An edge's triple product d · ((a − o) × (b − o)) is trusted when it exceeds this times
/// |a − o|₁ |b − o|₁ (d a unit vector). Below it the ray is within about 2⁻¹⁸ radians of the
/// edge's plane, and the packet is decided by the watertight test instead. The bound covers
/// both tests' rounding with a wide margin: the cone test's (the edge vector rounded to
/// f32, a three-term f32 dot product) is below 4 · 2⁻²⁴ of it, the watertight test's
/// (sheared coordinates and their 2 × 2 determinants, all of the vertices' magnitudes) a
/// few tens of 2⁻²⁴. Where the trusted signs of both tests are the exact ones, every edge's
/// sign is the watertight test's, so the two tests together are as watertight as it is.
const NEAR_EDGE: f32 = 1.0 / (1 << 18) as f32;

impl ConePacket {
    /// Packs the triangles `indices` (1 to 8) of `all` (BVH order) seen from `origin`.
    fn new(origin: Vec3, indices: &[u32], all: &[Triangle]) -> Self {
        let triangles: Vec<Triangle> = indices.iter().map(|&i| all[i as usize]).collect();
        let o = origin.as_dvec3();
        let mut edges = [[[0.0f32; 8]; 3]; 3];
        let mut edge_bounds = [[-1.0f32; 8]; 3];
        let mut normal = [[0.0f32; 8]; 3];
        let mut offset = [f32::NAN; 8];
        for (lane, t) in triangles.iter().enumerate() {
            let v = [t.v0, t.v1, t.v2].map(Vec3::from);
            for i in 0..3 {
                let (a, b) = (v[i], v[(i + 1) % 3]);
                let e = edge_vector(o, a, b);
                for axis in 0..3 {
                    edges[i][axis][lane] = e[axis];
                }
                let l1 = |p: Vec3| (p.as_dvec3() - o).abs().element_sum();
                edge_bounds[i][lane] = (f64::from(NEAR_EDGE) * l1(a) * l1(b)) as f32;
            }
            let [a, b, c] = v.map(Vec3::as_dvec3);
            let n = (b - a).cross(c - a);
            for axis in 0..3 {
                normal[axis][lane] = n[axis] as f32;
            }
            offset[lane] = n.dot(a - o) as f32;
        }
        Self {
            edges: edges.map(|e| e.map(f32x8::from)),
            edge_bounds: edge_bounds.map(f32x8::from),
            normal: normal.map(f32x8::from),
            offset: f32x8::from(offset),
            exact: TrianglePacket::new(0, &triangles),
            triangles: std::array::from_fn(|lane| *indices.get(lane).unwrap_or(&NO_TRIANGLE)),
        }
    }

    /// Each lane's distance along the unit `direction` from `origin` (the pinhole; `d` is
    /// the direction splatted) and the mask of lanes hit within [0, `t_max`).
    #[inline(always)]
    fn intersect(&self, origin: Vec3, direction: Vec3, d: &[f32x8; 3], t_max: f32) -> (f32x8, u32) {
        let dot = |v: &[f32x8; 3]| d[0] * v[0] + d[1] * v[1] + d[2] * v[2];
        let [e0, e1, e2] = self.edges.each_ref().map(dot);
        let [b0, b1, b2] = self.edge_bounds;
        let near = e0.abs().simd_le(b0) | e1.abs().simd_le(b1) | e2.abs().simd_le(b2);
        let zero = f32x8::splat(0.0);
        let inside = (e0.simd_ge(zero) & e1.simd_ge(zero) & e2.simd_ge(zero))
            | (e0.simd_le(zero) & e1.simd_le(zero) & e2.simd_le(zero));
        let t = self.offset / dot(&self.normal);
        // t = 0 counts, as in the BVH's test: a camera on a surface sees it.
        let hit = inside & t.simd_ge(zero) & t.simd_lt(f32x8::splat(t_max));
        let near = near.to_bitmask();
        if near == 0 {
            (t, hit.to_bitmask())
        } else {
            self.near_an_edge(origin, direction, t_max, (t, hit.to_bitmask()), near)
        }
    }

    /// The lanes in `near` decided by the watertight test, the others as in `cone`.
    #[cold]
    #[inline(never)]
    fn near_an_edge(
        &self,
        origin: Vec3,
        direction: Vec3,
        t_max: f32,
        cone: (f32x8, u32),
        near: u32,
    ) -> (f32x8, u32) {
        let ray = PacketRay::<f32x8>::new(origin.into(), direction.into());
        let (t_exact, hits_exact) = ray.intersect(&self.exact, 0.0, t_max);
        let (mut t, t_exact) = (cone.0.to_array(), t_exact.to_array());
        for lane in 0..8 {
            if near & (1 << lane) != 0 {
                t[lane] = t_exact[lane];
            }
        }
        (f32x8::from(t), (cone.1 & !near) | (hits_exact & near))
    }
}

/// The vector of edge (`a`, `b`) seen from `origin`, (a − o) × (b − o), the same bits
/// whichever way round the edge is given but for the sign: it is computed from the edge's
/// vertices in a fixed order and negated when they come the other way.
fn edge_vector(origin: DVec3, a: Vec3, b: Vec3) -> [f32; 3] {
    let key = |v: Vec3| v.to_array().map(f32::to_bits);
    let (first, second, sign) = if key(a) <= key(b) {
        (a, b, 1.0)
    } else {
        (b, a, -1.0)
    };
    let e = (first.as_dvec3() - origin).cross(second.as_dvec3() - origin);
    [e.x, e.y, e.z].map(|c| sign * c as f32)
}

/// Where a triangle's projection lies.
enum Footprint {
    /// No part of it is within the (widened) view: no camera ray reaches it.
    Hidden,
    /// It passes through the pinhole: it may be anywhere on the film.
    Anywhere,
    /// The film positions (pixels) of its visible part, a convex polygon.
    Film(Vec<DVec2>),
}

/// The camera's film mapping, inverted, and the widened view to clip triangles to.
struct Projection<'a> {
    camera: &'a Camera,
    /// The widened film's half-extent in sx and sy: 1 + the margin.
    reach: DVec2,
}

impl<'a> Projection<'a> {
    fn new(camera: &'a Camera) -> Self {
        let size = DVec2::new(f64::from(camera.width()), f64::from(camera.height()));
        Self {
            camera,
            // sx = 2x/W − 1: a pixel is 2/W of it.
            reach: DVec2::ONE + 2.0 * MARGIN_PIXELS / size,
        }
    }

    fn footprint(&self, triangle: &Triangle) -> Footprint {
        let mut polygon: Vec<DVec3> = [triangle.v0, triangle.v1, triangle.v2]
            .iter()
            .map(|&v| self.camera.camera_coordinates(Vec3::from(v).as_dvec3()))
            .collect();
        let scale = polygon.iter().map(|p| p.length()).fold(0.0, f64::max);
        // The four side planes of the widened frustum, each through the pinhole:
        // reach · c ∓ a ≥ 0 and reach · c ∓ b ≥ 0.
        let planes = [
            DVec3::new(self.reach.x, -1.0, 0.0),
            DVec3::new(self.reach.x, 1.0, 0.0),
            DVec3::new(self.reach.y, 0.0, -1.0),
            DVec3::new(self.reach.y, 0.0, 1.0),
        ];
        for plane in planes {
            polygon = clip(&polygon, plane);
            if polygon.is_empty() {
                return Footprint::Hidden;
            }
        }
        if polygon.iter().any(|p| p.x <= AT_PINHOLE * scale) {
            return Footprint::Anywhere;
        }
        Footprint::Film(
            polygon
                .iter()
                .map(|&p| self.camera.film_position(p))
                .collect(),
        )
    }
}

/// The part of the convex `polygon` where `plane` · p ≥ 0 (Sutherland–Hodgman).
fn clip(polygon: &[DVec3], plane: DVec3) -> Vec<DVec3> {
    let mut out = Vec::with_capacity(polygon.len() + 1);
    for (i, &p) in polygon.iter().enumerate() {
        let q = polygon[(i + 1) % polygon.len()];
        let (fp, fq) = (plane.dot(p), plane.dot(q));
        if fp >= 0.0 {
            out.push(p);
        }
        if (fp >= 0.0) != (fq >= 0.0) {
            out.push(p + (q - p) * (fp / (fp - fq)));
        }
    }
    out
}

/// Whether the convex `polygon` (film positions) overlaps the rectangle [`lo`, `hi`]:
/// separating axes, the rectangle's two (tested by the caller's block range) and the
/// polygon's edges. A polygon seen edge-on (no area to orient its edges by) overlaps
/// whatever its bounding box does.
fn overlaps(polygon: &[DVec2], lo: DVec2, hi: DVec2) -> bool {
    let n = polygon.len();
    let area: f64 = (0..n)
        .map(|i| polygon[i].perp_dot(polygon[(i + 1) % n]))
        .sum();
    let extent = polygon
        .iter()
        .map(|p| (*p - polygon[0]).length())
        .fold(0.0, f64::max);
    if area.abs() <= 1e-9 * extent * extent {
        return true;
    }
    let rect = [lo, DVec2::new(hi.x, lo.y), hi, DVec2::new(lo.x, hi.y)];
    (0..n).all(|i| {
        let (a, b) = (polygon[i], polygon[(i + 1) % n]);
        // Inside is where perp_dot has the sign of the area.
        rect.iter()
            .any(|&q| (b - a).perp_dot(q - a) * area.signum() >= 0.0)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accel::bvh8::Bvh8;
    use crate::test_support::{lcg, tri};
    use glam::Vec3A;
    use obvhs::BvhBuildParams;
    use obvhs::bvh2::builder::build_bvh2;

    /// obvhs's binary BVH collapsed to bvh8 over `triangles`, and the triangles in its order.
    fn bvh_of(triangles: &[Triangle]) -> (Bvh8, Vec<Triangle>) {
        let mut time = std::time::Duration::ZERO;
        let bvh2 = build_bvh2(triangles, BvhBuildParams::medium_build(), &mut time);
        let (bvh, order) = Bvh8::from_bvh2(&bvh2, triangles);
        let sorted = order.iter().map(|&i| triangles[i as usize]).collect();
        (bvh, sorted)
    }

    /// The smallest barycentric coordinate of the ray's crossing of the triangle's plane,
    /// in f64: negative outside, near 0 at an edge.
    fn edge_distance(t: &Triangle, origin: Vec3, direction: Vec3) -> f64 {
        let [a, b, c] = [t.v0, t.v1, t.v2].map(|v| Vec3::from(v).as_dvec3());
        let (o, d) = (origin.as_dvec3(), direction.as_dvec3());
        let (e1, e2) = (b - a, c - a);
        let p = d.cross(e2);
        let det = e1.dot(p);
        let s = o - a;
        let u = s.dot(p) / det;
        let v = d.dot(s.cross(e1)) / det;
        u.min(v).min(1.0 - u - v)
    }

    /// Random triangles in front of a camera, some large, pairs sharing an edge, a dense
    /// cluster, one behind the camera and one through its plane; every pixel's camera rays through the bins and
    /// through the BVH. They agree but where the ray passes within rounding of an edge.
    #[test]
    fn camera_rays_find_the_bvhs_hit_but_within_rounding_of_an_edge() {
        let camera = Camera::look_at(Vec3::new(0.0, 0.0, 4.0), Vec3::ZERO, Vec3::Y, 50.0, 160, 96)
            .expect("camera");
        let mut s = 3u64;
        let mut triangles = Vec::new();
        for i in 0..60 {
            let size = if i % 10 == 0 { 1.0 } else { 0.3 };
            let c = Vec3A::new(2.0 * lcg(&mut s), 1.5 * lcg(&mut s), 2.0 * lcg(&mut s));
            let mut v = || c + size * Vec3A::new(lcg(&mut s), lcg(&mut s), lcg(&mut s));
            let (v0, v1, v2) = (v(), v(), v());
            triangles.push(Triangle { v0, v1, v2 });
            // A neighbour across the edge v1–v2, the other way round.
            let v3 = v1 + (v2 - v0);
            triangles.push(Triangle { v0: v2, v1, v2: v3 });
        }
        // A cluster dense enough that its blocks keep the BVH.
        for _ in 0..24 {
            let mut v = || {
                Vec3A::new(0.5, 0.5, 1.0) + 0.05 * Vec3A::new(lcg(&mut s), lcg(&mut s), lcg(&mut s))
            };
            triangles.push(Triangle {
                v0: v(),
                v1: v(),
                v2: v(),
            });
        }
        triangles.push(tri([0.0, 0.0, 6.0], [1.0, 0.0, 6.0], [0.0, 1.0, 6.0]));
        triangles.push(tri([-1.0, 0.3, 5.0], [1.0, 0.3, 3.0], [0.0, 1.0, 3.0]));
        let (bvh, sorted) = bvh_of(&triangles);
        let bins = CameraBins::new(&camera, &sorted).expect("some block is small");
        let counts = bins.counts();
        assert!(
            counts.binned > 0 && counts.over > 0,
            "{counts:?}: both kinds of block"
        );
        let (mut binned, mut hits, mut near_edge) = (0, 0, 0);
        let o = camera.origin();
        for y in 0..camera.height() {
            for x in 0..camera.width() {
                for _ in 0..4 {
                    let fx = x as f32 + 0.5 + 0.5 * lcg(&mut s);
                    let fy = y as f32 + 0.5 + 0.5 * lcg(&mut s);
                    let d = camera.direction(fx, fy);
                    let Some(found) = bins.closest_hit(x, y, d) else {
                        continue;
                    };
                    binned += 1;
                    hits += usize::from(found.is_some());
                    let expected = bvh.closest_hit(o, d, f32::INFINITY);
                    if found.map(|h| h.1) == expected.map(|h| h.1) {
                        if let (Some(a), Some(b)) = (found, expected) {
                            assert!((a.0 - b.0).abs() <= 1e-5 * b.0, "({x}, {y}): {a:?} {b:?}");
                        }
                        continue;
                    }
                    // Each side's triangle that the other did not take is at an edge.
                    near_edge += 1;
                    for (hit, other) in [(found, expected), (expected, found)] {
                        if let Some((t, index)) = hit {
                            let edge = edge_distance(&sorted[index as usize], o, d);
                            let same_depth = other.is_some_and(|(u, _)| (t - u).abs() <= 1e-5 * t);
                            assert!(
                                edge.abs() < 1e-5 || same_depth && edge > -1e-5,
                                "({fx}, {fy}): {found:?} against the BVH's {expected:?}, {edge}"
                            );
                        }
                    }
                }
            }
        }
        assert!(
            binned > 10_000 && hits > 1000,
            "{binned} binned rays, {hits} hits"
        );
        assert!(
            near_edge * 1000 < binned,
            "{near_edge} of {binned} rays disagree"
        );
    }

    /// A cube of 4 × 4 squares per face around the camera, every ray aimed at a film
    /// position, at a vertex or at the middle of an edge: none gets out.
    #[test]
    fn a_closed_mesh_around_the_camera_stops_every_ray() {
        let origin = Vec3::new(0.1, -0.2, 0.05);
        let camera = Camera::look_at(origin, Vec3::new(0.3, 0.1, -1.0), Vec3::Y, 100.0, 64, 48)
            .expect("camera");
        let mut triangles = Vec::new();
        let cells = 4;
        for axis in 0..3 {
            for side in [-1.0f32, 1.0] {
                let corner = |i: usize, j: usize| {
                    let (u, v) = (
                        i as f32 / cells as f32 * 2.0 - 1.0,
                        j as f32 / cells as f32 * 2.0 - 1.0,
                    );
                    let mut p = [0.0; 3];
                    p[axis] = side;
                    p[(axis + 1) % 3] = u;
                    p[(axis + 2) % 3] = v;
                    p
                };
                for i in 0..cells {
                    for j in 0..cells {
                        let [a, b, c, d] = [
                            corner(i, j),
                            corner(i + 1, j),
                            corner(i + 1, j + 1),
                            corner(i, j + 1),
                        ];
                        triangles.push(tri(a, b, c));
                        triangles.push(tri(a, c, d));
                    }
                }
            }
        }
        let (_, sorted) = bvh_of(&triangles);
        let bins = CameraBins::new(&camera, &sorted).expect("blocks see few squares");
        let mut aims: Vec<Vec3> = Vec::new();
        for t in &sorted {
            let v = [t.v0, t.v1, t.v2].map(Vec3::from);
            for i in 0..3 {
                aims.push(v[i]);
                aims.push(0.5 * (v[i] + v[(i + 1) % 3]));
            }
        }
        let mut s = 9u64;
        let mut binned = 0;
        let mut shoot = |x: u32, y: u32, d: Vec3| {
            if let Some(found) = bins.closest_hit(x, y, d) {
                binned += 1;
                assert!(found.is_some(), "a ray along {d} leaves the closed cube");
            }
        };
        for aim in aims {
            let p = camera.camera_coordinates(aim.as_dvec3());
            if p.x <= 0.0 {
                continue;
            }
            let film = camera.film_position(p);
            let (x, y) = (film.x.floor(), film.y.floor());
            if (0.0..f64::from(camera.width())).contains(&x)
                && (0.0..f64::from(camera.height())).contains(&y)
            {
                shoot(x as u32, y as u32, (aim - origin).normalize());
            }
        }
        for y in 0..camera.height() {
            for x in 0..camera.width() {
                for _ in 0..8 {
                    let fx = x as f32 + 0.5 + 0.5 * lcg(&mut s);
                    let fy = y as f32 + 0.5 + 0.5 * lcg(&mut s);
                    shoot(x, y, camera.direction(fx, fy));
                }
            }
        }
        assert!(binned > 10_000, "{binned} binned rays");
    }

    #[test]
    fn an_edge_on_triangle_overlaps_what_its_box_does_and_a_far_one_nothing() {
        let flat = [DVec2::ZERO, DVec2::new(4.0, 4.0), DVec2::new(8.0, 8.0)];
        let no_area = [DVec2::ZERO, DVec2::new(8.0, 8.0), DVec2::ZERO];
        assert!(overlaps(
            &no_area,
            DVec2::new(6.0, 0.0),
            DVec2::new(7.0, 1.0)
        ));
        assert!(overlaps(&flat, DVec2::new(6.0, 0.0), DVec2::new(7.0, 1.0)));
        let corner = [DVec2::ZERO, DVec2::new(4.0, 0.0), DVec2::new(0.0, 4.0)];
        assert!(overlaps(
            &corner,
            DVec2::new(1.0, 1.0),
            DVec2::new(2.0, 2.0)
        ));
        assert!(!overlaps(
            &corner,
            DVec2::new(3.0, 3.0),
            DVec2::new(5.0, 5.0)
        ));
        let reversed = [corner[0], corner[2], corner[1]];
        assert!(!overlaps(
            &reversed,
            DVec2::new(3.0, 3.0),
            DVec2::new(5.0, 5.0)
        ));
        assert!(overlaps(
            &reversed,
            DVec2::new(1.0, 1.0),
            DVec2::new(2.0, 2.0)
        ));
    }
}
