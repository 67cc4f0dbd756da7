//! Software prefetch: asking the cache for data a kernel will read a little later, where
//! the hardware cannot guess the address (a BVH child, the triangle a queued hit names).

/// Tables above this many bytes do not stay in a core's L2 (2 MiB here) beside the queues,
/// so their reads are worth prefetching. Below it, prefetches only cost instructions: the
/// Cornell box lost 1.4 % to them (BENCHMARKS.md, "Prefetching the big mesh's nodes").
pub const WORTH_ABOVE_BYTES: usize = 1 << 20;

/// Asks the cache for the 64-byte lines that hold `items`. A hint only: it changes no value.
#[inline(always)]
pub fn prefetch_lines<T>(items: &[T]) {
    let first = items.as_ptr().cast::<i8>();
    for offset in (0..size_of_val(items)).step_by(64) {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: a prefetch cannot fault and reads nothing into the program; the address
        // lies inside the live slice `items`.
        unsafe {
            std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(
                first.wrapping_add(offset),
            );
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = first.wrapping_add(offset);
    }
}
