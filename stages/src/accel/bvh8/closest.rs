//! The closest-hit traversal as a state that makes one visit (a node's boxes or a leaf's
//! triangles) per step: run to its end for one ray ([`Bvh8::closest_hit`]), or taking
//! turns with other rays' ([`Bvh8::closest_hits`], [`in_turn`]).

use super::interleaved::{Stepwise, in_turn};
use super::{Bvh8, ChildRef, Entry, LEAF, LeafRay, SMALL_STACK, SlabRay, nearer};
use crate::accel::bvh8::traversal_stack::TraversalStack;
use glam::Vec3;
use obvhs::faststack::FastStack;

/// One ray's closest-hit traversal between visits.
pub(super) struct ClosestTraversal<S> {
    slab: SlabRay,
    ray: LeafRay,
    stack: S,
    best: Option<(f32, u32)>,
    t_best: f32,
    /// The child the next step visits; `None` once the traversal is over.
    next: Option<ChildRef>,
}

impl<S: FastStack<Entry>> ClosestTraversal<S> {
    /// The traversal of the ray from `origin` along `direction` within (0, `t_max`], before
    /// its first visit (the root).
    #[inline(always)]
    pub(super) fn new(stack: S, origin: Vec3, direction: Vec3, t_max: f32) -> Self {
        Self {
            slab: SlabRay::new(origin, direction),
            ray: LeafRay::new(origin.into(), direction.into()),
            stack,
            best: None,
            t_best: t_max,
            next: Some(0),
        }
    }

    /// Visits the next child: a leaf's triangles, or an inner node's boxes (pushing the
    /// children the ray enters but the nearest, which is visited next). Then picks the
    /// child after it and, with `AHEAD`, asks the cache for it. Returns whether the
    /// traversal goes on.
    #[inline(always)]
    pub(super) fn step<const AHEAD: bool>(&mut self, bvh: &Bvh8) -> bool {
        let Some(child) = self.next else {
            return false;
        };
        if child & LEAF != 0 {
            if let Some(hit) = bvh.leaf_closest(&self.ray, child, self.t_best)
                && nearer(hit, self.best)
            {
                self.t_best = hit.0;
                self.best = Some(hit);
            }
            self.next = None;
        } else {
            let node = &bvh.nodes[child as usize];
            let (hits, t_enter) = self.slab.test(node, 0.0, self.t_best);
            self.next = bvh.push_all_but_nearest(&mut self.stack, node, hits, t_enter);
        }
        if self.next.is_none() {
            self.next = self.pop();
        }
        match self.next {
            Some(next) => {
                if AHEAD {
                    bvh.prefetch_child(next);
                }
                true
            }
            None => false,
        }
    }

    /// Starts the traversal of another ray in place (a new one would copy the stack's
    /// uninitialised array).
    #[inline(always)]
    fn restart(&mut self, origin: Vec3, direction: Vec3, t_max: f32) {
        self.slab = SlabRay::new(origin, direction);
        self.ray = LeafRay::new(origin.into(), direction.into());
        self.stack.clear();
        self.best = None;
        self.t_best = t_max;
        self.next = Some(0);
    }

    /// The nearest stacked child whose box the ray enters before its best hit so far.
    #[inline(always)]
    fn pop(&mut self) -> Option<ChildRef> {
        while let Some(entry) = self.stack.pop() {
            if entry.t_enter <= self.t_best {
                return Some(entry.child);
            }
        }
        None
    }

    /// The closest hit found: (distance, triangle), or `None`. A hit at the ray's very
    /// origin is at +0: the division gives −0 or +0 by the signs of the triangle's edge
    /// functions, which [`crate::accel::all_triangles`] may see negated (its axes across the ray
    /// in another order); the two report the same distance either way.
    #[inline(always)]
    pub(super) fn best(&self) -> Option<(f32, u32)> {
        self.best.map(|(t, triangle)| (t + 0.0, triangle))
    }
}

impl<S: FastStack<Entry>> Stepwise for ClosestTraversal<S> {
    #[inline(always)]
    fn step_ahead(&mut self, bvh: &Bvh8) -> bool {
        self.step::<true>(bvh)
    }
}

impl Bvh8 {
    /// [`Self::closest_hit`] of each ray (`origins[i]`, `directions[i]`) within (0, ∞),
    /// handed to `hit(i, …)` as (distance, triangle) or `None`. Where the tree
    /// `Self::takes_turns`, the rays are traversed `in_turn`, which hides the loads of
    /// their nodes behind each other's visits; the hits are [`Self::closest_hit`]'s, bit for
    /// bit.
    pub fn closest_hits(
        &self,
        origins: &[Vec3],
        directions: &[Vec3],
        mut hit: impl FnMut(usize, Option<(f32, u32)>),
    ) {
        let n = origins.len().min(directions.len());
        if !self.takes_turns() {
            for i in 0..n {
                hit(
                    i,
                    self.closest_hit(origins[i], directions[i], f32::INFINITY),
                );
            }
            return;
        }
        in_turn(
            self,
            n,
            |i| {
                let stack = TraversalStack::<Entry, SMALL_STACK>::new();
                ClosestTraversal::new(stack, origins[i], directions[i], f32::INFINITY)
            },
            |t, i| t.restart(origins[i], directions[i], f32::INFINITY),
            |i, t| hit(i, t.best()),
        );
    }
}
