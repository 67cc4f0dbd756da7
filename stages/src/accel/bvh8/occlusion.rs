//! The occlusion traversal as a state that makes one visit per step: run to its end for one
//! ray ([`Bvh8::occluded`]), or taking turns with other rays' ([`Bvh8::occluded_each`],
//! [`in_turn`]).

use super::interleaved::{Stepwise, in_turn};
use super::{Bvh8, ChildRef, LEAF, LeafRay, SMALL_STACK, SlabRay};
use crate::accel::bvh8::traversal_stack::TraversalStack;
use glam::Vec3;
use obvhs::faststack::FastStack;

/// One shadow ray's traversal between visits.
pub(super) struct OcclusionTraversal<S> {
    slab: SlabRay,
    ray: LeafRay,
    t_max: f32,
    /// Inner nodes still to visit.
    stack: S,
    /// When stepping `AHEAD`: the slots of the leaves of node `pending_node` that the
    /// next step tests first (bit i for slot i).
    pending_leaves: u32,
    pending_node: ChildRef,
    blocked: bool,
}

impl<S: FastStack<ChildRef>> OcclusionTraversal<S> {
    /// The traversal of the segment from `origin` along `direction` within (0, `t_max`],
    /// before its first visit (the root).
    #[inline(always)]
    pub(super) fn new(mut stack: S, origin: Vec3, direction: Vec3, t_max: f32) -> Self {
        stack.push(0);
        Self {
            slab: SlabRay::new(origin, direction),
            ray: LeafRay::new(origin.into(), direction.into()),
            t_max,
            stack,
            pending_leaves: 0,
            pending_node: 0,
            blocked: false,
        }
    }

    /// Starts another segment's traversal in place (a new one would copy the stack's
    /// uninitialised array).
    #[inline(always)]
    fn restart(&mut self, origin: Vec3, direction: Vec3, t_max: f32) {
        self.slab = SlabRay::new(origin, direction);
        self.ray = LeafRay::new(origin.into(), direction.into());
        self.t_max = t_max;
        self.stack.clear();
        self.stack.push(0);
        self.pending_leaves = 0;
        self.blocked = false;
    }

    /// Any hit ends the query, so a node's leaves are tested before any of its inner
    /// children is visited: alone (`AHEAD` false) as soon as the node's boxes are; taking
    /// turns (`AHEAD`), the leaves the ray enters are asked of the cache and tested all
    /// together at the start of the next step, which then visits the next stacked inner
    /// node. Inner children are asked of the cache when stacked, in trees worth it
    /// ([`Bvh8::prefetch_inner`]). Returns whether the traversal goes on.
    #[inline(always)]
    pub(super) fn step<const AHEAD: bool>(&mut self, bvh: &Bvh8) -> bool {
        if AHEAD && self.pending_leaves != 0 {
            let node = &bvh.nodes[self.pending_node as usize];
            let mut leaves = self.pending_leaves;
            self.pending_leaves = 0;
            while leaves != 0 {
                let child = node.children[leaves.trailing_zeros() as usize];
                leaves &= leaves - 1;
                if bvh.leaf_any(&self.ray, child, self.t_max) {
                    return self.block();
                }
            }
        }
        let Some(inner) = self.stack.pop() else {
            return false;
        };
        let node = &bvh.nodes[inner as usize];
        let (mut hits, _) = self.slab.test(node, 0.0, self.t_max);
        let mut leaves = 0;
        while hits != 0 {
            let slot = hits.trailing_zeros();
            hits &= hits - 1;
            let child = node.children[slot as usize];
            if child & LEAF == 0 {
                bvh.prefetch_inner(child);
                self.stack.push(child);
            } else if AHEAD {
                bvh.prefetch_child(child);
                leaves |= 1 << slot;
            } else if bvh.leaf_any(&self.ray, child, self.t_max) {
                return self.block();
            }
        }
        if AHEAD {
            self.pending_node = inner;
            self.pending_leaves = leaves;
        }
        self.pending_leaves != 0 || !self.stack.is_empty()
    }

    /// Ends the traversal with a blocker found; emptying the stack (the pending leaves
    /// are already taken) makes further steps return false.
    #[inline(always)]
    fn block(&mut self) -> bool {
        self.blocked = true;
        self.stack.clear();
        false
    }

    /// Whether the traversal found a blocker.
    #[inline(always)]
    pub(super) fn blocked(&self) -> bool {
        self.blocked
    }
}

impl<S: FastStack<ChildRef>> Stepwise for OcclusionTraversal<S> {
    #[inline(always)]
    fn step_ahead(&mut self, bvh: &Bvh8) -> bool {
        self.step::<true>(bvh)
    }
}

impl Bvh8 {
    /// [`Self::occluded`] of each segment (`origins[i]`, `directions[i]`, `t_max[i]`),
    /// handed to `blocked(i, …)`. Where the tree `Self::takes_turns`, the segments are
    /// traversed `in_turn`, which hides the loads of their nodes and leaves behind each
    /// other's visits.
    pub fn occluded_each(
        &self,
        origins: &[Vec3],
        directions: &[Vec3],
        t_max: &[f32],
        mut blocked: impl FnMut(usize, bool),
    ) {
        let n = origins.len().min(directions.len()).min(t_max.len());
        if !self.takes_turns() {
            for i in 0..n {
                blocked(i, self.occluded(origins[i], directions[i], t_max[i]));
            }
            return;
        }
        in_turn(
            self,
            n,
            |i| {
                let stack = TraversalStack::<ChildRef, SMALL_STACK>::new();
                OcclusionTraversal::new(stack, origins[i], directions[i], t_max[i])
            },
            |t, i| t.restart(origins[i], directions[i], t_max[i]),
            |i, t| blocked(i, t.blocked()),
        );
    }
}
