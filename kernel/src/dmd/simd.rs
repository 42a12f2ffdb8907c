//! Packed IEEE square roots and divisions for the DMD hot loops, through `safe_arch` (safe
//! wrappers of `core::arch`, chosen by `#[cfg(target_feature)]`, so the kernel needs no `unsafe`).
//!
//! [`W`] lanes: four (one AVX register, `vsqrtpd`/`vdivpd` on ymm) where the build has AVX2, else
//! two (`sqrtpd`/`divpd`, SSE2, the baseline of every x86-64). Everywhere else, and with
//! `--cfg tapsim_scalar` (to test this path on x86), lane by lane through `libm::sqrt` and `/`.
//! The intrinsics are encoded for the build's features: a `-C target-cpu=native` build gets VEX
//! forms only, never a legacy-SSE `sqrtsd` among VEX code (which on Intel pays an SSE/AVX
//! transition on each one; `libm::sqrt` with its `arch` feature is such an `asm!` `sqrtsd`).
//!
//! Same bits on every path: IEEE 754 square root and division are correctly rounded, in every
//! lane of a packed instruction as in a scalar one and in `libm::sqrt`.

#[cfg(all(target_arch = "x86_64", target_feature = "sse2", not(tapsim_scalar)))]
use safe_arch::{div_m128d, get_f64_from_m128d_s, m128d, set_m128d_s, sqrt_m128d, sqrt_m128d_s};
#[cfg(all(target_arch = "x86_64", target_feature = "avx2", not(tapsim_scalar)))]
use safe_arch::{div_m256d, m256d, sqrt_m256d};

/// Lanes of the batched contact law: 4 with AVX2, else 2.
#[cfg(all(target_arch = "x86_64", target_feature = "avx2", not(tapsim_scalar)))]
pub(crate) const W: usize = 4;
/// Lanes of the batched contact law: 4 with AVX2, else 2.
#[cfg(not(all(target_arch = "x86_64", target_feature = "avx2", not(tapsim_scalar))))]
pub(crate) const W: usize = 2;

/// `[e(0), …, e(W − 1)]` for `per_lane!(l => e(l))`: the lanes written out, so that every lane's
/// operation is visible to LLVM's SLP vectoriser (`core::array::from_fn` and `map` left loops
/// and scalar selects behind: +10 % instructions in the law).
#[cfg(all(target_arch = "x86_64", target_feature = "avx2", not(tapsim_scalar)))]
macro_rules! per_lane {
    ($l:ident => $e:expr) => {
        [
            {
                let $l = 0;
                $e
            },
            {
                let $l = 1;
                $e
            },
            {
                let $l = 2;
                $e
            },
            {
                let $l = 3;
                $e
            },
        ]
    };
}
/// `[e(0), …, e(W − 1)]` for `per_lane!(l => e(l))` (see the AVX2 form).
#[cfg(not(all(target_arch = "x86_64", target_feature = "avx2", not(tapsim_scalar))))]
macro_rules! per_lane {
    ($l:ident => $e:expr) => {
        [
            {
                let $l = 0;
                $e
            },
            {
                let $l = 1;
                $e
            },
        ]
    };
}
pub(crate) use per_lane;

/// √x lane by lane.
#[cfg(all(target_arch = "x86_64", target_feature = "avx2", not(tapsim_scalar)))]
#[inline(always)]
pub(crate) fn sqrt(x: [f64; W]) -> [f64; W] {
    sqrt_m256d(m256d::from_array(x)).to_array()
}

/// a / b lane by lane.
#[cfg(all(target_arch = "x86_64", target_feature = "avx2", not(tapsim_scalar)))]
#[inline(always)]
pub(crate) fn div(a: [f64; W], b: [f64; W]) -> [f64; W] {
    div_m256d(m256d::from_array(a), m256d::from_array(b)).to_array()
}

/// √x lane by lane.
#[cfg(all(
    target_arch = "x86_64",
    target_feature = "sse2",
    not(target_feature = "avx2"),
    not(tapsim_scalar)
))]
#[inline(always)]
pub(crate) fn sqrt(x: [f64; W]) -> [f64; W] {
    sqrt_m128d(m128d::from_array(x)).to_array()
}

/// a / b lane by lane.
#[cfg(all(
    target_arch = "x86_64",
    target_feature = "sse2",
    not(target_feature = "avx2"),
    not(tapsim_scalar)
))]
#[inline(always)]
pub(crate) fn div(a: [f64; W], b: [f64; W]) -> [f64; W] {
    div_m128d(m128d::from_array(a), m128d::from_array(b)).to_array()
}

/// √x of one value (`sqrtsd`, `vsqrtsd` in a VEX build).
#[cfg(all(target_arch = "x86_64", target_feature = "sse2", not(tapsim_scalar)))]
#[inline(always)]
pub(crate) fn sqrt1(x: f64) -> f64 {
    let v = set_m128d_s(x);
    get_f64_from_m128d_s(sqrt_m128d_s(v, v))
}

/// √x lane by lane.
#[cfg(not(all(target_arch = "x86_64", target_feature = "sse2", not(tapsim_scalar))))]
#[inline(always)]
pub(crate) fn sqrt(x: [f64; W]) -> [f64; W] {
    per_lane!(l => libm::sqrt(x[l]))
}

/// a / b lane by lane.
#[cfg(not(all(target_arch = "x86_64", target_feature = "sse2", not(tapsim_scalar))))]
#[inline(always)]
pub(crate) fn div(a: [f64; W], b: [f64; W]) -> [f64; W] {
    per_lane!(l => a[l] / b[l])
}

/// √x of one value.
#[cfg(not(all(target_arch = "x86_64", target_feature = "sse2", not(tapsim_scalar))))]
#[inline(always)]
pub(crate) fn sqrt1(x: f64) -> f64 {
    libm::sqrt(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn packed_roots_and_divisions_are_the_scalar_ones_bit_for_bit() {
        // Random bit patterns over the positive finite doubles, the edge cases, and lanes mixed.
        let mut s: u64 = 0x2545_f491_4f6c_dd1d;
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            s
        };
        let special = [
            0.0,
            -0.0,
            1.0,
            4.0,
            f64::MIN_POSITIVE,
            5e-324,
            f64::MAX,
            f64::INFINITY,
        ];
        for k in 0..100_000 {
            let x: [f64; W] = core::array::from_fn(|l| {
                if (k + l) % 17 == 0 {
                    special[(k / 17 + l) % special.len()]
                } else {
                    f64::from_bits(next() % 0x7ff0_0000_0000_0000)
                }
            });
            let y: [f64; W] =
                core::array::from_fn(|_| f64::from_bits(next() % 0x7ff0_0000_0000_0000));
            let (r, q) = (sqrt(x), div(x, y));
            for l in 0..W {
                assert_eq!(
                    r[l].to_bits(),
                    libm::sqrt(x[l]).to_bits(),
                    "sqrt({:e})",
                    x[l]
                );
                assert_eq!(
                    sqrt1(x[l]).to_bits(),
                    libm::sqrt(x[l]).to_bits(),
                    "sqrt1({:e})",
                    x[l]
                );
                assert_eq!(
                    q[l].to_bits(),
                    (x[l] / y[l]).to_bits(),
                    "{:e} / {:e}",
                    x[l],
                    y[l]
                );
            }
        }
        assert!(sqrt([-1.0; W]).iter().all(|r| r.is_nan()));
    }
}
