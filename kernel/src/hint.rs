//! A cache hint: start loading a slice element that will be read soon.

/// Asks for the cache line of `slice[i]` (an out-of-range `i` is ignored), without waiting for it.
///
/// On x86 (SSE, so every x86-64) this is `prefetcht0` through `safe_arch`: unlike a plain read it
/// retires at once, so a trial does not wait for lines requested for later trials and many misses
/// can be in flight. Elsewhere it does nothing. It never changes a result.
#[inline(always)]
pub(crate) fn prefetch<T>(slice: &[T], i: usize) {
    #[cfg(target_feature = "sse")]
    if let Some(x) = slice.get(i) {
        safe_arch::prefetch_t0(x);
    }
    #[cfg(not(target_feature = "sse"))]
    let _ = (slice, i);
}
