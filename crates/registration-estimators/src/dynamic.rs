//! A Kalman filter whose state size and measurement size are known only at run time, and the
//! registration filter on any bias model built on it.
//!
//! The arithmetic is the one of [`crate::KalmanFilter`] (Joseph form expanded as
//! `P + KE + (KE)ᵀ`, `E = ½SKᵀ − HP`, symmetric by construction, checked positive definite after
//! every update), on column-major slices with a workspace kept between updates, so that an update
//! allocates nothing. `S` is factorised by Cholesky, so measurements of any size (`3 (k − 1)` rows
//! for `k` radars) are handled alike. Where const generics pay — epochs of two radars (3 rows) on
//! states of 8, 12 or 14 components, the paper's models — the update runs on
//! [`crate::KalmanFilter`] of that size (the same algorithm, tested equal to the run-time sized
//! path); [`DynKalmanFilter::run_time_sized`] turns that off. NEES reuses the `LDLᵀ` factors of the
//! last positive-definiteness check (`O(N²)`).

use crate::KalmanFilter;
use crate::estimator::{Estimator, RecursiveEstimator};
use crate::{BiasModel, Epoch, FilterError, Linearisation, Observation, PriorSigmas, TrueBiases};
use nalgebra::{DMatrix, DVector, Matrix3, SMatrix, SVector, Vector3};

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
    ht: Vec<f64>, // m×n, H row-major
    hp: Vec<f64>, // m×n, row c at [c*n..]
    kt: Vec<f64>, // m×n, Kᵀ
    s: Vec<f64>,  // m×m, row-major, then its Cholesky factor (lower)
    s_full: Vec<f64>,
    col: Vec<f64>,
    l: Vec<f64>, // n×n, LDLᵀ scratch
    inv_d: Vec<f64>,
    w: Vec<f64>,
    next_p: Vec<f64>,
}

/// The fixed-size filters that updates of 3 rows (two radars) with the paper's state sizes run
/// on: const generics pay there (unrolled loops, no bounds checks), and the result is the same
/// algorithm (tested against the run-time sized path).
#[derive(Debug, Clone, PartialEq)]
enum Fixed {
    S8(Box<KalmanFilter<8>>),
    S12(Box<KalmanFilter<12>>),
    S14(Box<KalmanFilter<14>>),
}

fn fixed_update<const N: usize>(
    f: &mut KalmanFilter<N>,
    z: &[f64],
    h: &[f64],
    r: &[f64],
    x: &mut [f64],
    p: &mut [f64],
) -> Result<f64, FilterError> {
    let info = f.update(
        &Vector3::from_column_slice(z),
        &SMatrix::<f64, 3, N>::from_column_slice(h),
        &Matrix3::from_column_slice(r),
    )?;
    x.copy_from_slice(f.state().as_slice());
    p.copy_from_slice(f.covariance().as_slice());
    Ok(info.nis)
}

impl Fixed {
    fn nees(&self, truth: &[f64]) -> f64 {
        match self {
            Fixed::S8(f) => f.nees(&SVector::from_column_slice(truth)),
            Fixed::S12(f) => f.nees(&SVector::from_column_slice(truth)),
            Fixed::S14(f) => f.nees(&SVector::from_column_slice(truth)),
        }
    }
    fn new(x0: &DVector<f64>, p0: &DMatrix<f64>) -> Option<Self> {
        fn make<const N: usize>(x0: &DVector<f64>, p0: &DMatrix<f64>) -> Option<KalmanFilter<N>> {
            KalmanFilter::new(
                SVector::<f64, N>::from_column_slice(x0.as_slice()),
                SMatrix::<f64, N, N>::from_column_slice(p0.as_slice()),
            )
            .ok()
        }
        match x0.len() {
            8 => make::<8>(x0, p0).map(|f| Fixed::S8(Box::new(f))),
            12 => make::<12>(x0, p0).map(|f| Fixed::S12(Box::new(f))),
            14 => make::<14>(x0, p0).map(|f| Fixed::S14(Box::new(f))),
            _ => None,
        }
    }
    fn update(
        &mut self,
        z: &[f64],
        h: &[f64],
        r: &[f64],
        x: &mut [f64],
        p: &mut [f64],
    ) -> Result<f64, FilterError> {
        match self {
            Fixed::S8(f) => fixed_update(f, z, h, r, x, p),
            Fixed::S12(f) => fixed_update(f, z, h, r, x, p),
            Fixed::S14(f) => fixed_update(f, z, h, r, x, p),
        }
    }
}

/// A linear Kalman filter for a constant state of run-time dimension.
#[derive(Debug, Clone, PartialEq)]
pub struct DynKalmanFilter {
    x: DVector<f64>,
    p: DMatrix<f64>,
    updates: usize,
    ws: Workspace,
    fixed: Option<Fixed>,
    /// Whether `ws.l`, `ws.inv_d` hold the `LDLᵀ` factors of `p` (for NEES).
    factored: bool,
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

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// `a += s·b`.
fn axpy(a: &mut [f64], s: f64, b: &[f64]) {
    for (x, y) in a.iter_mut().zip(b) {
        *x += s * y;
    }
}

/// Whether the column-major symmetric `n×n` matrix `p` is positive definite (`LDLᵀ` pivots).
/// `l` holds `L(i,k)·D(k)` row by row; `w` is scratch.
fn positive_definite(
    p: &[f64],
    n: usize,
    l: &mut Vec<f64>,
    inv_d: &mut Vec<f64>,
    w: &mut Vec<f64>,
) -> bool {
    l.clear();
    l.resize(n * n, 0.0);
    inv_d.clear();
    inv_d.resize(n, 0.0);
    w.clear();
    w.resize(n, 0.0);
    for j in 0..n {
        // w[k] = (L·D)(j,k) / D(k), so that the dots below are Σ_k L(i,k) D(k) L(j,k).
        for k in 0..j {
            w[k] = l[j * n + k] * inv_d[k];
        }
        let dj = p[j * n + j] - dot(&l[j * n..j * n + j], &w[..j]);
        if !(dj > 0.0 && dj.is_finite()) {
            return false;
        }
        inv_d[j] = 1.0 / dj;
        for i in (j + 1)..n {
            let row = &mut l[i * n..i * n + j + 1];
            row[j] = p[j * n + i] - dot(&row[..j], &w[..j]);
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
        if !positive_definite(p0.as_slice(), n, &mut ws.l, &mut ws.inv_d, &mut ws.w) {
            return Err(FilterError::NotPositiveDefinite {
                which: "state",
                update: 0,
            });
        }
        Ok(Self {
            fixed: Fixed::new(&x0, &p0),
            x: x0,
            p: p0,
            updates: 0,
            ws,
            factored: true,
        })
    }

    /// Runs every update on the run-time sized arithmetic, even where a fixed-size one exists
    /// (for tests and benchmarks of that path).
    pub fn run_time_sized(mut self) -> Self {
        self.fixed = None;
        self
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
        if m == 3
            && let Some(f) = &mut self.fixed
        {
            let nis = f.update(z, h, r, self.x.as_mut_slice(), self.p.as_mut_slice())?;
            self.factored = false;
            self.updates += 1;
            return Ok(Update { nis, rows: m });
        }
        let fail = |which| FilterError::NotPositiveDefinite { which, update };
        let ws = &mut self.ws;
        let p = self.p.as_slice();
        let x = self.x.as_slice();
        // Hᵀ stored row-major as H's rows (m×n), so that every product below runs over
        // contiguous slices.
        ws.ht.clear();
        ws.ht.resize(m * n, 0.0);
        for k in 0..n {
            for c in 0..m {
                ws.ht[c * n + k] = h[k * m + c];
            }
        }
        // ν = z − Hx
        ws.nu.clear();
        ws.nu
            .extend((0..m).map(|c| z[c] - dot(&ws.ht[c * n..(c + 1) * n], x)));
        // HP (m×n, row-major): row c = Σ_k H[c,k] P[:,k] (P symmetric).
        ws.hp.clear();
        ws.hp.resize(m * n, 0.0);
        for k in 0..n {
            let pk = &p[k * n..(k + 1) * n];
            for c in 0..m {
                let hck = ws.ht[c * n + k];
                if hck != 0.0 {
                    axpy(&mut ws.hp[c * n..(c + 1) * n], hck, pk);
                }
            }
        }
        // S = HPHᵀ + R (row-major; symmetric).
        ws.s.clear();
        ws.s.resize(m * m, 0.0);
        for c in 0..m {
            for d in 0..=c {
                let v = r[d * m + c] + dot(&ws.hp[c * n..(c + 1) * n], &ws.ht[d * n..(d + 1) * n]);
                ws.s[c * m + d] = v;
                ws.s[d * m + c] = v;
            }
        }
        ws.s_full.clear();
        ws.s_full.extend_from_slice(&ws.s);
        if !cholesky(&mut ws.s, m) {
            return Err(fail("innovation"));
        }
        // Kᵀ = S⁻¹ HP = L⁻ᵀ L⁻¹ HP, by row operations on HP's rows.
        ws.kt.clear();
        ws.kt.extend_from_slice(&ws.hp);
        for i in 0..m {
            for k in 0..i {
                let (done, rest) = ws.kt.split_at_mut(i * n);
                axpy(&mut rest[..n], -ws.s[i * m + k], &done[k * n..(k + 1) * n]);
            }
            let inv = 1.0 / ws.s[i * m + i];
            ws.kt[i * n..(i + 1) * n].iter_mut().for_each(|v| *v *= inv);
        }
        for i in (0..m).rev() {
            for k in (i + 1)..m {
                let (head, tail) = ws.kt.split_at_mut(k * n);
                axpy(&mut head[i * n..(i + 1) * n], -ws.s[k * m + i], &tail[..n]);
            }
            let inv = 1.0 / ws.s[i * m + i];
            ws.kt[i * n..(i + 1) * n].iter_mut().for_each(|v| *v *= inv);
        }
        // NIS = |L⁻¹ν|²
        let col = &mut ws.col;
        col.clear();
        col.extend_from_slice(&ws.nu);
        forward(&ws.s, m, col);
        let nis: f64 = col.iter().map(|v| v * v).sum();
        // E = ½ S Kᵀ − HP, stored in hp row by row.
        for c in 0..m {
            let row = &mut ws.hp[c * n..(c + 1) * n];
            row.iter_mut().for_each(|v| *v = -*v);
            for d in 0..m {
                axpy(row, 0.5 * ws.s_full[c * m + d], &ws.kt[d * n..(d + 1) * n]);
            }
        }
        // P⁺ = P + KE + (KE)ᵀ: the upper triangle, column by column, then mirrored.
        ws.next_p.clear();
        ws.next_p.extend_from_slice(p);
        {
            let q = ws.next_p.as_mut_slice();
            for c in 0..m {
                let kc = &ws.kt[c * n..(c + 1) * n];
                let ec = &ws.hp[c * n..(c + 1) * n];
                for j in 0..n {
                    let (a, b) = (kc[j], ec[j]);
                    for ((qi, ki), ei) in q[j * n..=j * n + j].iter_mut().zip(kc).zip(ec) {
                        *qi += ki * b + a * ei;
                    }
                }
            }
            for j in 0..n {
                for i in (j + 1)..n {
                    q[j * n + i] = q[i * n + j];
                }
            }
            if !positive_definite(q, n, &mut ws.l, &mut ws.inv_d, &mut ws.w) {
                self.factored = false;
                return Err(fail("state"));
            }
        }
        let xs = self.x.as_mut_slice();
        for c in 0..m {
            axpy(xs, ws.nu[c], &ws.kt[c * n..(c + 1) * n]);
        }
        self.p.as_mut_slice().copy_from_slice(&ws.next_p);
        self.factored = true;
        self.fixed = None; // the state now lives here
        self.updates += 1;
        Ok(Update { nis, rows: m })
    }

    /// Normalised estimation error squared against a true state (χ² with `n` degrees of freedom
    /// when the filter is consistent); infinite if the covariance cannot be factorised.
    pub fn nees(&self, truth: &[f64]) -> f64 {
        let n = self.x.len();
        if truth.len() != n {
            return f64::INFINITY;
        }
        if let Some(f) = &self.fixed {
            return f.nees(truth);
        }
        if !self.factored {
            return nees(self.x.as_slice(), &self.p, truth);
        }
        // From the LDLᵀ factors of the last check: L y = e, NEES = Σ y_k² / D_k.
        let (l, inv_d) = (&self.ws.l, &self.ws.inv_d);
        let mut y: Vec<f64> = self.x.iter().zip(truth).map(|(a, b)| a - b).collect();
        for i in 0..n {
            let mut v = y[i];
            for k in 0..i {
                v -= l[i * n + k] * inv_d[k] * y[k];
            }
            y[i] = v;
        }
        y.iter().zip(inv_d).map(|(v, d)| v * v * d).sum()
    }
}

/// `(x̂ − x)ᵀP⁻¹(x̂ − x)`; infinite if `P` cannot be factorised.
pub fn nees(x: &[f64], p: &DMatrix<f64>, truth: &[f64]) -> f64 {
    let n = x.len();
    if p.nrows() != n || p.ncols() != n {
        return f64::INFINITY;
    }
    // P is symmetric: its column-major storage is also its row-major one.
    let mut l = p.as_slice().to_vec();
    if truth.len() != n || !cholesky(&mut l, n) {
        return f64::INFINITY;
    }
    let mut e: Vec<f64> = x.iter().zip(truth).map(|(a, b)| a - b).collect();
    forward(&l, n, &mut e);
    e.iter().map(|v| v * v).sum()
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
        let p0 = DMatrix::from_diagonal(&DVector::from_vec(model.prior_variances(prior)?));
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
    /// Runs every update on the run-time sized arithmetic (see
    /// [`DynKalmanFilter::run_time_sized`]).
    pub fn run_time_sized(mut self) -> Self {
        self.kf = self.kf.run_time_sized();
        self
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
        for b in &obs.blocks {
            crate::observation::check_radar_known(b.radar, self.radars)?;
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
        crate::biases_of(
            self.model.components(),
            self.kf.state().as_slice(),
            self.radars,
        )
    }
}

impl Estimator for BiasFilter {
    fn model(&self) -> &BiasModel {
        &self.model
    }
    fn nees(&self, truth: &[TrueBiases]) -> f64 {
        self.kf.nees(&self.model.true_state(truth))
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
