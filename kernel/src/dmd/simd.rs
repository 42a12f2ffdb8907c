//! The lane registers of the DMD contact law and their operations, through `safe_arch` (safe
//! wrappers of `core::arch`, chosen by `#[cfg(target_feature)]`, so the kernel needs no `unsafe`).
//!
//! [`W`] lanes: four (one AVX register, `ymm`) where the build has AVX2, else two (`xmm`, SSE2,
//! the baseline of every x86-64). Everywhere else, and with `--cfg tapsim_scalar` (to test this
//! path on x86), `[f64; W]` arrays lane by lane, with `libm::sqrt` and `/`. Every operation is one
//! packed instruction (`mulpd`, `sqrtpd`, `cmpltpd`, `andpd`, …): the values stay in vector
//! registers, which `[f64; W]` arrays left to LLVM's SLP vectoriser did not (it re-paired lanes of
//! neighbouring blocks with shuffles and spills). The intrinsics are encoded for the build's
//! features: a `-C target-cpu=native` build gets VEX forms only, never a legacy-SSE `sqrtsd` among
//! VEX code (which on Intel pays an SSE/AVX transition on each one).
//!
//! Same bits on every path: each operation is the scalar IEEE one lane by lane (root and division
//! are correctly rounded in every lane of a packed instruction as in a scalar one and in
//! `libm::sqrt`). A mask is a [`V`] whose lanes are all ones (true) or all zeros (false).

#[cfg(all(target_arch = "x86_64", target_feature = "avx2", not(tapsim_scalar)))]
mod backend {
    use safe_arch::*;

    /// Lanes of the batched contact law: 4 with AVX2, else 2.
    pub(crate) const W: usize = 4;
    /// [`W`] f64 lanes (or a mask).
    pub(crate) type V = m256d;
    /// [`W`] u64 lanes.
    pub(crate) type I = m256i;

    #[inline(always)]
    pub(crate) fn splat(x: f64) -> V {
        set_splat_m256d(x)
    }
    #[inline(always)]
    pub(crate) fn from_array(a: [f64; W]) -> V {
        m256d::from_array(a)
    }
    #[inline(always)]
    pub(crate) fn to_array(v: V) -> [f64; W] {
        v.to_array()
    }
    #[inline(always)]
    pub(crate) fn add(a: V, b: V) -> V {
        add_m256d(a, b)
    }
    #[inline(always)]
    pub(crate) fn sub(a: V, b: V) -> V {
        sub_m256d(a, b)
    }
    #[inline(always)]
    pub(crate) fn mul(a: V, b: V) -> V {
        mul_m256d(a, b)
    }
    #[inline(always)]
    pub(crate) fn div(a: V, b: V) -> V {
        div_m256d(a, b)
    }
    #[inline(always)]
    pub(crate) fn sqrt(a: V) -> V {
        sqrt_m256d(a)
    }
    /// `a < b ? a : b` lane by lane (`b` where either is NaN).
    #[inline(always)]
    pub(crate) fn min(a: V, b: V) -> V {
        min_m256d(a, b)
    }
    /// `a > b ? a : b` lane by lane (`b` where either is NaN).
    #[inline(always)]
    pub(crate) fn max(a: V, b: V) -> V {
        max_m256d(a, b)
    }
    #[inline(always)]
    pub(crate) fn and(a: V, b: V) -> V {
        bitand_m256d(a, b)
    }
    /// `!a & b`.
    #[inline(always)]
    pub(crate) fn andnot(a: V, b: V) -> V {
        bitandnot_m256d(a, b)
    }
    #[inline(always)]
    pub(crate) fn or(a: V, b: V) -> V {
        bitor_m256d(a, b)
    }
    #[inline(always)]
    pub(crate) fn xor(a: V, b: V) -> V {
        bitxor_m256d(a, b)
    }
    #[inline(always)]
    pub(crate) fn lt(a: V, b: V) -> V {
        cmp_op_mask_m256d::<{ cmp_op!(LessThanOrdered) }>(a, b)
    }
    #[inline(always)]
    pub(crate) fn gt(a: V, b: V) -> V {
        cmp_op_mask_m256d::<{ cmp_op!(GreaterThanOrdered) }>(a, b)
    }
    #[inline(always)]
    pub(crate) fn le(a: V, b: V) -> V {
        cmp_op_mask_m256d::<{ cmp_op!(LessEqualOrdered) }>(a, b)
    }
    #[inline(always)]
    pub(crate) fn eq(a: V, b: V) -> V {
        cmp_op_mask_m256d::<{ cmp_op!(EqualOrdered) }>(a, b)
    }
    /// `a != b` as Rust has it: true where either is NaN.
    #[inline(always)]
    pub(crate) fn ne(a: V, b: V) -> V {
        cmp_op_mask_m256d::<{ cmp_op!(NotEqualUnordered) }>(a, b)
    }
    #[inline(always)]
    pub(crate) fn bits(a: V) -> I {
        cast_to_m256i_from_m256d(a)
    }
    #[inline(always)]
    pub(crate) fn from_bits(a: I) -> V {
        cast_to_m256d_from_m256i(a)
    }
    #[inline(always)]
    pub(crate) fn isplat(x: u64) -> I {
        set_splat_i64_m256i(x as i64)
    }
    #[inline(always)]
    pub(crate) fn ito_array(a: I) -> [u64; W] {
        a.into()
    }
    #[inline(always)]
    pub(crate) fn ishr<const K: i32>(a: I) -> I {
        shr_imm_u64_m256i::<K>(a)
    }
    #[inline(always)]
    pub(crate) fn ishl<const K: i32>(a: I) -> I {
        shl_imm_u64_m256i::<K>(a)
    }
    #[inline(always)]
    pub(crate) fn iadd(a: I, b: I) -> I {
        add_i64_m256i(a, b)
    }
    #[inline(always)]
    pub(crate) fn isub(a: I, b: I) -> I {
        sub_i64_m256i(a, b)
    }
    /// The product of the lanes' low 32 bits (exact, 64 bits).
    #[inline(always)]
    pub(crate) fn imul32(a: I, b: I) -> I {
        mul_u64_low_bits_m256i(a, b)
    }
    #[inline(always)]
    pub(crate) fn iand(a: I, b: I) -> I {
        bitand_m256i(a, b)
    }
    #[inline(always)]
    pub(crate) fn ior(a: I, b: I) -> I {
        bitor_m256i(a, b)
    }
}

#[cfg(all(
    target_arch = "x86_64",
    target_feature = "sse2",
    not(target_feature = "avx2"),
    not(tapsim_scalar)
))]
mod backend {
    use safe_arch::*;

    /// Lanes of the batched contact law: 4 with AVX2, else 2.
    pub(crate) const W: usize = 2;
    /// [`W`] f64 lanes (or a mask).
    pub(crate) type V = m128d;
    /// [`W`] u64 lanes.
    pub(crate) type I = m128i;

    #[inline(always)]
    pub(crate) fn splat(x: f64) -> V {
        set_splat_m128d(x)
    }
    #[inline(always)]
    pub(crate) fn from_array(a: [f64; W]) -> V {
        m128d::from_array(a)
    }
    #[inline(always)]
    pub(crate) fn to_array(v: V) -> [f64; W] {
        v.to_array()
    }
    #[inline(always)]
    pub(crate) fn add(a: V, b: V) -> V {
        add_m128d(a, b)
    }
    #[inline(always)]
    pub(crate) fn sub(a: V, b: V) -> V {
        sub_m128d(a, b)
    }
    #[inline(always)]
    pub(crate) fn mul(a: V, b: V) -> V {
        mul_m128d(a, b)
    }
    #[inline(always)]
    pub(crate) fn div(a: V, b: V) -> V {
        div_m128d(a, b)
    }
    #[inline(always)]
    pub(crate) fn sqrt(a: V) -> V {
        sqrt_m128d(a)
    }
    /// `a < b ? a : b` lane by lane (`b` where either is NaN).
    #[inline(always)]
    pub(crate) fn min(a: V, b: V) -> V {
        min_m128d(a, b)
    }
    /// `a > b ? a : b` lane by lane (`b` where either is NaN).
    #[inline(always)]
    pub(crate) fn max(a: V, b: V) -> V {
        max_m128d(a, b)
    }
    #[inline(always)]
    pub(crate) fn and(a: V, b: V) -> V {
        bitand_m128d(a, b)
    }
    /// `!a & b`.
    #[inline(always)]
    pub(crate) fn andnot(a: V, b: V) -> V {
        bitandnot_m128d(a, b)
    }
    #[inline(always)]
    pub(crate) fn or(a: V, b: V) -> V {
        bitor_m128d(a, b)
    }
    #[inline(always)]
    pub(crate) fn xor(a: V, b: V) -> V {
        bitxor_m128d(a, b)
    }
    #[inline(always)]
    pub(crate) fn lt(a: V, b: V) -> V {
        cmp_lt_mask_m128d(a, b)
    }
    #[inline(always)]
    pub(crate) fn gt(a: V, b: V) -> V {
        cmp_gt_mask_m128d(a, b)
    }
    #[inline(always)]
    pub(crate) fn le(a: V, b: V) -> V {
        cmp_le_mask_m128d(a, b)
    }
    #[inline(always)]
    pub(crate) fn eq(a: V, b: V) -> V {
        cmp_eq_mask_m128d(a, b)
    }
    /// `a != b` as Rust has it: true where either is NaN (`cmpneqpd` is unordered).
    #[inline(always)]
    pub(crate) fn ne(a: V, b: V) -> V {
        cmp_neq_mask_m128d(a, b)
    }
    #[inline(always)]
    pub(crate) fn bits(a: V) -> I {
        cast_to_m128i_from_m128d(a)
    }
    #[inline(always)]
    pub(crate) fn from_bits(a: I) -> V {
        cast_to_m128d_from_m128i(a)
    }
    #[inline(always)]
    pub(crate) fn isplat(x: u64) -> I {
        set_splat_i64_m128i(x as i64)
    }
    #[inline(always)]
    pub(crate) fn ito_array(a: I) -> [u64; W] {
        a.into()
    }
    #[inline(always)]
    pub(crate) fn ishr<const K: i32>(a: I) -> I {
        shr_imm_u64_m128i::<K>(a)
    }
    #[inline(always)]
    pub(crate) fn ishl<const K: i32>(a: I) -> I {
        shl_imm_u64_m128i::<K>(a)
    }
    #[inline(always)]
    pub(crate) fn iadd(a: I, b: I) -> I {
        add_i64_m128i(a, b)
    }
    #[inline(always)]
    pub(crate) fn isub(a: I, b: I) -> I {
        sub_i64_m128i(a, b)
    }
    /// The product of the lanes' low 32 bits (exact, 64 bits).
    #[inline(always)]
    pub(crate) fn imul32(a: I, b: I) -> I {
        mul_widen_u32_odd_m128i(a, b)
    }
    #[inline(always)]
    pub(crate) fn iand(a: I, b: I) -> I {
        bitand_m128i(a, b)
    }
    #[inline(always)]
    pub(crate) fn ior(a: I, b: I) -> I {
        bitor_m128i(a, b)
    }
}

#[cfg(not(all(target_arch = "x86_64", target_feature = "sse2", not(tapsim_scalar))))]
mod backend {
    /// Lanes of the batched contact law: 4 with AVX2, else 2.
    pub(crate) const W: usize = 2;
    /// [`W`] f64 lanes (or a mask).
    pub(crate) type V = [f64; W];
    /// [`W`] u64 lanes.
    pub(crate) type I = [u64; W];

    #[inline(always)]
    fn map(a: V, f: impl Fn(f64) -> f64) -> V {
        [f(a[0]), f(a[1])]
    }
    #[inline(always)]
    fn zip(a: V, b: V, f: impl Fn(f64, f64) -> f64) -> V {
        [f(a[0], b[0]), f(a[1], b[1])]
    }
    #[inline(always)]
    fn izip(a: I, b: I, f: impl Fn(u64, u64) -> u64) -> I {
        [f(a[0], b[0]), f(a[1], b[1])]
    }
    #[inline(always)]
    fn mask(c: bool) -> f64 {
        f64::from_bits(if c { u64::MAX } else { 0 })
    }
    #[inline(always)]
    fn bitwise(a: V, b: V, f: impl Fn(u64, u64) -> u64) -> V {
        zip(a, b, |x, y| f64::from_bits(f(x.to_bits(), y.to_bits())))
    }

    #[inline(always)]
    pub(crate) fn splat(x: f64) -> V {
        [x; W]
    }
    #[inline(always)]
    pub(crate) fn from_array(a: [f64; W]) -> V {
        a
    }
    #[inline(always)]
    pub(crate) fn to_array(v: V) -> [f64; W] {
        v
    }
    #[inline(always)]
    pub(crate) fn add(a: V, b: V) -> V {
        zip(a, b, |x, y| x + y)
    }
    #[inline(always)]
    pub(crate) fn sub(a: V, b: V) -> V {
        zip(a, b, |x, y| x - y)
    }
    #[inline(always)]
    pub(crate) fn mul(a: V, b: V) -> V {
        zip(a, b, |x, y| x * y)
    }
    #[inline(always)]
    pub(crate) fn div(a: V, b: V) -> V {
        zip(a, b, |x, y| x / y)
    }
    #[inline(always)]
    pub(crate) fn sqrt(a: V) -> V {
        map(a, libm::sqrt)
    }
    /// `a < b ? a : b` lane by lane (`b` where either is NaN), as `minpd`.
    #[inline(always)]
    pub(crate) fn min(a: V, b: V) -> V {
        zip(a, b, |x, y| if x < y { x } else { y })
    }
    /// `a > b ? a : b` lane by lane (`b` where either is NaN), as `maxpd`.
    #[inline(always)]
    pub(crate) fn max(a: V, b: V) -> V {
        zip(a, b, |x, y| if x > y { x } else { y })
    }
    #[inline(always)]
    pub(crate) fn and(a: V, b: V) -> V {
        bitwise(a, b, |x, y| x & y)
    }
    /// `!a & b`.
    #[inline(always)]
    pub(crate) fn andnot(a: V, b: V) -> V {
        bitwise(a, b, |x, y| !x & y)
    }
    #[inline(always)]
    pub(crate) fn or(a: V, b: V) -> V {
        bitwise(a, b, |x, y| x | y)
    }
    #[inline(always)]
    pub(crate) fn xor(a: V, b: V) -> V {
        bitwise(a, b, |x, y| x ^ y)
    }
    #[inline(always)]
    pub(crate) fn lt(a: V, b: V) -> V {
        zip(a, b, |x, y| mask(x < y))
    }
    #[inline(always)]
    pub(crate) fn gt(a: V, b: V) -> V {
        zip(a, b, |x, y| mask(x > y))
    }
    #[inline(always)]
    pub(crate) fn le(a: V, b: V) -> V {
        zip(a, b, |x, y| mask(x <= y))
    }
    #[inline(always)]
    pub(crate) fn eq(a: V, b: V) -> V {
        zip(a, b, |x, y| mask(x == y))
    }
    /// `a != b` as Rust has it: true where either is NaN.
    #[inline(always)]
    pub(crate) fn ne(a: V, b: V) -> V {
        zip(a, b, |x, y| mask(x != y))
    }
    #[inline(always)]
    pub(crate) fn bits(a: V) -> I {
        [a[0].to_bits(), a[1].to_bits()]
    }
    #[inline(always)]
    pub(crate) fn from_bits(a: I) -> V {
        [f64::from_bits(a[0]), f64::from_bits(a[1])]
    }
    #[inline(always)]
    pub(crate) fn isplat(x: u64) -> I {
        [x; W]
    }
    #[inline(always)]
    pub(crate) fn ito_array(a: I) -> [u64; W] {
        a
    }
    #[inline(always)]
    pub(crate) fn ishr<const K: i32>(a: I) -> I {
        [a[0] >> K, a[1] >> K]
    }
    #[inline(always)]
    pub(crate) fn ishl<const K: i32>(a: I) -> I {
        [a[0] << K, a[1] << K]
    }
    #[inline(always)]
    pub(crate) fn iadd(a: I, b: I) -> I {
        izip(a, b, u64::wrapping_add)
    }
    #[inline(always)]
    pub(crate) fn isub(a: I, b: I) -> I {
        izip(a, b, u64::wrapping_sub)
    }
    /// The product of the lanes' low 32 bits (exact, 64 bits).
    #[inline(always)]
    pub(crate) fn imul32(a: I, b: I) -> I {
        izip(a, b, |x, y| (x & 0xffff_ffff) * (y & 0xffff_ffff))
    }
    #[inline(always)]
    pub(crate) fn iand(a: I, b: I) -> I {
        izip(a, b, |x, y| x & y)
    }
    #[inline(always)]
    pub(crate) fn ior(a: I, b: I) -> I {
        izip(a, b, |x, y| x | y)
    }
}

pub(crate) use backend::*;

/// √x of one value (`sqrtsd`, `vsqrtsd` in a VEX build).
#[cfg(all(target_arch = "x86_64", target_feature = "sse2", not(tapsim_scalar)))]
#[inline(always)]
pub(crate) fn sqrt1(x: f64) -> f64 {
    use safe_arch::{get_f64_from_m128d_s, set_m128d_s, sqrt_m128d_s};
    let v = set_m128d_s(x);
    get_f64_from_m128d_s(sqrt_m128d_s(v, v))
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

    /// Lane by lane: the scalar operation's bits.
    fn check(what: &str, x: [f64; W], y: [f64; W], got: V, f: impl Fn(f64, f64) -> f64) {
        let got = to_array(got);
        for l in 0..W {
            let want = f(x[l], y[l]);
            assert_eq!(
                got[l].to_bits(),
                want.to_bits(),
                "{what}({:e}, {:e})",
                x[l],
                y[l]
            );
        }
    }

    fn mask(c: bool) -> f64 {
        f64::from_bits(if c { u64::MAX } else { 0 })
    }

    #[test]
    fn packed_operations_are_the_scalar_ones_bit_for_bit() {
        // Random bit patterns over the finite doubles of both signs, the edge cases (zeros of
        // both signs, infinities, NaN), and lanes mixed.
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
            -1.0,
            4.0,
            f64::MIN_POSITIVE,
            5e-324,
            f64::MAX,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        for k in 0..100_000 {
            let mut draw = |l: usize| {
                if (k + l).is_multiple_of(13) {
                    special[(k / 13 + l) % special.len()]
                } else {
                    let b = next();
                    f64::from_bits((b % 0x7ff0_0000_0000_0000) | (b & (1 << 63)))
                }
            };
            let x: [f64; W] = core::array::from_fn(&mut draw);
            let y: [f64; W] = core::array::from_fn(|l| {
                if k.is_multiple_of(7) {
                    x[l]
                } else {
                    draw(l + 1)
                }
            });
            let (a, b) = (from_array(x), from_array(y));
            check("add", x, y, add(a, b), |p, q| p + q);
            check("sub", x, y, sub(a, b), |p, q| p - q);
            check("mul", x, y, mul(a, b), |p, q| p * q);
            check("div", x, y, div(a, b), |p, q| p / q);
            check("sqrt", x, y, sqrt(a), |p, _| libm::sqrt(p));
            check("sqrt1", x, y, from_array(x.map(sqrt1)), |p, _| {
                libm::sqrt(p)
            });
            check("min", x, y, min(a, b), |p, q| if p < q { p } else { q });
            check("max", x, y, max(a, b), |p, q| if p > q { p } else { q });
            check("lt", x, y, lt(a, b), |p, q| mask(p < q));
            check("gt", x, y, gt(a, b), |p, q| mask(p > q));
            check("le", x, y, le(a, b), |p, q| mask(p <= q));
            check("eq", x, y, eq(a, b), |p, q| mask(p == q));
            check("ne", x, y, ne(a, b), |p, q| mask(p != q));
            let bitwise = |f: fn(u64, u64) -> u64| {
                move |p: f64, q: f64| f64::from_bits(f(p.to_bits(), q.to_bits()))
            };
            check("and", x, y, and(a, b), bitwise(|p, q| p & q));
            check("andnot", x, y, andnot(a, b), bitwise(|p, q| !p & q));
            check("or", x, y, or(a, b), bitwise(|p, q| p | q));
            check("xor", x, y, xor(a, b), bitwise(|p, q| p ^ q));
            // The integer lanes on the bits (shifts as the cube root uses them).
            let (u, v) = (bits(a), bits(b));
            let (ux, vx) = (ito_array(u), ito_array(v));
            let low = |z: u64| z & 0xffff_ffff;
            type Case = (&'static str, I, fn(u64, u64) -> u64);
            let int: [Case; 7] = [
                ("iadd", iadd(u, v), u64::wrapping_add),
                ("isub", isub(u, v), u64::wrapping_sub),
                ("imul32", imul32(u, v), |p, q| {
                    (p & 0xffff_ffff) * (q & 0xffff_ffff)
                }),
                ("iand", iand(u, v), |p, q| p & q),
                ("ior", ior(u, v), |p, q| p | q),
                ("ishr", ishr::<52>(u), |p, _| p >> 52),
                ("ishl", ishl::<7>(u), |p, _| p << 7),
            ];
            for (what, got, f) in int {
                let got = ito_array(got);
                for l in 0..W {
                    assert_eq!(got[l], f(ux[l], vx[l]), "{what}({:x}, {:x})", ux[l], vx[l]);
                }
            }
            assert_eq!(
                to_array(from_bits(u)).map(f64::to_bits),
                x.map(f64::to_bits)
            );
            assert_eq!(ito_array(isplat(low(ux[0]))), [low(ux[0]); W]);
            assert_eq!(to_array(splat(x[0])).map(f64::to_bits), [x[0].to_bits(); W]);
        }
    }
}
