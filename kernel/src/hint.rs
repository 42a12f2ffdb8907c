//! A cache hint: start loading a slice element that will be read soon.

/// Reads `slice[i]` for nothing but its cache line (an out-of-range `i` is ignored).
#[inline(always)]
pub(crate) fn prefetch<T: Copy>(slice: &[T], i: usize) {
    if let Some(x) = slice.get(i) {
        core::hint::black_box(*x);
    }
}
