//! A fixed-capacity stack for BVH traversal that costs nothing to create.
//!
//! A traversal starts once per ray, and most rays push only a few entries. obvhs's
//! `StackStack` default-initialises its whole array at every start, 512 bytes for 64
//! entries. This one leaves its slots uninitialised until pushed: 3.15 against 3.04 M
//! paths/s on the Cornell box (medians of 5 interleaved rounds, faster in 4 of them;
//! BENCHMARKS.md, "BVH8 and the traversal").

use obvhs::faststack::FastStack;
use std::mem::MaybeUninit;

/// A stack of at most `N` entries, on the call stack.
pub struct TraversalStack<T: Copy, const N: usize> {
    data: [MaybeUninit<T>; N],
    len: usize,
}

impl<T: Copy, const N: usize> TraversalStack<T, N> {
    /// An empty stack; no slot is written.
    #[inline(always)]
    pub fn new() -> Self {
        Self {
            data: [const { MaybeUninit::uninit() }; N],
            len: 0,
        }
    }
}

impl<T: Copy, const N: usize> Default for TraversalStack<T, N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: Copy + Default, const N: usize> FastStack<T> for TraversalStack<T, N> {
    /// Pushes `v`. The caller sizes `N` for the tree (see `Bvh8::stack_size`); pushing onto
    /// a full stack panics on the bounds check rather than overwrite anything.
    #[inline(always)]
    fn push(&mut self, v: T) {
        self.data[self.len] = MaybeUninit::new(v);
        self.len += 1;
    }

    #[inline(always)]
    fn pop_fast(&mut self) -> T {
        self.pop().unwrap_or_default()
    }

    #[inline(always)]
    fn pop(&mut self) -> Option<T> {
        if self.len == 0 {
            return None;
        }
        self.len -= 1;
        // SAFETY: slots 0..len (before the decrement) were each written by `push`, and
        // `pop` is the only thing that lowers `len`, so slot `len` holds a pushed value.
        Some(unsafe { self.data[self.len].assume_init() })
    }

    #[inline(always)]
    fn len(&self) -> usize {
        self.len
    }

    #[inline(always)]
    fn is_empty(&self) -> bool {
        self.len == 0
    }

    #[inline(always)]
    fn clear(&mut self) {
        self.len = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pops_what_was_pushed_in_reverse_order() {
        let mut s = TraversalStack::<u32, 4>::new();
        assert!(s.is_empty());
        for v in [3, 1, 4] {
            s.push(v);
        }
        assert_eq!(s.len(), 3);
        assert_eq!(s.pop(), Some(4));
        s.push(9);
        assert_eq!(
            [s.pop(), s.pop(), s.pop(), s.pop()],
            [Some(9), Some(1), Some(3), None]
        );
        assert_eq!(s.pop_fast(), 0);
    }

    #[test]
    #[should_panic]
    fn pushing_onto_a_full_stack_panics_instead_of_overwriting() {
        let mut s = TraversalStack::<u32, 2>::new();
        for v in 0..3 {
            s.push(v);
        }
    }
}
