//! Batch MAP on asynchronous plots: Gauss–Newton over the biases and every track's trajectory.
//!
//! The joint filter ([`JointFilter`]) linearises each plot at the target's *filtered* estimate,
//! which early in a track is far from the truth; with attitude biases (the merged model) the
//! Jacobians' errors then bias the estimate and make it overconfident (measured: mean z² 4–5
//! over 10 seeds with 0.5° and 0.05° plots, while the same filter linearised at the true targets
//! gives 0.4–0.5). The batch estimator linearises every plot at a fixed point instead, the
//! biases `b_i` and each track's *smoothed* trajectory `u_i(t)`, and iterates:
//!
//! 1. `u_i`: per track, a constant-velocity Kalman filter at the biases `b_i` (exact model,
//!    [`JointSettings`]'s process noise and new-track velocity σ) and its Rauch–Tung–Striebel
//!    smoother, linearised along `u_{i−1}` (iterated at the running estimate on the first
//!    iteration);
//! 2. `b_{i+1}`: the joint filter over every plot, linearised at `b_i` and `u_i`. Its updates
//!    are then linear, so its final bias estimate and covariance are the exact MAP solution of
//!    the problem linearised there (the tracks' trajectories eliminated with their dynamics):
//!    one Gauss–Newton step.
//!
//! It stops when every component's step is below [`GaussNewton::step_tolerance`] of its σ. The
//! start `b_0` is the joint filter's two passes (the second linearised in the biases at the
//! first's estimate). The covariance is the last filter's, the inverse of the information of
//! the linearised problem at the solution, prior included (MAP, zero-mean prior).

use super::smooth::smoothed_targets;
use super::{JointFilter, JointSettings, JointUpdate, TimedPlot};
use crate::exact::StateMap;
use crate::{BiasModel, FilterError, GaussNewton, PriorSigmas, biases_of};
use nalgebra::{DMatrix, Vector6};
use registration_frames::EnuFrame;

/// Batch MAP of the biases from asynchronous plots (see the module docs).
#[derive(Debug, Clone)]
pub struct JointSmoother {
    /// The model.
    pub model: BiasModel,
    /// The prior 1σ (zero mean).
    pub prior: PriorSigmas,
    /// Number of radars of the data.
    pub radars: usize,
    /// The fusion centre's ENU frame, in which the tracks are carried.
    pub centre: EnuFrame,
    /// The tracks' dynamics and start.
    pub settings: JointSettings,
    /// When to stop.
    pub options: GaussNewton,
}

/// The batch estimate.
#[derive(Debug, Clone)]
pub struct JointSolution {
    /// The estimate (m, 1, rad; s): the model's components in its order, then the clock
    /// offsets of radars 2 to R if estimated ([`JointSettings::clock_offsets`]).
    pub state: Vec<f64>,
    /// Its covariance.
    pub covariance: DMatrix<f64>,
    /// Mean NIS per update of the last iteration (about 3 when the data fit).
    pub mean_nis: f64,
    /// Plots used as updates (every plot but each track's first).
    pub updates: usize,
    /// Gauss–Newton iterations made.
    pub iterations: usize,
    /// What each plot did in the last iteration (its NIS; rows 0 for a track's first plot).
    pub plots: Vec<JointUpdate>,
    /// Every plot's smoothed target position and velocity (centre ENU, m and m/s), at the
    /// solution's start point.
    pub targets: Vec<Vector6<f64>>,
    /// The data's misfit at the last iteration's biases: Σ NIS of the per-track filters with the
    /// biases (and clock offsets) fixed there, over [`JointSolution::misfit_updates`] plots —
    /// for linear-Gaussian tracks the minimum over the trajectories of Σ rᵀR⁻¹r + Σ wᵀQ⁻¹w, i.e.
    /// `−2 log L` of the plots at those biases up to a constant, the trajectories eliminated
    /// with their dynamics (the statistic `estimate --compare` scores models by).
    pub misfit: f64,
    /// The plots in [`JointSolution::misfit`] (every plot but each track's first).
    pub misfit_updates: usize,
}

impl JointSmoother {
    /// The estimator with default settings and stopping rule.
    pub fn new(model: &BiasModel, prior: &PriorSigmas, radars: usize, centre: EnuFrame) -> Self {
        Self {
            model: model.clone(),
            prior: *prior,
            radars,
            centre,
            settings: JointSettings::default(),
            options: GaussNewton::default(),
        }
    }

    fn filter(&self) -> Result<JointFilter, FilterError> {
        JointFilter::new(
            &self.model,
            self.radars,
            &self.prior,
            self.centre,
            self.settings,
        )
    }

    /// The joint filter after two passes over `plots`, the second linearised in the biases at
    /// the first's estimate: the smoother's start, and an estimator of its own (consistent for
    /// OBEM, not for the merged model; see [`super`]).
    pub fn two_pass_filter(&self, plots: &[TimedPlot<'_>]) -> Result<JointFilter, FilterError> {
        let first = self.run(self.filter()?, plots)?;
        let start = first.bias_state().to_vec();
        self.run(self.filter()?.linearised_at(&start)?, plots)
    }

    fn run(&self, f: JointFilter, plots: &[TimedPlot<'_>]) -> Result<JointFilter, FilterError> {
        Ok(self.run_with_nis(f, plots)?.0)
    }

    /// The filter after every plot, and what each plot did.
    fn run_with_nis(
        &self,
        mut f: JointFilter,
        plots: &[TimedPlot<'_>],
    ) -> Result<(JointFilter, Vec<JointUpdate>), FilterError> {
        let mut updates = Vec::with_capacity(plots.len());
        for p in plots {
            updates.push(f.update(p)?);
        }
        Ok((f, updates))
    }

    /// The bound of the estimate from `plots`: the covariance of the constants (biases, then
    /// clock offsets) of the problem linearised at the truth, `truth` (the constants, as in
    /// [`JointSolution::state`]) and `targets` (every plot's true target position and velocity,
    /// centre ENU, m and m/s, at its stamped time), the tracks eliminated with their dynamics
    /// and the prior included: `(P₀⁻¹ + J)⁻¹`, `J` the Fisher information of the data at the
    /// truth. For MAP with a Gaussian prior it is the Bayesian bound's counterpart; the tracks'
    /// process noise is part of the model (the bound for asynchronous data with manoeuvring
    /// targets).
    pub fn bound(
        &self,
        plots: &[TimedPlot<'_>],
        truth: &[f64],
        targets: Vec<Vector6<f64>>,
    ) -> Result<DMatrix<f64>, FilterError> {
        if targets.len() != plots.len() {
            return Err(FilterError::InvalidObservation(format!(
                "the bound needs one true target per plot: {} targets for {} plots",
                targets.len(),
                plots.len()
            )));
        }
        let f = self.run(
            self.filter()?
                .linearised_at(truth)?
                .linearised_along(targets),
            plots,
        )?;
        Ok(f.bias_covariance())
    }

    /// The MAP estimate from `plots` (in time order per track).
    pub fn estimate(&self, plots: &[TimedPlot<'_>]) -> Result<JointSolution, FilterError> {
        let n = self.model.len();
        let map = StateMap::new(&self.model, self.radars);
        let mut state = self.two_pass_filter(plots)?.bias_state().to_vec();
        let mut targets: Option<Vec<Vector6<f64>>> = None;
        let mut iterations = 0;
        let nc = state.len();
        loop {
            let biases = biases_of(self.model.components(), &state[..n], self.radars)?;
            // Radar 1's clock is the reference; the others' offsets follow the biases.
            let clock: Vec<f64> = std::iter::once(0.0)
                .chain(state[n..].iter().copied())
                .collect();
            let smooth = |along: Option<&[Vector6<f64>]>| {
                smoothed_targets(self, plots, &biases, &clock, along, &map)
            };
            let mut smoothed = smooth(targets.as_deref())?;
            if targets.is_none() {
                smoothed = smooth(Some(&smoothed.targets))?;
            }
            let u = smoothed.targets;
            let (f, updates) = self.run_with_nis(
                self.filter()?
                    .linearised_at(&state)?
                    .linearised_along(u.clone()),
                plots,
            )?;
            iterations += 1;
            let p = f.bias_covariance();
            let largest = (0..nc)
                .map(|k| (f.bias_state()[k] - state[k]).abs() / p[(k, k)].sqrt())
                .fold(0.0, f64::max);
            state = f.bias_state().to_vec();
            if largest < self.options.step_tolerance {
                return Ok(JointSolution {
                    state,
                    covariance: p,
                    mean_nis: f.mean_nis(),
                    updates: f.updates(),
                    iterations,
                    targets: u,
                    plots: updates,
                    misfit: smoothed.misfit,
                    misfit_updates: smoothed.updates,
                });
            }
            if iterations >= self.options.max_iterations {
                return Err(FilterError::NotConverged {
                    iterations,
                    step_sigmas: largest,
                });
            }
            targets = Some(u);
        }
    }
}
