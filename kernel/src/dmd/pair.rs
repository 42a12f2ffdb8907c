//! Two f64 lanes and their masks, for the batched contact law: each operation is the scalar one
//! lane by lane (so the same bits), written on `[f64; 2]` so that LLVM packs it into one SSE2
//! instruction. Selects are selects, never branches.

use core::hint::select_unpredictable;
use core::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

/// Two f64 lanes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct F2(pub [f64; 2]);

/// Two lane conditions.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct M2([bool; 2]);

/// Two u64 lanes (the bits of an [`F2`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct U2(pub [u64; 2]);

macro_rules! lanewise {
    ($t:ident, $tr:ident, $f:ident, $op:tt) => {
        impl $tr for $t {
            type Output = $t;
            #[inline(always)]
            fn $f(self, o: $t) -> $t {
                $t([self.0[0] $op o.0[0], self.0[1] $op o.0[1]])
            }
        }
    };
}

lanewise!(F2, Add, add, +);
lanewise!(F2, Sub, sub, -);
lanewise!(F2, Mul, mul, *);
lanewise!(F2, Div, div, /);
lanewise!(M2, BitAnd, bitand, &);
lanewise!(M2, BitOr, bitor, |);
lanewise!(U2, BitAnd, bitand, &);
lanewise!(U2, BitOr, bitor, |);

impl Neg for F2 {
    type Output = F2;
    #[inline(always)]
    fn neg(self) -> F2 {
        F2([-self.0[0], -self.0[1]])
    }
}

impl Not for M2 {
    type Output = M2;
    #[inline(always)]
    fn not(self) -> M2 {
        M2([!self.0[0], !self.0[1]])
    }
}

macro_rules! compare {
    ($f:ident, $op:tt) => {
        /// Lane by lane comparison.
        #[inline(always)]
        pub fn $f(self, o: F2) -> M2 {
            M2([self.0[0] $op o.0[0], self.0[1] $op o.0[1]])
        }
    };
}

impl F2 {
    /// Both lanes `x`.
    #[inline(always)]
    pub const fn splat(x: f64) -> F2 {
        F2([x, x])
    }

    /// Lanes `o`, `o + 1` of `a`.
    #[inline(always)]
    pub fn load<const B: usize>(a: &[f64; B], o: usize) -> F2 {
        F2([a[o], a[o + 1]])
    }

    /// Writes the lanes to `a[o]`, `a[o + 1]`.
    #[inline(always)]
    pub fn store<const B: usize>(self, a: &mut [f64; B], o: usize) {
        a[o] = self.0[0];
        a[o + 1] = self.0[1];
    }

    compare!(lt, <);
    compare!(gt, >);
    compare!(le, <=);
    compare!(eq, ==);
    compare!(ne, !=);

    /// `f64::min` lane by lane.
    #[inline(always)]
    pub fn min(self, o: F2) -> F2 {
        F2([self.0[0].min(o.0[0]), self.0[1].min(o.0[1])])
    }

    /// `f64::max` lane by lane.
    #[inline(always)]
    pub fn max(self, o: F2) -> F2 {
        F2([self.0[0].max(o.0[0]), self.0[1].max(o.0[1])])
    }

    /// `f64::clamp` lane by lane.
    #[inline(always)]
    pub fn clamp(self, lo: f64, hi: f64) -> F2 {
        F2([self.0[0].clamp(lo, hi), self.0[1].clamp(lo, hi)])
    }

    /// `libm::sqrt` lane by lane (correctly rounded, as `sqrtpd` would be).
    #[inline(always)]
    pub fn sqrt(self) -> F2 {
        F2([libm::sqrt(self.0[0]), libm::sqrt(self.0[1])])
    }

    /// `1.0f64.copysign(self)` lane by lane.
    #[inline(always)]
    pub fn sign_one(self) -> F2 {
        F2([1.0f64.copysign(self.0[0]), 1.0f64.copysign(self.0[1])])
    }

    /// The lanes' bits.
    #[inline(always)]
    pub fn bits(self) -> U2 {
        U2([self.0[0].to_bits(), self.0[1].to_bits()])
    }

    /// The lanes with bits `u`.
    #[inline(always)]
    pub fn from_bits(u: U2) -> F2 {
        F2([f64::from_bits(u.0[0]), f64::from_bits(u.0[1])])
    }
}

impl M2 {
    /// `if self { a } else { b }` lane by lane, as selects LLVM may not turn into branches
    /// (the conditions are data, often a coin toss).
    #[inline(always)]
    pub fn select(self, a: F2, b: F2) -> F2 {
        F2([
            select_unpredictable(self.0[0], a.0[0], b.0[0]),
            select_unpredictable(self.0[1], a.0[1], b.0[1]),
        ])
    }
}

impl U2 {
    /// Both lanes `x`.
    #[inline(always)]
    pub const fn splat(x: u64) -> U2 {
        U2([x, x])
    }

    /// Shift right by `k` lane by lane.
    #[inline(always)]
    pub fn shr(self, k: u32) -> U2 {
        U2([self.0[0] >> k, self.0[1] >> k])
    }

    /// Shift left by `k` lane by lane.
    #[inline(always)]
    pub fn shl(self, k: u32) -> U2 {
        U2([self.0[0] << k, self.0[1] << k])
    }

    /// Wrapping addition lane by lane.
    #[inline(always)]
    pub fn add(self, o: U2) -> U2 {
        U2([
            self.0[0].wrapping_add(o.0[0]),
            self.0[1].wrapping_add(o.0[1]),
        ])
    }

    /// Wrapping subtraction lane by lane.
    #[inline(always)]
    pub fn sub(self, o: U2) -> U2 {
        U2([
            self.0[0].wrapping_sub(o.0[0]),
            self.0[1].wrapping_sub(o.0[1]),
        ])
    }

    /// Wrapping multiplication lane by lane.
    #[inline(always)]
    pub fn mul(self, o: U2) -> U2 {
        U2([
            self.0[0].wrapping_mul(o.0[0]),
            self.0[1].wrapping_mul(o.0[1]),
        ])
    }
}
