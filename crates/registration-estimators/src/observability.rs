//! The observability Gramian of a bias model (Proposition 1, eqs 21–23).
//!
//! # Reading the report
//!
//! The Gramian `M = Σ_k H_kᵀH_k` mixes units (metres, range gain × range, angles × range), so its
//! raw eigenvalues say more about units than about observability. The report therefore works on
//! the Jacobi-scaled Gramian `D^{-1/2} M D^{-1/2}` (`D = diag M`, unit diagonal), whose
//! eigenvalues are unit-free: a direction is unobservable when its eigenvalue is below
//! [`RANK_TOLERANCE`] times the largest. Null directions are mapped back to the original
//! components and written as sparse combinations: `Δθ1 + Δφ1` means that adding the same amount
//! to `Δθ1` and to `Δφ1` changes no measurement.

use crate::{BiasModel, Component, FilterError, Observation, PairBlocks};
use faer::{Mat, Side};
use nalgebra::Matrix3;

/// Relative eigenvalue tolerance of the numerical rank (scaled Gramian): `λ ≤ 1e-12 · λ_max`
/// counts as zero. Exact null directions sit near 1e-16 (round-off); four nearly degenerate
/// target positions can give genuine but weak directions near 1e-11.
pub const RANK_TOLERANCE: f64 = 1e-12;

/// Coefficients of a null direction below this fraction of its largest one (in the scaled
/// coordinates) are round-off and set to zero.
pub const NULL_COEFFICIENT_TOLERANCE: f64 = 1e-6;

/// Eigenvalues, eigenvectors (columns) and the scale `D^{-1/2}` of the Jacobi-scaled Gramian.
type ScaledEigen = (Vec<f64>, Mat<f64>, Vec<f64>);

/// An accumulating observability Gramian for one bias model.
#[derive(Debug, Clone)]
pub struct Gramian {
    model: BiasModel,
    weighted: bool,
    m: Vec<f64>,
    count: usize,
    first_full_rank_at: Option<usize>,
    track: bool,
}

/// One unobservable direction, as a combination of components.
#[derive(Debug, Clone, PartialEq)]
pub struct NullDirection {
    /// Coefficients in the components' units (largest magnitude 1); components whose scaled
    /// coefficient is below [`NULL_COEFFICIENT_TOLERANCE`] are left out.
    pub coefficients: Vec<(Component, f64)>,
    /// A readable form, e.g. `Δθ1 + Δφ1`.
    pub label: String,
}

/// What [`Gramian::report`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct ObservabilityReport {
    /// The model's name.
    pub model: String,
    /// The components, in state order.
    pub components: Vec<Component>,
    /// Number of `H_k` accumulated.
    pub measurements: usize,
    /// Whether the Gramian is weighted by `R_k⁻¹` (Fisher information).
    pub weighted: bool,
    /// Eigenvalues of the scaled Gramian, ascending.
    pub eigenvalues: Vec<f64>,
    /// Numerical rank.
    pub rank: usize,
    /// The relative tolerance used for the rank.
    pub tolerance: f64,
    /// `λ_max / λ_min` of the scaled Gramian (infinite when singular to the last bit).
    pub condition_number: f64,
    /// A sparse basis of the null space.
    pub null_space: Vec<NullDirection>,
    /// The smallest number of measurements after which the Gramian was positive definite (when
    /// tracked, see [`Gramian::tracking_rank`]).
    pub first_full_rank_at: Option<usize>,
}

impl ObservabilityReport {
    /// Whether every component is observable.
    pub fn is_full_rank(&self) -> bool {
        self.rank == self.components.len()
    }
}

impl Gramian {
    /// An empty Gramian for `model`; `weighted` uses `H_kᵀR_k⁻¹H_k` (every `R_k` must then be
    /// finite and positive definite, see [`Gramian::add`]).
    pub fn new(model: &BiasModel, weighted: bool) -> Self {
        let n = model.len();
        Self {
            model: model.clone(),
            weighted,
            m: vec![0.0; n * n],
            count: 0,
            first_full_rank_at: None,
            track: false,
        }
    }

    /// The Gramian of a given Fisher information of `model`'s components (`n×n` row-major,
    /// internal units), e.g. what the plots add to the prior, `P⁻¹ − P₀⁻¹`, of an estimate
    /// that keeps no per-measurement `H` (every plot at its own time). Counted as one
    /// measurement; symmetrised.
    pub fn from_information(model: &BiasModel, information: &[f64]) -> Result<Self, FilterError> {
        let n = model.len();
        if information.len() != n * n || information.iter().any(|x| !x.is_finite()) {
            return Err(FilterError::InvalidObservation(format!(
                "an information matrix of {n}×{n} finite numbers is needed, got {} numbers",
                information.len()
            )));
        }
        let mut g = Self::new(model, true);
        for i in 0..n {
            for j in 0..n {
                g.m[i * n + j] = 0.5 * (information[i * n + j] + information[j * n + i]);
            }
        }
        g.count = 1;
        Ok(g)
    }

    /// Also find the first measurement count at which the Gramian is positive definite (one
    /// eigen-decomposition per added pair until then).
    pub fn tracking_rank(mut self) -> Self {
        self.track = true;
        self
    }

    /// Adds one pair's `H` (and `R`).
    ///
    /// A weighted Gramian needs `R⁻¹`: an `R` that is not finite, singular (e.g. both radars
    /// noise-free) or not positive definite is refused with
    /// [`FilterError::InvalidMeasurementCovariance`] and the Gramian is left unchanged (it is
    /// never given weight zero). An unweighted Gramian does not read `R`.
    pub fn add(&mut self, blocks: &PairBlocks) -> Result<(), FilterError> {
        let n = self.model.len();
        let cols: Vec<usize> = self
            .model
            .components()
            .iter()
            .map(|c| c.pair_column())
            .collect();
        let w = if self.weighted {
            measurement_weight(&blocks.r).map_err(|problem| {
                FilterError::InvalidMeasurementCovariance {
                    problem,
                    pair: self.count,
                }
            })?
        } else {
            Matrix3::identity()
        };
        for i in 0..n {
            let hi = blocks.columns.column(cols[i]);
            let whi = w * hi;
            for (j, cj) in cols.iter().enumerate() {
                self.m[i * n + j] += blocks.columns.column(*cj).dot(&whi);
            }
        }
        self.counted()
    }

    /// Adds one epoch of any number of radars: `HᵀH` (or `HᵀR⁻¹H`).
    pub fn add_observation(&mut self, obs: &Observation) -> Result<(), FilterError> {
        let n = self.model.len();
        let h = obs.h(&self.model);
        let wh = if self.weighted {
            let r = obs.r();
            let problem = if r.iter().all(|x| x.is_finite()) {
                "singular or not positive definite"
            } else {
                "not finite"
            };
            let Some(c) = r.cholesky() else {
                return Err(FilterError::InvalidMeasurementCovariance {
                    problem,
                    pair: self.count,
                });
            };
            c.solve(&h)
        } else {
            h.clone()
        };
        let m = h.transpose() * wh;
        for i in 0..n {
            for j in 0..n {
                self.m[i * n + j] += m[(i, j)];
            }
        }
        self.counted()
    }

    fn counted(&mut self) -> Result<(), FilterError> {
        let n = self.model.len();
        self.count += 1;
        if self.track && self.first_full_rank_at.is_none() && self.count >= 1 {
            let (eig, _, _) = self.scaled_eigen()?;
            if rank(&eig) == n {
                self.first_full_rank_at = Some(self.count);
            }
        }
        Ok(())
    }

    /// The raw Gramian, row-major `n×n`.
    pub fn matrix(&self) -> &[f64] {
        &self.m
    }

    /// Eigenvalues (ascending) and unit eigenvectors (columns) of the Jacobi-scaled Gramian, and
    /// the scale `D^{-1/2}` that maps scaled vectors back to the components' units.
    fn scaled_eigen(&self) -> Result<ScaledEigen, FilterError> {
        let n = self.model.len();
        let scale: Vec<f64> = (0..n)
            .map(|i| {
                let d = self.m[i * n + i];
                if d > 0.0 { 1.0 / d.sqrt() } else { 1.0 }
            })
            .collect();
        let a = Mat::<f64>::from_fn(n, n, |i, j| self.m[i * n + j] * scale[i] * scale[j]);
        let evd = a
            .self_adjoint_eigen(Side::Lower)
            .map_err(|e| FilterError::Eigen(format!("{e:?}")))?;
        let values: Vec<f64> = evd.S().column_vector().iter().copied().collect();
        Ok((values, evd.U().to_owned(), scale))
    }

    /// The report: eigenvalues, rank, condition number and named null space.
    pub fn report(&self) -> Result<ObservabilityReport, FilterError> {
        let n = self.model.len();
        let (eig, vecs, scale) = self.scaled_eigen()?;
        let r = rank(&eig);
        let max = eig.last().copied().unwrap_or(0.0);
        let min = eig.first().copied().unwrap_or(0.0);
        let condition_number = if min > 0.0 { max / min } else { f64::INFINITY };
        // Null basis: eigenvectors of the n − r smallest eigenvalues, reduced to a sparse form.
        let k = n - r;
        // Reduce and threshold in the scaled (unit-free) coordinates, where "small" means the
        // same for every component; only then map back to metres, gains and radians.
        let mut basis: Vec<Vec<f64>> = (0..k)
            .map(|j| (0..n).map(|i| vecs[(i, j)]).collect())
            .collect();
        let clean = |rows: &mut [Vec<f64>]| {
            for row in rows.iter_mut() {
                let big = row.iter().fold(0.0f64, |m, x| m.max(x.abs()));
                for x in row.iter_mut() {
                    if x.abs() < NULL_COEFFICIENT_TOLERANCE * big {
                        *x = 0.0;
                    }
                }
            }
        };
        clean(&mut basis);
        reduced_row_echelon(&mut basis);
        clean(&mut basis);
        let null_space = basis
            .into_iter()
            .map(|u| {
                let v: Vec<f64> = u.iter().zip(&scale).map(|(x, s)| x * s).collect();
                let big = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
                let coefficients: Vec<(Component, f64)> = v
                    .iter()
                    .enumerate()
                    .filter(|(_, x)| **x != 0.0)
                    .map(|(i, x)| (self.model.components()[i], x / big))
                    .collect();
                NullDirection {
                    label: label(&coefficients),
                    coefficients,
                }
            })
            .collect();
        Ok(ObservabilityReport {
            model: self.model.name().to_string(),
            components: self.model.components().to_vec(),
            measurements: self.count,
            weighted: self.weighted,
            eigenvalues: eig,
            rank: r,
            tolerance: RANK_TOLERANCE,
            condition_number,
            null_space,
            first_full_rank_at: self.first_full_rank_at,
        })
    }
}

/// `R⁻¹` for the Fisher weighting when `R` is finite and positive definite (a Cholesky
/// factorisation exists), or what is wrong with `R`: `"not finite"`, `"singular"` (its smallest
/// eigenvalue is zero to round-off, `λ_min ≥ −1e-12·max|λ|`, or the inverse overflows) or
/// `"not positive definite"` (a clearly negative eigenvalue).
fn measurement_weight(r: &Matrix3<f64>) -> Result<Matrix3<f64>, &'static str> {
    if !r.iter().all(|x| x.is_finite()) {
        return Err("not finite");
    }
    if r.cholesky().is_some() {
        return match r.try_inverse() {
            Some(w) if w.iter().all(|x| x.is_finite()) => Ok(w),
            _ => Err("singular"),
        };
    }
    let eig = r.symmetric_eigenvalues();
    let (min, max) = (eig.min(), eig.amax());
    if min >= -1e-12 * max {
        Err("singular")
    } else {
        Err("not positive definite")
    }
}

fn rank(eig: &[f64]) -> usize {
    let max = eig.iter().fold(0.0f64, |m, x| m.max(*x));
    if max <= 0.0 {
        return 0;
    }
    eig.iter().filter(|&&l| l > RANK_TOLERANCE * max).count()
}

/// Gauss-Jordan elimination of the rows (a basis of the null space), so that each basis vector
/// has a leading 1 where the others have 0: `e3 + e9`, `e7 + e12` rather than rotations of them.
fn reduced_row_echelon(rows: &mut [Vec<f64>]) {
    let k = rows.len();
    if k == 0 {
        return;
    }
    let n = rows[0].len();
    let mut lead = 0;
    for col in 0..n {
        if lead == k {
            break;
        }
        let (best, val) = (lead..k)
            .map(|r| (r, rows[r][col].abs()))
            .fold((lead, 0.0), |a, b| if b.1 > a.1 { b } else { a });
        if val < 1e-8 {
            continue;
        }
        rows.swap(lead, best);
        let p = rows[lead][col];
        for x in rows[lead].iter_mut() {
            *x /= p;
        }
        for r in 0..k {
            if r != lead {
                let f = rows[r][col];
                if f != 0.0 {
                    let pivot_row = rows[lead].clone();
                    for (x, p) in rows[r].iter_mut().zip(&pivot_row) {
                        *x -= f * p;
                    }
                }
            }
        }
        lead += 1;
    }
}

fn label(coefficients: &[(Component, f64)]) -> String {
    let mut s = String::new();
    for (i, (c, x)) in coefficients.iter().enumerate() {
        let mag = x.abs();
        let sign = if *x < 0.0 { "−" } else { "+" };
        if i == 0 {
            if *x < 0.0 {
                s.push('−');
            }
        } else {
            s.push_str(&format!(" {sign} "));
        }
        // A coefficient that prints as 1 is left out.
        let shown = format!("{mag:.4}");
        if shown != "1.0000" {
            s.push_str(&shown);
            s.push('·');
        }
        s.push_str(&c.symbol());
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::FULL_COLUMNS;
    use nalgebra::{SMatrix, Vector3};

    fn blocks(r: Matrix3<f64>) -> PairBlocks {
        PairBlocks {
            z: Vector3::zeros(),
            columns: SMatrix::<f64, 3, FULL_COLUMNS>::from_fn(|i, j| {
                ((3 * j + i) as f64 + 0.5).sin()
            }),
            r,
        }
    }

    #[test]
    fn weighted_gramian_refuses_an_unusable_r() {
        let good = Matrix3::new(2500.0, 10.0, 0.0, 10.0, 900.0, 5.0, 0.0, 5.0, 400.0);
        let mut g = Gramian::new(&BiasModel::aam(), true);
        g.add(&blocks(good)).unwrap();
        let before = g.matrix().to_vec();
        let rank_one = Vector3::new(1.0, 2.0, 3.0) * Vector3::new(1.0, 2.0, 3.0).transpose();
        let cases = [
            (Matrix3::zeros(), "singular"),
            (rank_one, "singular"),
            (
                Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, 1.0)),
                "not positive definite",
            ),
            (-good, "not positive definite"),
            (Matrix3::from_element(f64::NAN), "not finite"),
            (good * f64::INFINITY, "not finite"),
        ];
        for (r, problem) in cases {
            let e = g.add(&blocks(r)).unwrap_err();
            assert_eq!(
                e,
                FilterError::InvalidMeasurementCovariance { problem, pair: 1 },
                "{r}"
            );
            assert!(e.to_string().contains(problem), "{e}");
            assert_eq!(g.matrix(), &before[..], "a refused R changed the Gramian");
        }
        assert_eq!(g.report().unwrap().measurements, 1);
        // The unweighted Gramian does not read R.
        let mut u = Gramian::new(&BiasModel::aam(), false);
        u.add(&blocks(Matrix3::zeros())).unwrap();
        u.add(&blocks(Matrix3::from_element(f64::NAN))).unwrap();
        assert_eq!(u.report().unwrap().measurements, 2);
    }
}
