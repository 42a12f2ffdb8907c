//! [`W`] f64 lanes and their masks, for the batched contact law: each operation is the scalar one
//! lane by lane (so the same bits), one packed instruction from [`super::simd`] (`sqrtpd`,
//! `divpd`, `mulpd`, `cmppd`, `andpd`, … on SSE2, two lanes; their VEX forms on ymm with AVX2,
//! four). Selects are bit masks, never branches.

use core::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

pub(crate) use super::simd::W;
use super::simd::{self as s, I, V};

/// [`W`] f64 lanes.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Fx(V);

/// [`W`] lane conditions: every bit of a lane set (true) or clear (false).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Mx(V);

/// [`W`] u64 lanes (the bits of an [`Fx`]).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Ux(I);

macro_rules! binary {
    ($t:ident, $tr:ident, $f:ident, $op:path) => {
        impl $tr for $t {
            type Output = $t;
            #[inline(always)]
            fn $f(self, o: $t) -> $t {
                $t($op(self.0, o.0))
            }
        }
    };
}

binary!(Fx, Add, add, s::add);
binary!(Fx, Sub, sub, s::sub);
binary!(Fx, Mul, mul, s::mul);
binary!(Fx, Div, div, s::div);
binary!(Mx, BitAnd, bitand, s::and);
binary!(Mx, BitOr, bitor, s::or);
binary!(Ux, BitAnd, bitand, s::iand);
binary!(Ux, BitOr, bitor, s::ior);

impl Neg for Fx {
    type Output = Fx;
    /// The sign bit flipped, as the scalar `-x`.
    #[inline(always)]
    fn neg(self) -> Fx {
        Fx(s::xor(self.0, s::splat(-0.0)))
    }
}

impl Not for Mx {
    type Output = Mx;
    #[inline(always)]
    fn not(self) -> Mx {
        Mx(s::xor(self.0, s::from_bits(s::isplat(u64::MAX))))
    }
}

macro_rules! compare {
    ($f:ident) => {
        /// Lane by lane comparison.
        #[inline(always)]
        pub fn $f(self, o: Fx) -> Mx {
            Mx(s::$f(self.0, o.0))
        }
    };
}

impl Fx {
    /// Every lane `x`.
    #[inline(always)]
    pub fn splat(x: f64) -> Fx {
        Fx(s::splat(x))
    }

    /// The lanes `a`.
    #[inline(always)]
    pub fn from_array(a: [f64; W]) -> Fx {
        Fx(s::from_array(a))
    }

    /// Lanes `o` to `o + W − 1` of `a`.
    #[inline(always)]
    pub fn load<const B: usize>(a: &[f64; B], o: usize) -> Fx {
        let mut l = [0.0; W];
        l.copy_from_slice(&a[o..o + W]);
        Fx(s::from_array(l))
    }

    /// Writes the lanes to `a[o]` to `a[o + W − 1]`.
    #[inline(always)]
    pub fn store<const B: usize>(self, a: &mut [f64; B], o: usize) {
        a[o..o + W].copy_from_slice(&s::to_array(self.0));
    }

    compare!(lt);
    compare!(gt);
    compare!(le);
    compare!(eq);
    compare!(ne);

    /// `self < o ? self : o` lane by lane (`minpd`): `f64::min` where neither is NaN and they
    /// are not zeros of opposite signs.
    #[inline(always)]
    pub fn min(self, o: Fx) -> Fx {
        Fx(s::min(self.0, o.0))
    }

    /// `self > o ? self : o` lane by lane (`maxpd`): `f64::max` where neither is NaN and they
    /// are not zeros of opposite signs; with `o` not NaN, `f64::max` where `self` is NaN too.
    #[inline(always)]
    pub fn max(self, o: Fx) -> Fx {
        Fx(s::max(self.0, o.0))
    }

    /// Packed square root (correctly rounded in every lane, as `libm::sqrt`).
    #[inline(always)]
    pub fn sqrt(self) -> Fx {
        Fx(s::sqrt(self.0))
    }

    /// `1.0f64.copysign(self)` lane by lane.
    #[inline(always)]
    pub fn sign_one(self) -> Fx {
        Fx(s::or(s::and(self.0, s::splat(-0.0)), s::splat(1.0)))
    }

    /// The lanes' bits.
    #[inline(always)]
    pub fn bits(self) -> Ux {
        Ux(s::bits(self.0))
    }

    /// The lanes with bits `u`.
    #[inline(always)]
    pub fn from_bits(u: Ux) -> Fx {
        Fx(s::from_bits(u.0))
    }
}

impl Mx {
    /// `if self { a } else { b }` lane by lane, by bit masks (the conditions are data, often a
    /// coin toss: no branch).
    #[inline(always)]
    pub fn select(self, a: Fx, b: Fx) -> Fx {
        Fx(s::or(s::and(self.0, a.0), s::andnot(self.0, b.0)))
    }

    /// `if self { a } else { 0 }` lane by lane.
    #[inline(always)]
    pub fn or_zero(self, a: Fx) -> Fx {
        Fx(s::and(self.0, a.0))
    }

    /// `if self { 0 } else { a }` lane by lane.
    #[inline(always)]
    pub fn zero_or(self, a: Fx) -> Fx {
        Fx(s::andnot(self.0, a.0))
    }

    /// `if self { -a } else { a }` lane by lane (the sign bit flipped, as the scalar `-x`).
    #[inline(always)]
    pub fn negate(self, a: Fx) -> Fx {
        Fx(s::xor(a.0, s::and(self.0, s::splat(-0.0))))
    }

    /// `!self & o`, lane by lane.
    #[inline(always)]
    pub fn and_not(self, o: Mx) -> Mx {
        Mx(s::andnot(self.0, o.0))
    }
}

impl Ux {
    /// Every lane `x`.
    #[inline(always)]
    pub fn splat(x: u64) -> Ux {
        Ux(s::isplat(x))
    }

    /// The lanes.
    #[inline(always)]
    pub fn to_array(self) -> [u64; W] {
        s::ito_array(self.0)
    }

    /// Shift right by `K` lane by lane.
    #[inline(always)]
    pub fn shr<const K: i32>(self) -> Ux {
        Ux(s::ishr::<K>(self.0))
    }

    /// Shift left by `K` lane by lane.
    #[inline(always)]
    pub fn shl<const K: i32>(self) -> Ux {
        Ux(s::ishl::<K>(self.0))
    }

    /// Wrapping addition lane by lane.
    #[inline(always)]
    pub fn add(self, o: Ux) -> Ux {
        Ux(s::iadd(self.0, o.0))
    }

    /// Wrapping subtraction lane by lane.
    #[inline(always)]
    pub fn sub(self, o: Ux) -> Ux {
        Ux(s::isub(self.0, o.0))
    }

    /// Multiplication lane by lane, exact where both lanes are below 2³².
    #[inline(always)]
    pub fn mul(self, o: Ux) -> Ux {
        Ux(s::imul32(self.0, o.0))
    }
}
