//! The measurement update of both forms, from the transform's moments.

use super::factor::{cholesky, lower_factor_of_columns, rank_one, solve_lower};
use super::sigma::{Transformed, Weights};
use crate::FilterError;
use nalgebra::{DMatrix, DVector};

/// What an update needs: `ȳ`, `P_yy = CCᵀ + c·ddᵀ` and `P_by`.
pub(super) struct Moments {
    /// `ȳ`.
    pub mean: DVector<f64>,
    /// `C`: the slope, curvature and noise columns (the weighted deviations, rotated pairwise).
    columns: DMatrix<f64>,
    /// `d = ȳ − y₀`.
    offset: DVector<f64>,
    /// `c = β − α²`.
    correction: f64,
    /// `P_by`.
    cross: DMatrix<f64>,
}

impl Moments {
    /// The moments of the transform `t` of the state with lower factor `s`.
    pub(super) fn new(t: Transformed, w: &Weights, s: &DMatrix<f64>) -> Self {
        let (m, n) = t.slopes.shape();
        let mut columns = DMatrix::zeros(m, n + t.spread.ncols());
        columns.columns_mut(0, n).copy_from(&t.slopes);
        columns
            .columns_mut(n, t.spread.ncols())
            .copy_from(&t.spread);
        Self {
            // P_by = Σ W (χᵢ − x̂)(yᵢ − ȳ)ᵀ: a pair ±γsⱼ gives W γ sⱼ (e₊ − e₋)ᵀ = sⱼ slopeⱼᵀ.
            cross: s * t.slopes.transpose(),
            columns,
            mean: t.mean,
            offset: t.offset,
            correction: w.correction,
        }
    }
}

/// The state, its factor and covariance after an update, and the update's NIS.
pub(super) struct Updated {
    pub x: DVector<f64>,
    pub s: DMatrix<f64>,
    pub p: DMatrix<f64>,
    pub nis: f64,
}

/// The covariance form: `K = P_by P_yy⁻¹`, `P − K P_yy Kᵀ` symmetrised and factorised.
pub(super) fn covariance_form(
    x: &DVector<f64>,
    p: &DMatrix<f64>,
    m: &Moments,
    fail: impl Fn(&'static str) -> FilterError,
) -> Result<Updated, FilterError> {
    let c = &m.columns;
    let pyy = c * c.transpose() + &m.offset * m.offset.transpose() * m.correction;
    let chol = nalgebra::Cholesky::new(pyy.clone()).ok_or_else(|| fail("innovation"))?;
    // K = P_by P_yy⁻¹, from Kᵀ = P_yy⁻¹ P_byᵀ.
    let k = chol.solve(&m.cross.transpose()).transpose();
    let nis = m.mean.dot(&chol.solve(&m.mean));
    let x = x - &k * &m.mean;
    let mut p = p - &k * &pyy * k.transpose();
    p = (&p + p.transpose()) * 0.5;
    let s = cholesky(&p).ok_or_else(|| fail("state"))?;
    Ok(Updated { x, s, p, nis })
}

/// The square-root form: `S_y` by QR (and the rank-one term), `U = K S_y` by triangular solves,
/// `S` downdated by the columns of `U`. `P` is formed from `S` only to report it.
pub(super) fn square_root_form(
    x: &DVector<f64>,
    s: &DMatrix<f64>,
    m: &Moments,
    fail: impl Fn(&'static str) -> FilterError,
) -> Result<Updated, FilterError> {
    let mut sy = lower_factor_of_columns(&m.columns).ok_or_else(|| fail("innovation"))?;
    if m.correction != 0.0 {
        let mut u = &m.offset * m.correction.abs().sqrt();
        if !rank_one(&mut sy, &mut u, m.correction.signum()) {
            return Err(fail("innovation"));
        }
    }
    // U = K S_y = P_by S_y⁻ᵀ, row by row: S_y uᵢ = (row i of P_by)ᵀ.
    let mut u = m.cross.clone();
    for i in 0..u.nrows() {
        let mut row = u.row(i).transpose();
        solve_lower(&sy, &mut row);
        u.row_mut(i).copy_from(&row.transpose());
    }
    // K ȳ = U S_y⁻¹ ȳ, and the NIS is |S_y⁻¹ ȳ|².
    let mut z = m.mean.clone();
    solve_lower(&sy, &mut z);
    let nis = z.norm_squared();
    let x = x - &u * &z;
    let mut s = s.clone();
    for j in 0..u.ncols() {
        let mut col = u.column(j).into_owned();
        if !rank_one(&mut s, &mut col, -1.0) {
            return Err(fail("state"));
        }
    }
    let p = &s * s.transpose();
    Ok(Updated { x, s, p, nis })
}
