//! wavepath's own 8-wide BVH: uncompressed 8-child nodes tested against a ray with one
//! 8-lane slab test, and leaves of up to eight triangles tested as one or two 4-lane
//! [`TrianglePacket`]s.
//!
//! It is built by collapsing obvhs's binary BVH (PLOC with reinsertion), the way Embree and
//! pbrt-v4's wide BVHs are made from binary ones: each node takes the largest-area inner
//! nodes below it until it has eight children, and each leaf of the binary BVH (at most
//! [`LEAF_TRIANGLES`] triangles, chosen by obvhs's SAH rule but without obvhs rewriting the
//! tree, `binary_tree`) becomes one packet, or two for more than four triangles
//! (`collapse`, on every core; [`Bvh8::build`] runs it all). A million-triangle mesh's
//! leaves hold 2.8 triangles on average: in 4-lane packets of 160 bytes rather than 8-lane
//! ones of 320 they take half the memory (Embree's BVH8 has 4-wide triangle blocks for the
//! same reason). Only one packet width is compiled: with both, every specialised kernel's
//! inlined traversal held two leaf tests, and the release test build took 17½ minutes
//! instead of 11½.
//! obvhs's compressed CWBVH (Ylitie et al. 2017) quantises boxes to 8 bits and decodes them
//! on every visit, and tests its leaves' triangles one at a time; on a CPU with 8-wide
//! vectors both cost more than they save (BENCHMARKS.md, "BVH8 and the traversal").
//!
//! Memory. A million-triangle mesh's nodes (10 MB) and packets (58 MB) do not fit a core's
//! L2, and each node visit would wait on a load the previous visit decided; so in trees
//! larger than `WORTH_ABOVE_BYTES` (1 MiB) the traversal prefetches each inner child as it
//! pushes it (big-mesh shadow rays +27 %, BENCHMARKS.md). The nearest child, visited at
//! once, cannot be prefetched that way; the wavefront's stages therefore traverse a queue's
//! rays several at a time in turn, one visit each, prefetching whatever each visits next
//! (`interleaved`; [`Bvh8::closest_hits`], [`Bvh8::occluded_each`]).
//!
//! Robustness. Triangle boxes come in padded by a few ulps of their own size and position
//! (`PaddedTriangle` in [`crate::world`]), and the slab test widens each box's exit distance
//! by 1 + 2γ₃ (Ize, "Robust BVH Ray Traversal", JCGT 2013), so the traversal never culls a box
//! that the exact ray meets, and the leaves' test is watertight: no ray slips through a
//! closed mesh (`tests/watertight.rs`).

mod binary_tree;
mod build;
mod closest;
mod collapse;
mod interleaved;
mod occlusion;
pub mod traversal_stack;

use crate::accel::prefetch::prefetch_lines;
use crate::geometry::triangle_packet::{PacketRay, TrianglePacket};
use closest::ClosestTraversal;
use glam::{Vec3, Vec3A};
use obvhs::faststack::{FastStack, HeapStack};
use occlusion::OcclusionTraversal;
use traversal_stack::TraversalStack;
use wide::{f32x4, f32x8};

/// The most triangles a leaf holds: two packets.
pub const LEAF_TRIANGLES: usize = 2 * PACKET_TRIANGLES;

/// Triangles per packet.
const PACKET_TRIANGLES: usize = 4;

/// Traversal stack entries kept in an array on the call stack (uninitialised, so its size
/// costs nothing per ray); deeper trees (a traversal needs 7 entries per level) use a heap
/// stack, allocated per ray. 256 covers 36 levels; the million-triangle mesh has 11 and
/// needs 78 entries. With 64, it took the heap stack and traced 20-30 % slower.
const SMALL_STACK: usize = 256;

/// A child slot's reference: an inner node's index, or [`LEAF`] | its first packet's index
/// (with [`TWO_PACKETS`] when the next packet belongs to it too), or [`EMPTY`].
type ChildRef = u32;
const LEAF: ChildRef = 1 << 31;
const TWO_PACKETS: ChildRef = 1 << 30;
const EMPTY: ChildRef = u32::MAX;

/// 1 + 2γ₃ (γₙ = nε/(1 − nε), ε = 2⁻²⁴): Ize's bound on the slab test's relative rounding.
const EXIT_WIDENING: f32 =
    1.0 + 2.0 * (3.0 * f32::EPSILON / 2.0) / (1.0 - 3.0 * f32::EPSILON / 2.0);

/// An inner node: the boxes of its (up to) eight children, structure-of-arrays.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(32))]
struct Node {
    /// min x, min y, min z, max x, max y, max z of each child; empty slots hold an inverted
    /// box (+∞ … −∞) that no ray enters.
    bounds: [f32x8; 6],
    children: [ChildRef; 8],
}

impl Node {
    fn empty() -> Self {
        let inf = f32x8::splat(f32::INFINITY);
        Self {
            bounds: [inf, inf, inf, -inf, -inf, -inf],
            children: [EMPTY; 8],
        }
    }

    fn set_child(&mut self, slot: usize, min: Vec3A, max: Vec3A, child: ChildRef) {
        for axis in 0..3 {
            self.bounds[axis].as_mut_array()[slot] = min[axis];
            self.bounds[3 + axis].as_mut_array()[slot] = max[axis];
        }
        self.children[slot] = child;
    }
}

/// The 8-wide BVH over a world's triangles.
#[derive(Clone, Debug)]
pub struct Bvh8 {
    nodes: Vec<Node>,
    packets: Vec<TrianglePacket<f32x4>>,
    /// Stack entries a traversal may need: 7 per level, plus one. Each inner node visited
    /// takes one entry off (or continues with it) and pushes at most 8.
    stack_size: usize,
    /// Whether the traversal asks the cache for the children it will visit before it gets
    /// to them: only when the tree is larger than [`WORTH_ABOVE_BYTES`].
    prefetch: bool,
}

/// A traversal stack entry: a child and the distance at which the ray enters its box.
#[derive(Clone, Copy, Default)]
struct Entry {
    child: ChildRef,
    t_enter: f32,
}

/// Whether `hit`, no farther than `best`, replaces it: the lower (distance, triangle) is
/// the closest hit, so that two triangles at exactly the same distance (a ray through
/// their shared edge) give the same answer whichever leaf the traversal reaches first, and
/// the same as [`crate::accel::all_triangles`], which tests the triangles in index order.
#[inline(always)]
fn nearer(hit: (f32, u32), best: Option<(f32, u32)>) -> bool {
    best.is_none_or(|(t, triangle)| hit.0 < t || hit.1 < triangle)
}

/// The ray as the slab test needs it.
struct SlabRay {
    origin: [f32x8; 3],
    inv_direction: [f32x8; 3],
    /// For each axis, the index into `Node::bounds` of the plane the ray crosses first.
    near: [usize; 3],
}

impl SlabRay {
    #[inline(always)]
    fn new(origin: Vec3, direction: Vec3) -> Self {
        // A zero component would give 0 · ∞ = NaN where a box's plane contains the origin;
        // a tiny slope instead keeps every product finite or ±∞ and the test conservative.
        let guard = |d: f32| {
            if d.abs() < 1e-30 {
                1e-30f32.copysign(d)
            } else {
                d
            }
        };
        let inv = Vec3::new(
            1.0 / guard(direction.x),
            1.0 / guard(direction.y),
            1.0 / guard(direction.z),
        );
        let near = |i: usize| if inv[i] >= 0.0 { i } else { i + 3 };
        Self {
            origin: [
                f32x8::splat(origin.x),
                f32x8::splat(origin.y),
                f32x8::splat(origin.z),
            ],
            inv_direction: [
                f32x8::splat(inv.x),
                f32x8::splat(inv.y),
                f32x8::splat(inv.z),
            ],
            near: [near(0), near(1), near(2)],
        }
    }

    /// The children whose boxes the ray enters within [`t_min`, `t_max`] (bit i for slot i),
    /// and each child's entry distance.
    #[inline(always)]
    fn test(&self, node: &Node, t_min: f32, t_max: f32) -> (u32, f32x8) {
        let b = &node.bounds;
        let plane =
            |axis: usize, index: usize| (b[index] - self.origin[axis]) * self.inv_direction[axis];
        let [nx, ny, nz] = self.near;
        let enter = plane(0, nx)
            .fast_max(plane(1, ny))
            .fast_max(plane(2, nz))
            .fast_max(f32x8::splat(t_min));
        let exit = plane(0, (nx + 3) % 6)
            .fast_min(plane(1, (ny + 3) % 6))
            .fast_min(plane(2, (nz + 3) % 6))
            * f32x8::splat(EXIT_WIDENING);
        let exit = exit.fast_min(f32x8::splat(t_max));
        (enter.simd_le(exit).to_bitmask(), enter)
    }
}

impl Bvh8 {
    /// Closest hit of the ray from `origin` along `direction` within (0, `t_max`]:
    /// (distance in units of the direction's length, triangle index), or `None`.
    #[inline(always)]
    pub fn closest_hit(&self, origin: Vec3, direction: Vec3, t_max: f32) -> Option<(f32, u32)> {
        if self.stack_size <= SMALL_STACK {
            let stack = TraversalStack::<Entry, SMALL_STACK>::new();
            self.closest_hit_with(stack, origin, direction, t_max)
        } else {
            self.closest_hit_deep(origin, direction, t_max)
        }
    }

    /// Whether anything lies on the ray from `origin` along `direction` within (0, `t_max`].
    #[inline(always)]
    pub fn occluded(&self, origin: Vec3, direction: Vec3, t_max: f32) -> bool {
        if self.stack_size <= SMALL_STACK {
            let stack = TraversalStack::<ChildRef, SMALL_STACK>::new();
            self.occluded_with(stack, origin, direction, t_max)
        } else {
            self.occluded_deep(origin, direction, t_max)
        }
    }

    /// [`Self::closest_hit`] in a tree too deep for the small stack. Kept out of line: one
    /// inlined traversal per call site is enough code (the two together in every
    /// specialised kernel made the release test build 1.8× slower).
    #[inline(never)]
    fn closest_hit_deep(&self, origin: Vec3, direction: Vec3, t_max: f32) -> Option<(f32, u32)> {
        let stack = HeapStack::new_with_capacity(self.stack_size);
        self.closest_hit_with(stack, origin, direction, t_max)
    }

    /// [`Self::occluded`] in a tree too deep for the small stack.
    #[inline(never)]
    fn occluded_deep(&self, origin: Vec3, direction: Vec3, t_max: f32) -> bool {
        let stack = HeapStack::new_with_capacity(self.stack_size);
        self.occluded_with(stack, origin, direction, t_max)
    }

    /// [`Self::closest_hit`] with a stack that holds at least `self.stack_size` entries.
    #[inline(always)]
    fn closest_hit_with(
        &self,
        stack: impl FastStack<Entry>,
        origin: Vec3,
        direction: Vec3,
        t_max: f32,
    ) -> Option<(f32, u32)> {
        let mut traversal = ClosestTraversal::new(stack, origin, direction, t_max);
        while traversal.step::<false>(self) {}
        traversal.best()
    }

    /// [`Self::occluded`] with a stack that holds at least `self.stack_size` entries.
    #[inline(always)]
    fn occluded_with(
        &self,
        stack: impl FastStack<ChildRef>,
        origin: Vec3,
        direction: Vec3,
        t_max: f32,
    ) -> bool {
        let mut traversal = OcclusionTraversal::new(stack, origin, direction, t_max);
        while traversal.step::<false>(self) {}
        traversal.blocked()
    }

    /// Returns the nearest of the children in `hits` and pushes the others so that the nearer
    /// are popped first, and asks the cache for the inner nodes among them ([`Self::prefetch_inner`]).
    #[inline(always)]
    fn push_all_but_nearest(
        &self,
        stack: &mut impl FastStack<Entry>,
        node: &Node,
        hits: u32,
        t_enter: f32x8,
    ) -> Option<ChildRef> {
        match hits.count_ones() {
            0 => None,
            1 => Some(node.children[hits.trailing_zeros() as usize]),
            _ => {
                let t = t_enter.to_array();
                // Insertion sort of at most eight entries, farthest first.
                let mut sorted = [Entry::default(); 8];
                let mut n = 0;
                let mut rest = hits;
                while rest != 0 {
                    let slot = rest.trailing_zeros() as usize;
                    rest &= rest - 1;
                    let entry = Entry {
                        child: node.children[slot],
                        t_enter: t[slot],
                    };
                    let mut i = n;
                    while i > 0 && sorted[i - 1].t_enter < entry.t_enter {
                        sorted[i] = sorted[i - 1];
                        i -= 1;
                    }
                    sorted[i] = entry;
                    n += 1;
                }
                for entry in &sorted[..n - 1] {
                    self.prefetch_inner(entry.child);
                    stack.push(*entry);
                }
                Some(sorted[n - 1].child)
            }
        }
    }

    /// Starts loading `child`'s box planes into the cache if it is an inner node and the
    /// tree is large enough for that to pay ([`Self::prefetch`]). The traversal pops it a
    /// few node visits later, by when the load has had time to arrive. Pushed leaves are
    /// not prefetched: a lone ray's occlusion traversal tests them at once, and in the
    /// closest-hit one most are culled before they are popped (prefetching them too was
    /// slower on the big mesh, BENCHMARKS.md). Rays taken in turn prefetch the one child
    /// each visits next, leaf or not ([`Self::prefetch_child`]).
    #[inline(always)]
    fn prefetch_inner(&self, child: ChildRef) {
        if self.prefetch
            && child & LEAF == 0
            && let Some(node) = self.nodes.get(child as usize)
        {
            prefetch_lines(std::slice::from_ref(node));
        }
    }

    /// Asks the cache for what a visit of `child` reads: an inner node's boxes, or a
    /// leaf's packets.
    #[inline(always)]
    fn prefetch_child(&self, child: ChildRef) {
        if child & LEAF == 0 {
            if let Some(node) = self.nodes.get(child as usize) {
                prefetch_lines(std::slice::from_ref(node));
            }
        } else {
            // One packet at a time: a slice of known size is prefetched without a loop.
            let first = (child & !(LEAF | TWO_PACKETS)) as usize;
            let count = if child & TWO_PACKETS != 0 { 2 } else { 1 };
            for packet in self.packets.iter().skip(first).take(count) {
                prefetch_lines(std::slice::from_ref(packet));
            }
        }
    }

    /// The packets of leaf `leaf`: its first, and the next one if it has two.
    #[inline(always)]
    fn leaf_packets(&self, leaf: ChildRef) -> &[TrianglePacket<f32x4>] {
        let first = (leaf & !(LEAF | TWO_PACKETS)) as usize;
        let count = if leaf & TWO_PACKETS != 0 { 2 } else { 1 };
        &self.packets[first..first + count]
    }

    /// The nearest hit within (0, `t_max`] among the triangles of leaf `leaf`.
    #[inline(always)]
    fn leaf_closest(&self, ray: &LeafRay, leaf: ChildRef, t_max: f32) -> Option<(f32, u32)> {
        let mut best = None;
        let mut t_best = t_max;
        for packet in self.leaf_packets(leaf) {
            if let Some(hit) = ray.closest(packet, 0.0, t_best)
                && nearer(hit, best)
            {
                t_best = hit.0;
                best = Some(hit);
            }
        }
        best
    }

    /// Whether a triangle of leaf `leaf` lies within (0, `t_max`].
    #[inline(always)]
    fn leaf_any(&self, ray: &LeafRay, leaf: ChildRef, t_max: f32) -> bool {
        // A plain loop: `Iterator::any` over the one or two packets was left out of line
        // (2.4 % of a Cornell box render's samples in the call).
        for packet in self.leaf_packets(leaf) {
            if ray.any(packet, 0.0, t_max) {
                return true;
            }
        }
        false
    }

    /// Inner nodes and leaves, for the build summary.
    pub fn node_and_leaf_counts(&self) -> (usize, usize) {
        let (one, two) = self.leaves_of_one_and_two_packets();
        (self.nodes.len(), one + two)
    }

    /// Leaves of one packet (up to 4 triangles) and of two (5 to 8), counted from the
    /// nodes' child references.
    pub fn leaves_of_one_and_two_packets(&self) -> (usize, usize) {
        let leaves = self.nodes.iter().flat_map(|node| node.children);
        let leaves = leaves.filter(|&child| child != EMPTY && child & LEAF != 0);
        let (mut one, mut two) = (0, 0);
        for leaf in leaves {
            if leaf & TWO_PACKETS != 0 {
                two += 1;
            } else {
                one += 1;
            }
        }
        (one, two)
    }
}

/// The ray as the leaves' packet test needs it.
type LeafRay = PacketRay<f32x4>;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::watertight::ShearedRay;
    use crate::test_support::{lcg, soup_triangles};
    use obvhs::BvhBuildParams;
    use obvhs::bvh2::Bvh2;
    use obvhs::bvh2::builder::build_bvh2;
    use obvhs::triangle::Triangle;

    /// A soup of small random triangles in [-1, 1]³, the BVH over it, and the triangles
    /// in the BVH's order.
    pub(super) fn soup(count: usize, seed: u64) -> (Bvh8, Vec<Triangle>) {
        let (bvh2, triangles) = soup_bvh2(count, seed);
        let (bvh, order) = Bvh8::from_bvh2(&bvh2, &triangles);
        let mut sorted = order.clone();
        sorted.sort_unstable();
        assert_eq!(
            sorted,
            (0..count as u32).collect::<Vec<_>>(),
            "a permutation"
        );
        (bvh, order.iter().map(|&i| triangles[i as usize]).collect())
    }

    /// The soup's triangles in their input order and obvhs's binary BVH over them.
    pub(super) fn soup_bvh2(count: usize, seed: u64) -> (Bvh2, Vec<Triangle>) {
        let triangles = soup_triangles(count, seed);
        let mut time = std::time::Duration::ZERO;
        let bvh2 = build_bvh2(&triangles, BvhBuildParams::medium_build(), &mut time);
        (bvh2, triangles)
    }

    /// A node's boxes (as bits) and children.
    pub(super) type NodeBits = ([[u32; 8]; 6], [ChildRef; 8]);

    /// Every node's boxes and children, and every packet's first triangle and count: what
    /// two collapses must agree on.
    pub(super) fn layout(bvh: &Bvh8) -> (Vec<NodeBits>, Vec<(u32, u32)>) {
        let nodes = bvh.nodes.iter();
        let nodes = nodes.map(|n| (n.bounds.map(|b| b.to_array().map(f32::to_bits)), n.children));
        let packets = bvh.packets.iter().map(|p| (p.first, p.count));
        (nodes.collect(), packets.collect())
    }

    #[test]
    fn both_stacks_find_the_brute_force_closest_hit_and_occlusion() {
        let (bvh, triangles) = soup(3000, 11);
        let (one, two) = bvh.leaves_of_one_and_two_packets();
        assert!(
            one > 0 && two > 0,
            "leaves of one and of two packets are tested ({one} and {two})"
        );
        let mut s = 5u64;
        for _ in 0..3000 {
            let origin = Vec3::new(lcg(&mut s), lcg(&mut s), lcg(&mut s)) * 1.5;
            let direction = Vec3::new(lcg(&mut s), lcg(&mut s), lcg(&mut s)).normalize();
            let scalar = ShearedRay::new(origin.into(), direction.into());
            let brute = triangles
                .iter()
                .enumerate()
                .map(|(i, t)| (scalar.intersect(t, 0.0, f32::INFINITY), i as u32))
                .filter(|(t, _)| t.is_finite())
                .min_by(|a, b| a.0.total_cmp(&b.0));
            let small = bvh.closest_hit(origin, direction, f32::INFINITY);
            let deep = bvh.closest_hit_deep(origin, direction, f32::INFINITY);
            assert_eq!(small.map(|h| h.0.to_bits()), brute.map(|h| h.0.to_bits()));
            assert_eq!(small, deep);
            for t_max in [0.5, 2.0] {
                let blocked = brute.is_some_and(|(t, _)| t <= t_max);
                assert_eq!(bvh.occluded(origin, direction, t_max), blocked);
                assert_eq!(bvh.occluded_deep(origin, direction, t_max), blocked);
            }
        }
    }

    #[test]
    fn a_single_triangle_is_one_leaf_under_the_root() {
        let (bvh, triangles) = soup(1, 3);
        assert_eq!(bvh.node_and_leaf_counts(), (1, 1));
        let c = (triangles[0].v0 + triangles[0].v1 + triangles[0].v2) / 3.0;
        let origin = Vec3::from(c) + Vec3::Z * 5.0;
        let hit = bvh.closest_hit(origin, (Vec3::from(c) - origin).normalize(), f32::INFINITY);
        assert_eq!(hit.map(|h| h.1), Some(0));
    }
}
