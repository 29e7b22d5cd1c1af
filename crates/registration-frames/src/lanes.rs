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
//! The Kalman update (`registration_estimators::lanes`), [`crate::Ecef::to_geodetic`] with
//! [`crate::Ecef::to_geodetic_lanes`], [`crate::EnuFrame::at`] with
//! [`crate::EnuFrame::at_lanes`], and the sines, cosines and arctangents ([`crate::trig`]) are
//! written this way.

use crate::trig;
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
    /// Lane-wise `(sin x, cos x)`, the same bits for `f64` and each lane ([`crate::trig`]).
    fn sin_cos(self) -> (Self, Self);
    /// Lane-wise `atan2(self, x)` (`self` the ordinate), the same bits for `f64` and each lane
    /// ([`crate::trig`]).
    fn atan2(self, x: Self) -> Self;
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
    #[inline(always)]
    fn sin_cos(self) -> (f64, f64) {
        if trig::sin_cos_in_domain(self) {
            let (s, c, y) = trig::sin_cos_reduced(self);
            trig::quadrant_f64(self, s, c, y)
        } else {
            f64::sin_cos(self)
        }
    }
    #[inline(always)]
    fn atan2(self, x: f64) -> f64 {
        if trig::atan2_in_domain(self, x) {
            trig::atan2_f64(self, x)
        } else {
            f64::atan2(self, x)
        }
    }
}

/// `[f(0), f(1), f(2), f(3)]`, written out: the lane-wise operations stay straight-line code
/// that the compiler maps to vector instructions (`array::from_fn` and `map` were left as calls,
/// compiled without the dispatched instruction set, in the study's hot loops).
#[inline(always)]
pub fn each<T>(mut f: impl FnMut(usize) -> T) -> [T; LANES] {
    [f(0), f(1), f(2), f(3)]
}

/// `[f(0), f(1), f(2)]`, written out (see [`each`]): for 3-vectors and 3×3 matrices.
#[inline(always)]
pub fn each3<T>(mut f: impl FnMut(usize) -> T) -> [T; 3] {
    [f(0), f(1), f(2)]
}

/// `|v|` summed as nalgebra's `norm` sums it, `√((x² + y²) + z²)`, over [`Real`]: for `f64`
/// the bits of `Vector3::norm`.
#[inline(always)]
pub fn norm3<T: Real>(v: [T; 3]) -> T {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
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
        F64x4(each(|l| -self.0[l]))
    }
}

/// Four lane booleans as [`F64x4`]'s comparisons give them: all bits set (true) or none
/// (false) per lane, so that masks combine and select with bitwise vector operations.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(C, align(32))]
pub struct M64x4(pub [u64; LANES]);

impl M64x4 {
    #[inline(always)]
    fn of(f: impl Fn(usize) -> bool) -> Self {
        M64x4(each(|l| if f(l) { u64::MAX } else { 0 }))
    }
    /// Lane `l`.
    #[inline(always)]
    pub fn lane(self, l: usize) -> bool {
        self.0[l] != 0
    }
    /// From one boolean per lane.
    #[inline(always)]
    pub fn from_bools(b: [bool; LANES]) -> Self {
        Self::of(|l| b[l])
    }
    /// One boolean per lane.
    #[inline(always)]
    pub fn to_bools(self) -> [bool; LANES] {
        each(|l| self.0[l] != 0)
    }
}

impl Real for F64x4 {
    type Mask = M64x4;
    #[inline(always)]
    fn splat(v: f64) -> Self {
        F64x4([v; LANES])
    }
    #[inline(always)]
    fn positive(self) -> M64x4 {
        M64x4::of(|l| self.0[l] > 0.0)
    }
    #[inline(always)]
    fn positive_finite(self) -> M64x4 {
        M64x4::of(|l| self.0[l] > 0.0 && self.0[l].is_finite())
    }
    #[inline(always)]
    fn finite(self) -> M64x4 {
        M64x4::of(|l| self.0[l].is_finite())
    }
    #[inline(always)]
    fn min(self, o: F64x4) -> F64x4 {
        F64x4(each(|l| {
            if o.0[l] < self.0[l] {
                o.0[l]
            } else {
                self.0[l]
            }
        }))
    }
    #[inline(always)]
    fn sqrt(self) -> F64x4 {
        F64x4(each(|l| self.0[l].sqrt()))
    }
    #[inline(always)]
    fn abs(self) -> F64x4 {
        F64x4(each(|l| self.0[l].abs()))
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
    fn le(self, o: F64x4) -> M64x4 {
        M64x4::of(|l| self.0[l] <= o.0[l])
    }
    #[inline(always)]
    fn or(a: M64x4, b: M64x4) -> M64x4 {
        M64x4(each(|l| a.0[l] | b.0[l]))
    }
    #[inline(always)]
    fn not(m: M64x4) -> M64x4 {
        M64x4(each(|l| !m.0[l]))
    }
    #[inline(always)]
    fn and(a: M64x4, b: M64x4) -> M64x4 {
        M64x4(each(|l| a.0[l] & b.0[l]))
    }
    #[inline(always)]
    fn select(m: M64x4, a: F64x4, b: F64x4) -> F64x4 {
        F64x4(each(|l| {
            f64::from_bits((m.0[l] & a.0[l].to_bits()) | (!m.0[l] & b.0[l].to_bits()))
        }))
    }
    #[inline(always)]
    fn all_true() -> M64x4 {
        M64x4([u64::MAX; LANES])
    }
    #[inline(always)]
    fn all(m: M64x4) -> bool {
        m.0.iter().all(|v| *v != 0)
    }
    #[inline(always)]
    fn sin_cos(self) -> (F64x4, F64x4) {
        if Self::all(trig::sin_cos_in_domain(self)) {
            let (s, c, y) = trig::sin_cos_reduced(self);
            trig::quadrant_lanes(self, s, c, y)
        } else {
            let v: [(f64, f64); LANES] = self.0.map(Real::sin_cos);
            (F64x4(v.map(|p| p.0)), F64x4(v.map(|p| p.1)))
        }
    }
    #[inline(always)]
    fn atan2(self, x: F64x4) -> F64x4 {
        if Self::all(trig::atan2_in_domain(self, x)) {
            trig::atan2_lanes(self, x)
        } else {
            F64x4(std::array::from_fn(|l| Real::atan2(self.0[l], x.0[l])))
        }
    }
}
