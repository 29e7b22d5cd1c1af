//! A Kalman filter whose state size and measurement size are known only at run time, and the
//! registration filter on any bias model built on it.
//!
//! The arithmetic is the one of [`crate::KalmanFilter`] (Joseph form expanded as
//! `P + KE + (KE)ᵀ`, `E = ½SKᵀ − HP`, symmetric by construction, checked positive definite after
//! every update), on column-major slices with a workspace kept between updates, so that an update
//! allocates nothing. `S` is factorised by Cholesky, so measurements of any size (`3 (k − 1)` rows
//! for `k` radars) are handled alike.

use crate::estimator::{Estimator, RecursiveEstimator};
use crate::{
    BiasModel, Epoch, FilterError, Linearisation, Observation, PriorSigmas, TrueBiases,
    observation::current_biases,
};
use nalgebra::{DMatrix, DVector};

/// What one update did, for measurements of any size.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Update {
    /// Normalised innovation squared `νᵀS⁻¹ν` (χ² with `rows` degrees of freedom when
    /// consistent).
    pub nis: f64,
    /// Number of scalar measurements (`3 (k − 1)` for `k` radars).
    pub rows: usize,
}

#[derive(Debug, Clone, Default, PartialEq)]
struct Workspace {
    nu: Vec<f64>,
    hp: Vec<f64>, // m×n, row c at [c*n..]
    kt: Vec<f64>, // m×n, Kᵀ
    s: Vec<f64>,  // m×m, row-major, then its Cholesky factor (lower)
    s_full: Vec<f64>,
    col: Vec<f64>,
    l: Vec<f64>, // n×n, LDLᵀ scratch
    inv_d: Vec<f64>,
    next_p: Vec<f64>,
}

/// A linear Kalman filter for a constant state of run-time dimension.
#[derive(Debug, Clone, PartialEq)]
pub struct DynKalmanFilter {
    x: DVector<f64>,
    p: DMatrix<f64>,
    updates: usize,
    ws: Workspace,
}

fn finite(what: &'static str, v: &[f64], update: usize) -> Result<(), FilterError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(FilterError::NonFiniteInput { what, update })
    }
}

/// In-place Cholesky factorisation of a row-major `m×m` symmetric matrix (lower triangle).
fn cholesky(a: &mut [f64], m: usize) -> bool {
    for j in 0..m {
        let mut d = a[j * m + j];
        for k in 0..j {
            d -= a[j * m + k] * a[j * m + k];
        }
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let d = d.sqrt();
        a[j * m + j] = d;
        for i in (j + 1)..m {
            let mut v = a[i * m + j];
            for k in 0..j {
                v -= a[i * m + k] * a[j * m + k];
            }
            a[i * m + j] = v / d;
        }
    }
    true
}

/// Solves `L y = b` in place.
fn forward(l: &[f64], m: usize, b: &mut [f64]) {
    for i in 0..m {
        let mut v = b[i];
        for k in 0..i {
            v -= l[i * m + k] * b[k];
        }
        b[i] = v / l[i * m + i];
    }
}

/// Solves `Lᵀ y = b` in place.
fn backward(l: &[f64], m: usize, b: &mut [f64]) {
    for i in (0..m).rev() {
        let mut v = b[i];
        for k in (i + 1)..m {
            v -= l[k * m + i] * b[k];
        }
        b[i] = v / l[i * m + i];
    }
}

/// Whether the column-major symmetric `n×n` matrix `p` is positive definite (`LDLᵀ` pivots).
fn positive_definite(p: &[f64], n: usize, l: &mut Vec<f64>, inv_d: &mut Vec<f64>) -> bool {
    l.clear();
    l.resize(n * n, 0.0);
    inv_d.clear();
    inv_d.resize(n, 0.0);
    for j in 0..n {
        let mut dj = p[j * n + j];
        for k in 0..j {
            dj -= l[j * n + k] * l[j * n + k] * inv_d[k];
        }
        if !(dj > 0.0 && dj.is_finite()) {
            return false;
        }
        inv_d[j] = 1.0 / dj;
        for i in (j + 1)..n {
            let mut v = p[j * n + i];
            for k in 0..j {
                v -= l[i * n + k] * l[j * n + k] * inv_d[k];
            }
            l[i * n + j] = v;
        }
    }
    true
}

impl DynKalmanFilter {
    /// A filter with prior mean `x0` and covariance `p0` (symmetric positive definite).
    pub fn new(x0: DVector<f64>, p0: DMatrix<f64>) -> Result<Self, FilterError> {
        let n = x0.len();
        if p0.nrows() != n || p0.ncols() != n {
            return Err(FilterError::InvalidModel(format!(
                "prior covariance is {}×{}, the state has {n} components",
                p0.nrows(),
                p0.ncols()
            )));
        }
        finite("x0", x0.as_slice(), 0)?;
        let mut ws = Workspace::default();
        if !positive_definite(p0.as_slice(), n, &mut ws.l, &mut ws.inv_d) {
            return Err(FilterError::NotPositiveDefinite {
                which: "state",
                update: 0,
            });
        }
        Ok(Self {
            x: x0,
            p: p0,
            updates: 0,
            ws,
        })
    }

    /// The state estimate.
    pub fn state(&self) -> &DVector<f64> {
        &self.x
    }
    /// The state covariance.
    pub fn covariance(&self) -> &DMatrix<f64> {
        &self.p
    }
    /// Number of updates so far.
    pub fn updates(&self) -> usize {
        self.updates
    }
    /// The innovation `ν = z − Hx̂⁻` of the last update.
    pub fn last_innovation(&self) -> &[f64] {
        &self.ws.nu
    }

    /// One update with `z = H x + v`, `v ~ N(0, R)`: `z` has `m` values, `h` is `m×n` and `r`
    /// `m×m`, both column-major. Non-finite inputs and a covariance that loses positive
    /// definiteness are errors, and the filter is then left unchanged.
    pub fn update(&mut self, z: &[f64], h: &[f64], r: &[f64]) -> Result<Update, FilterError> {
        let n = self.x.len();
        let m = z.len();
        let update = self.updates;
        if h.len() != m * n || r.len() != m * m {
            return Err(FilterError::InvalidObservation(format!(
                "z has {m} rows: H must be {m}×{n} and R {m}×{m}, got {} and {} values",
                h.len(),
                r.len()
            )));
        }
        finite("z", z, update)?;
        finite("H", h, update)?;
        finite("R", r, update)?;
        let fail = |which| FilterError::NotPositiveDefinite { which, update };
        let ws = &mut self.ws;
        let p = self.p.as_slice();
        let x = self.x.as_slice();
        // ν = z − Hx
        ws.nu.clear();
        ws.nu.extend_from_slice(z);
        for (k, xk) in x.iter().enumerate() {
            if *xk != 0.0 {
                for c in 0..m {
                    ws.nu[c] -= h[k * m + c] * xk;
                }
            }
        }
        // HP (m×n, row-major): row c = Σ_k H[c,k] P[:,k] (P symmetric).
        ws.hp.clear();
        ws.hp.resize(m * n, 0.0);
        for k in 0..n {
            let pk = &p[k * n..(k + 1) * n];
            for c in 0..m {
                let hck = h[k * m + c];
                if hck != 0.0 {
                    let row = &mut ws.hp[c * n..(c + 1) * n];
                    for (o, v) in row.iter_mut().zip(pk) {
                        *o += hck * v;
                    }
                }
            }
        }
        // S = HPHᵀ + R (row-major; symmetric).
        ws.s.clear();
        ws.s.resize(m * m, 0.0);
        for c in 0..m {
            let row = &ws.hp[c * n..(c + 1) * n];
            for d in 0..=c {
                let mut acc = r[d * m + c];
                for k in 0..n {
                    acc += row[k] * h[k * m + d];
                }
                ws.s[c * m + d] = acc;
                ws.s[d * m + c] = acc;
            }
        }
        ws.s_full.clear();
        ws.s_full.extend_from_slice(&ws.s);
        if !cholesky(&mut ws.s, m) {
            return Err(fail("innovation"));
        }
        // Kᵀ = S⁻¹ HP, column by column of HP.
        ws.kt.clear();
        ws.kt.extend_from_slice(&ws.hp);
        let col = &mut ws.col;
        col.clear();
        col.resize(m, 0.0);
        for j in 0..n {
            for (c, v) in col.iter_mut().enumerate() {
                *v = ws.kt[c * n + j];
            }
            forward(&ws.s, m, col);
            backward(&ws.s, m, col);
            for (c, v) in col.iter().enumerate() {
                ws.kt[c * n + j] = *v;
            }
        }
        // NIS = |L⁻¹ν|²
        col.copy_from_slice(&ws.nu);
        forward(&ws.s, m, col);
        let nis: f64 = col.iter().map(|v| v * v).sum();
        // E = ½ S Kᵀ − HP, stored in hp.
        for j in 0..n {
            for c in 0..m {
                let mut acc = 0.0;
                for d in 0..m {
                    acc += ws.s_full[c * m + d] * ws.kt[d * n + j];
                }
                ws.hp[c * n + j] = 0.5 * acc - ws.hp[c * n + j];
            }
        }
        // P⁺ = P + KE + (KE)ᵀ, upper triangle then mirrored.
        ws.next_p.clear();
        ws.next_p.extend_from_slice(p);
        {
            let q = ws.next_p.as_mut_slice();
            for j in 0..n {
                for i in 0..=j {
                    let mut acc = 0.0;
                    for c in 0..m {
                        acc += ws.kt[c * n + i] * ws.hp[c * n + j]
                            + ws.kt[c * n + j] * ws.hp[c * n + i];
                    }
                    q[j * n + i] += acc;
                }
            }
            for j in 0..n {
                for i in (j + 1)..n {
                    q[j * n + i] = q[i * n + j];
                }
            }
            if !positive_definite(q, n, &mut ws.l, &mut ws.inv_d) {
                return Err(fail("state"));
            }
        }
        let xs = self.x.as_mut_slice();
        for c in 0..m {
            let row = &ws.kt[c * n..(c + 1) * n];
            let v = ws.nu[c];
            for (xi, k) in xs.iter_mut().zip(row) {
                *xi += k * v;
            }
        }
        self.p.as_mut_slice().copy_from_slice(&ws.next_p);
        self.updates += 1;
        Ok(Update { nis, rows: m })
    }

    /// Normalised estimation error squared against a true state (χ² with `n` degrees of freedom
    /// when the filter is consistent); infinite if the covariance cannot be factorised.
    pub fn nees(&self, truth: &[f64]) -> f64 {
        nees(&self.x, &self.p, truth)
    }
}

/// `(x̂ − x)ᵀP⁻¹(x̂ − x)`; infinite if `P` cannot be factorised.
pub fn nees(x: &DVector<f64>, p: &DMatrix<f64>, truth: &[f64]) -> f64 {
    let e = x - DVector::from_column_slice(truth);
    match p.clone().cholesky() {
        Some(c) => e.dot(&c.solve(&e)),
        None => f64::INFINITY,
    }
}

/// A Kalman filter on any bias model of any number of radars: the recursive estimator of the
/// paper (eqs 20, 49), updated with epochs of two or more radars.
#[derive(Debug, Clone, PartialEq)]
pub struct BiasFilter {
    model: BiasModel,
    kf: DynKalmanFilter,
    radars: usize,
    linearisation: Linearisation,
    h: Vec<f64>,
    z: Vec<f64>,
    r: Vec<f64>,
}

impl BiasFilter {
    /// A filter on `model` with zero prior mean and the prior standard deviations `prior`,
    /// linearised as `linearisation` says, for data of `radars` radars (the model may not name
    /// more).
    pub fn new(
        model: &BiasModel,
        prior: &PriorSigmas,
        linearisation: Linearisation,
        radars: usize,
    ) -> Result<Self, FilterError> {
        model.check_radars(radars)?;
        let n = model.len();
        let mut p0 = DMatrix::zeros(n, n);
        for (i, c) in model.components().iter().enumerate() {
            let s = c.prior_sigma(prior);
            if !(s.is_finite() && s > 0.0) {
                return Err(FilterError::InvalidPrior {
                    component: c.symbol(),
                    value: s,
                });
            }
            p0[(i, i)] = s * s;
        }
        if let Linearisation::At(b) = &linearisation
            && b.len() < radars
        {
            return Err(FilterError::InvalidModel(format!(
                "linearisation point has {} radars, the data {radars}",
                b.len()
            )));
        }
        Ok(Self {
            model: model.clone(),
            kf: DynKalmanFilter::new(DVector::zeros(n), p0)?,
            radars,
            linearisation,
            h: Vec::new(),
            z: Vec::new(),
            r: Vec::new(),
        })
    }

    /// The underlying filter.
    pub fn filter(&self) -> &DynKalmanFilter {
        &self.kf
    }
    /// How epochs are linearised.
    pub fn linearisation(&self) -> &Linearisation {
        &self.linearisation
    }
    /// Number of radars of the data.
    pub fn radars(&self) -> usize {
        self.radars
    }

    /// One update with an already linearised observation.
    pub fn update_observation(&mut self, obs: &Observation) -> Result<Update, FilterError> {
        if let Some(b) = obs.blocks.iter().find(|b| b.radar >= self.radars) {
            return Err(FilterError::UnknownRadar {
                component: format!("a plot of radar {}", b.radar + 1),
                radars: self.radars,
            });
        }
        let m = obs.rows();
        let n = self.model.len();
        self.z.resize(m, 0.0);
        self.h.resize(m * n, 0.0);
        self.r.resize(m * m, 0.0);
        obs.z_into(&mut self.z);
        obs.h_into(&self.model, &mut self.h);
        obs.r_into(&mut self.r);
        self.kf.update(&self.z, &self.h, &self.r)
    }

    /// The current estimate as bias values per radar (the exact model's point, see
    /// [`crate::biases_of`]).
    pub fn current_biases(&self) -> Result<Vec<TrueBiases>, FilterError> {
        current_biases(&self.model, self.kf.state().as_slice(), self.radars)
    }
}

impl Estimator for BiasFilter {
    fn model(&self) -> &BiasModel {
        &self.model
    }
    fn state(&self) -> &[f64] {
        self.kf.state().as_slice()
    }
    fn covariance(&self) -> &DMatrix<f64> {
        self.kf.covariance()
    }
}

impl RecursiveEstimator for BiasFilter {
    fn update(&mut self, epoch: &Epoch<'_>) -> Result<Update, FilterError> {
        let current = match self.linearisation {
            Linearisation::Fused | Linearisation::Iterated => self.current_biases()?,
            _ => Vec::new(),
        };
        let obs = Observation::linearise(epoch, &self.linearisation, &current)?;
        self.update_observation(&obs)
    }
    fn updates(&self) -> usize {
        self.kf.updates()
    }
}
