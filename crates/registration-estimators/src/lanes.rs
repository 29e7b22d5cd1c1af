//! The Kalman update of [`crate::KalmanFilter`] written once, for one filter (`f64`) or for
//! [`LANES`] filters at a time in SIMD lanes ([`F64x4`]).
//!
//! A Monte Carlo study runs the same filter on many runs whose data differ but whose arithmetic
//! does not: with the runs' numbers side by side (a structure of arrays, `[F64x4; N]` for a
//! state), every multiply and add of the update serves four runs in one vector instruction, and
//! each lane computes exactly what [`crate::KalmanFilter`] computes for that run alone (the same
//! operations in the same order: IEEE arithmetic is lane-wise, and no operation is fused), so the
//! results are bit for bit those of the scalar filter. Where a lane's update must be refused (a
//! non-finite input, an innovation or state covariance that is not positive definite, or simply
//! no data for that run at this epoch) the lane keeps its old state: every step is computed for
//! all lanes, and the lanes are committed or not by masks at the end.
//!
//! Matrices are stored as nalgebra stores them, column-major: `p[j][i]` is `P(i, j)`, `h[k][c]`
//! is `H(c, k)`, so that [`crate::KalmanFilter`] passes its own storage without copying.
//!
//! The Monte Carlo study's filters in lanes (`BiasFilterLanes`, `PairLanes`, ...) are here too,
//! not among the crate's estimators: they are the study's machinery, tested lane for lane against
//! the scalar filters, not an API for estimating biases.

// Matrix code indexes by row and column, as the formulas do.
#![allow(clippy::needless_range_loop)]

pub use crate::component::physical_valid_lanes;
pub use crate::lane_filter::{BiasFilterLanes, KalmanLanes, LinearisedPair, PairLanes};
pub use crate::observation::{BlockLanes, measured_block_lanes};
pub use registration_frames::lanes::{F64x4, LANES, M64x4, Real};

/// The `LDLᵀ` factors of a symmetric `N×N` matrix: `l[i][k] = L(i,k)·D(k)` below the diagonal,
/// and `1/D(k)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Factors<T, const N: usize> {
    /// `L(i,k)·D(k)` for `k < i` (other entries unused).
    pub l: [[T; N]; N],
    /// `1/D(k)`.
    pub inv_d: [T; N],
}

impl<T: Real, const N: usize> Factors<T, N> {
    /// All zeros (to be overwritten by [`ldl_factors`]).
    pub fn zeros() -> Self {
        Self {
            l: [[T::splat(0.0); N]; N],
            inv_d: [T::splat(0.0); N],
        }
    }
}

/// Writes the `LDLᵀ` factors of the symmetric `p` (column-major, `p[j][i] = P(i,j)`) into `f`
/// (no square roots, one division per column, about `N³/6` multiply-adds); the mask tells the
/// lanes whose pivots were all finite and > 0 (positive definite). A lane that fails keeps
/// computing (its values are then meaningless).
#[inline(always)]
pub fn ldl_factors<T: Real, const N: usize>(p: &[[T; N]; N], f: &mut Factors<T, N>) -> T::Mask {
    // Every pivot finite and > 0 exactly where `Σ 0·D_k` is finite (see `all_finite`) and the
    // smallest pivot is > 0: three vector operations a column instead of a mask each.
    let zero = T::splat(0.0);
    let mut non_finite = zero;
    let mut smallest = T::splat(f64::INFINITY);
    for j in 0..N {
        let mut dj = p[j][j];
        for k in 0..j {
            dj -= f.l[j][k] * f.l[j][k] * f.inv_d[k];
        }
        non_finite += dj * zero;
        smallest = smallest.min(dj);
        f.inv_d[j] = T::splat(1.0) / dj;
        for i in (j + 1)..N {
            let mut v = p[j][i];
            for k in 0..j {
                v -= f.l[i][k] * f.l[j][k] * f.inv_d[k];
            }
            f.l[i][j] = v;
        }
    }
    T::and(non_finite.finite(), smallest.positive())
}

/// `eᵀP⁻¹e` from the `LDLᵀ` factors of `P`: `L y = e`, `Σ y_k²/D_k`.
#[inline(always)]
pub fn nees_from_factors<T: Real, const N: usize>(f: &Factors<T, N>, e: &[T; N]) -> T {
    // `y[k]` holds `y_k/D_k`, which the stored `L(i,k)·D(k)` multiplies into `L(i,k)·y_k`: two
    // operations per term instead of three.
    let mut y = [T::splat(0.0); N];
    let mut nees = T::splat(0.0);
    for i in 0..N {
        let mut v = e[i];
        for k in 0..i {
            v -= f.l[i][k] * y[k];
        }
        let scaled = v * f.inv_d[i];
        y[i] = scaled;
        nees += v * scaled;
    }
    nees
}

/// Inverse of a symmetric 3×3 matrix (column-major; only the upper triangle is read) where it is
/// positive definite (Sylvester's criterion on the leading minors, then the adjugate); the mask
/// tells where.
#[inline(always)]
pub fn spd_inverse3<T: Real>(s: &[[T; 3]; 3]) -> ([[T; 3]; 3], T::Mask) {
    let (a, b, c) = (s[0][0], s[1][0], s[2][0]);
    let (e, f, i) = (s[1][1], s[2][1], s[2][2]);
    let m11 = e * i - f * f;
    let m12 = c * f - b * i;
    let m13 = b * f - c * e;
    let det = a * m11 + b * m12 + c * m13;
    let m22 = a * i - c * c;
    let m23 = b * c - a * f;
    let m33 = a * e - b * b;
    let ok = T::and(T::and(a.positive(), m33.positive()), det.positive_finite());
    let inv = T::splat(1.0) / det;
    (
        [
            [m11 * inv, m12 * inv, m13 * inv],
            [m12 * inv, m22 * inv, m23 * inv],
            [m13 * inv, m23 * inv, m33 * inv],
        ],
        ok,
    )
}

/// What [`kalman_step`] did, per lane.
#[derive(Debug, Clone, Copy)]
pub struct UpdateMasks<T: Real> {
    /// `z`, `H`, `R` were finite (in that order of checking).
    pub finite_z: T::Mask,
    /// `H` was finite.
    pub finite_h: T::Mask,
    /// `R` was finite.
    pub finite_r: T::Mask,
    /// `S = HPHᵀ + R` was positive definite.
    pub innovation: T::Mask,
    /// The updated state covariance was positive definite.
    pub state: T::Mask,
    /// The lanes committed: active, finite, both positive definite.
    pub committed: T::Mask,
    /// `ν = z − Hx̂⁻`.
    pub innovation_m: [T; 3],
    /// `νᵀS⁻¹ν`.
    pub nis: T,
}

fn all_finite<T: Real>(v: &[T]) -> T::Mask {
    // `0·x` is ±0 for a finite `x` and NaN for ±∞ or NaN, so the sum is finite exactly where
    // every value is (two operations a value instead of a mask each).
    let zero = T::splat(0.0);
    let mut acc = zero;
    for x in v {
        acc += *x * zero;
    }
    acc.finite()
}

/// Takes the lanes of `committed` from `next_p` and `scratch` into `p` and `factors` (the others
/// keep theirs): the last step of an update after [`kalman_step`].
#[inline(always)]
pub fn commit<T: Real, const N: usize>(
    p: &mut [[T; N]; N],
    factors: &mut Factors<T, N>,
    next_p: &[[T; N]; N],
    scratch: &Factors<T, N>,
    committed: T::Mask,
) {
    if T::all(committed) {
        // (A copy, not a swap, which would move three times as much.)
        *p = *next_p;
        *factors = *scratch;
        return;
    }
    for i in 0..N {
        factors.inv_d[i] = T::select(committed, scratch.inv_d[i], factors.inv_d[i]);
        for j in 0..N {
            p[j][i] = T::select(committed, next_p[j][i], p[j][i]);
            factors.l[j][i] = T::select(committed, scratch.l[j][i], factors.l[j][i]);
        }
    }
}

/// One measurement update `z = Hx + v`, `v ~ N(0, R)`, of the constant state `x`, `P` with the
/// expanded Joseph form `P + KE + (KE)ᵀ`, `E = ½SKᵀ − HP` (see
/// [`crate::CovarianceUpdate::JosephExpanded`]), checked positive definite by `LDLᵀ` (whose
/// factors are kept for NEES), up to its last step: the state `x` of the lanes of `active` that
/// pass every check (the committed lanes) is updated, and the new covariance and its factors are
/// written into `next_p` and `scratch` for every lane (their contents on entry do not matter).
/// The caller commits them: by [`commit`] into `P` and its factors, or, where every lane
/// committed, by taking `next_p` and `scratch` as the new ones (a study's lanes swap two buffers
/// instead of copying one into the other).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn kalman_step<T: Real, const N: usize>(
    x: &mut [T; N],
    p: &[[T; N]; N],
    next_p: &mut [[T; N]; N],
    scratch: &mut Factors<T, N>,
    z: &[T; 3],
    h: &[[T; 3]; N],
    r: &[[T; 3]; 3],
    active: T::Mask,
) -> UpdateMasks<T> {
    let finite_z = all_finite(z);
    let finite_h = all_finite(h.as_flattened());
    let finite_r = all_finite(r.as_flattened());
    // ν = z − Hx
    let mut nu = *z;
    for k in 0..N {
        for c in 0..3 {
            nu[c] -= h[k][c] * x[k];
        }
    }
    // HP (3×N), hp[j][c] = Σ_k H(c,k) P(k,j)
    let zero = T::splat(0.0);
    let mut hp = [[zero; 3]; N];
    for j in 0..N {
        // (Summed in registers, stored once.)
        let mut col = [zero; 3];
        for k in 0..N {
            let pkj = p[j][k];
            for c in 0..3 {
                col[c] += h[k][c] * pkj;
            }
        }
        hp[j] = col;
    }
    // S = HPHᵀ + R (upper triangle, mirrored)
    let mut s = *r;
    for d in 0..3 {
        for c in 0..=d {
            let mut v = zero;
            for k in 0..N {
                v += hp[k][c] * h[k][d];
            }
            s[d][c] = r[d][c] + v;
            s[c][d] = s[d][c];
        }
    }
    let (s_inv, innovation) = spd_inverse3(&s);
    // K = (HP)ᵀ S⁻¹ (N×3), k[c][i] = K(i,c)
    let mut k = [[zero; N]; 3];
    for c in 0..3 {
        for i in 0..N {
            k[c][i] = hp[i][0] * s_inv[c][0] + hp[i][1] * s_inv[c][1] + hp[i][2] * s_inv[c][2];
        }
    }
    let mut nis = zero;
    for c in 0..3 {
        nis += nu[c] * (s_inv[0][c] * nu[0] + s_inv[1][c] * nu[1] + s_inv[2][c] * nu[2]);
    }
    // E = ½SKᵀ − HP (3×N), e[j][c]
    let half = T::splat(0.5);
    let mut e = [[zero; 3]; N];
    for j in 0..N {
        for c in 0..3 {
            let ske = s[0][c] * k[0][j] + s[1][c] * k[1][j] + s[2][c] * k[2][j];
            e[j][c] = ske * half - hp[j][c];
        }
    }
    // P⁺ = P + KE + (KE)ᵀ, upper triangle then mirrored.
    let next = next_p;
    for j in 0..N {
        for i in 0..=j {
            let mut acc = zero;
            for c in 0..3 {
                acc += k[c][i] * e[j][c] + k[c][j] * e[i][c];
            }
            next[j][i] = p[j][i] + acc;
        }
    }
    for j in 0..N {
        for i in (j + 1)..N {
            next[j][i] = next[i][j];
        }
    }
    let state = ldl_factors(next, scratch);
    let committed = T::and(
        T::and(active, T::and(finite_z, T::and(finite_h, finite_r))),
        T::and(innovation, state),
    );
    for i in 0..N {
        let mut xi = x[i];
        for c in 0..3 {
            xi += k[c][i] * nu[c];
        }
        x[i] = T::select(committed, xi, x[i]);
    }
    UpdateMasks {
        finite_z,
        finite_h,
        finite_r,
        innovation,
        state,
        committed,
        innovation_m: nu,
        nis,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{SMatrix, SVector};
    use proptest::prelude::*;

    proptest! {
        /// The factors reproduce `P` (`L D Lᵀ`), and NEES from them is `eᵀP⁻¹e` by nalgebra's
        /// Cholesky solve, for covariances whose eigenvalues span up to twelve decades.
        #[test]
        fn factors_rebuild_p_and_give_nalgebras_nees(
            a in proptest::collection::vec(-1.0f64..1.0, 14 * 14),
            e in proptest::collection::vec(-10.0f64..10.0, 14),
            decades in 0.0f64..12.0,
        ) {
            const N: usize = 14;
            let a = SMatrix::<f64, N, N>::from_column_slice(&a);
            let scale = SMatrix::<f64, N, N>::from_diagonal(&SVector::from_fn(|i, _| {
                10f64.powf(-decades * i as f64 / (N - 1) as f64 / 2.0)
            }));
            let p = scale * (a * a.transpose() + SMatrix::identity() * 0.1) * scale;
            let mut f = Factors::<f64, N>::zeros();
            prop_assert!(ldl_factors(&p.data.0, &mut f));
            for i in 0..N {
                for j in 0..=i {
                    // P(i,j) = Σ_k L(i,k) D(k) L(j,k), with L(k,k) = 1.
                    let l = |r: usize, k: usize| if r == k { 1.0 } else { f.l[r][k] * f.inv_d[k] };
                    let v: f64 = (0..=j).map(|k| l(i, k) * l(j, k) / f.inv_d[k]).sum();
                    let tol = 1e-12 * (p[(i, i)] * p[(j, j)]).sqrt();
                    prop_assert!((v - p[(i, j)]).abs() <= tol, "P({i},{j}) {v} against {}", p[(i, j)]);
                }
            }
            let e = SVector::<f64, N>::from_column_slice(&e);
            let expected = e.dot(&p.cholesky().unwrap().solve(&e));
            let got = nees_from_factors(&f, &e.data.0[0]);
            prop_assert!((got - expected).abs() <= 1e-9 * expected, "{got} against {expected}");
        }
    }
}
