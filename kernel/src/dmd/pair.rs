//! [`W`] f64 lanes and their masks, for the batched contact law: each operation is the scalar one
//! lane by lane (so the same bits). Roots and divisions are packed instructions from
//! [`super::simd`] (`sqrtpd`/`divpd` on SSE2, two lanes; `vsqrtpd`/`vdivpd` on ymm with AVX2,
//! four); the rest is written on `[f64; W]` so that LLVM packs it (`mulpd`, `cmppd`, `andpd`, …).
//! Selects are selects, never branches.

use core::hint::select_unpredictable;
use core::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

pub(crate) use super::simd::W;
use super::simd::{self, per_lane};

/// [`W`] f64 lanes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Fx(pub [f64; W]);

/// [`W`] lane conditions.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Mx([bool; W]);

/// [`W`] u64 lanes (the bits of an [`Fx`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Ux(pub [u64; W]);

macro_rules! lanewise {
    ($t:ident, $tr:ident, $f:ident, $op:tt) => {
        impl $tr for $t {
            type Output = $t;
            #[inline(always)]
            fn $f(self, o: $t) -> $t {
                $t(per_lane!(l => self.0[l] $op o.0[l]))
            }
        }
    };
}

lanewise!(Fx, Add, add, +);
lanewise!(Fx, Sub, sub, -);
lanewise!(Fx, Mul, mul, *);
lanewise!(Mx, BitAnd, bitand, &);
lanewise!(Mx, BitOr, bitor, |);
lanewise!(Ux, BitAnd, bitand, &);
lanewise!(Ux, BitOr, bitor, |);

impl Div for Fx {
    type Output = Fx;
    /// Packed division (correctly rounded in every lane, as the scalar `/`).
    #[inline(always)]
    fn div(self, o: Fx) -> Fx {
        Fx(simd::div(self.0, o.0))
    }
}

impl Neg for Fx {
    type Output = Fx;
    #[inline(always)]
    fn neg(self) -> Fx {
        Fx(per_lane!(l => -self.0[l]))
    }
}

impl Not for Mx {
    type Output = Mx;
    #[inline(always)]
    fn not(self) -> Mx {
        Mx(per_lane!(l => !self.0[l]))
    }
}

macro_rules! compare {
    ($f:ident, $op:tt) => {
        /// Lane by lane comparison.
        #[inline(always)]
        pub fn $f(self, o: Fx) -> Mx {
            Mx(per_lane!(l => self.0[l] $op o.0[l]))
        }
    };
}

impl Fx {
    /// Every lane `x`.
    #[inline(always)]
    pub const fn splat(x: f64) -> Fx {
        Fx([x; W])
    }

    /// Lanes `o` to `o + W − 1` of `a`.
    #[inline(always)]
    pub fn load<const B: usize>(a: &[f64; B], o: usize) -> Fx {
        Fx(per_lane!(l => a[o + l]))
    }

    /// Writes the lanes to `a[o]` to `a[o + W − 1]`.
    #[inline(always)]
    pub fn store<const B: usize>(self, a: &mut [f64; B], o: usize) {
        a[o..o + W].copy_from_slice(&self.0);
    }

    compare!(lt, <);
    compare!(gt, >);
    compare!(le, <=);
    compare!(eq, ==);
    compare!(ne, !=);

    /// `f64::min` lane by lane.
    #[inline(always)]
    pub fn min(self, o: Fx) -> Fx {
        Fx(per_lane!(l => self.0[l].min(o.0[l])))
    }

    /// `f64::max` lane by lane.
    #[inline(always)]
    pub fn max(self, o: Fx) -> Fx {
        Fx(per_lane!(l => self.0[l].max(o.0[l])))
    }

    /// `f64::clamp` lane by lane.
    #[inline(always)]
    pub fn clamp(self, lo: f64, hi: f64) -> Fx {
        Fx(per_lane!(l => self.0[l].clamp(lo, hi)))
    }

    /// Packed square root (correctly rounded in every lane, as `libm::sqrt`).
    #[inline(always)]
    pub fn sqrt(self) -> Fx {
        Fx(simd::sqrt(self.0))
    }

    /// `1.0f64.copysign(self)` lane by lane.
    #[inline(always)]
    pub fn sign_one(self) -> Fx {
        Fx(per_lane!(l => 1.0f64.copysign(self.0[l])))
    }

    /// The lanes' bits.
    #[inline(always)]
    pub fn bits(self) -> Ux {
        Ux(per_lane!(l => self.0[l].to_bits()))
    }

    /// The lanes with bits `u`.
    #[inline(always)]
    pub fn from_bits(u: Ux) -> Fx {
        Fx(per_lane!(l => f64::from_bits(u.0[l])))
    }
}

impl Mx {
    /// `if self { a } else { b }` lane by lane, as selects LLVM may not turn into branches
    /// (the conditions are data, often a coin toss).
    #[inline(always)]
    pub fn select(self, a: Fx, b: Fx) -> Fx {
        Fx(per_lane!(l => {
            select_unpredictable(self.0[l], a.0[l], b.0[l])
        }))
    }
}

impl Ux {
    /// Every lane `x`.
    #[inline(always)]
    pub const fn splat(x: u64) -> Ux {
        Ux([x; W])
    }

    /// Shift right by `k` lane by lane.
    #[inline(always)]
    pub fn shr(self, k: u32) -> Ux {
        Ux(per_lane!(l => self.0[l] >> k))
    }

    /// Shift left by `k` lane by lane.
    #[inline(always)]
    pub fn shl(self, k: u32) -> Ux {
        Ux(per_lane!(l => self.0[l] << k))
    }

    /// Wrapping addition lane by lane.
    #[inline(always)]
    pub fn add(self, o: Ux) -> Ux {
        Ux(per_lane!(l => self.0[l].wrapping_add(o.0[l])))
    }

    /// Wrapping subtraction lane by lane.
    #[inline(always)]
    pub fn sub(self, o: Ux) -> Ux {
        Ux(per_lane!(l => self.0[l].wrapping_sub(o.0[l])))
    }

    /// Wrapping multiplication lane by lane.
    #[inline(always)]
    pub fn mul(self, o: Ux) -> Ux {
        Ux(per_lane!(l => self.0[l].wrapping_mul(o.0[l])))
    }
}
