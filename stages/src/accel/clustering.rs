//! The binary BVH every wavepath tree starts from: PLOC clustering (Meister and Bittner
//! 2018) exactly as obvhs's `PlocBuilder` does it, bit for bit, with one rule added so that
//! it always makes progress.
//!
//! PLOC sorts the primitives along a Morton curve, then in passes merges each pair of
//! clusters that are each other's cheapest neighbour (within a few places). Nothing bounds
//! how few pairs agree: where every box overlaps one point (triangles fanned around one
//! vertex, as the OBJ loader makes of a disc, a cone's cap or a polygon with many corners)
//! each pass merges about ten pairs, whatever the number of clusters, and the build is
//! quadratic (a 100,000-triangle fan took 4.4 s, a million-triangle sphere 0.3 s;
//! BENCHMARKS.md, "BVH build"). Here a pass in which fewer than one cluster in
//! [`STALLED_CLUSTERS_PER_PAIR`] finds its partner also merges the clusters left unpaired
//! two by two, neighbours along the curve, so the work is at most that many times the
//! number of primitives. On every scene measured no pass stalls, and the tree is obvhs's
//! (`tests` below).

use obvhs::aabb::Aabb;
use obvhs::bvh2::leaf_collapser::collapse;
use obvhs::bvh2::node::Bvh2Node;
use obvhs::bvh2::reinsertion::ReinsertionOptimizer;
use obvhs::bvh2::{Bvh2, DEFAULT_MAX_STACK_DEPTH};
use obvhs::cwbvh::CwBvh;
use obvhs::cwbvh::bvh2_to_cwbvh::bvh2_to_cwbvh;
use obvhs::ploc::morton::{morton_encode_u64_unorm, morton_encode_u128_unorm};
use obvhs::ploc::{PlocSearchDistance, SortPrecision};
use obvhs::{Boundable, BvhBuildParams};
use rayon::prelude::*;

/// A pass merging fewer pairs than one per this many clusters has stalled. Passes that do
/// not stall shrink the clusters by at least this fraction, so all passes together visit at
/// most this many clusters per primitive; on the scenes measured a pass merges a third to
/// a half of them, far from the threshold.
pub const STALLED_CLUSTERS_PER_PAIR: usize = 64;

/// Passes over fewer clusters than this run on one thread: dividing them costs more than
/// it saves.
const SERIAL_CLUSTERS: usize = 4096;

/// A binary BVH with one primitive per leaf, and what building it took.
pub struct Clustering {
    /// The tree, in obvhs's form (children after their parents, siblings side by side).
    pub bvh: Bvh2,
    /// Merge passes made.
    pub passes: usize,
    /// Passes that stalled and paired the unpaired clusters.
    pub stalled_passes: usize,
    /// Clusters looked at over all passes: the build's work.
    pub clusters_visited: usize,
}

/// The PLOC tree over `boxes` (one per primitive, in primitive order), with obvhs's
/// meaning of `search_distance`, `sort_precision` and `search_depth_threshold` (below that
/// many passes, each cluster only compares its two neighbours).
pub fn cluster<T: Boundable>(
    boxes: &[T],
    search_distance: PlocSearchDistance,
    sort_precision: SortPrecision,
    search_depth_threshold: usize,
) -> Clustering {
    let run = match search_distance {
        PlocSearchDistance::Minimum => cluster_within::<1, T>,
        PlocSearchDistance::VeryLow => cluster_within::<2, T>,
        PlocSearchDistance::Low => cluster_within::<6, T>,
        PlocSearchDistance::Medium => cluster_within::<14, T>,
        PlocSearchDistance::High => cluster_within::<24, T>,
        PlocSearchDistance::VeryHigh => cluster_within::<32, T>,
    };
    run(boxes, sort_precision, search_depth_threshold)
}

/// obvhs's binary BVH over `boxes` as its `build_bvh2` makes it with `params` (clustering,
/// reinsertion, leaf collapse, reinsertion), clustered by [`cluster`]. Pre-splits are not
/// supported.
pub fn binary_bvh<T: Boundable>(boxes: &[T], params: &BvhBuildParams) -> Bvh2 {
    debug_assert!(!params.pre_split, "pre-splits are not supported");
    let mut bvh = clustered(boxes, params);
    collapse(
        &mut bvh,
        params.max_prims_per_leaf.clamp(1, 255),
        params.collapse_traversal_cost,
    );
    let ratio =
        params.reinsertion_batch_ratio * params.post_collapse_reinsertion_batch_ratio_multiplier;
    ReinsertionOptimizer::default().run(&mut bvh, ratio, None);
    bvh
}

/// obvhs's compressed wide BVH over `boxes` as its `build_cwbvh` makes it with `params`,
/// clustered by [`cluster`]. Pre-splits are not supported.
pub fn compressed_wide_bvh<T: Boundable>(boxes: &[T], params: &BvhBuildParams) -> CwBvh {
    debug_assert!(!params.pre_split, "pre-splits are not supported");
    let bvh = clustered(boxes, params);
    bvh2_to_cwbvh(&bvh, params.max_prims_per_leaf.clamp(1, 3), true, false)
}

/// The tree of one primitive per leaf that obvhs's builders start from: [`cluster`], then
/// one round of reinsertion, as `params` asks.
pub fn clustered<T: Boundable>(boxes: &[T], params: &BvhBuildParams) -> Bvh2 {
    let clustering = cluster(
        boxes,
        params.ploc_search_distance,
        params.sort_precision,
        params.search_depth_threshold,
    );
    let mut bvh = clustering.bvh;
    let ratio = params.reinsertion_batch_ratio;
    if clustering.stalled_passes == 0 {
        ReinsertionOptimizer::default().run(&mut bvh, ratio, None);
        return bvh;
    }
    // obvhs's reinsertion sizes its search stack from `max_depth` (the passes made) and
    // panics when it is full; each of its rounds searches a fixed tree, but moving subtrees
    // can deepen it, and on a tree that stalled (a fan) it did past twice the passes. So
    // here the rounds run one by one (the same rounds: its default sequence), each
    // knowing the tree's real depth.
    let mut optimizer = ReinsertionOptimizer::default();
    for round in (1..32).step_by(2) {
        bvh.max_depth = DEFAULT_MAX_STACK_DEPTH.max(depth(&bvh) + 1);
        optimizer.run(&mut bvh, ratio, Some(vec![1.0 / round as f32]));
    }
    bvh.max_depth = DEFAULT_MAX_STACK_DEPTH.max(depth(&bvh) + 1);
    bvh
}

/// The number of nodes on the longest path from the root of `bvh` to a leaf.
fn depth(bvh: &Bvh2) -> usize {
    let mut deepest = 0;
    let mut stack = vec![(0usize, 1usize)];
    while let Some((index, level)) = stack.pop() {
        let node = &bvh.nodes[index];
        deepest = deepest.max(level);
        if node.prim_count == 0 {
            let first = node.first_index as usize;
            stack.extend([(first, level + 1), (first + 1, level + 1)]);
        }
    }
    deepest
}

/// [`cluster`] with each cluster searching `D` places either side for its partner.
fn cluster_within<const D: usize, T: Boundable>(
    boxes: &[T],
    sort_precision: SortPrecision,
    search_depth_threshold: usize,
) -> Clustering {
    let primitives = boxes.len();
    let mut bvh = Bvh2::zeroed(primitives);
    bvh.reset_for_reuse(primitives, Some((0..primitives as u32).collect()));
    let mut clustering = Clustering {
        bvh,
        passes: 0,
        stalled_passes: 0,
        clusters_visited: 0,
    };
    if primitives == 0 {
        return clustering;
    }
    let leaves: Vec<Bvh2Node> = boxes
        .par_iter()
        .enumerate()
        .map(|(index, bounded)| Bvh2Node::new(bounded.aabb(), 1, index as u32))
        .collect();
    let bounds = leaves
        .par_iter()
        .fold(Aabb::empty, |mut bounds, leaf| {
            bounds.extend(leaf.aabb().min);
            bounds.extend(leaf.aabb().max);
            bounds
        })
        .reduce(Aabb::empty, |a, b| a.union(&b));
    let mut current = along_morton_curve(&leaves, bounds, sort_precision);
    drop(leaves);

    let nodes = &mut clustering.bvh.nodes;
    let mut next = vec![Bvh2Node::default(); primitives];
    let mut partner = vec![0i8; primitives];
    let mut free = nodes.len();
    let mut count = primitives;
    while count > 1 {
        let partner = &mut partner[..count];
        let clusters = &current[..count];
        if D == 1 || clustering.passes < search_depth_threshold {
            cheaper_neighbours(clusters, partner);
        } else {
            cheapest_within::<D>(clusters, partner);
        }
        if pairs(partner) * STALLED_CLUSTERS_PER_PAIR < count {
            pair_the_unpaired(partner);
            clustering.stalled_passes += 1;
        }
        let mut kept = 0;
        for index in 0..count {
            let other = (index as isize + partner[index] as isize) as usize;
            if (other as isize + partner[other] as isize) as usize != index {
                next[kept] = clusters[index];
                kept += 1;
            } else if other < index {
                // The pair is merged at its second cluster, as obvhs does.
                free -= 2;
                let (left, right) = (clusters[index], clusters[other]);
                nodes[free] = left;
                nodes[free + 1] = right;
                next[kept] = Bvh2Node::new(left.aabb().union(right.aabb()), 0, free as u32);
                kept += 1;
            }
        }
        clustering.clusters_visited += count;
        clustering.passes += 1;
        std::mem::swap(&mut current, &mut next);
        count = kept;
    }
    debug_assert_eq!(free, 1);
    nodes[0] = current[0];
    clustering.bvh.max_depth = DEFAULT_MAX_STACK_DEPTH.max(clustering.passes + 1);
    clustering.bvh.children_are_ordered_after_parents = true;
    clustering
}

/// A 64-bit Morton code and the cluster it belongs to, laid out as obvhs sorts them (the
/// sort is unstable, so equal codes must meet the same algorithm on the same elements to
/// land in the same order).
#[derive(Clone, Copy)]
#[repr(C)]
struct Morton64 {
    code: u64,
    index: u64,
}

/// A 128-bit Morton code and its cluster, as [`Morton64`].
#[derive(Clone, Copy)]
#[repr(C)]
struct Morton128 {
    code: u128,
    index: u64,
    padding: u64,
}

/// `leaves` ordered along the Morton curve of their boxes' centres within `bounds`.
fn along_morton_curve(
    leaves: &[Bvh2Node],
    bounds: Aabb,
    precision: SortPrecision,
) -> Vec<Bvh2Node> {
    let scale = 1.0 / bounds.diagonal().as_dvec3();
    let offset = -bounds.min.as_dvec3() * scale;
    let unit = |leaf: &Bvh2Node| leaf.aabb().center().as_dvec3() * scale + offset;
    match precision {
        SortPrecision::U64 => {
            let mut codes: Vec<Morton64> = (leaves.par_iter().enumerate())
                .map(|(index, leaf)| Morton64 {
                    code: morton_encode_u64_unorm(unit(leaf)),
                    index: index as u64,
                })
                .collect();
            codes.par_sort_unstable_by_key(|morton| morton.code);
            codes.par_iter().map(|m| leaves[m.index as usize]).collect()
        }
        SortPrecision::U128 => {
            let mut codes: Vec<Morton128> = (leaves.par_iter().enumerate())
                .map(|(index, leaf)| Morton128 {
                    code: morton_encode_u128_unorm(unit(leaf)),
                    index: index as u64,
                    padding: 0,
                })
                .collect();
            codes.par_sort_unstable_by_key(|morton| morton.code);
            codes.par_iter().map(|m| leaves[m.index as usize]).collect()
        }
    }
}

/// The surface-area cost of merging clusters `a` and `b`.
fn merged_cost(a: &Bvh2Node, b: &Bvh2Node) -> f32 {
    a.aabb().union(b.aabb()).half_area()
}

/// Each cluster's partner as the cheaper of its two neighbours (the next one on a tie), as
/// an offset: −1 or +1.
fn cheaper_neighbours(clusters: &[Bvh2Node], partner: &mut [i8]) {
    let last = clusters.len() - 1;
    let choose = |(index, offset): (usize, &mut i8)| {
        *offset = if index == last {
            -1
        } else {
            let before = match index {
                0 => f32::INFINITY,
                _ => merged_cost(&clusters[index - 1], &clusters[index]),
            };
            let after = merged_cost(&clusters[index], &clusters[index + 1]);
            if before < after { -1 } else { 1 }
        };
    };
    if clusters.len() < SERIAL_CLUSTERS {
        partner.iter_mut().enumerate().for_each(choose);
    } else {
        (partner.par_iter_mut().enumerate())
            .with_min_len(SERIAL_CLUSTERS)
            .for_each(choose);
    }
}

/// Each cluster's partner as the cheapest merge within `D` places either side (the last
/// of equal costs, the order obvhs compares them in), as an offset. Each chunk of clusters
/// computes each pair's cost once, as obvhs's search cache does.
fn cheapest_within<const D: usize>(clusters: &[Bvh2Node], partner: &mut [i8]) {
    let count = clusters.len();
    let chunk = if count < SERIAL_CLUSTERS {
        count
    } else {
        SERIAL_CLUSTERS
    };
    let search = |(number, offsets): (usize, &mut [i8]), costs: &mut Vec<[f32; D]>| {
        let start = number * chunk;
        let first = start.saturating_sub(D);
        let end = start + offsets.len();
        // costs[k][d] is the cost of merging cluster first + k with cluster first + k + d + 1.
        costs.clear();
        costs.extend((first..end).map(|index| {
            let mut ahead = [f32::INFINITY; D];
            for (d, cost) in ahead.iter_mut().enumerate() {
                if let Some(other) = clusters.get(index + d + 1) {
                    *cost = merged_cost(&clusters[index], other);
                }
            }
            ahead
        }));
        for (index, offset) in (start..end).zip(offsets.iter_mut()) {
            let mut best = (index, f32::INFINITY);
            for other in index.saturating_sub(D)..index {
                let cost = costs[other - first][index - other - 1];
                if cost <= best.1 {
                    best = (other, cost);
                }
            }
            for (d, &cost) in costs[index - first].iter().enumerate() {
                if index + d + 1 < count && cost <= best.1 {
                    best = (index + d + 1, cost);
                }
            }
            *offset = (best.0 as isize - index as isize) as i8;
        }
    };
    if count < SERIAL_CLUSTERS {
        search((0, partner), &mut Vec::with_capacity(count + D));
    } else {
        (partner.par_chunks_mut(chunk).enumerate()).for_each_init(
            || Vec::with_capacity(chunk + D),
            |costs, job| search(job, costs),
        );
    }
}

/// Whether cluster `index` and the one it chose chose each other.
fn agrees(partner: &[i8], index: usize) -> bool {
    let other = (index as isize + partner[index] as isize) as usize;
    (other as isize + partner[other] as isize) as usize == index
}

/// The pairs of clusters that chose each other.
fn pairs(partner: &[i8]) -> usize {
    let agreed = (0..partner.len())
        .into_par_iter()
        .with_min_len(SERIAL_CLUSTERS);
    agreed.filter(|&index| agrees(partner, index)).count() / 2
}

/// Makes each two clusters that follow one another along the curve and found no partner
/// each other's partner.
fn pair_the_unpaired(partner: &mut [i8]) {
    let mut index = 0;
    while index + 1 < partner.len() {
        // Rewriting a pair of unpaired clusters cannot make a later cluster look paired: it
        // would have to have chosen one of these two, which now point at each other.
        if !agrees(partner, index) && !agrees(partner, index + 1) {
            partner[index] = 1;
            partner[index + 1] = -1;
            index += 2;
        } else {
            index += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::soup_triangles;
    use glam::Vec3A;
    use obvhs::ploc::PlocBuilder;
    use obvhs::triangle::Triangle;

    /// `count` triangles fanned around the origin, their far corners on a circle: a disc
    /// as the OBJ loader triangulates a polygon around a centre vertex.
    fn fan(count: usize) -> Vec<Triangle> {
        let rim = |index: usize| {
            let angle = std::f32::consts::TAU * (index % count) as f32 / count as f32;
            Vec3A::new(angle.cos(), angle.sin(), 0.0)
        };
        (0..count)
            .map(|index| Triangle {
                v0: Vec3A::ZERO,
                v1: rim(index),
                v2: rim(index + 1),
            })
            .collect()
    }

    /// `count` triangles fanned from the first corner of a `count + 2`-gon on a circle,
    /// as the OBJ loader triangulates one polygon: slivers that all share that corner.
    fn polygon(count: usize) -> Vec<Triangle> {
        let corner = |index: usize| {
            let angle = std::f32::consts::TAU * index as f32 / (count + 2) as f32;
            Vec3A::new(angle.cos(), angle.sin(), 0.0)
        };
        (1..=count)
            .map(|index| Triangle {
                v0: corner(0),
                v1: corner(index),
                v2: corner(index + 1),
            })
            .collect()
    }

    fn same_tree(ours: &Bvh2, theirs: &Bvh2) -> bool {
        let node = |n: &Bvh2Node| (n.aabb().min, n.aabb().max, n.prim_count, n.first_index);
        ours.nodes.len() == theirs.nodes.len()
            && ours
                .nodes
                .iter()
                .zip(&theirs.nodes)
                .all(|(a, b)| node(a) == node(b))
            && ours.primitive_indices == theirs.primitive_indices
            && ours.max_depth == theirs.max_depth
    }

    #[test]
    fn where_no_pass_stalls_the_tree_is_that_of_obvhs() {
        use PlocSearchDistance::*;
        for count in [1, 2, 3, 9, 40, 3000, 5000, 20_000] {
            let triangles = soup_triangles(count, 7);
            for search in [Minimum, VeryLow, Low, Medium, VeryHigh] {
                for threshold in [0, 2, 3] {
                    for precision in [SortPrecision::U64, SortPrecision::U128] {
                        let ours = cluster(&triangles, search, precision, threshold);
                        let theirs = PlocBuilder::with_capacity(count).build(
                            search,
                            &triangles,
                            (0..count as u32).collect(),
                            precision,
                            threshold,
                        );
                        let case =
                            format!("{count} triangles, {search:?}, {threshold}, {precision:?}");
                        assert_eq!(ours.stalled_passes, 0, "{case}");
                        assert!(same_tree(&ours.bvh, &theirs), "{case}");
                    }
                }
            }
        }
    }

    #[test]
    fn a_fan_around_one_vertex_costs_at_most_the_stall_bound_per_triangle() {
        let count = 20_000;
        let triangles = fan(count);
        let clustering = cluster(&triangles, PlocSearchDistance::Low, SortPrecision::U64, 3);
        assert!(
            clustering.stalled_passes > 0,
            "the fan no longer stalls PLOC"
        );
        assert!(
            clustering.clusters_visited <= STALLED_CLUSTERS_PER_PAIR * count,
            "{} clusters visited for {count} triangles",
            clustering.clusters_visited
        );
        // A valid tree: every triangle in exactly one leaf, each box holding its children.
        let bvh = &clustering.bvh;
        let mut seen = vec![false; count];
        let mut stack = vec![0usize];
        while let Some(index) = stack.pop() {
            let node = bvh.nodes[index];
            if node.prim_count > 0 {
                let primitive = bvh.primitive_indices[node.first_index as usize] as usize;
                assert!(!std::mem::replace(&mut seen[primitive], true));
                let bounds = triangles[primitive].aabb();
                assert_eq!(node.aabb().union(&bounds), *node.aabb());
            } else {
                for child in [node.first_index as usize, node.first_index as usize + 1] {
                    assert_eq!(node.aabb().union(bvh.nodes[child].aabb()), *node.aabb());
                    stack.push(child);
                }
            }
        }
        assert!(seen.iter().all(|&s| s));
    }

    #[test]
    fn a_polygon_fanned_from_one_corner_is_clustered_and_reinserted() {
        // Before the reinsertion rounds knew the tree's depth, obvhs's search stack
        // overflowed (a panic) on this tree.
        let triangles = polygon(200_000);
        let params = BvhBuildParams::fast_build();
        let bvh = clustered(&triangles, &params);
        assert!(depth(&bvh) < bvh.max_depth);
        let mut leaves: Vec<u32> = (bvh.nodes.iter().filter(|node| node.prim_count > 0))
            .map(|node| bvh.primitive_indices[node.first_index as usize])
            .collect();
        leaves.sort_unstable();
        assert!(leaves.iter().copied().eq(0..triangles.len() as u32));
    }
}
