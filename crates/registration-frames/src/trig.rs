//! Sine, cosine and arctangent written once over [`Real`]: the same bits for one value (`f64`)
//! and for each lane of four ([`F64x4`](crate::lanes::F64x4)), on every platform.
//!
//! The platform's `libm` (glibc, musl, macOS) gives its own last bits, has no four-lane form, and
//! cannot be called inside a formula written over [`Real`] without leaving the vector registers
//! lane by lane. These kernels are polynomial (Cody–Waite reduction by π/2 in three parts, then
//! the minimax polynomials published with Cephes for `sin`, `cos` on \[−π/4, π/4\] and the
//! rational form for `atan`), built only from IEEE additions, multiplications and divisions in a
//! fixed order, none fused: so they are deterministic across machines and compilers, and a
//! formula that calls them keeps its lanes bit for bit equal to its `f64` form.
//!
//! Accuracy (tested against the platform's correctly rounded functions over their domains, see
//! the tests): within 2 ulp, plus an absolute `1e-20` for `sin_cos` near its zeros (the error of
//! the reduced argument). Outside the domain the platform's function is called, lane by lane, so
//! the IEEE special cases (NaN, ±∞, signed zeros) are the platform's: `sin_cos` for `|x| > 1024`
//! or NaN ([`SIN_COS_MAX_RAD`]), `atan2` where `y` or `x` is zero, non-finite or
//! beyond `1e300` ([`ATAN2_MAX`]).

use crate::lanes::Real;

/// The largest `|x|` (radians) that [`Real::sin_cos`] reduces itself; beyond, and for NaN, the
/// platform's `sin_cos` is called.
pub const SIN_COS_MAX_RAD: f64 = 1024.0;

/// `x + 1.5·2⁵²`, then minus it: `x` rounded to the nearest integer, ties to even, for
/// `|x| < 2⁵¹`, with two IEEE additions (no rounding instruction the baseline target may lack).
#[inline(always)]
fn round_to_integer<T: Real>(x: T) -> T {
    let magic = T::splat(6_755_399_441_055_744.0);
    (x + magic) - magic
}

/// The reduction and polynomials of `sin_cos` for `|x| ≤ SIN_COS_MAX_RAD`: `(s, c, y)` with
/// `x = y·π/2 + r`, `s ≈ sin r`, `c ≈ cos r`, `y` an integer; the quadrant `y mod 4` then says
/// which of `±s`, `±c` are `sin x` and `cos x` ([`quadrant_lanes`], and a branch for `f64`:
/// the same choice).
#[inline(always)]
pub(crate) fn sin_cos_reduced<T: Real>(x: T) -> (T, T, T) {
    // π/2 = P1 + P2 + P3; P1 and P2 have few significant bits, so that y·P1 and y·P2 are exact
    // for the integers y of the domain and x − y·P1 is exact (Sterbenz).
    const P1: f64 = 1.5707963109016418;
    const P2: f64 = 1.5893254712295857e-08;
    const P3: f64 = 6.123233995736766e-17;
    const SIN: [f64; 6] = [
        -0.1666666666666663,
        0.008333333333322118,
        -0.0001984126982958954,
        2.7557313621385722e-06,
        -2.5050747762857807e-08,
        1.5896230157654656e-10,
    ];
    const COS: [f64; 6] = [
        0.041666666666666595,
        -0.0013888888888873056,
        2.4801587288851704e-05,
        -2.755731417929674e-07,
        2.087570084197473e-09,
        -1.1358536521387682e-11,
    ];
    let y = round_to_integer(x * T::splat(std::f64::consts::FRAC_2_PI));
    let r = ((x - y * T::splat(P1)) - y * T::splat(P2)) - y * T::splat(P3);
    let z = r * r;
    let horner = |c: &[f64; 6]| {
        let mut p = T::splat(c[5]);
        for k in (0..5).rev() {
            p = p * z + T::splat(c[k]);
        }
        p
    };
    let s = r + r * z * horner(&SIN);
    let c = (T::splat(1.0) - T::splat(0.5) * z) + z * z * horner(&COS);
    (s, c, y)
}

/// `(sin x, cos x)` from [`sin_cos_reduced`] in lanes, by masks.
#[inline(always)]
pub(crate) fn quadrant_lanes<T: Real>(x: T, s: T, c: T, y: T) -> (T, T) {
    // The quadrant q = y mod 4, as y − 4·round(y/4) ∈ {−2, −1, 0, 1, 2} (exact).
    let q = y - T::splat(4.0) * round_to_integer(y * T::splat(0.25));
    let half = T::splat(0.5);
    let odd = T::and(half.le(q.abs()), q.abs().le(T::splat(1.5)));
    // sin is −s at q = ±2, −c at q = −1; cos is −s at q = 1, −c at q = ±2.
    let sin_negative = T::or(q.le(-half), T::splat(1.5).le(q));
    let cos_negative = T::or(half.le(q), q.le(T::splat(-1.5)));
    let (s, c) = (T::select(odd, c, s), T::select(odd, s, c));
    // sin(±0) = ±0 (the polynomial gives +0 for both).
    let s = T::select(x.abs().le(T::splat(0.0)), x, T::select(sin_negative, -s, s));
    (s, T::select(cos_negative, -c, c))
}

/// `(sin x, cos x)` from [`sin_cos_reduced`] for one value, by the quadrant's integer: the
/// choice of [`quadrant_lanes`].
#[inline(always)]
pub(crate) fn quadrant_f64(x: f64, s: f64, c: f64, y: f64) -> (f64, f64) {
    if x == 0.0 {
        // sin(±0) = ±0 (the polynomial gives +0 for both); cos 0 = 1.
        return (x, c);
    }
    // `y` is an integer of at most 652 in magnitude: exact as i64.
    match (y as i64) & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// Whether [`sin_cos_reduced`] serves `x`: `|x| ≤ SIN_COS_MAX_RAD` (not NaN).
#[inline(always)]
pub(crate) fn sin_cos_in_domain<T: Real>(x: T) -> T::Mask {
    x.abs().le(T::splat(SIN_COS_MAX_RAD))
}

/// tan(3π/8): beyond it, `atan t = π/2 + atan(−1/t)`.
const TAN_3PI_8: f64 = 2.414213562373095;

/// π/2 − its nearest double.
const MORE_BITS: f64 = 6.123233995736766e-17;
/// π − its nearest double.
const PI_REST: f64 = 1.2246467991473532e-16;

/// Cephes' rational form of `atan u` for `|u| ≤ 0.66`: `u + u·z·P(z)/Q(z)`, `z = u²`.
#[inline(always)]
fn atan_rational<T: Real>(u: T) -> T {
    const P: [f64; 5] = [
        -0.8750608600031904,
        -16.157537187333652,
        -75.00855792314705,
        -122.88666844901361,
        -64.85021904942025,
    ];
    const Q: [f64; 5] = [
        24.858464901423062,
        165.02700983169885,
        432.88106049129027,
        485.3903996359137,
        194.5506571482614,
    ];
    let z = u * u;
    let mut num = T::splat(P[0]);
    for p in &P[1..] {
        num = num * z + T::splat(*p);
    }
    let mut den = z + T::splat(Q[0]);
    for q in &Q[1..] {
        den = den * z + T::splat(*q);
    }
    u * (z * num / den) + u
}

/// `atan2(y, x)` for finite, non-zero `y` and `x` of magnitude at most [`ATAN2_MAX`], in lanes
/// (masks): Cephes' reduction of `t = |y/x|` to `|u| ≤ 0.66` (`u = t`, `(t − 1)/(t + 1)` plus
/// π/4, or `−1/t` plus π/2), each `u` formed from `|y|` and `|x|` by one division, then
/// [`atan_rational`], the sign of `y/x`, and ±π where `x < 0`. [`atan2_f64`] makes the same
/// choices by branches, with the same operations.
#[inline(always)]
pub(crate) fn atan2_lanes<T: Real>(y: T, x: T) -> T {
    let zero = T::splat(0.0);
    let (ay, ax) = (y.abs(), x.abs());
    let big = T::not(ay.le(T::splat(TAN_3PI_8) * ax));
    let mid = T::and(T::not(big), T::not(ay.le(T::splat(0.66) * ax)));
    let num_u = T::select(big, -ax, T::select(mid, ay - ax, ay));
    let den_u = T::select(big, ay, T::select(mid, ay + ax, ax));
    let u = num_u / den_u;
    let base = T::select(
        big,
        T::splat(std::f64::consts::FRAC_PI_2),
        T::select(mid, T::splat(std::f64::consts::FRAC_PI_4), zero),
    );
    let extra = T::select(
        big,
        T::splat(MORE_BITS),
        T::select(mid, T::splat(0.5 * MORE_BITS), zero),
    );
    let a = base + (atan_rational(u) + extra);
    // y/x < 0 exactly where one of them is.
    let negative_x = x.le(zero);
    let below = y.le(zero);
    let opposite = T::and(T::or(negative_x, below), T::not(T::and(negative_x, below)));
    let atan = T::select(opposite, -a, a);
    // ±π where x < 0, as its nearest double and the rest.
    let pi = T::splat(std::f64::consts::PI);
    let pi_rest = T::splat(PI_REST);
    let turn = T::select(negative_x, T::select(below, -pi, pi), zero);
    let turn_rest = T::select(negative_x, T::select(below, -pi_rest, pi_rest), zero);
    turn + (atan + turn_rest)
}

/// [`atan2_lanes`] for one value, its choices by branches.
#[inline(always)]
pub(crate) fn atan2_f64(y: f64, x: f64) -> f64 {
    let (ay, ax) = (y.abs(), x.abs());
    let a = if ay > TAN_3PI_8 * ax {
        std::f64::consts::FRAC_PI_2 + (atan_rational(-ax / ay) + MORE_BITS)
    } else if ay > 0.66 * ax {
        std::f64::consts::FRAC_PI_4 + (atan_rational((ay - ax) / (ay + ax)) + 0.5 * MORE_BITS)
    } else {
        0.0 + (atan_rational(ay / ax) + 0.0)
    };
    let (negative_x, below) = (x <= 0.0, y <= 0.0);
    let atan = if negative_x != below { -a } else { a };
    let (turn, turn_rest) = match (negative_x, below) {
        (false, _) => (0.0, 0.0),
        (true, false) => (std::f64::consts::PI, PI_REST),
        (true, true) => (-std::f64::consts::PI, -PI_REST),
    };
    turn + (atan + turn_rest)
}

/// The largest `|y|`, `|x|` that [`Real::atan2`] serves itself (`|y| + |x|` must not overflow).
pub const ATAN2_MAX: f64 = 1e300;

/// Whether [`atan2_lanes`] and [`atan2_f64`] serve `(y, x)`: both non-zero and at most [`ATAN2_MAX`] in magnitude
/// (so finite).
#[inline(always)]
pub(crate) fn atan2_in_domain<T: Real>(y: T, x: T) -> T::Mask {
    let (ay, ax) = (y.abs(), x.abs());
    let max = T::splat(ATAN2_MAX);
    T::and(
        T::and(ay.positive(), ax.positive()),
        T::and(ay.le(max), ax.le(max)),
    )
}

#[cfg(test)]
mod tests {
    use crate::lanes::{F64x4, LANES, Real};
    use proptest::prelude::*;

    /// The error of `got` in units in the last place of `want` (the spacing of doubles at
    /// `want`), beyond an absolute allowance `abs`.
    fn ulps(got: f64, want: f64, abs: f64) -> f64 {
        let spacing = if want == 0.0 {
            f64::MIN_POSITIVE
        } else {
            let e = want.abs().log2().floor() as i32;
            2f64.powi(e - 52).max(f64::MIN_POSITIVE)
        };
        (((got - want).abs() - abs).max(0.0)) / spacing
    }

    fn worst_sin_cos(xs: impl Iterator<Item = f64>) -> (f64, f64) {
        let mut worst = (0.0, 0.0);
        for x in xs {
            let (s, c) = Real::sin_cos(x);
            let (s0, c0) = x.sin_cos();
            let e = ulps(s, s0, 1e-20).max(ulps(c, c0, 1e-20));
            if e > worst.0 {
                worst = (e, x);
            }
        }
        worst
    }

    #[test]
    fn sin_cos_is_within_two_ulp_over_its_domain() {
        let n = 2_000_000;
        let dense = (0..=n).map(|i| -7.0 + 14.0 * i as f64 / n as f64);
        let (e, x) = worst_sin_cos(dense);
        assert!(e <= 2.0, "{e} ulp at {x}");
        let wide = (0..=n).map(|i| -1024.0 + 2048.0 * i as f64 / n as f64);
        let (e, x) = worst_sin_cos(wide);
        assert!(e <= 2.0, "{e} ulp at {x}");
        // Next to the multiples of π/2, where the reduced argument is smallest.
        let near = (-600..=600).flat_map(|k| {
            let m = k as f64 * std::f64::consts::FRAC_PI_2;
            (-50..=50).map(move |j| m + j as f64 * 1e-12 * m.abs().max(1.0))
        });
        let (e, x) = worst_sin_cos(near);
        assert!(e <= 2.0, "{e} ulp at {x}");
        let tiny = (-300..0).map(|p| 10f64.powi(p / 10));
        let (e, x) = worst_sin_cos(tiny.clone().chain(tiny.map(|v| -v)));
        assert!(e <= 2.0, "{e} ulp at {x}");
    }

    #[test]
    fn sin_cos_outside_its_domain_is_the_platforms() {
        for x in [
            1_024.000_000_000_1,
            -3e5,
            1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ] {
            let (s, c) = Real::sin_cos(x);
            let (s0, c0) = x.sin_cos();
            assert_eq!(
                (s.to_bits(), c.to_bits()),
                (s0.to_bits(), c0.to_bits()),
                "{x}"
            );
        }
        for x in [0.0, -0.0] {
            let (s, c) = Real::sin_cos(x);
            assert_eq!((s.to_bits(), c), (x.to_bits(), 1.0), "{x}");
        }
    }

    fn worst_atan2(points: impl Iterator<Item = (f64, f64)>) -> (f64, (f64, f64)) {
        let mut worst = (0.0, (0.0, 0.0));
        for (y, x) in points {
            let e = ulps(Real::atan2(y, x), y.atan2(x), 0.0);
            if e > worst.0 {
                worst = (e, (y, x));
            }
        }
        worst
    }

    #[test]
    fn atan2_is_within_two_ulp() {
        // Every direction, finely, and ratios from 1e-300 to 1e300.
        let n = 2_000_000;
        let circle = (0..n).map(|i| {
            let a = -std::f64::consts::PI + std::f64::consts::TAU * (i as f64 + 0.5) / n as f64;
            let (s, c) = a.sin_cos();
            (s * 3.7e4, c * 3.7e4)
        });
        let (e, p) = worst_atan2(circle);
        assert!(e <= 2.0, "{e} ulp at {p:?}");
        let ratios = (-300..=300).flat_map(|p| {
            let t = 10f64.powi(p) * 1.234_567;
            [
                (t, 1.0),
                (-t, 1.0),
                (t, -1.0),
                (-t, -1.0),
                (1.0, t),
                (-1.0, -t),
            ]
        });
        let (e, p) = worst_atan2(ratios);
        assert!(e <= 2.0, "{e} ulp at {p:?}");
        // Next to the thresholds of the reduction.
        let edges = [0.66, super::TAN_3PI_8]
            .into_iter()
            .flat_map(|t| (-1000..=1000).map(move |j| (t * (1.0 + j as f64 * 1e-15), 1.0)));
        let (e, p) = worst_atan2(edges);
        assert!(e <= 2.0, "{e} ulp at {p:?}");
    }

    #[test]
    fn atan2_at_zeros_and_non_finite_is_the_platforms() {
        let special = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        for y in special {
            for x in special {
                let (a, a0) = (Real::atan2(y, x), y.atan2(x));
                assert!(
                    a.to_bits() == a0.to_bits() || (a.is_nan() && a0.is_nan()),
                    "atan2({y}, {x}) = {a}, platform {a0}"
                );
            }
        }
    }

    #[test]
    fn lanes_choose_every_branch_as_the_scalar_functions() {
        // Both sides of every multiple of π/4 in the domain, and its ends and zeros.
        let mut xs = vec![0.0, -0.0, 1024.0, -1024.0, 5e-324, -5e-324];
        for k in -1304..=1304 {
            let m = k as f64 * std::f64::consts::FRAC_PI_4;
            xs.extend([m, m * (1.0 + 1e-15), m * (1.0 - 1e-15), m + 1e-3, m - 1e-3]);
        }
        for q in xs.chunks(LANES) {
            let v: [f64; LANES] = std::array::from_fn(|l| q.get(l).copied().unwrap_or(0.5));
            let (s, c) = F64x4(v).sin_cos();
            for (l, x) in v.into_iter().enumerate() {
                let (s0, c0) = Real::sin_cos(x);
                assert_eq!(
                    (s.0[l].to_bits(), c.0[l].to_bits()),
                    (s0.to_bits(), c0.to_bits()),
                    "{x}"
                );
            }
        }
        // atan2 on both sides of its reduction's thresholds, in every quadrant.
        let mut pts = Vec::new();
        for t in [0.66, super::TAN_3PI_8, 1.0, 1e-310, 1e300] {
            for j in -20..=20 {
                let y = t * (1.0 + j as f64 * 1e-16);
                for (sy, sx) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
                    pts.push((sy * y, sx * 1.0));
                    pts.push((sx * 1.0, sy * y));
                }
            }
        }
        for q in pts.chunks(LANES) {
            let v: [(f64, f64); LANES] =
                std::array::from_fn(|l| q.get(l).copied().unwrap_or((1.0, 2.0)));
            let a = F64x4(v.map(|p| p.0)).atan2(F64x4(v.map(|p| p.1)));
            for (l, (y, x)) in v.into_iter().enumerate() {
                assert_eq!(a.0[l].to_bits(), Real::atan2(y, x).to_bits(), "({y}, {x})");
            }
        }
    }

    proptest! {
        /// Each lane of the four-lane functions is the `f64` function's bits, whatever the
        /// other lanes hold (in the domain or not).
        #[test]
        fn lanes_are_the_scalar_bits(
            xs in proptest::array::uniform4(prop_oneof![
                -8.0..8.0f64,
                -1100.0..1100.0f64,
                Just(0.0),
                Just(f64::NAN),
                Just(1e10),
            ]),
            ys in proptest::array::uniform4(prop_oneof![
                -1e5..1e5f64,
                Just(0.0),
                Just(-0.0),
                Just(f64::INFINITY),
            ]),
        ) {
            let (s, c) = F64x4(xs).sin_cos();
            let a = F64x4(ys).atan2(F64x4(xs));
            for l in 0..LANES {
                let (s0, c0) = Real::sin_cos(xs[l]);
                prop_assert_eq!(s.0[l].to_bits(), s0.to_bits());
                prop_assert_eq!(c.0[l].to_bits(), c0.to_bits());
                let a0 = Real::atan2(ys[l], xs[l]);
                prop_assert!(a.0[l].to_bits() == a0.to_bits() || (a.0[l].is_nan() && a0.is_nan()));
            }
        }
    }
}
