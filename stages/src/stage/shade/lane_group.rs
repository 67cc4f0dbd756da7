//! Which queue entries the eight lanes of a lane kernel shade: eight consecutive ones, or
//! eight whose indices a stage has listed (the diffuse or the glass vertices of a wave
//! that mixes materials).

use crate::queue::{HitQueue, group_of_eight};
use crate::world::World;

/// The lanes of one group.
const LANES: usize = 8;

/// Which queue entries a group's eight lanes shade.
pub(crate) trait LaneGroup: Copy {
    /// How many lanes hold a vertex (1 to 8).
    fn live(self) -> usize;
    /// The queue index of lane `lane` (< [`Self::live`]).
    fn index(self, lane: usize) -> usize;
    /// `values` at each lane's index; lanes past [`Self::live`] repeat the last live one's.
    fn gather<T: Copy>(self, values: &[T]) -> [T; LANES];
}

/// Eight (or, at the queue's end, fewer) consecutive entries from `start`: loaded as one
/// slice of each array.
#[derive(Clone, Copy)]
pub(crate) struct Consecutive {
    /// The first entry's index.
    pub start: usize,
    /// How many entries from it (1 to 8).
    pub live: usize,
}

impl LaneGroup for Consecutive {
    #[inline(always)]
    fn live(self) -> usize {
        self.live
    }
    #[inline(always)]
    fn index(self, lane: usize) -> usize {
        self.start + lane
    }
    #[inline(always)]
    fn gather<T: Copy>(self, values: &[T]) -> [T; LANES] {
        group_of_eight(values, self.start, self.live)
    }
}

/// The (1 to 8) entries whose indices are listed.
#[derive(Clone, Copy)]
pub(crate) struct Listed<'a>(pub &'a [u32]);

impl LaneGroup for Listed<'_> {
    #[inline(always)]
    fn live(self) -> usize {
        self.0.len()
    }
    #[inline(always)]
    fn index(self, lane: usize) -> usize {
        self.0[lane] as usize
    }
    #[inline(always)]
    fn gather<T: Copy>(self, values: &[T]) -> [T; LANES] {
        let last = self.0.len() - 1;
        std::array::from_fn(|lane| values[self.0[lane.min(last)] as usize])
    }
}

/// The groups of eight (the last possibly fewer) of `listed`, in order, each handed out
/// after asking the cache for the triangle records of the group after it, which a large
/// mesh would miss.
#[inline(always)]
pub(crate) fn listed_groups<'a>(
    world: &'a World,
    hits: &'a HitQueue,
    listed: &'a [u32],
) -> impl Iterator<Item = Listed<'a>> {
    listed.chunks(LANES).enumerate().map(move |(k, group)| {
        let next = listed.get((k + 1) * LANES..listed.len().min((k + 2) * LANES));
        for &i in next.into_iter().flatten() {
            world.prefetch_hit(hits.triangle[i as usize]);
        }
        Listed(group)
    })
}
