//! Collapsing obvhs's binary BVH into [`Bvh8`], on every core.
//!
//! Each wide node takes the largest-area inner nodes below it until it has eight children,
//! and each leaf (at most [`LEAF_TRIANGLES`] triangles: the binary tree's own, or the nodes
//! that obvhs's SAH rule would make leaves, [`super::binary_tree`]) becomes one packet, or
//! two for more than four triangles. Merging every subtree of at most eight triangles
//! instead of following the SAH was 4-10 % slower: it puts far-apart triangles (two walls of
//! a room) under one large box that most rays enter.
//!
//! The wide nodes of the top levels are made first, one at a time; the subtrees below them
//! (at least [`PARALLEL_SUBTREES`] where the tree has them) are then collapsed in parallel,
//! each into its own contiguous run of nodes, packets and triangles. A first parallel pass
//! counts each subtree's nodes, packets and triangles; the final arrays are then filled with
//! placeholders in parallel, which spreads their first-touch page faults over the cores (a
//! third of the serial collapse's 125 ms for a million triangles: 2.4 µs per 4 KiB page on
//! the benchmark machine); a second parallel pass writes each subtree into its run. On two
//! cores the collapse takes 82–101 ms (BENCHMARKS.md, "The BVH collapse on both cores"). The
//! result does not depend on the number of threads: the subtrees and their places are fixed
//! before the parallel passes.

use super::binary_tree::{BinaryTree, LeafIndices};
use super::{Bvh8, ChildRef, LEAF, LEAF_TRIANGLES, Node, PACKET_TRIANGLES, TWO_PACKETS};
use crate::accel::prefetch::WORTH_ABOVE_BYTES;
use crate::geometry::triangle_packet::TrianglePacket;
use obvhs::bvh2::Bvh2;
use obvhs::triangle::Triangle;
use rayon::prelude::*;
use wide::f32x4;

/// Subtrees to collapse in parallel: the top levels are made one at a time until at least
/// this many inner nodes hang below them, enough for work stealing to even out their sizes.
const PARALLEL_SUBTREES: usize = 32;

/// At most this many top levels are made one at a time, so that a degenerate, list-like
/// tree does not keep the collapse serial.
const MAX_SERIAL_LEVELS: usize = 8;

/// A leaf's packets.
type Packet = TrianglePacket<f32x4>;

/// What a subtree's collapse produces: counted first, then written.
#[derive(Clone, Copy, Debug, Default)]
struct Size {
    nodes: usize,
    packets: usize,
    triangles: usize,
    /// Depth of its deepest wide node below its root (0 for the root alone).
    depth: usize,
}

/// A subtree collapsed in parallel: its binary root, the depth of its wide root, and the
/// slot of the serial node that points at it.
#[derive(Clone, Copy, Debug)]
struct Subtree {
    binary: usize,
    depth: usize,
    parent: usize,
    slot: usize,
}

/// Where a subtree writes: its runs of the final arrays and their offsets in them.
struct Output<'a> {
    nodes: &'a mut [Node],
    packets: &'a mut [Packet],
    order: &'a mut [u32],
    node_base: usize,
    packet_base: usize,
    order_base: usize,
}

impl Bvh8 {
    /// Collapses `bvh2` (built over `triangles`, in their input order) into an 8-wide BVH.
    /// Returns it and the order in which the world must store its triangles: the BVH's
    /// triangle `i` is input triangle `order[i]`.
    pub fn from_bvh2(bvh2: &Bvh2, triangles: &[Triangle]) -> (Self, Vec<u32>) {
        let (bvh, order, _) = Self::collapse(&BinaryTree::with_its_leaves(bvh2), triangles);
        (bvh, order)
    }

    /// [`Self::from_bvh2`] of `bvh2` as PLOC and reinsertion leave it (one triangle per
    /// leaf), with its leaves chosen as obvhs's SAH collapse would choose them for
    /// `traversal_cost` (its `collapse_traversal_cost`) and leaves of up to
    /// [`LEAF_TRIANGLES`] triangles, without obvhs rewriting the tree ([`binary_tree`]).
    ///
    /// [`binary_tree`]: super::binary_tree
    pub(super) fn from_uncollapsed_bvh2(
        bvh2: &Bvh2,
        triangles: &[Triangle],
        traversal_cost: f32,
    ) -> (Self, Vec<u32>) {
        let tree = BinaryTree::with_sah_leaves(bvh2, traversal_cost);
        let (bvh, order, _) = Self::collapse(&tree, triangles);
        (bvh, order)
    }

    /// The collapse of `tree`, and how many subtrees were collapsed in parallel.
    fn collapse(tree: &BinaryTree, triangles: &[Triangle]) -> (Self, Vec<u32>, usize) {
        let mut nodes = vec![Node::empty()];
        let mut packets = Vec::new();
        let mut order = Vec::new();
        if tree.nodes().is_empty() {
            return (Self::assemble(nodes, packets, 0), order, 0);
        }
        if tree.becomes_leaf(0) {
            // The whole scene is one leaf, under a root with one child.
            let reference = push_leaf(tree, 0, triangles, &mut packets, &mut order);
            let root = &tree.nodes()[0].aabb;
            nodes[0].set_child(0, root.min, root.max, reference);
            return (Self::assemble(nodes, packets, 0), order, 0);
        }

        let (subtrees, serial_depth) =
            top_levels(tree, triangles, &mut nodes, &mut packets, &mut order);
        // The subtrees, in parallel: count, place, write.
        let sizes: Vec<Size> = subtrees
            .par_iter()
            .map(|s| subtree_size(tree, s.binary))
            .collect();
        // Each subtree's place: where its runs start in the three arrays.
        let (serial_nodes, serial_packets, serial_order) =
            (nodes.len(), packets.len(), order.len());
        let mut bases = Vec::with_capacity(subtrees.len());
        let mut base = (serial_nodes, serial_packets, serial_order);
        let mut max_depth = serial_depth;
        for (subtree, size) in subtrees.iter().zip(&sizes) {
            bases.push(base);
            nodes[subtree.parent].children[subtree.slot] = base.0 as ChildRef;
            max_depth = max_depth.max(subtree.depth + size.depth);
            base = (
                base.0 + size.nodes,
                base.1 + size.packets,
                base.2 + size.triangles,
            );
        }
        // Filled with placeholders first, in parallel, to spread the arrays' first-touch page
        // faults over the cores. (Writing the subtrees straight into uninitialised capacity
        // instead measured no faster: 75-100 ms against 75-85 ms for the two passes.)
        nodes.par_extend(rayon::iter::repeat_n(Node::empty(), base.0 - serial_nodes));
        packets.par_extend(rayon::iter::repeat_n(
            Packet::default(),
            base.1 - serial_packets,
        ));
        order.par_extend(rayon::iter::repeat_n(0u32, base.2 - serial_order));
        let mut outputs = Vec::with_capacity(subtrees.len());
        let (mut node_rest, mut packet_rest, mut order_rest) = (
            &mut nodes[serial_nodes..],
            &mut packets[serial_packets..],
            &mut order[serial_order..],
        );
        for (size, &(node_base, packet_base, order_base)) in sizes.iter().zip(&bases) {
            let (n, rest_n) = std::mem::take(&mut node_rest).split_at_mut(size.nodes);
            let (p, rest_p) = std::mem::take(&mut packet_rest).split_at_mut(size.packets);
            let (o, rest_o) = std::mem::take(&mut order_rest).split_at_mut(size.triangles);
            (node_rest, packet_rest, order_rest) = (rest_n, rest_p, rest_o);
            outputs.push(Output {
                nodes: n,
                packets: p,
                order: o,
                node_base,
                packet_base,
                order_base,
            });
        }
        subtrees
            .par_iter()
            .zip(outputs)
            .zip(&sizes)
            .for_each(|((subtree, output), size)| {
                fill_subtree(tree, subtree.binary, triangles, output, size);
            });
        let parallel = subtrees.len();
        (Self::assemble(nodes, packets, max_depth), order, parallel)
    }

    /// The BVH of these arrays, whose deepest inner node is `max_depth` levels below the root.
    fn assemble(nodes: Vec<Node>, packets: Vec<Packet>, max_depth: usize) -> Self {
        let bytes = nodes.len() * size_of::<Node>() + packets.len() * size_of::<Packet>();
        Self {
            nodes,
            packets,
            stack_size: 7 * (max_depth + 1) + 1,
            prefetch: bytes > WORTH_ABOVE_BYTES,
        }
    }
}

/// Makes the top levels' wide nodes of `tree`, one at a time, into `nodes` (whose root is
/// there already) with their leaves, until enough subtrees hang below them; returns those
/// subtrees and the depth of the deepest node made.
fn top_levels(
    tree: &BinaryTree,
    triangles: &[Triangle],
    nodes: &mut Vec<Node>,
    packets: &mut Vec<Packet>,
    order: &mut Vec<u32>,
) -> (Vec<Subtree>, usize) {
    let mut subtrees = Vec::new();
    let mut max_depth = 0;
    let mut level = vec![(0usize, 0usize)];
    for depth in 0.. {
        let expanded: Vec<_> = level
            .iter()
            .map(|&(binary, wide)| (wide, widest_children(tree, binary)))
            .collect();
        let inner = expanded
            .iter()
            .flat_map(|(_, (children, len))| &children[..*len]);
        let inner = inner.filter(|&&c| !tree.becomes_leaf(c)).count();
        let last = inner >= PARALLEL_SUBTREES || depth + 1 == MAX_SERIAL_LEVELS;
        let mut next = Vec::new();
        for (wide, (children, len)) in expanded {
            for (slot, &child) in children[..len].iter().enumerate() {
                let aabb = tree.nodes()[child].aabb;
                let reference = if tree.becomes_leaf(child) {
                    push_leaf(tree, child, triangles, packets, order)
                } else if !last {
                    nodes.push(Node::empty());
                    next.push((child, nodes.len() - 1));
                    max_depth = max_depth.max(depth + 1);
                    (nodes.len() - 1) as ChildRef
                } else {
                    subtrees.push(Subtree {
                        binary: child,
                        depth: depth + 1,
                        parent: wide,
                        slot,
                    });
                    // Set by the caller, once the subtree's place is known.
                    0
                };
                nodes[wide].set_child(slot, aabb.min, aabb.max, reference);
            }
        }
        if last || next.is_empty() {
            break;
        }
        level = next;
    }
    (subtrees, max_depth)
}

/// Up to eight nodes under inner node `binary` that cover it: its two children, then
/// repeatedly the largest-area one that is not a leaf replaced by its two children. Returned
/// in an array with its length rather than in a vector: this runs once per wide node.
fn widest_children(tree: &BinaryTree, binary: usize) -> ([usize; 8], usize) {
    let nodes = tree.nodes();
    let node = &nodes[binary];
    let mut children = [0; 8];
    children[0] = node.first_index as usize;
    children[1] = node.first_index as usize + 1;
    let mut len = 2;
    while len < 8 {
        let mut widest = None;
        let mut widest_area = 0.0;
        for (i, &c) in children[..len].iter().enumerate() {
            if tree.becomes_leaf(c) {
                continue;
            }
            let area = nodes[c].aabb.half_area();
            // Keeps the last of equal areas, as `Iterator::max_by` does.
            if widest.is_none() || area.total_cmp(&widest_area).is_ge() {
                widest = Some(i);
                widest_area = area;
            }
        }
        let Some(i) = widest else { break };
        let split = &nodes[children[i]];
        children[i] = split.first_index as usize;
        children[len] = split.first_index as usize + 1;
        len += 1;
    }
    (children, len)
}

/// A leaf's triangles packed: one packet, or two.
struct LeafPackets {
    packets: [Packet; 2],
    count: usize,
}

impl LeafPackets {
    fn packets(&self) -> &[Packet] {
        &self.packets[..self.count]
    }

    /// The child reference of this leaf when its first packet is packet `first`.
    fn reference(&self, first: usize) -> ChildRef {
        let two = if self.count == 2 { TWO_PACKETS } else { 0 };
        LEAF | two | first as ChildRef
    }
}

/// Packets of ceil(n / 4) for a leaf of `n` triangles.
fn packets_for(triangles: usize) -> usize {
    triangles.div_ceil(PACKET_TRIANGLES)
}

/// Leaf `binary` of `tree` packed, its first triangle being triangle `first` in the world's
/// order, and its triangles' input indices (which go to the order from `first`).
fn leaf_contents(
    tree: &BinaryTree,
    binary: usize,
    triangles: &[Triangle],
    first: usize,
) -> (LeafPackets, LeafIndices) {
    let indices = tree.gather(binary);
    let mut members = [Triangle::default(); LEAF_TRIANGLES];
    for (member, &i) in members.iter_mut().zip(indices.as_slice()) {
        *member = triangles[i as usize];
    }
    let members = &members[..indices.as_slice().len()];
    let mut packets = [Packet::default(); 2];
    for (k, chunk) in members.chunks(PACKET_TRIANGLES).enumerate() {
        packets[k] = Packet::new((first + k * PACKET_TRIANGLES) as u32, chunk);
    }
    let count = packets_for(members.len());
    (LeafPackets { packets, count }, indices)
}

/// Appends leaf `binary` of `tree` to the ends of `packets` and `order`; returns its child
/// reference.
fn push_leaf(
    tree: &BinaryTree,
    binary: usize,
    triangles: &[Triangle],
    packets: &mut Vec<Packet>,
    order: &mut Vec<u32>,
) -> ChildRef {
    let (leaf, indices) = leaf_contents(tree, binary, triangles, order.len());
    order.extend_from_slice(indices.as_slice());
    packets.extend_from_slice(leaf.packets());
    leaf.reference(packets.len() - leaf.count)
}

/// Counts what collapsing the subtree under inner node `binary` produces, without making it.
fn subtree_size(tree: &BinaryTree, binary: usize) -> Size {
    let mut size = Size::default();
    let mut work = vec![(binary, 0)];
    while let Some((binary, depth)) = work.pop() {
        size.nodes += 1;
        size.depth = size.depth.max(depth);
        let (children, len) = widest_children(tree, binary);
        for &child in &children[..len] {
            if tree.becomes_leaf(child) {
                let triangles = tree.leaf_triangles(child);
                size.packets += packets_for(triangles);
                size.triangles += triangles;
            } else {
                work.push((child, depth + 1));
            }
        }
    }
    size
}

/// Collapses the subtree under inner node `binary` into `out`, whose runs are exactly its
/// `size` ([`subtree_size`]): packets and order entries contiguously from the start of their
/// runs, and each node once, numbered in the order it is reached (the root 0).
fn fill_subtree(
    tree: &BinaryTree,
    binary: usize,
    triangles: &[Triangle],
    out: Output,
    size: &Size,
) {
    let (mut next_node, mut next_packet, mut next_order) = (1, 0, 0);
    let mut work = vec![(binary, 0)];
    while let Some((binary, wide)) = work.pop() {
        let mut node = Node::empty();
        let (children, len) = widest_children(tree, binary);
        for (slot, &child) in children[..len].iter().enumerate() {
            let aabb = tree.nodes()[child].aabb;
            let reference = if tree.becomes_leaf(child) {
                let (leaf, indices) =
                    leaf_contents(tree, child, triangles, out.order_base + next_order);
                let reference = leaf.reference(out.packet_base + next_packet);
                let indices = indices.as_slice();
                out.order[next_order..next_order + indices.len()].copy_from_slice(indices);
                out.packets[next_packet..next_packet + leaf.count].copy_from_slice(leaf.packets());
                next_order += indices.len();
                next_packet += leaf.count;
                reference
            } else {
                work.push((child, next_node));
                next_node += 1;
                (out.node_base + next_node - 1) as ChildRef
            };
            node.set_child(slot, aabb.min, aabb.max, reference);
        }
        out.nodes[wide] = node;
    }
    debug_assert_eq!(
        (next_node, next_packet, next_order),
        (size.nodes, size.packets, size.triangles),
        "the count and the collapse of the subtree agree"
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accel::bvh8::tests::{layout, soup_bvh2};

    #[test]
    fn the_collapse_does_not_depend_on_the_thread_count() {
        let (bvh2, triangles) = soup_bvh2(3000, 7);
        let on = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build();
            let pool = pool.expect("a thread pool for the test");
            let tree = BinaryTree::with_its_leaves(&bvh2);
            let (bvh, order, parallel) = pool.install(|| Bvh8::collapse(&tree, &triangles));
            (layout(&bvh), order, parallel)
        };
        let one = on(1);
        assert!(
            one.2 >= PARALLEL_SUBTREES,
            "deep enough that subtrees are collapsed in parallel ({})",
            one.2
        );
        assert!(one == on(2) && one == on(3));
    }

    #[test]
    fn the_count_matches_the_collapse() {
        for count in [1, 2, 9, 40, 3000] {
            let (bvh2, triangles) = soup_bvh2(count, 3);
            let (bvh, order) = Bvh8::from_bvh2(&bvh2, &triangles);
            let tree = BinaryTree::with_its_leaves(&bvh2);
            if tree.becomes_leaf(0) {
                assert_eq!(
                    bvh.nodes.len(),
                    1,
                    "{count} triangles: one leaf under the root"
                );
                continue;
            }
            let size = subtree_size(&tree, 0);
            assert_eq!(
                (size.nodes, size.packets, size.triangles),
                (bvh.nodes.len(), bvh.packets.len(), order.len()),
                "{count} triangles"
            );
            assert_eq!(
                bvh.stack_size,
                7 * (size.depth + 1) + 1,
                "{count} triangles"
            );
            let placeholders = bvh.packets.iter().filter(|p| p.count == 0).count();
            assert_eq!(placeholders, 0, "{count} triangles: every packet written");
        }
    }
}
