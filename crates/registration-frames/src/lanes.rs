//! Numbers in SIMD lanes: formulas written once, for one value (`f64`) or for [`LANES`] values
//! at a time ([`F64x4`]).
//!
//! A Monte Carlo study computes the same formulas for many runs whose data differ but whose
//! arithmetic does not. Written over [`Real`], a formula serves one run (`f64`) or four runs side
//! by side (`F64x4`: every add, multiply, divide and square root one vector instruction for four
//! runs), and each lane computes exactly what the `f64` formula computes for that run alone: the
//! same IEEE operations in the same order, none fused, so the results agree bit for bit. Branches
//! become masks ([`Real::Mask`]): every lane computes both sides and [`Real::select`] keeps its
//! own; a loop runs until every lane is done, a finished lane keeping its values.
//!
//! The Kalman update (`registration_estimators::lanes`) and [`crate::Ecef::to_geodetic`] with
//! [`crate::Ecef::to_geodetic_lanes`] are written this way.

use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub, SubAssign};

/// Number of lanes of [`F64x4`] (runs computed together).
pub const LANES: usize = 4;

/// A number type the lane-wise formulas are written for: `f64` (one value) or [`F64x4`] (four).
pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
{
    /// Per-lane booleans.
    type Mask: Copy;
    /// Every lane `v`.
    fn splat(v: f64) -> Self;
    /// Lanes `> 0`.
    fn positive(self) -> Self::Mask;
    /// Lanes `> 0` and finite.
    fn positive_finite(self) -> Self::Mask;
    /// Lanes finite.
    fn finite(self) -> Self::Mask;
    /// Lane-wise `if o < self { o } else { self }` (the smaller where both are numbers).
    fn min(self, o: Self) -> Self;
    /// Lane-wise square root (IEEE, correctly rounded).
    fn sqrt(self) -> Self;
    /// Lane-wise absolute value.
    fn abs(self) -> Self;
    /// Lane-wise [`crate::hypot`].
    fn hypot(self, o: Self) -> Self;
    /// Lanes `self ≤ o`.
    fn le(self, o: Self) -> Self::Mask;
    /// Lane-wise or.
    fn or(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    /// Lane-wise not.
    fn not(m: Self::Mask) -> Self::Mask;
    /// Lane-wise and.
    fn and(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    /// Lane-wise `if m { a } else { b }`.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    /// Every lane true.
    fn all_true() -> Self::Mask;
    /// Whether every lane is true.
    fn all(m: Self::Mask) -> bool;
}

impl Real for f64 {
    type Mask = bool;
    #[inline(always)]
    fn splat(v: f64) -> Self {
        v
    }
    #[inline(always)]
    fn positive(self) -> bool {
        self > 0.0
    }
    #[inline(always)]
    fn positive_finite(self) -> bool {
        self > 0.0 && self.is_finite()
    }
    #[inline(always)]
    fn finite(self) -> bool {
        self.is_finite()
    }
    #[inline(always)]
    fn min(self, o: f64) -> f64 {
        if o < self { o } else { self }
    }
    #[inline(always)]
    fn sqrt(self) -> f64 {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn abs(self) -> f64 {
        f64::abs(self)
    }
    #[inline(always)]
    fn hypot(self, o: f64) -> f64 {
        crate::hypot(self, o)
    }
    #[inline(always)]
    fn le(self, o: f64) -> bool {
        self <= o
    }
    #[inline(always)]
    fn or(a: bool, b: bool) -> bool {
        a || b
    }
    #[inline(always)]
    fn not(m: bool) -> bool {
        !m
    }
    #[inline(always)]
    fn and(a: bool, b: bool) -> bool {
        a && b
    }
    #[inline(always)]
    fn select(m: bool, a: f64, b: f64) -> f64 {
        if m { a } else { b }
    }
    #[inline(always)]
    fn all_true() -> bool {
        true
    }
    #[inline(always)]
    fn all(m: bool) -> bool {
        m
    }
}

/// Four `f64`, one per lane, with lane-wise arithmetic (the compiler maps it to SIMD
/// registers: two SSE2 or one AVX operation per arithmetic operation).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[repr(C, align(32))]
pub struct F64x4(pub [f64; LANES]);

macro_rules! lane_op {
    ($tr:ident, $f:ident, $op:tt) => {
        impl $tr for F64x4 {
            type Output = F64x4;
            #[inline(always)]
            fn $f(self, o: F64x4) -> F64x4 {
                let (a, b) = (self.0, o.0);
                F64x4([a[0] $op b[0], a[1] $op b[1], a[2] $op b[2], a[3] $op b[3]])
            }
        }
    };
}
lane_op!(Add, add, +);
lane_op!(Sub, sub, -);
lane_op!(Mul, mul, *);
lane_op!(Div, div, /);

impl AddAssign for F64x4 {
    #[inline(always)]
    fn add_assign(&mut self, o: F64x4) {
        *self = *self + o;
    }
}
impl SubAssign for F64x4 {
    #[inline(always)]
    fn sub_assign(&mut self, o: F64x4) {
        *self = *self - o;
    }
}

impl Neg for F64x4 {
    type Output = F64x4;
    #[inline(always)]
    fn neg(self) -> F64x4 {
        F64x4(self.0.map(|v| -v))
    }
}

impl Real for F64x4 {
    type Mask = [bool; LANES];
    #[inline(always)]
    fn splat(v: f64) -> Self {
        F64x4([v; LANES])
    }
    #[inline(always)]
    fn positive(self) -> [bool; LANES] {
        self.0.map(|v| v > 0.0)
    }
    #[inline(always)]
    fn positive_finite(self) -> [bool; LANES] {
        self.0.map(|v| v > 0.0 && v.is_finite())
    }
    #[inline(always)]
    fn finite(self) -> [bool; LANES] {
        self.0.map(f64::is_finite)
    }
    #[inline(always)]
    fn min(self, o: F64x4) -> F64x4 {
        F64x4(std::array::from_fn(|l| {
            if o.0[l] < self.0[l] {
                o.0[l]
            } else {
                self.0[l]
            }
        }))
    }
    #[inline(always)]
    fn sqrt(self) -> F64x4 {
        F64x4(self.0.map(f64::sqrt))
    }
    #[inline(always)]
    fn abs(self) -> F64x4 {
        F64x4(self.0.map(f64::abs))
    }
    #[inline(always)]
    fn hypot(self, o: F64x4) -> F64x4 {
        // `crate::hypot`'s fast path in vector operations, its careful one lane by lane where
        // a square overflows or underflows: the same numbers.
        let s = self * self + o * o;
        if s.0.iter().all(|v| v.is_finite() && *v >= f64::MIN_POSITIVE) {
            s.sqrt()
        } else {
            F64x4(std::array::from_fn(|l| crate::hypot(self.0[l], o.0[l])))
        }
    }
    #[inline(always)]
    fn le(self, o: F64x4) -> [bool; LANES] {
        std::array::from_fn(|l| self.0[l] <= o.0[l])
    }
    #[inline(always)]
    fn or(a: [bool; LANES], b: [bool; LANES]) -> [bool; LANES] {
        std::array::from_fn(|l| a[l] || b[l])
    }
    #[inline(always)]
    fn not(m: [bool; LANES]) -> [bool; LANES] {
        m.map(|b| !b)
    }
    #[inline(always)]
    fn and(a: [bool; LANES], b: [bool; LANES]) -> [bool; LANES] {
        std::array::from_fn(|l| a[l] && b[l])
    }
    #[inline(always)]
    fn select(m: [bool; LANES], a: F64x4, b: F64x4) -> F64x4 {
        F64x4(std::array::from_fn(|l| if m[l] { a.0[l] } else { b.0[l] }))
    }
    #[inline(always)]
    fn all_true() -> [bool; LANES] {
        [true; LANES]
    }
    #[inline(always)]
    fn all(m: [bool; LANES]) -> bool {
        m.iter().all(|b| *b)
    }
}
