//! The constant-state Kalman filter and its registration wrapper.

use crate::lanes::{Factors, commit, kalman_step, ldl_factors, nees_from_factors};
use crate::{BiasModel, Component, FilterError, PairBlocks, PriorSigmas, TrueBiases};
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

/// How the Joseph-form covariance update `P⁺ = (I−KH)P(I−KH)ᵀ + KRKᵀ` is evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CovarianceUpdate {
    /// The products as written: two `N×N×N` matrix products.
    Joseph,
    /// The same polynomial in `K` expanded as `P − K(HP) − (K(HP))ᵀ + KSKᵀ` (`S = HPHᵀ + R`):
    /// algebraically identical to the Joseph form for any gain, so it keeps its insensitivity to
    /// errors in `K`, at `O(N²)` cost. The default; both are symmetrised and checked.
    #[default]
    JosephExpanded,
}

fn symmetrise<const N: usize>(p: &mut SMatrix<f64, N, N>) {
    for i in 0..N {
        for j in 0..i {
            let m = 0.5 * (p[(i, j)] + p[(j, i)]);
            p[(i, j)] = m;
            p[(j, i)] = m;
        }
    }
}

/// Whether a symmetric matrix is positive definite (the `LDLᵀ` pivots of
/// [`crate::lanes::ldl_factors`] all > 0).
#[cfg(test)]
fn positive_definite<const N: usize>(p: &SMatrix<f64, N, N>) -> bool {
    ldl_factors(&p.data.0, &mut Factors::zeros())
}

#[cfg(test)]
fn spd_inverse3(s: &Matrix3<f64>) -> Option<Matrix3<f64>> {
    let (inv, ok) = crate::lanes::spd_inverse3(&s.data.0);
    ok.then(|| Matrix3::from_data(nalgebra::ArrayStorage(inv)))
}

/// What one measurement update did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UpdateInfo {
    /// Innovation `ν = Z − Hx̂⁻`, metres.
    pub innovation: Vector3<f64>,
    /// Normalised innovation squared `νᵀS⁻¹ν` (χ² with 3 degrees of freedom when consistent).
    pub nis: f64,
}

/// A linear Kalman filter for a constant state of dimension `N` with 3-D measurements.
#[derive(Debug, Clone)]
pub struct KalmanFilter<const N: usize> {
    x: SVector<f64, N>,
    p: SMatrix<f64, N, N>,
    form: CovarianceUpdate,
    updates: usize,
    /// The `LDLᵀ` factors of `p` from the last check (for an `O(N²)` NEES).
    factors: Box<Factors<f64, N>>,
    /// Working space of an update (the next covariance and its factors).
    work: Box<([[f64; N]; N], Factors<f64, N>)>,
}

/// Equal filters have the same state, covariance, factors, form and update count (the working
/// space of an update is not compared).
impl<const N: usize> PartialEq for KalmanFilter<N> {
    fn eq(&self, o: &Self) -> bool {
        (self.x, self.p, self.form, self.updates) == (o.x, o.p, o.form, o.updates)
            && self.factors == o.factors
    }
}

impl<const N: usize> KalmanFilter<N> {
    /// A filter with prior mean `x0` and covariance `p0` (symmetric positive definite).
    pub fn new(x0: SVector<f64, N>, p0: SMatrix<f64, N, N>) -> Result<Self, FilterError> {
        let mut factors = Box::new(Factors::zeros());
        if !ldl_factors(&p0.data.0, &mut factors) {
            return Err(FilterError::NotPositiveDefinite {
                which: "state",
                update: 0,
            });
        }
        Ok(Self {
            x: x0,
            p: p0,
            form: CovarianceUpdate::default(),
            updates: 0,
            factors,
            work: Box::new(([[0.0; N]; N], Factors::zeros())),
        })
    }

    /// Chooses the evaluation of the covariance update.
    pub fn with_covariance_update(mut self, form: CovarianceUpdate) -> Self {
        self.form = form;
        self
    }

    /// The state estimate.
    pub fn state(&self) -> &SVector<f64, N> {
        &self.x
    }
    /// The state covariance.
    pub fn covariance(&self) -> &SMatrix<f64, N, N> {
        &self.p
    }
    /// Number of updates so far.
    pub fn updates(&self) -> usize {
        self.updates
    }

    /// One measurement update with `z = H x + v`, `v ~ N(0, R)`.
    ///
    /// A NaN or infinite entry in `z`, `H` or `R` is refused with [`FilterError::NonFiniteInput`];
    /// like every error, it leaves the filter unchanged.
    pub fn update(
        &mut self,
        z: &Vector3<f64>,
        h: &SMatrix<f64, 3, N>,
        r: &Matrix3<f64>,
    ) -> Result<UpdateInfo, FilterError> {
        let update = self.updates;
        let fail = |which| FilterError::NotPositiveDefinite { which, update };
        let non_finite = |what| FilterError::NonFiniteInput { what, update };
        let (next, scratch) = &mut *self.work;
        let (innovation, nis) = match self.form {
            CovarianceUpdate::JosephExpanded => {
                // The update shared with the lanes of a study (crate::lanes).
                let m = kalman_step(
                    &mut self.x.data.0[0],
                    &self.p.data.0,
                    next,
                    scratch,
                    &z.data.0[0],
                    &h.data.0,
                    &r.data.0,
                    true,
                );
                commit(
                    &mut self.p.data.0,
                    &mut self.factors,
                    next,
                    scratch,
                    m.committed,
                );
                for (ok, what) in [(m.finite_z, "z"), (m.finite_h, "H"), (m.finite_r, "R")] {
                    if !ok {
                        return Err(non_finite(what));
                    }
                }
                if !m.innovation {
                    return Err(fail("innovation"));
                }
                if !m.state {
                    return Err(fail("state"));
                }
                (Vector3::from(m.innovation_m), m.nis)
            }
            CovarianceUpdate::Joseph => {
                for (what, finite) in [
                    ("z", z.iter().all(|x| x.is_finite())),
                    ("H", h.iter().all(|x| x.is_finite())),
                    ("R", r.iter().all(|x| x.is_finite())),
                ] {
                    if !finite {
                        return Err(non_finite(what));
                    }
                }
                let innovation = z - h * self.x;
                let hp = h * self.p; // 3×N
                let s = hp * h.transpose() + r;
                let (s_inv, ok) = crate::lanes::spd_inverse3(&s.data.0);
                if !ok {
                    return Err(fail("innovation"));
                }
                let s_inv = Matrix3::from_data(nalgebra::ArrayStorage(s_inv));
                // K = P Hᵀ S⁻¹ = (HP)ᵀ S⁻¹, P symmetric.
                let k = hp.transpose() * s_inv; // N×3
                let nis = innovation.dot(&(s_inv * innovation));
                let l = SMatrix::<f64, N, N>::identity() - k * h;
                let mut p = l * self.p * l.transpose() + k * r * k.transpose();
                symmetrise(&mut p);
                if !ldl_factors(&p.data.0, scratch) {
                    return Err(fail("state"));
                }
                std::mem::swap(&mut *self.factors, scratch);
                self.x += k * innovation;
                self.p = p;
                (innovation, nis)
            }
        };
        self.updates += 1;
        Ok(UpdateInfo { innovation, nis })
    }

    /// Normalised estimation error squared `(x̂ − x)ᵀP⁻¹(x̂ − x)` against a true state
    /// (χ² with `N` degrees of freedom when the filter is consistent).
    pub fn nees(&self, truth: &SVector<f64, N>) -> f64 {
        let e = self.x - truth;
        nees_from_factors(&self.factors, &e.data.0[0])
    }
}

/// One component's estimate with its 1σ, in the component's display unit (m, 1, or degrees).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// The component.
    pub component: Component,
    /// The estimate, display unit.
    pub value: f64,
    /// Its standard deviation, display unit.
    pub sigma: f64,
}

impl Estimate {
    /// Each of `components`' estimate from a state (m, 1, rad) and its covariance, whose first
    /// rows and columns are the components' in order (a negative variance from round-off reads
    /// as zero).
    pub fn all_of(
        components: &[Component],
        state: &[f64],
        covariance: &nalgebra::DMatrix<f64>,
    ) -> Vec<Estimate> {
        components
            .iter()
            .zip(state)
            .enumerate()
            .map(|(i, (c, x))| Estimate {
                component: *c,
                value: c.unit().display(*x),
                sigma: c.unit().display(covariance[(i, i)].max(0.0).sqrt()),
            })
            .collect()
    }
}

/// A Kalman filter on a two-radar bias model of `N` components, updated with the paper's pair
/// blocks ([`PairBlocks`]); sizes fixed at compile time (the benches' and the propositions'
/// filter). Models of any size and any number of radars: [`crate::BiasFilter`].
#[derive(Debug, Clone, PartialEq)]
pub struct RegistrationFilter<const N: usize> {
    kf: KalmanFilter<N>,
    components: [Component; N],
    columns: [usize; N],
    name: String,
}

impl<const N: usize> RegistrationFilter<N> {
    /// A filter on `model` with zero prior mean and the prior standard deviations `prior`.
    pub fn new(model: &BiasModel, prior: &PriorSigmas) -> Result<Self, FilterError> {
        if model.len() != N {
            return Err(FilterError::DimensionMismatch {
                model: model.name().to_string(),
                components: model.len(),
                states: N,
            });
        }
        let components: [Component; N] = std::array::from_fn(|i| model.components()[i]);
        let p0 = SMatrix::<f64, N, N>::from_diagonal(&SVector::from_column_slice(
            &model.prior_variances(prior)?,
        ));
        Ok(Self {
            kf: KalmanFilter::new(SVector::zeros(), p0)?,
            columns: components.map(|c| c.pair_column()),
            components,
            name: model.name().to_string(),
        })
    }

    /// The model's name.
    pub fn name(&self) -> &str {
        &self.name
    }
    /// The state components.
    pub fn components(&self) -> &[Component; N] {
        &self.components
    }
    /// The underlying filter.
    pub fn filter(&self) -> &KalmanFilter<N> {
        &self.kf
    }
    /// Chooses the evaluation of the covariance update.
    pub fn with_covariance_update(mut self, form: CovarianceUpdate) -> Self {
        self.kf = self.kf.with_covariance_update(form);
        self
    }

    /// `H` of this model for one pair.
    pub fn h(&self, blocks: &PairBlocks) -> SMatrix<f64, 3, N> {
        blocks.h(&self.columns)
    }

    /// One update with a synchronous pair.
    pub fn update(&mut self, blocks: &PairBlocks) -> Result<UpdateInfo, FilterError> {
        let h = blocks.h(&self.columns);
        self.kf.update(&blocks.z, &h, &blocks.r)
    }

    /// The estimate of component `i` (m, 1, rad).
    pub fn value(&self, i: usize) -> f64 {
        self.kf.state()[i]
    }
    /// The estimate of the first component of kind `c`, if the model has it (m, 1, rad).
    pub fn get(&self, c: Component) -> Option<f64> {
        self.components
            .iter()
            .position(|k| *k == c)
            .map(|i| self.value(i))
    }

    /// Every component's estimate and 1σ in display units.
    pub fn estimates(&self) -> Vec<Estimate> {
        self.components
            .iter()
            .enumerate()
            .map(|(i, c)| Estimate {
                component: *c,
                value: c.unit().display(self.kf.state()[i]),
                sigma: c.unit().display(self.kf.covariance()[(i, i)].sqrt()),
            })
            .collect()
    }

    /// NEES against the true biases of both radars.
    pub fn nees(&self, truth: &[TrueBiases]) -> f64 {
        let exact = crate::model::exact_true_state(&self.components, truth);
        let t = SVector::<f64, N>::from_column_slice(&exact);
        self.kf.nees(&t)
    }

    /// The state covariance (m, 1, rad).
    pub fn covariance_matrix(&self) -> Vec<Vec<f64>> {
        let p = self.kf.covariance();
        (0..N)
            .map(|i| (0..N).map(|j| p[(i, j)]).collect())
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn positive_definite_check_and_spd_inverse() {
        let a = Matrix3::new(4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0);
        assert!(positive_definite(&a));
        let inv = spd_inverse3(&a).unwrap();
        assert!((inv * a - Matrix3::identity()).abs().max() < 1e-14);
        let indefinite = Matrix3::new(1.0, 2.0, 0.0, 2.0, 1.0, 0.0, 0.0, 0.0, 1.0);
        assert!(!positive_definite(&indefinite));
        assert!(spd_inverse3(&indefinite).is_none());
        let semidefinite = Matrix3::new(1.0, 1.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0);
        assert!(!positive_definite(&semidefinite));
        assert!(!positive_definite(&SMatrix::<f64, 2, 2>::new(
            f64::NAN,
            0.0,
            0.0,
            1.0
        )));
    }
}
