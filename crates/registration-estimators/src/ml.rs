//! Batch maximum likelihood and maximum a posteriori estimation on the exact model.
//!
//! The unknowns are the model's bias state `b` and, per epoch, the target's position `u_e` (a
//! nuisance, see [`crate::exact`] for the model). Maximum likelihood minimises
//! `Σ_e Σ_j ‖Σ_j^{-1/2}(m_ej − h(x_ej(u_e); b_j))‖²`; MAP adds `bᵀP₀⁻¹b` (zero prior mean).
//!
//! Gauss–Newton on the profile likelihood, started from the two-pass Kalman estimate on the
//! exact model (or a given warm start): each pass over the data first moves every epoch's
//! target to its best position at the current biases (a few Gauss–Newton steps in `u_e` alone),
//! then linearises the epoch there and eliminates `δu_e` by its Schur complement, so one pass
//! costs time linear in the number of epochs and memory of `3 + 3n` numbers per epoch. The
//! reduced normal equations `N δb = g` give the step in `b`; the targets start the next pass
//! from `u_e + U_e⁻¹(F_eᵀr_e − V_e δb)`. A step that raises the cost is shortened along its
//! direction (to the minimum of the parabola through the cost at both ends, at most 12 times);
//! a whole step that lowers it by more than 4/3 of the predicted decrease (the quadratic model
//! says a longer one would lower it more) is lengthened while longer steps still lower it. The
//! iteration stops when every component of the next step is below
//! [`GaussNewton::step_tolerance`] times its standard
//! deviation, or when the decrease of the cost (`−2 log` likelihood) the step predicts, `gᵀδ`,
//! is below `10⁻⁸` (or the cost's round-off); the covariance is `N⁻¹` there, the inverse Fisher
//! information of the profile likelihood at the solution (with the prior's information for
//! MAP).
//!
//! The start is the warm start if given, else the two-pass Kalman estimate, else zero: the one at
//! which the exact model can predict the most epochs. An epoch it cannot predict there (a plot
//! at or beyond the zenith at those biases, or data that do not fit the model at all) is left
//! out of every pass; [`Solution::updates`](crate::Solution) counts the epochs used.
//!
//! Far from the solution, and where a direction is only weakly determined (the merged model's
//! common rotation of both platforms about the baseline, with 0.5° plots), the likelihood is far
//! from quadratic at the scale of a Gauss–Newton step; convergence can then take many
//! iterations or fail ([`FilterError::NotConverged`]). MAP, whose prior bounds that direction,
//! is the estimator to use there.
//!
//! Maximum likelihood needs an observable model (`N` positive definite): AAM, whose azimuth
//! offsets and yaws are not separable (Proposition 1), is refused ([`FilterError::NotObservable`])
//! and so is a recording too short to determine the model; MAP is always defined.

use crate::exact::{StateMap, check_epoch, initial_target, profile_target};
use crate::{
    BatchEstimator, BiasModel, Epoch, EpochSource, FilterError, KalmanBatch, Linearisation,
    PriorSigmas, Solution, Step, Update, biases_of,
};
use nalgebra::{DMatrix, DVector, Vector3};

/// A predicted decrease of the cost (`−2 log` likelihood) below which the step is immaterial:
/// the Mahalanobis length of the step is then below 10⁻⁴.
const MIN_DECREASE: f64 = 1e-8;

/// Relative size of the cost below which a decrease cannot be told from round-off.
const ROUND_OFF: f64 = 1e-13;

/// When Gauss–Newton stops.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaussNewton {
    /// Most passes over the data before [`FilterError::NotConverged`].
    pub max_iterations: usize,
    /// Converged when every component's next step is below this many of its standard deviations.
    pub step_tolerance: f64,
}

impl Default for GaussNewton {
    /// 1000 iterations, steps below 10⁻⁴ σ. Well-determined models converge in a few; with
    /// 0.5° plots the merged model's weak rotation about the baseline took up to 468 (100 runs
    /// of the paper's scenario, all converged).
    fn default() -> Self {
        Self {
            max_iterations: 1000,
            step_tolerance: 1e-4,
        }
    }
}

/// Batch maximum likelihood (`prior: None`) or MAP (`Some`) on the exact model.
#[derive(Debug, Clone, PartialEq)]
pub struct MaximumLikelihood {
    /// The model.
    pub model: BiasModel,
    /// The prior 1σ (zero mean) for MAP; `None` for maximum likelihood.
    pub prior: Option<PriorSigmas>,
    /// Number of radars of the data.
    pub radars: usize,
    /// The stopping rule.
    pub options: GaussNewton,
}

/// A starting point: a state and the targets of the first epochs (e.g. a previous solution on
/// a prefix of the same recording).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct WarmStart {
    /// The state (m, 1, rad); empty for zero.
    pub state: Vec<f64>,
    /// The targets of the first epochs, reference radar's ENU frame, metres.
    pub targets: Vec<Vector3<f64>>,
}

/// Epochs left out because the exact model cannot predict them at the starting point (a plot
/// at the zenith, or data that do not fit the model at all).
#[derive(Debug, Clone, Default)]
struct Exclusions {
    list: Vec<bool>,
    count: usize,
    deciding: bool,
}

/// A starting point that could be evaluated: state, targets, its pass, its exclusions.
type Started = (Vec<f64>, Vec<Vector3<f64>>, Pass, Exclusions);

struct Pass {
    cost: f64,
    info: DMatrix<f64>,
    grad: DVector<f64>,
    /// Per epoch `U⁻¹Fᵀr` (3) then `U⁻¹V` (3 × n, column-major).
    steps: Vec<f64>,
    nis: Vec<f64>,
    rows: Vec<usize>,
}

impl MaximumLikelihood {
    /// Maximum likelihood on `model` for data of `radars` radars.
    pub fn ml(model: &BiasModel, radars: usize) -> Self {
        Self {
            model: model.clone(),
            prior: None,
            radars,
            options: GaussNewton::default(),
        }
    }
    /// MAP on `model` with the prior `prior` (zero mean).
    pub fn map(model: &BiasModel, prior: &PriorSigmas, radars: usize) -> Self {
        Self {
            prior: Some(*prior),
            ..Self::ml(model, radars)
        }
    }

    fn prior_information(&self) -> Result<Option<Vec<f64>>, FilterError> {
        self.prior
            .map(|p| {
                self.model
                    .prior_variances(&p)
                    .map(|v| v.iter().map(|x| 1.0 / x).collect())
            })
            .transpose()
    }

    /// The starting point without a warm start: the two-pass Kalman estimate on the exact model
    /// ([`KalmanBatch`] with [`Linearisation::Iterated`]; MAP's prior, or the default prior for
    /// maximum likelihood). From zero bias Gauss–Newton is far from the solution when the biases
    /// are many plot σ (2° against 0.5′ plots), where the likelihood is far from quadratic.
    fn kalman_start<S: EpochSource>(&self, source: &mut S) -> Result<Vec<f64>, S::Error> {
        let kalman = KalmanBatch {
            model: self.model.clone(),
            prior: self.prior.unwrap_or_default(),
            linearisation: Linearisation::Iterated,
            radars: self.radars,
        };
        Ok(kalman.estimate(source, &mut |_| {})?.state)
    }

    /// One pass at `state`: the cost, the reduced normal equations and the target steps. Filter
    /// errors (an epoch outside the sensor model at this state) come back as the inner error,
    /// except while `excluded` is being decided (the first pass): an epoch the exact model
    /// cannot predict there is then marked and left out of every pass.
    fn pass<S: EpochSource>(
        &self,
        source: &mut S,
        state: &[f64],
        targets: &mut Vec<Vector3<f64>>,
        map: &StateMap,
        prior_info: Option<&[f64]>,
        excluded: &mut Exclusions,
    ) -> Result<Result<Pass, FilterError>, S::Error> {
        let n = self.model.len();
        let biases = match biases_of(self.model.components(), state, self.radars) {
            Ok(b) => b,
            Err(e) => return Ok(Err(e)),
        };
        let mut p = Pass {
            cost: 0.0,
            info: DMatrix::zeros(n, n),
            grad: DVector::zeros(n),
            steps: Vec::new(),
            nis: Vec::new(),
            rows: Vec::new(),
        };
        let mut failed = None;
        let mut i = 0usize;
        let radars = self.radars;
        source.replay(&mut |epoch: &Epoch<'_>| {
            check_epoch(epoch, Some(radars))?;
            if failed.is_some() {
                return Ok(());
            }
            if i == targets.len() {
                targets.push(initial_target(epoch, &biases));
            }
            let skip = excluded.list.get(i).copied().unwrap_or(false);
            let result = if skip {
                Err(FilterError::InvalidObservation("excluded".into()))
            } else {
                // `reduce` fails before it adds anything (the target's information first).
                profile_target(epoch, &biases, &mut targets[i], map, n)
                    .and_then(|t| t.reduce(&mut p.info, Some(&mut p.grad)).map(|s| (t, s)))
            };
            match result {
                Ok((terms, (ufr, uv))) => {
                    let c = terms.r.norm_squared();
                    p.cost += c;
                    p.nis.push(c);
                    p.rows.push(3 * (epoch.sightings.len() - 1));
                    p.steps.extend(ufr.iter());
                    p.steps.extend(uv.iter());
                }
                Err(_) if skip || excluded.deciding => {
                    if !skip {
                        excluded.list.resize(i + 1, false);
                        excluded.list[i] = true;
                        excluded.count += 1;
                    }
                    p.nis.push(f64::NAN);
                    p.rows.push(0);
                    p.steps.extend(std::iter::repeat_n(0.0, 3 + 3 * n));
                }
                Err(e) => failed = Some(e),
            }
            i += 1;
            Ok(())
        })?;
        if let Some(e) = failed {
            return Ok(Err(e));
        }
        targets.truncate(i);
        if let Some(w) = prior_info {
            for (k, (wk, x)) in w.iter().zip(state).enumerate() {
                p.info[(k, k)] += wk;
                p.grad[k] -= wk * x;
                p.cost += wk * x * x;
            }
        }
        Ok(Ok(p))
    }

    /// [`BatchEstimator::estimate`] from a starting point; also returns the solution's targets
    /// (to warm-start a longer recording).
    pub fn estimate_from<S: EpochSource>(
        &self,
        source: &mut S,
        start: &WarmStart,
        observer: &mut dyn FnMut(&Step<'_>),
    ) -> Result<(Solution, WarmStart), S::Error> {
        self.model.check_radars(self.radars)?;
        let n = self.model.len();
        let map = StateMap::new(&self.model, self.radars);
        let prior_info = self.prior_information()?;
        let prior_info = prior_info.as_deref();
        // The start: the warm start, else the Kalman estimate, else zero, whichever the exact
        // model can predict the most epochs at; those it cannot are left out.
        let mut starts = Vec::new();
        if start.state.len() == n {
            starts.push((start.state.clone(), start.targets.clone()));
        } else {
            if let Ok(k) = self.kalman_start(source) {
                starts.push((k, Vec::new()));
            }
            starts.push((vec![0.0; n], Vec::new()));
        }
        let mut best: Option<Started> = None;
        let mut first_error = None;
        let mut passes = 0;
        for (s0, mut t0) in starts {
            passes += 1;
            let mut ex = Exclusions {
                deciding: true,
                ..Exclusions::default()
            };
            match self.pass(source, &s0, &mut t0, &map, prior_info, &mut ex)? {
                Ok(p) if best.as_ref().is_none_or(|b| ex.count < b.3.count) => {
                    let done = ex.count == 0;
                    best = Some((s0, t0, p, ex));
                    if done {
                        break;
                    }
                }
                Ok(_) => {}
                Err(e) => {
                    first_error.get_or_insert(e);
                }
            }
        }
        let Some((mut state, mut targets, mut current, mut excluded)) = best else {
            return Err(first_error
                .unwrap_or_else(|| FilterError::NotObservable("no epochs".into()))
                .into());
        };
        excluded.deciding = false;
        let mut iterations = 0;
        let covariance = loop {
            if current.nis.len() == excluded.count && prior_info.is_none() {
                return Err(FilterError::NotObservable(
                    "maximum likelihood needs at least one epoch".into(),
                )
                .into());
            }
            let chol = current.info.clone().cholesky().ok_or_else(|| {
                FilterError::NotObservable(format!(
                    "the Fisher information of model '{}' over {} epochs is singular; \
                     estimate fewer components or use MAP",
                    self.model.name(),
                    current.nis.len() - excluded.count
                ))
            })?;
            let step = chol.solve(&current.grad);
            let cov = chol.inverse();
            let largest = (0..n)
                .map(|k| step[k].abs() / cov[(k, k)].sqrt())
                .fold(0.0, f64::max);
            // Gauss–Newton's predicted decrease of the cost, gᵀδ: below the cost's round-off
            // no step can be verified, so that is converged too.
            let predicted = current.grad.dot(&step);
            if largest < self.options.step_tolerance
                || predicted <= MIN_DECREASE.max(ROUND_OFF * current.cost)
            {
                break cov;
            }
            iterations += 1;
            if iterations > self.options.max_iterations {
                return Err(FilterError::NotConverged {
                    iterations: self.options.max_iterations,
                    step_sigmas: largest,
                }
                .into());
            }
            // The Gauss–Newton step, shortened along its direction while it does not lower the
            // cost (first to the minimum of the parabola through the cost at 0 and 1, then by
            // halves), lengthened while longer steps still lower it.
            let before = current.cost;
            let mut alpha = 1.0;
            let mut accepted = false;
            for _ in 0..MAX_SHORTENINGS {
                let (trial, mut trial_targets) = along(&state, &targets, &current, &step, alpha);
                let result = self.pass(
                    source,
                    &trial,
                    &mut trial_targets,
                    &map,
                    prior_info,
                    &mut excluded,
                )?;
                passes += 1;
                match result {
                    Ok(p) if p.cost <= current.cost => {
                        state = trial;
                        targets = trial_targets;
                        current = p;
                        accepted = true;
                        break;
                    }
                    Ok(p) => {
                        // c(α) ≈ c₀ − 2αgᵀδ + α²q through the cost at this α: minimum at gᵀδ/q.
                        let q = (p.cost - current.cost + 2.0 * alpha * predicted) / (alpha * alpha);
                        alpha = (predicted / q).clamp(1e-3 * alpha, 0.5 * alpha);
                    }
                    Err(_) => alpha *= 0.5,
                }
            }
            if !accepted {
                return Err(FilterError::NotConverged {
                    iterations,
                    step_sigmas: largest,
                }
                .into());
            }
            // Lengthened only where the parabola through the cost at 0 and 1 (slope −2gᵀδ at
            // 0) has its minimum beyond 1.5: where the decrease was at most 4/3 of the predicted
            // gᵀδ, the quadratic model holds and a longer step would raise the cost (near the
            // solution, every step), so that pass is saved.
            let q = current.cost - before + 2.0 * predicted;
            if alpha == 1.0 && (q <= 0.0 || predicted >= 1.5 * q) {
                let base = state.clone();
                let mut m = 2.0;
                while m <= MAX_EXPANSION {
                    let trial = shifted(&base, &step, m - 1.0);
                    let mut trial_targets = targets.clone();
                    let r = self.pass(
                        source,
                        &trial,
                        &mut trial_targets,
                        &map,
                        prior_info,
                        &mut excluded,
                    )?;
                    passes += 1;
                    match r {
                        Ok(p) if p.cost < current.cost => {
                            state = trial;
                            targets = trial_targets;
                            current = p;
                            m *= 2.0;
                        }
                        _ => break,
                    }
                }
            }
        };
        let epochs = current.nis.len() - excluded.count;
        let total_nis: f64 = current.nis.iter().filter(|v| v.is_finite()).sum();
        let total_rows: usize = current.rows.iter().sum();
        let solution = Solution {
            model: self.model.clone(),
            state: state.clone(),
            covariance,
            updates: epochs,
            mean_nis_per_row: total_nis / total_rows.max(1) as f64,
            mean_nis: total_nis / epochs.max(1) as f64,
            passes: passes + 1,
        };
        let mut i = 0usize;
        source.replay(&mut |epoch| {
            if let (Some(nis), Some(rows)) = (current.nis.get(i), current.rows.get(i))
                && nis.is_finite()
            {
                observer(&Step {
                    pass: solution.passes,
                    passes: solution.passes,
                    epoch,
                    update: Update {
                        nis: *nis,
                        rows: *rows,
                    },
                    estimator: &solution,
                });
            }
            i += 1;
            Ok(())
        })?;
        Ok((solution, WarmStart { state, targets }))
    }
}

/// `state + alpha · step`.
fn shifted(state: &[f64], step: &DVector<f64>, alpha: f64) -> Vec<f64> {
    state
        .iter()
        .zip(step.iter())
        .map(|(x, d)| x + alpha * d)
        .collect()
}

/// The state and targets a fraction `alpha` of the way along a Gauss–Newton step.
fn along(
    state: &[f64],
    targets: &[Vector3<f64>],
    pass: &Pass,
    step: &DVector<f64>,
    alpha: f64,
) -> (Vec<f64>, Vec<Vector3<f64>>) {
    let n = state.len();
    let trial = shifted(state, step, alpha);
    let moved = targets
        .iter()
        .enumerate()
        .map(|(e, u)| {
            let s = &pass.steps[e * (3 + 3 * n)..(e + 1) * (3 + 3 * n)];
            let uv = nalgebra::DMatrixView::from_slice(&s[3..], 3, n);
            let du = (Vector3::new(s[0], s[1], s[2]) - uv * step) * alpha;
            u + du
        })
        .collect();
    (trial, moved)
}

/// Most shortenings of a step that does not lower the cost.
const MAX_SHORTENINGS: usize = 12;

/// Longest multiple of a Gauss–Newton step tried along its direction.
const MAX_EXPANSION: f64 = 64.0;

impl BatchEstimator for MaximumLikelihood {
    fn estimate<S: EpochSource>(
        &self,
        source: &mut S,
        observer: &mut dyn FnMut(&Step<'_>),
    ) -> Result<Solution, S::Error> {
        self.estimate_from(source, &WarmStart::default(), observer)
            .map(|(s, _)| s)
    }
}
