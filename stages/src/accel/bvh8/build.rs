//! The BVH8 built from scratch: PLOC ([`clustered`]) and obvhs's reinsertion make the
//! binary tree, whose leaves are then chosen and collapsed here
//! ([`Bvh8::from_uncollapsed_bvh2`]).

use super::Bvh8;
use crate::accel::clustering::clustered;
use obvhs::triangle::Triangle;
use obvhs::{Boundable, BvhBuildParams};

impl Bvh8 {
    /// The BVH8 over `triangles` (in their input order), whose boxes as the traversal must
    /// see them are `boxes` (one per triangle): what obvhs's `build_bvh2` with `params`
    /// followed by [`Self::from_bvh2`] makes, bit for bit, without obvhs's leaf collapse
    /// rewriting the binary tree first. `params.max_prims_per_leaf` is
    /// [`LEAF_TRIANGLES`](super::LEAF_TRIANGLES) whatever it says; pre-splits and the
    /// reinsertion pass after the collapse are not supported (`params` must ask for neither).
    /// Returns the BVH and the order in which the world must store its triangles (as
    /// [`Self::from_bvh2`]).
    pub fn build<T: Boundable>(
        boxes: &[T],
        triangles: &[Triangle],
        params: &BvhBuildParams,
    ) -> (Self, Vec<u32>) {
        debug_assert_eq!(boxes.len(), triangles.len());
        debug_assert!(
            !params.pre_split && params.post_collapse_reinsertion_batch_ratio_multiplier == 0.0,
            "pre-splits and post-collapse reinsertion are not supported"
        );
        let binary = clustered(boxes, params);
        Self::from_uncollapsed_bvh2(&binary, triangles, params.collapse_traversal_cost)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accel::bvh8::LEAF_TRIANGLES;
    use crate::accel::bvh8::tests::layout;
    use crate::test_support::soup_triangles;
    use obvhs::bvh2::builder::build_bvh2;

    #[test]
    fn the_build_is_that_of_obvhs_build_and_collapse() {
        for count in [1, 2, 9, 17, 40, 3000, 20_000] {
            for cost in [2.0, 3.0] {
                let triangles = soup_triangles(count, 13);
                let params = BvhBuildParams {
                    collapse_traversal_cost: cost,
                    max_prims_per_leaf: LEAF_TRIANGLES as u32,
                    ..BvhBuildParams::fast_build()
                };
                let (ours, our_order) = Bvh8::build(&triangles, &triangles, &params);
                let mut time = std::time::Duration::ZERO;
                let binary = build_bvh2(&triangles, params, &mut time);
                let (theirs, their_order) = Bvh8::from_bvh2(&binary, &triangles);
                assert!(
                    layout(&ours) == layout(&theirs) && our_order == their_order,
                    "{count} triangles, traversal cost {cost}"
                );
                assert_eq!(ours.stack_size, theirs.stack_size);
            }
        }
    }
}
