//! The structure-of-arrays queues the stages read and write.
//!
//! Each queue is declared once, in `soa_queue!` (below), so that its storage, its item type, the
//! move used by compaction and its per-item byte count cannot drift apart (the idea of
//! Cycles' `state_template.h`). A queue has a fixed capacity allocated once per worker;
//! `len` marks the live prefix. Stages index fields directly: a kernel touches only the
//! arrays it needs, which is the point of SoA.

use glam::{Vec2, Vec3};

/// The hit queue's triangle index of a ray that hit nothing.
pub const NO_HIT: u32 = u32::MAX;

/// Declares a fixed-capacity SoA queue and the item type pushed into it.
macro_rules! soa_queue {
    (
        $(#[$queue_meta:meta])*
        pub struct $queue:ident / $item:ident {
            $( $(#[$field_meta:meta])* pub $field:ident : $ty:ty ),* $(,)?
        }
    ) => {
        $(#[$queue_meta])*
        #[derive(Clone, Debug)]
        pub struct $queue {
            len: usize,
            $( $(#[$field_meta])* pub $field: Vec<$ty>, )*
        }

        #[doc = concat!("One element of a [`", stringify!($queue), "`], for pushing.")]
        #[derive(Clone, Copy, Debug, Default, PartialEq)]
        pub struct $item {
            $( $(#[$field_meta])* pub $field: $ty, )*
        }

        impl $queue {
            /// Bytes one item occupies across all of the queue's arrays.
            pub const ITEM_BYTES: usize = 0 $( + core::mem::size_of::<$ty>() )*;

            /// An empty queue able to hold `capacity` items without reallocating.
            pub fn with_capacity(capacity: usize) -> Self {
                Self { len: 0, $( $field: vec![<$ty>::default(); capacity], )* }
            }

            /// How many items the queue can hold.
            pub fn capacity(&self) -> usize {
                self.first_array_len()
            }

            fn first_array_len(&self) -> usize {
                [$( self.$field.len() ),*][0]
            }

            /// Number of live items.
            #[inline(always)]
            pub fn len(&self) -> usize {
                self.len
            }

            /// Whether no item is live.
            #[inline(always)]
            pub fn is_empty(&self) -> bool {
                self.len == 0
            }

            /// Drops every item (capacity is kept).
            #[inline(always)]
            pub fn clear(&mut self) {
                self.len = 0;
            }

            /// Declares the first `len` slots live; the caller has written them.
            ///
            /// # Panics
            /// If `len` exceeds the capacity: a sizing bug in the pipeline, not bad input.
            #[inline(always)]
            pub fn set_len(&mut self, len: usize) {
                assert!(len <= self.capacity(), "queue overflow: {len} > {}", self.capacity());
                self.len = len;
            }

            /// Appends an item.
            ///
            /// # Panics
            /// If the queue is full: each stage's output queue is sized to its input's
            /// capacity, so a full queue is a pipeline bug.
            #[inline(always)]
            pub fn push(&mut self, item: $item) {
                let i = self.len;
                $( self.$field[i] = item.$field; )*
                self.len = i + 1;
            }

            /// The item at index `i`.
            #[inline(always)]
            pub fn get(&self, i: usize) -> $item {
                $item { $( $field: self.$field[i], )* }
            }

            /// Overwrites the item at index `i` (which must be live).
            #[inline(always)]
            pub fn set(&mut self, i: usize, item: $item) {
                $( self.$field[i] = item.$field; )*
            }

            /// Copies item `from` over item `to` (used by compaction, `to <= from`).
            #[inline(always)]
            pub fn move_item(&mut self, from: usize, to: usize) {
                $( self.$field[to] = self.$field[from]; )*
            }
        }
    };
}

/// Items `start .. start + 8` of one of a queue's arrays, those past `live` (1 ..= 8)
/// repeating the last live one: for kernels that take eight items at a time into lanes. A
/// whole group is one copy, without a bounds check per lane.
#[inline(always)]
pub fn group_of_eight<T: Copy>(values: &[T], start: usize, live: usize) -> [T; 8] {
    match values[start..].first_chunk::<8>() {
        Some(whole) if live == 8 => *whole,
        _ => std::array::from_fn(|lane| values[start + lane.min(live - 1)]),
    }
}

/// How a fixed-size lane batch ([`soa_batch!`]) stores one field: a scalar as `[T; N]`, a
/// vector as one `[f32; N]` per coordinate, so that a lane kernel loads eight lanes of one
/// coordinate with one load.
pub trait Column: Copy {
    /// The storage of `N` values.
    type Of<const N: usize>;
    /// `N` zeros.
    fn zeros<const N: usize>() -> Self::Of<N>;
    /// Writes `value` at index `i`.
    fn store<const N: usize>(column: &mut Self::Of<N>, i: usize, value: Self);
    /// Reads the value at index `i`.
    fn load<const N: usize>(column: &Self::Of<N>, i: usize) -> Self;
}

impl Column for f32 {
    type Of<const N: usize> = [f32; N];
    fn zeros<const N: usize>() -> [f32; N] {
        [0.0; N]
    }
    #[inline(always)]
    fn store<const N: usize>(column: &mut [f32; N], i: usize, value: f32) {
        column[i] = value;
    }
    #[inline(always)]
    fn load<const N: usize>(column: &[f32; N], i: usize) -> f32 {
        column[i]
    }
}

impl Column for u32 {
    type Of<const N: usize> = [u32; N];
    fn zeros<const N: usize>() -> [u32; N] {
        [0; N]
    }
    #[inline(always)]
    fn store<const N: usize>(column: &mut [u32; N], i: usize, value: u32) {
        column[i] = value;
    }
    #[inline(always)]
    fn load<const N: usize>(column: &[u32; N], i: usize) -> u32 {
        column[i]
    }
}

impl Column for Vec2 {
    type Of<const N: usize> = [[f32; N]; 2];
    fn zeros<const N: usize>() -> [[f32; N]; 2] {
        [[0.0; N]; 2]
    }
    #[inline(always)]
    fn store<const N: usize>(column: &mut [[f32; N]; 2], i: usize, value: Vec2) {
        column[0][i] = value.x;
        column[1][i] = value.y;
    }
    #[inline(always)]
    fn load<const N: usize>(column: &[[f32; N]; 2], i: usize) -> Vec2 {
        Vec2::new(column[0][i], column[1][i])
    }
}

impl Column for Vec3 {
    type Of<const N: usize> = [[f32; N]; 3];
    fn zeros<const N: usize>() -> [[f32; N]; 3] {
        [[0.0; N]; 3]
    }
    #[inline(always)]
    fn store<const N: usize>(column: &mut [[f32; N]; 3], i: usize, value: Vec3) {
        for axis in 0..3 {
            column[axis][i] = value[axis];
        }
    }
    #[inline(always)]
    fn load<const N: usize>(column: &[[f32; N]; 3], i: usize) -> Vec3 {
        Vec3::new(column[0][i], column[1][i], column[2][i])
    }
}

/// Declares a fixed-capacity SoA lane batch and the item type pushed into it: the shade
/// stage's small L1-sized batches that a lane kernel flushes, as [`soa_queue!`] declares the
/// queues (one declaration, so the item and its columns cannot drift apart). The fields
/// stay private to the declaring module, whose kernel reads them column by column.
macro_rules! soa_batch {
    (
        $(#[$batch_meta:meta])*
        pub struct $batch:ident / $item:ident [$capacity:expr] {
            $( $(#[$field_meta:meta])* pub $field:ident : $ty:ty ),* $(,)?
        }
    ) => {
        #[doc = concat!("One element of a [`", stringify!($batch), "`], for pushing.")]
        #[derive(Clone, Copy, Debug)]
        pub struct $item {
            $( $(#[$field_meta])* pub $field: $ty, )*
        }

        $crate::queue::soa_batch! {
            $(#[$batch_meta])*
            pub struct $batch of $item [$capacity] { $( pub $field: $ty ),* }
        }
    };
    // The columns of an item type declared elsewhere (whose fields these must name).
    (
        $(#[$batch_meta:meta])*
        pub struct $batch:ident of $item:ident [$capacity:expr] {
            $( $(#[$field_meta:meta])* pub $field:ident : $ty:ty ),* $(,)?
        }
    ) => {
        $(#[$batch_meta])*
        pub struct $batch {
            len: usize,
            $( $field: <$ty as $crate::queue::Column>::Of<{ $capacity }>, )*
        }

        impl Default for $batch {
            fn default() -> Self {
                Self::new()
            }
        }

        impl $batch {
            /// An empty batch.
            pub fn new() -> Self {
                Self {
                    len: 0,
                    $( $field: <$ty as $crate::queue::Column>::zeros::<{ $capacity }>(), )*
                }
            }

            /// Whether the batch must be flushed before the next push.
            #[inline(always)]
            pub fn is_full(&self) -> bool {
                self.len == $capacity
            }

            /// Whether the batch holds no item.
            #[inline(always)]
            pub fn is_empty(&self) -> bool {
                self.len == 0
            }

            /// Drops every item.
            #[inline(always)]
            pub fn clear(&mut self) {
                self.len = 0;
            }

            /// Adds an item (the batch must not be full).
            #[inline(always)]
            pub fn push(&mut self, item: $item) {
                let i = self.len;
                $( <$ty as $crate::queue::Column>::store(&mut self.$field, i, item.$field); )*
                self.len = i + 1;
            }

            /// The item at index `i` (which must have been pushed since the last clear).
            #[inline(always)]
            pub fn get(&self, i: usize) -> $item {
                debug_assert!(i < self.len);
                $item { $( $field: <$ty as $crate::queue::Column>::load(&self.$field, i), )* }
            }
        }
    };
}
pub(crate) use soa_batch;

soa_queue! {
    /// The paths in flight: the ray each one traces next and what it carries.
    pub struct PathQueue / PathItem {
        /// Origin of the ray to trace next (already offset off its surface).
        pub origin: Vec3,
        /// Unit direction of the ray to trace next.
        pub direction: Vec3,
        /// Product of BSDF · cos / pdf (and 1/P_RR) along the path so far.
        pub throughput: Vec3,
        /// Product of η² over the refractions so far ([`crate::material::bsdf::BsdfSample::eta`]):
        /// Russian roulette judges `throughput` × this, which refraction leaves unchanged.
        pub eta_scale: f32,
        /// Density per solid angle of the BSDF sample that chose the current ray (0 after a
        /// delta bounce or for a camera ray): MIS weighs an emitter the ray hits with it.
        pub prev_pdf: f32,
        /// The path's counter-based random-number key (seed, pixel, sample).
        pub key: u64,
        /// Index of the path's entry in the batch's sample-radiance buffer, where the
        /// radiance it gathers accumulates (so that compaction never moves it).
        pub slot: u32,
        /// False once the path has ended (missed, or hit nothing to continue from).
        pub alive: bool,
    }
}

soa_queue! {
    /// Closest-hit results, one per path, index-aligned with the [`PathQueue`].
    pub struct HitQueue / HitItem {
        /// Distance along the ray to the hit (infinity for a miss).
        pub t: f32,
        /// Triangle index in the world's BVH order ([`crate::queue::NO_HIT`] for a miss).
        pub triangle: u32,
    }
}

soa_queue! {
    /// Paths whose ray left the scene, for the escape stage (which exists only when the
    /// scene has an environment).
    pub struct EscapedQueue / EscapedItem {
        /// Index of the path in the [`PathQueue`] of this wave.
        pub path: u32,
    }
}

soa_queue! {
    /// Shadow rays from next-event estimation, each carrying the contribution it adds to
    /// its path if nothing blocks it.
    pub struct ShadowQueue / ShadowItem {
        /// Origin, offset off the shading point.
        pub origin: Vec3,
        /// Unit direction towards the point sampled on the emitter.
        pub direction: Vec3,
        /// Distance to stop at, just short of the emitter.
        pub distance: f32,
        /// Radiance added to the path when the ray is unblocked.
        pub contribution: Vec3,
        /// The issuing path's slot in the batch's sample-radiance buffer.
        pub slot: u32,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn push_get_move_round_trip() {
        let mut q = ShadowQueue::with_capacity(4);
        assert_eq!(q.capacity(), 4);
        let a = ShadowItem {
            distance: 1.0,
            slot: 3,
            ..Default::default()
        };
        let b = ShadowItem {
            distance: 2.0,
            slot: 5,
            ..Default::default()
        };
        q.push(a);
        q.push(b);
        assert_eq!(q.len(), 2);
        assert_eq!(q.get(1), b);
        q.move_item(1, 0);
        assert_eq!(q.get(0), b);
    }

    #[test]
    fn item_bytes_count_every_array() {
        assert_eq!(HitQueue::ITEM_BYTES, 8);
        assert_eq!(ShadowQueue::ITEM_BYTES, 12 + 12 + 4 + 12 + 4);
        assert_eq!(PathQueue::ITEM_BYTES, 3 * 12 + 4 + 4 + 8 + 4 + 1);
    }
}
