//! Sigma-point weights and the unscented transform of one epoch over the augmented state
//! `(b, v)`.

use super::plots::Geometry;
use super::{Kappa, SigmaScaling};
use crate::{Component, FilterError, biases_of};
use nalgebra::{DMatrix, DVector, Vector3};

/// The weights of the scaled transform for an augmented dimension `L`, with `s = L + λ =
/// α²(L + κ)`: the `2L` points `±√s` columns of the square root carry `1/(2s)` each, the central
/// one `1 − L/s` in the mean.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Weights {
    /// `γ = √s`, the points' distance in units of the square root's columns.
    pub gamma: f64,
    /// `1/(2s)`, the weight of every non-central point.
    pub point: f64,
    /// `β − α²`: the covariance about the mean is the covariance about the central point plus
    /// this times `(ȳ − y₀)(ȳ − y₀)ᵀ` (see the module docs).
    pub correction: f64,
}

impl SigmaScaling {
    /// The weights for augmented dimension `dim`; refuses parameters that give `s ≤ 0`.
    pub(super) fn weights(&self, dim: usize) -> Result<Weights, FilterError> {
        let l = dim as f64;
        let kappa = match self.kappa {
            Kappa::ThreeMinusDimension => 3.0 - l,
            Kappa::Fixed(k) => k,
        };
        let s = self.alpha * self.alpha * (l + kappa);
        if !(s > 0.0 && s.is_finite() && self.alpha > 0.0 && self.beta.is_finite()) {
            return Err(FilterError::InvalidModel(format!(
                "sigma-point scaling α = {}, β = {}, κ = {kappa} gives α²(L + κ) = {s} for L = \
                 {dim}; it must be finite and > 0 (α > 0)",
                self.alpha, self.beta
            )));
        }
        Ok(Weights {
            gamma: s.sqrt(),
            point: 0.5 / s,
            correction: self.beta - self.alpha * self.alpha,
        })
    }
}

/// The transform of one epoch, as square-root columns.
///
/// Each `±` pair of sigma points (deviations `e₊`, `e₋` from the central point) contributes
/// `w(e₊e₊ᵀ + e₋e₋ᵀ) = (w/2)[(e₊ − e₋)(e₊ − e₋)ᵀ + (e₊ + e₋)(e₊ + e₋)ᵀ]` to the covariance about
/// the central point: the weighted deviations rotated pairwise (an orthogonal change of the
/// columns, which leaves `P_yy` and its triangular factor as they are) into a slope and a
/// curvature column.
#[derive(Debug, Clone)]
pub(super) struct Transformed {
    /// `ȳ`, the predicted mean with the noise at its prior mean (length `m`).
    pub mean: DVector<f64>,
    /// `(e₊ − e₋)/(2γ) = √(w/2)(e₊ − e₋)` along each column of the state's factor (`m × n`).
    pub slopes: DMatrix<f64>,
    /// The other columns (`m × (n + 6k)`): `√(w/2)(e₊ + e₋)` of each state pair, then
    /// `√(w/2)(e₊ − e₋)` and `√(w/2)(e₊ + e₋)` of each noise pair.
    pub spread: DMatrix<f64>,
    /// `ȳ − y₀` at the sigma points' centre (the rank-one term's vector, `β − α²` its weight).
    pub offset: DVector<f64>,
}

/// Every sighting's point at `values` (noise at the sigma points' centre).
fn points_at(
    geo: &Geometry<'_>,
    components: &[Component],
    values: &[f64],
    radars: usize,
) -> Result<Vec<Vector3<f64>>, FilterError> {
    let b = biases_of(components, values, radars)?;
    (0..geo.len())
        .map(|i| geo.point(i, &b[geo.radar(i)], &[0.0; 3]))
        .collect()
}

/// `y − y₀` from every sighting's point deviation `d_i = p_i − p_i⁰`: `y_j = p_j − p_0`, so its
/// deviation is `d_j − d_0`.
fn difference(d: &[Vector3<f64>]) -> DVector<f64> {
    let mut out = DVector::zeros(3 * (d.len() - 1));
    for j in 1..d.len() {
        out.rows_mut(3 * (j - 1), 3).copy_from(&(d[j] - d[0]));
    }
    out
}

/// The unscented transform of `y(b, v)` about the state `x` with lower factor `factor`, the
/// noise of each sighting independent with diagonal covariance (so its square root is its σ and
/// needs no factorisation); a noise sigma point moves one sighting's point only.
pub(super) fn transform(
    geo: &Geometry<'_>,
    components: &[Component],
    x: &DVector<f64>,
    factor: &DMatrix<f64>,
    radars: usize,
    w: &Weights,
) -> Result<Transformed, FilterError> {
    let n = x.len();
    let k = geo.len();
    let m = 3 * (k - 1);
    let central = biases_of(components, x.as_slice(), radars)?;
    let p0: Vec<Vector3<f64>> = (0..k)
        .map(|i| geo.point(i, &central[geo.radar(i)], &[0.0; 3]))
        .collect::<Result<_, _>>()?;
    let half = (0.5 * w.point).sqrt();
    let mut slopes = DMatrix::zeros(m, n);
    let mut spread = DMatrix::zeros(m, n + 6 * k);
    // Σ of all deviations, for ȳ = y₀ + w Σ eᵢ.
    let mut sum = DVector::zeros(m);
    let mut xs = x.clone();
    for j in 0..n {
        let mut e = [DVector::zeros(m), DVector::zeros(m)];
        for (side, sign) in [1.0, -1.0].into_iter().enumerate() {
            xs.copy_from(x);
            xs.axpy(sign * w.gamma, &factor.column(j), 1.0);
            let p = points_at(geo, components, xs.as_slice(), radars)?;
            let d: Vec<Vector3<f64>> = p.iter().zip(&p0).map(|(a, b)| a - b).collect();
            e[side] = difference(&d);
        }
        slopes.set_column(j, &((&e[0] - &e[1]) / (2.0 * w.gamma)));
        let curvature = &e[0] + &e[1];
        spread.set_column(j, &(&curvature * half));
        sum += curvature;
    }
    // A noise centre v̂ ≠ 0: the mean under the noise's prior (mean 0) is the mean at v̂ moved by
    // the statistical slope in v times −v̂.
    let mut shift = DVector::zeros(m);
    for i in 0..k {
        let sigma = geo.noise_sigmas(i);
        let centre = geo.centre(i);
        let b = &central[geo.radar(i)];
        for (c, sc) in sigma.iter().enumerate() {
            let mut e = [DVector::zeros(m), DVector::zeros(m)];
            for (side, sign) in [1.0, -1.0].into_iter().enumerate() {
                let mut v = [0.0; 3];
                v[c] = sign * w.gamma * sc;
                let mut d = vec![Vector3::zeros(); k];
                d[i] = geo.point(i, b, &v)? - p0[i];
                e[side] = difference(&d);
            }
            let col = n + 6 * i + 2 * c;
            let slope = &e[0] - &e[1];
            spread.set_column(col, &(&slope * half));
            if *sc > 0.0 {
                shift.axpy(-centre[c] / (2.0 * w.gamma * sc), &slope, 1.0);
            }
            let curvature = &e[0] + &e[1];
            spread.set_column(col + 1, &(&curvature * half));
            sum += curvature;
        }
    }
    let offset = sum * w.point;
    let y0 = difference(&p0);
    Ok(Transformed {
        mean: y0 + &offset + shift,
        slopes,
        spread,
        offset,
    })
}
