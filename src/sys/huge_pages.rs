//! The program's allocator: the system's for small blocks, and for large ones anonymous
//! mappings that Linux backs with transparent huge pages.
//!
//! Loading and building a million-triangle scene touches about 420 MB of fresh memory (the
//! OBJ parser's arrays, the world's, obvhs's PLOC buffers, the BVH8), and with 4 KiB pages
//! each of its ~230 000 first touches is a page fault: a fifth of the CPU time of `wavepath
//! rays` on the big mesh went to them (`perf`, BENCHMARKS.md, "Huge pages"). Where the
//! kernel's `transparent_hugepage/enabled` is `madvise` (a common default, and the benchmark
//! machine's), memory gets 2 MiB pages only where the program asks, by `madvise
//! (MADV_HUGEPAGE)`; glibc asks only under `GLIBC_TUNABLES=glibc.malloc.hugetlb=1`, which a
//! program cannot set for itself. Advising the blocks glibc returns is not enough: glibc has
//! written its header into the first 2 MiB of each before the advice can come, so that
//! stretch stays in small pages (82 000 faults where glibc's own tunable leaves 22 000). So
//! blocks of at least [`HUGE_PAGE`] bytes are mapped here, 2 MiB-aligned, in whole huge pages
//! and advised before anything touches them, as glibc's tunable maps them; growth moves them
//! with `mremap`, which keeps their pages and their advice. Everything else, and every system
//! other than Linux, is the system allocator's.

use std::alloc::{GlobalAlloc, Layout, System};

/// Size of a transparent huge page on x86-64 (and on aarch64 with 4 KiB pages): blocks at
/// least this large are mapped on their own, in whole huge pages.
pub const HUGE_PAGE: usize = 2 << 20;

/// The system allocator, with large blocks on transparent huge pages.
pub struct HugePageAllocator;

/// Whether blocks of `layout` are mapped here rather than by the system allocator. Decided
/// by the layout alone, so that `dealloc` and `realloc` know where a block came from.
fn is_large(layout: Layout) -> bool {
    cfg!(target_os = "linux") && layout.size() >= HUGE_PAGE && layout.align() <= HUGE_PAGE
}

// SAFETY: small blocks are `System`'s, which upholds `GlobalAlloc`'s contract; large ones are
// private anonymous mappings of at least the layout's size, aligned to 2 MiB (at least the
// layout's alignment, `is_large`), owned by the block until `dealloc` unmaps them, and zeroed
// by the kernel. `realloc` keeps the first min(old, new) bytes: `mremap` moves pages, and a
// change between the two kinds copies them.
unsafe impl GlobalAlloc for HugePageAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if is_large(layout) {
            mapping::map(layout.size())
        } else {
            // SAFETY: the caller's contract for `alloc` is `System.alloc`'s.
            unsafe { System.alloc(layout) }
        }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        if is_large(layout) {
            // Fresh anonymous memory reads as zeros.
            mapping::map(layout.size())
        } else {
            // SAFETY: as for `alloc`.
            unsafe { System.alloc_zeroed(layout) }
        }
    }

    unsafe fn dealloc(&self, block: *mut u8, layout: Layout) {
        if is_large(layout) {
            // SAFETY: `block` was mapped by `map` (or moved by `remap`) for `layout.size()`.
            unsafe { mapping::unmap(block, layout.size()) }
        } else {
            // SAFETY: `block` came from `System` with `layout`.
            unsafe { System.dealloc(block, layout) }
        }
    }

    unsafe fn realloc(&self, block: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // SAFETY: the caller guarantees a valid layout for `new_size` with the same alignment.
        let new_layout = unsafe { Layout::from_size_align_unchecked(new_size, layout.align()) };
        match (is_large(layout), is_large(new_layout)) {
            // SAFETY: `block` came from `System` with `layout`.
            (false, false) => unsafe { System.realloc(block, layout, new_size) },
            // SAFETY: `block` is a mapping of `layout.size()` bytes.
            (true, true) => unsafe { mapping::remap(block, layout.size(), new_size) },
            (was_large, _) => {
                // SAFETY: `new_layout` is valid and not zero-sized (`realloc`'s contract).
                let moved = unsafe { self.alloc(new_layout) };
                if !moved.is_null() {
                    // SAFETY: both blocks hold at least min(old, new) bytes and are distinct;
                    // the old one is freed as it was allocated.
                    unsafe {
                        std::ptr::copy_nonoverlapping(block, moved, layout.size().min(new_size));
                        if was_large {
                            mapping::unmap(block, layout.size());
                        } else {
                            System.dealloc(block, layout);
                        }
                    }
                }
                moved
            }
        }
    }
}

/// Large blocks as anonymous mappings in whole, advised huge pages.
#[cfg(target_os = "linux")]
mod mapping {
    use super::HUGE_PAGE;
    use libc::{
        MADV_HUGEPAGE, MAP_ANONYMOUS, MAP_FAILED, MAP_PRIVATE, MREMAP_FIXED, MREMAP_MAYMOVE,
        PROT_READ, PROT_WRITE, c_void,
    };

    /// Bytes mapped for a block of `size` bytes: whole huge pages.
    fn mapped(size: usize) -> usize {
        size.next_multiple_of(HUGE_PAGE)
    }

    /// A fresh, zeroed, 2 MiB-aligned mapping for `size` bytes, advised for huge pages before
    /// anything touches it; null if the address space is exhausted.
    pub(super) fn map(size: usize) -> *mut u8 {
        let len = mapped(size);
        // One huge page more than needed, so that an aligned stretch lies inside; the rest is
        // given back.
        let Some(reserve) = len.checked_add(HUGE_PAGE) else {
            return std::ptr::null_mut();
        };
        // SAFETY: a new private anonymous mapping, at an address of the kernel's choosing.
        let raw = unsafe {
            libc::mmap(
                std::ptr::null_mut(),
                reserve,
                PROT_READ | PROT_WRITE,
                MAP_PRIVATE | MAP_ANONYMOUS,
                -1,
                0,
            )
        };
        if raw == MAP_FAILED {
            return std::ptr::null_mut();
        }
        let raw = raw as usize;
        let start = raw.next_multiple_of(HUGE_PAGE);
        let end = start + len;
        // SAFETY: the two trimmed stretches are inside the mapping just made and outside the
        // block, and nothing refers to them.
        unsafe {
            if start > raw {
                libc::munmap(raw as *mut c_void, start - raw);
            }
            if raw + reserve > end {
                libc::munmap(end as *mut c_void, raw + reserve - end);
            }
            // A hint: where it fails (THP compiled out) the block is in small pages.
            libc::madvise(start as *mut c_void, len, MADV_HUGEPAGE);
        }
        start as *mut u8
    }

    /// Gives back the mapping of a block of `size` bytes.
    ///
    /// # Safety
    /// `block` must be a block of `size` bytes from [`map`] or [`remap`], not used after.
    pub(super) unsafe fn unmap(block: *mut u8, size: usize) {
        // SAFETY: the block's whole mapping, which the caller gives up.
        unsafe { libc::munmap(block as *mut c_void, mapped(size)) };
    }

    /// The block of `old` bytes at `block` resized to `new` bytes, its contents kept: in place
    /// where the mapping can shrink or grow there, else moved (pages, not bytes) to a fresh
    /// aligned stretch, so that its huge pages stay whole. Null, with the block untouched, if
    /// the address space is exhausted.
    ///
    /// # Safety
    /// `block` must be a block of `old` bytes from [`map`] or [`remap`]; on success it must
    /// not be used after (the returned one replaces it).
    pub(super) unsafe fn remap(block: *mut u8, old: usize, new: usize) -> *mut u8 {
        let (old_len, new_len) = (mapped(old), mapped(new));
        let address = block as *mut c_void;
        if new_len <= old_len {
            if new_len < old_len {
                // SAFETY: the block's tail beyond its new size, which no one refers to.
                unsafe { libc::munmap(block.add(new_len) as *mut c_void, old_len - new_len) };
            }
            return block;
        }
        // SAFETY: grows the block's own mapping where the address space after it is free;
        // otherwise fails and leaves it as it was. The grown stretch inherits its advice.
        if unsafe { libc::mremap(address, old_len, new_len, 0) } != MAP_FAILED {
            return block;
        }
        // SAFETY: as the caller's.
        unsafe { move_grown(block, old, new) }
    }

    /// [`remap`]'s growth where the block cannot grow in place: its pages moved to a fresh
    /// aligned mapping of `new` bytes.
    ///
    /// # Safety
    /// As for [`remap`], with `new` > `old`.
    pub(super) unsafe fn move_grown(block: *mut u8, old: usize, new: usize) -> *mut u8 {
        let (old_len, new_len) = (mapped(old), mapped(new));
        let address = block as *mut c_void;
        let target = map(new);
        if target.is_null() {
            return std::ptr::null_mut();
        }
        // SAFETY: moves the block's pages onto the fresh mapping `target`, which it replaces
        // (MREMAP_FIXED); the old addresses are unmapped and the caller drops them.
        let moved = unsafe {
            libc::mremap(
                address,
                old_len,
                new_len,
                MREMAP_MAYMOVE | MREMAP_FIXED,
                target as *mut c_void,
            )
        };
        if moved == MAP_FAILED {
            // SAFETY: `target` is the fresh mapping made above, unused.
            unsafe { unmap(target, new) };
            return std::ptr::null_mut();
        }
        moved as *mut u8
    }
}

/// Elsewhere than Linux no block is large ([`is_large`]): never called.
#[cfg(not(target_os = "linux"))]
mod mapping {
    pub(super) fn map(_size: usize) -> *mut u8 {
        std::ptr::null_mut()
    }
    pub(super) unsafe fn unmap(_block: *mut u8, _size: usize) {}
    pub(super) unsafe fn remap(_block: *mut u8, _old: usize, _new: usize) -> *mut u8 {
        std::ptr::null_mut()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Fills `size` bytes at `block` with a pattern of `seed`.
    unsafe fn fill(block: *mut u8, size: usize, seed: u8) {
        // SAFETY: the caller's block holds `size` bytes.
        let bytes = unsafe { std::slice::from_raw_parts_mut(block, size) };
        bytes
            .iter_mut()
            .enumerate()
            .for_each(|(i, b)| *b = (i as u8) ^ seed);
    }

    /// Whether the first `size` bytes at `block` hold the pattern of `seed`.
    unsafe fn holds(block: *const u8, size: usize, seed: u8) -> bool {
        // SAFETY: the caller's block holds at least `size` bytes.
        let bytes = unsafe { std::slice::from_raw_parts(block, size) };
        bytes
            .iter()
            .enumerate()
            .all(|(i, &b)| b == (i as u8) ^ seed)
    }

    /// Whether the `size` bytes at `block` are all zero.
    unsafe fn zeroed(block: *const u8, size: usize) -> bool {
        // SAFETY: the caller's block holds at least `size` bytes.
        unsafe { std::slice::from_raw_parts(block, size) }
            .iter()
            .all(|&b| b == 0)
    }

    #[test]
    fn a_block_keeps_its_bytes_through_every_kind_of_resize() {
        // Small to small, small to large, large to larger (in place or moved: another large
        // block is mapped after each resize, so that the next growth may have to move), large
        // to smaller large, large to small.
        let sizes = [
            1,
            4096,
            HUGE_PAGE - 1,
            HUGE_PAGE,
            3 * HUGE_PAGE + 17,
            9 * HUGE_PAGE,
        ];
        let sizes = sizes
            .into_iter()
            .chain([2 * HUGE_PAGE + 5, HUGE_PAGE, 100, 7]);
        let align = 64;
        let mut neighbours = Vec::new();
        // SAFETY: every layout is valid and not zero-sized; each block is used only while it
        // is live and freed once, with the layout it has then.
        unsafe {
            let first = Layout::from_size_align(1, align).expect("a valid layout");
            let mut block = HugePageAllocator.alloc_zeroed(first);
            assert!(!block.is_null());
            assert!(zeroed(block, 1), "zeroed");
            let mut size = 1;
            fill(block, size, 0x5a);
            for new_size in sizes.skip(1) {
                let layout = Layout::from_size_align(size, align).expect("a valid layout");
                block = HugePageAllocator.realloc(block, layout, new_size);
                assert!(!block.is_null(), "{size} -> {new_size} bytes");
                assert_eq!(block as usize % align, 0, "{new_size} bytes aligned");
                assert!(
                    holds(block, size.min(new_size), 0x5a),
                    "{size} -> {new_size} bytes: contents kept"
                );
                if is_large(Layout::from_size_align(new_size, align).expect("a valid layout")) {
                    assert_eq!(
                        block as usize % HUGE_PAGE,
                        0,
                        "{new_size} bytes on huge pages"
                    );
                }
                size = new_size;
                fill(block, size, 0x5a);
                let neighbour = Layout::from_size_align(HUGE_PAGE, align).expect("a valid layout");
                let other = HugePageAllocator.alloc_zeroed(neighbour);
                assert!(
                    !other.is_null() && zeroed(other, HUGE_PAGE),
                    "a zeroed neighbour"
                );
                fill(other, HUGE_PAGE, 0xa5);
                neighbours.push(other);
            }
            for &other in &neighbours {
                assert!(
                    holds(other, HUGE_PAGE, 0xa5),
                    "neighbours untouched by the resizes"
                );
                let neighbour = Layout::from_size_align(HUGE_PAGE, align).expect("a valid layout");
                HugePageAllocator.dealloc(other, neighbour);
            }
            let last = Layout::from_size_align(size, align).expect("a valid layout");
            HugePageAllocator.dealloc(block, last);
        }
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn a_moved_block_keeps_its_bytes_and_its_alignment() {
        let (old, new) = (HUGE_PAGE + 3, 5 * HUGE_PAGE);
        // SAFETY: the block is mapped for `old` bytes, moved once and freed at its new size.
        unsafe {
            let block = mapping::map(old);
            assert!(!block.is_null());
            fill(block, old, 0x3c);
            let moved = mapping::move_grown(block, old, new);
            assert!(!moved.is_null());
            assert_ne!(moved, block, "moved elsewhere");
            assert_eq!(moved as usize % HUGE_PAGE, 0, "aligned");
            assert!(holds(moved, old, 0x3c), "contents kept");
            assert!(zeroed(
                moved.add(old.next_multiple_of(HUGE_PAGE)),
                new - 2 * HUGE_PAGE
            ));
            fill(moved, new, 0x3c);
            mapping::unmap(moved, new);
        }
    }
}
