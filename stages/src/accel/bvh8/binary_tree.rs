//! obvhs's binary BVH as the collapse into [`Bvh8`](super::Bvh8) reads it: which nodes
//! become the wide BVH's leaves, and the triangles of each.
//!
//! The leaves are either the binary tree's own ([`BinaryTree::with_its_leaves`], for a tree
//! obvhs has collapsed already) or chosen here from a tree of one triangle per leaf, as
//! PLOC and reinsertion leave it ([`BinaryTree::with_sah_leaves`]), by exactly the rule of
//! obvhs's `leaf_collapser::collapse`: a node whose two children are leaves becomes one
//! when its triangles fit a leaf and the SAH says one box costs no more than two. Deciding
//! here, instead of letting obvhs rewrite its tree, skips that rewrite: on the
//! million-triangle mesh obvhs's collapse took 215–310 ms of a 0.9–1.1 s build (two cores of
//! a Skylake-SP), spent in an atomic counter per node, two prefix sums, a copy of
//! every node and index, and a recount of every parent; deciding takes one walk of the tree
//! that writes a byte per node. The wide BVH is the same, bit for bit (`tests` below).

use super::LEAF_TRIANGLES;
use obvhs::bvh2::Bvh2;
use obvhs::bvh2::node::Bvh2Node;
use std::sync::atomic::{AtomicU8, Ordering};

/// Levels of the tree decided as parallel tasks (2⁶ = 64 subtrees below them), enough for
/// work stealing to even out their sizes on a few cores.
const PARALLEL_LEVELS: u32 = 6;

/// A binary BVH and, for each of its nodes, how many triangles it holds if it becomes one
/// leaf of the wide BVH, or 0 if it does not.
pub(super) struct BinaryTree<'a> {
    bvh2: &'a Bvh2,
    /// Written once per node by the (parallel) decision, then only read; atomic so that the
    /// tasks can share the array without `unsafe` (a relaxed store is a plain store).
    leaf_triangles: Vec<AtomicU8>,
}

/// A wide leaf's triangles' input indices.
pub(super) struct LeafIndices {
    indices: [u32; LEAF_TRIANGLES],
    len: usize,
}

impl LeafIndices {
    /// The indices, in the leaf's order.
    pub(super) fn as_slice(&self) -> &[u32] {
        &self.indices[..self.len]
    }
}

impl<'a> BinaryTree<'a> {
    /// `bvh2` with its own leaves (each of at most [`LEAF_TRIANGLES`] triangles).
    pub(super) fn with_its_leaves(bvh2: &'a Bvh2) -> Self {
        let leaf_triangles = bvh2
            .nodes
            .iter()
            .map(|node| {
                debug_assert!(node.prim_count as usize <= LEAF_TRIANGLES);
                AtomicU8::new(node.prim_count as u8)
            })
            .collect();
        Self {
            bvh2,
            leaf_triangles,
        }
    }

    /// `bvh2` (leaves of one triangle each) with its leaves chosen as obvhs's SAH collapse
    /// would choose them for leaves of up to [`LEAF_TRIANGLES`] triangles and the given
    /// `traversal_cost` (obvhs's `collapse_traversal_cost`: a node visit's cost in triangle
    /// tests).
    pub(super) fn with_sah_leaves(bvh2: &'a Bvh2, traversal_cost: f32) -> Self {
        let nodes = bvh2.nodes.len();
        // obvhs leaves trees this small (or a single leaf) as they are.
        let small = nodes <= 2 * LEAF_TRIANGLES + 1
            || (!bvh2.primitive_indices.is_empty()
                && bvh2.primitive_indices.len() <= LEAF_TRIANGLES);
        if small || bvh2.nodes[0].is_leaf() {
            return Self::with_its_leaves(bvh2);
        }
        // Zeroed memory (collected in place: one zeroed allocation, no pass over it); the
        // walk then writes every node's entry, leaves included.
        let leaf_triangles = vec![0u8; nodes].into_iter().map(AtomicU8::new).collect();
        let tree = Self {
            bvh2,
            leaf_triangles,
        };
        tree.decide(0, PARALLEL_LEVELS, traversal_cost);
        tree
    }

    /// The binary tree's nodes.
    #[inline(always)]
    pub(super) fn nodes(&self) -> &'a [Bvh2Node] {
        &self.bvh2.nodes
    }

    /// Whether node `n` becomes one leaf of the wide BVH.
    #[inline(always)]
    pub(super) fn becomes_leaf(&self, n: usize) -> bool {
        self.leaf_triangles(n) > 0
    }

    /// How many triangles node `n` holds as a leaf of the wide BVH (0 if it is not one).
    #[inline(always)]
    pub(super) fn leaf_triangles(&self, n: usize) -> usize {
        usize::from(self.leaf_triangles[n].load(Ordering::Relaxed))
    }

    /// The input indices of leaf `n`'s triangles, left subtree first (the order in which
    /// obvhs's collapse stores them).
    pub(super) fn gather(&self, n: usize) -> LeafIndices {
        debug_assert!(self.becomes_leaf(n));
        let nodes = &self.bvh2.nodes;
        let mut out = LeafIndices {
            indices: [0; LEAF_TRIANGLES],
            len: 0,
        };
        // A subtree of at most eight triangles is at most eight levels deep, and its walk
        // holds at most one pending right child per level.
        let mut pending = [0usize; LEAF_TRIANGLES];
        let mut top = 1;
        pending[0] = n;
        while top > 0 {
            top -= 1;
            let node = &nodes[pending[top]];
            if node.is_leaf() {
                let start = node.first_index as usize;
                let indices = &self.bvh2.primitive_indices[start..start + node.prim_count as usize];
                out.indices[out.len..out.len + indices.len()].copy_from_slice(indices);
                out.len += indices.len();
            } else {
                pending[top] = node.first_index as usize + 1;
                pending[top + 1] = node.first_index as usize;
                top += 2;
            }
        }
        out
    }

    /// Decides the subtree under node `n`, its top `levels` levels as parallel tasks;
    /// returns `n`'s leaf triangles.
    fn decide(&self, n: usize, levels: u32, traversal_cost: f32) -> usize {
        let node = &self.bvh2.nodes[n];
        if levels == 0 || node.is_leaf() {
            return self.decide_serially(n, traversal_cost);
        }
        let left = node.first_index as usize;
        let (l, r) = rayon::join(
            || self.decide(left, levels - 1, traversal_cost),
            || self.decide(left + 1, levels - 1, traversal_cost),
        );
        self.merge(n, l, r, traversal_cost)
    }

    /// Decides the subtree under node `n` on this thread, children before parents (with a
    /// stack of its own rather than recursion: a degenerate tree can be as deep as it has
    /// triangles); returns `n`'s leaf triangles.
    fn decide_serially(&self, n: usize, traversal_cost: f32) -> usize {
        let nodes = &self.bvh2.nodes;
        let mut work = vec![(n, false)];
        while let Some((m, children_done)) = work.pop() {
            let node = &nodes[m];
            if node.is_leaf() {
                debug_assert!(node.prim_count as usize <= LEAF_TRIANGLES);
                self.leaf_triangles[m].store(node.prim_count as u8, Ordering::Relaxed);
                continue;
            }
            let left = node.first_index as usize;
            if children_done {
                let (l, r) = (self.leaf_triangles(left), self.leaf_triangles(left + 1));
                self.merge(m, l, r, traversal_cost);
            } else {
                work.extend([(m, true), (left + 1, false), (left, false)]);
            }
        }
        self.leaf_triangles(n)
    }

    /// Records whether inner node `n`, whose children hold `l` and `r` leaf triangles (0 for
    /// an inner child), becomes a leaf; returns its leaf triangles. The arithmetic is obvhs's,
    /// operation for operation, so that both decide alike.
    fn merge(&self, n: usize, l: usize, r: usize, traversal_cost: f32) -> usize {
        let nodes = &self.bvh2.nodes;
        let total = l + r;
        if l == 0 || r == 0 || total > LEAF_TRIANGLES {
            return 0;
        }
        let left = nodes[n].first_index as usize;
        let collapse_cost = nodes[n].aabb().half_area() * (total as f32 - traversal_cost);
        let base_cost = nodes[left].aabb().half_area() * l as f32
            + nodes[left + 1].aabb().half_area() * r as f32;
        if collapse_cost <= base_cost {
            self.leaf_triangles[n].store(total as u8, Ordering::Relaxed);
            total
        } else {
            0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::soup_triangles;
    use obvhs::BvhBuildParams;
    use obvhs::bvh2::leaf_collapser::collapse;
    use obvhs::bvh2::reinsertion::ReinsertionOptimizer;
    use obvhs::ploc::PlocBuilder;

    /// PLOC and reinsertion over `count` soup triangles, not collapsed.
    fn uncollapsed(count: usize, seed: u64) -> Bvh2 {
        let triangles = soup_triangles(count, seed);
        let params = BvhBuildParams::fast_build();
        let mut bvh2 = PlocBuilder::with_capacity(count).build(
            params.ploc_search_distance,
            &triangles,
            (0..count as u32).collect(),
            params.sort_precision,
            params.search_depth_threshold,
        );
        ReinsertionOptimizer::default().run(&mut bvh2, params.reinsertion_batch_ratio, None);
        bvh2
    }

    /// Each wide leaf's triangles, in order, listed by a walk from the root that stops at
    /// leaves.
    fn leaves_of(tree: &BinaryTree) -> Vec<Vec<u32>> {
        let mut leaves = Vec::new();
        let mut work = vec![0];
        while let Some(n) = work.pop() {
            if tree.becomes_leaf(n) {
                let leaf = tree.gather(n);
                assert_eq!(leaf.as_slice().len(), tree.leaf_triangles(n));
                leaves.push(leaf.as_slice().to_vec());
            } else {
                let left = tree.nodes()[n].first_index as usize;
                work.extend([left + 1, left]);
            }
        }
        leaves
    }

    #[test]
    fn the_sah_leaves_are_those_of_obvhs_collapse() {
        for (count, seed) in [(1, 1), (5, 2), (9, 3), (40, 4), (3000, 5), (20_000, 6)] {
            for cost in [0.5, 2.0, 3.0] {
                let bvh2 = uncollapsed(count, seed);
                let mut collapsed = bvh2.clone();
                collapse(&mut collapsed, LEAF_TRIANGLES as u32, cost);
                let ours = leaves_of(&BinaryTree::with_sah_leaves(&bvh2, cost));
                let theirs = leaves_of(&BinaryTree::with_its_leaves(&collapsed));
                assert_eq!(ours, theirs, "{count} triangles, traversal cost {cost}");
                if count >= 3000 && cost >= 2.0 {
                    assert!(
                        ours.iter().any(|leaf| leaf.len() > 4),
                        "{count} triangles, traversal cost {cost}: some leaves merged past one packet"
                    );
                }
            }
        }
    }

    #[test]
    fn the_decision_does_not_depend_on_the_thread_count() {
        let bvh2 = uncollapsed(20_000, 7);
        let on = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build();
            let pool = pool.expect("a thread pool for the test");
            pool.install(|| leaves_of(&BinaryTree::with_sah_leaves(&bvh2, 2.0)))
        };
        let one = on(1);
        assert!(one == on(2) && one == on(3));
    }
}
