//! Lower Cholesky factors: factorisation, rank-one update and downdate, the triangular factor of
//! a sum of outer products (by QR), the triangular solve.

use nalgebra::{DMatrix, DVector};

/// The lower Cholesky factor of a symmetric matrix (its lower triangle is read), or `None` if it
/// is not positive definite.
pub(crate) fn cholesky(p: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = p.nrows();
    let mut l = DMatrix::zeros(n, n);
    for j in 0..n {
        let mut d = p[(j, j)];
        for k in 0..j {
            d -= l[(j, k)] * l[(j, k)];
        }
        if !(d > 0.0 && d.is_finite()) {
            return None;
        }
        let d = d.sqrt();
        l[(j, j)] = d;
        for i in (j + 1)..n {
            let mut v = p[(i, j)];
            for k in 0..j {
                v -= l[(i, k)] * l[(j, k)];
            }
            l[(i, j)] = v / d;
        }
    }
    Some(l)
}

/// Turns the lower factor `l` of `A = LLᵀ` into that of `A + sign·xxᵀ` (`sign` = ±1) in place, by
/// plane rotations (update) or hyperbolic ones (downdate); `x` is used as scratch. Returns `false`
/// if a pivot is not positive (a downdate that would leave `A` indefinite): `l` is then partly
/// modified and must be discarded.
pub(crate) fn rank_one(l: &mut DMatrix<f64>, x: &mut DVector<f64>, sign: f64) -> bool {
    let n = l.nrows();
    for k in 0..n {
        let lkk = l[(k, k)];
        let r2 = lkk * lkk + sign * x[k] * x[k];
        if !(r2 > 0.0 && r2.is_finite()) {
            return false;
        }
        let r = r2.sqrt();
        let c = r / lkk;
        let s = x[k] / lkk;
        l[(k, k)] = r;
        for i in (k + 1)..n {
            let lik = (l[(i, k)] + sign * s * x[i]) / c;
            l[(i, k)] = lik;
            x[i] = c * x[i] - s * lik;
        }
    }
    true
}

/// The lower triangular `S` (positive diagonal) with `SSᵀ = AAᵀ`, for `A` with at least as many
/// columns as rows: from the QR factorisation `Aᵀ = QR`, `S = Rᵀ`, so `AAᵀ` is never formed.
/// `None` if `AAᵀ` is singular.
pub(crate) fn lower_factor_of_columns(a: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let m = a.nrows();
    let r = a.transpose().qr().unpack_r();
    let mut s = r.transpose();
    for j in 0..m {
        let d = s[(j, j)];
        if !(d != 0.0 && d.is_finite()) {
            return None;
        }
        if d < 0.0 {
            // Householder QR leaves signs free: flip a column of S (a row of R) to make it positive.
            s.column_mut(j).neg_mut();
        }
    }
    Some(s)
}

/// Solves `L y = b` in place for lower triangular `L` (non-zero diagonal).
pub(crate) fn solve_lower(l: &DMatrix<f64>, b: &mut DVector<f64>) {
    for i in 0..l.nrows() {
        let mut v = b[i];
        for k in 0..i {
            v -= l[(i, k)] * b[k];
        }
        b[i] = v / l[(i, i)];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spd(n: usize, seed: u64) -> DMatrix<f64> {
        // A deterministic, well-conditioned SPD matrix: BBᵀ + n I.
        let b = DMatrix::from_fn(n, n, |i, j| {
            (((i * 7 + j * 13) as u64 + seed) % 11) as f64 / 5.0 - 1.0
        });
        &b * b.transpose() + DMatrix::identity(n, n) * n as f64
    }

    fn max_diff(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
        (a - b).abs().max()
    }

    #[test]
    fn cholesky_reconstructs() {
        let p = spd(7, 3);
        let l = cholesky(&p).unwrap();
        assert!(max_diff(&(&l * l.transpose()), &p) < 1e-12 * p.abs().max());
        assert!(cholesky(&(-p)).is_none());
    }

    #[test]
    fn rank_one_update_and_downdate_reconstruct() {
        let p = spd(6, 1);
        let x = DVector::from_fn(6, |i, _| 0.3 * i as f64 - 0.7);
        for sign in [1.0, -1.0] {
            let mut l = cholesky(&p).unwrap();
            let mut scratch = x.clone();
            assert!(rank_one(&mut l, &mut scratch, sign));
            let want = &p + &x * x.transpose() * sign;
            assert!(max_diff(&(&l * l.transpose()), &want) < 1e-12 * p.abs().max());
            assert!((0..6).all(|i| l[(i, i)] > 0.0));
            for i in 0..6 {
                for j in (i + 1)..6 {
                    assert_eq!(l[(i, j)], 0.0);
                }
            }
        }
        // A downdate through zero: P − 2 e₀e₀ᵀ p₀₀ is indefinite.
        let mut l = cholesky(&p).unwrap();
        let mut big = DVector::zeros(6);
        big[0] = (2.0 * p[(0, 0)]).sqrt();
        assert!(!rank_one(&mut l, &mut big, -1.0));
    }

    #[test]
    fn factor_of_columns_and_solves() {
        let a = DMatrix::from_fn(3, 9, |i, j| ((i + 2 * j) as f64).sin());
        let s = lower_factor_of_columns(&a).unwrap();
        let aat = &a * a.transpose();
        assert!(max_diff(&(&s * s.transpose()), &aat) < 1e-12 * aat.abs().max());
        assert!((0..3).all(|i| s[(i, i)] > 0.0) && s[(0, 1)] == 0.0);
        let b = DVector::from_vec(vec![1.0, -2.0, 0.5]);
        let mut y = b.clone();
        solve_lower(&s, &mut y);
        assert!((&s * &y - &b).norm() < 1e-12);
        assert!(lower_factor_of_columns(&DMatrix::zeros(3, 9)).is_none());
    }
}
