//! Batch MAP on asynchronous plots: Gauss–Newton over the biases and every track's trajectory.
//!
//! The joint filter ([`JointFilter`]) linearises each plot at the target's *filtered* estimate
//! and the running biases, which early in a track are far from the truth; with attitude biases
//! (the merged model) the Jacobians' errors then bias the estimate and make it overconfident
//! (measured: mean z² 4–5 over 10 seeds with 0.5° and 0.05° plots, while the same filter
//! linearised at the true targets gives 0.4–0.5). The batch estimator linearises every plot at a
//! fixed point instead, the constants `b_i` and each track's *smoothed* trajectory `u_i(t)`, and
//! iterates, one pass over the plots per iteration:
//!
//! 1. `u_i`: per track, a constant-velocity Kalman filter at `b_i` (exact model,
//!    [`JointSettings`]'s process noise and new-track velocity σ, iterated at its running
//!    estimate) and its Rauch–Tung–Striebel smoother over a lag ([`super::smooth`]);
//! 2. `b_{i+1}`: the joint filter over every plot as the smoother gives it out, linearised at
//!    `b_i` and `u_i`. Its updates are then linear, so its final estimate and covariance of the
//!    constants are the exact MAP solution of the problem linearised there (the tracks'
//!    trajectories eliminated with their dynamics; the order in which the tracks' plots arrive
//!    does not change it): one Gauss–Newton step.
//!
//! It stops when every component's step is below [`GaussNewton::step_tolerance`] of its σ. The
//! start `b_0` is one pass of the joint filter at its running estimate. The covariance is the
//! last filter's, the inverse of the information of the linearised problem at the solution,
//! prior included (MAP, zero-mean prior). With [`JointSmoother::ml`], from the converged MAP
//! estimate on, each step is the same linearised problem's without the prior (maximum likelihood: the prior's information taken out
//! of the pass's, [`JointSmoother`]'s `likelihood_step`), and the covariance the inverse of the
//! data's information alone; a component the plots do not determine is then an error. Every
//! pass holds the constants, the tracks in
//! progress and the smoother's lag: memory does not grow with the number of plots.

use super::smooth::{TrackFits, TrackSmoother};
use super::source::{HeldPlot, PlotSource, TrackSizes};
use super::{JointFilter, JointForm, JointSettings, TimedPlot};
use crate::{BiasModel, FilterError, GaussNewton, PriorSigmas, biases_of};
use nalgebra::{DMatrix, DVector, Vector6};
use registration_frames::EnuFrame;
use std::sync::mpsc::sync_channel;

/// Plots per message to the joint filter's thread, and messages in flight.
const CHUNK: usize = 512;
const IN_FLIGHT: usize = 8;

/// What `feed` gives [`on_own_thread`]'s filter: a plot, the target to linearise it along (none:
/// the filter's running estimate), and whether it is its track's last (the track then ends).
type Emit<'e> = dyn FnMut(&TimedPlot<'_>, Option<&Vector6<f64>>, bool) + 'e;

/// Runs the joint filter `f` on a thread of its own over the plots `feed` emits, in their order
/// (in chunks through a bounded channel, so memory holds a few chunks): the source's reading
/// and the filter's updates overlap. Returns the filter after every plot and what `feed`
/// returned; `feed`'s error comes first, then the filter's (after which it ignores the plots).
fn on_own_thread<T, E: From<FilterError>>(
    mut f: JointFilter,
    feed: impl FnOnce(&mut Emit<'_>) -> Result<T, E>,
) -> Result<(JointFilter, T), E> {
    type Chunk = Vec<(HeldPlot, Option<Vector6<f64>>, bool)>;
    std::thread::scope(|scope| {
        let (tx, rx) = sync_channel::<Chunk>(IN_FLIGHT);
        let joint = scope.spawn(move || -> Result<JointFilter, FilterError> {
            for chunk in rx {
                for (p, u, last) in chunk {
                    match u {
                        Some(u) => f.update_along(&p.timed(), &u)?,
                        None => f.update(&p.timed())?,
                    };
                    if last {
                        f.end_track(p.track())?;
                    }
                }
            }
            Ok(f)
        });
        let mut chunk: Chunk = Vec::with_capacity(CHUNK);
        // A send fails only when the filter's thread stopped, with its error.
        let mut stopped = false;
        let mut emit = |p: &TimedPlot<'_>, u: Option<&Vector6<f64>>, last: bool| {
            chunk.push((HeldPlot::of(p), u.copied(), last));
            if chunk.len() == CHUNK && !stopped {
                let full = std::mem::replace(&mut chunk, Vec::with_capacity(CHUNK));
                stopped = tx.send(full).is_err();
            }
        };
        let fed = feed(&mut emit);
        if fed.is_ok() && !stopped && !chunk.is_empty() {
            let _ = tx.send(std::mem::take(&mut chunk));
        }
        drop(tx);
        let filtered = joint.join().expect("the joint filter's thread panicked");
        let fed = fed?;
        Ok((filtered?, fed))
    })
}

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
    /// Maximum likelihood: the prior's information leaves every Gauss–Newton step (see the
    /// module docs); `false` is MAP.
    pub ml: bool,
}

/// The batch estimate.
#[derive(Debug, Clone)]
pub struct JointSolution {
    /// The estimate (m, 1, rad; s): the model's components in its order, then the clock
    /// offsets of radars 2 to R if estimated ([`JointSettings::clock_offsets`]).
    pub state: Vec<f64>,
    /// Its covariance.
    pub covariance: DMatrix<f64>,
    /// Mean NIS per update of the last iteration's joint filter (about 3 when the data fit).
    pub mean_nis: f64,
    /// Plots used as updates (every plot but each track's first).
    pub updates: usize,
    /// Gauss–Newton iterations made.
    pub iterations: usize,
    /// The data's misfit at the last iteration's constants: Σ NIS of the per-track filters with
    /// the biases (and clock offsets) fixed there ([`TrackFits`]), over
    /// [`JointSolution::misfit_updates`] plots — for linear-Gaussian tracks the minimum over the
    /// trajectories of Σ rᵀR⁻¹r + Σ wᵀQ⁻¹w, i.e. `−2 log L` of the plots at those biases up to a
    /// constant, the trajectories eliminated with their dynamics (the statistic
    /// `estimate --compare` scores models by).
    pub misfit: f64,
    /// The plots in [`JointSolution::misfit`] (every plot but each track's first).
    pub misfit_updates: usize,
}

/// Maximum likelihood refuses a direction where the plots' information is below this share of
/// the prior's (it is the difference of two nearly equal inverses there, round-off).
const UNDETERMINED: f64 = 1e-9;

/// What [`JointSmoother::estimate_observed`] shows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Progress {
    /// A Gauss–Newton iteration begins (from 1).
    Iteration(usize),
    /// The next plot's NIS at the iteration's constants (3 degrees of freedom; `None` for a
    /// track's first plot, which starts it).
    Plot(Option<f64>),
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
            options: Self::default_options(),
            ml: false,
        }
    }

    /// The default stopping rule: a step below 10⁻² σ in every component. Gauss–Newton
    /// converges quadratically here (measured steps 0.5σ, 5·10⁻³σ, 3·10⁻⁵σ), so the estimate
    /// is then within about 10⁻⁴ σ of the converged one, and each iteration is a pass over the
    /// plots.
    pub fn default_options() -> GaussNewton {
        GaussNewton {
            step_tolerance: 1e-2,
            ..GaussNewton::default()
        }
    }

    /// The joint filter of the smoother's passes: the extended form, whatever `settings.form`.
    fn filter(&self) -> Result<JointFilter, FilterError> {
        JointFilter::new(
            &self.model,
            self.radars,
            &self.prior,
            self.centre,
            JointSettings {
                form: JointForm::Extended,
                ..self.settings
            },
        )
    }

    /// One pass of `f` over `source` at its running estimate, each track ended after its last
    /// plot; `f` runs on a thread of its own while the source is read.
    fn pass<S: PlotSource>(
        f: JointFilter,
        source: &mut S,
        sizes: &TrackSizes,
    ) -> Result<JointFilter, S::Error> {
        let mut countdown = sizes.countdown();
        let (f, ()) = on_own_thread(f, |emit| {
            source.replay(&mut |p| {
                let last = countdown.last(p.track);
                emit(p, None, last);
                Ok(())
            })
        })?;
        Ok(f)
    }

    /// The joint filter after two passes over `plots`, the second linearised in the constants
    /// at the first's estimate: an estimator of its own (consistent for OBEM, not for the
    /// merged model; see the module docs of `joint`).
    pub fn two_pass_filter(&self, plots: &[TimedPlot<'_>]) -> Result<JointFilter, FilterError> {
        let sizes = TrackSizes::of(plots);
        let first = Self::pass(self.filter()?, &mut &plots[..], &sizes)?;
        let start = first.bias_state().to_vec();
        Self::pass(
            self.filter()?.linearised_at(&start)?,
            &mut &plots[..],
            &sizes,
        )
    }

    /// The joint filter after one pass over `plots` in `form` (the unscented forms are used so:
    /// their sigma points sit about the running estimate, there is no linearisation point to
    /// fix for a second pass).
    pub fn filter_once(
        &self,
        plots: &[TimedPlot<'_>],
        form: JointForm,
    ) -> Result<JointFilter, FilterError> {
        let f = JointFilter::new(
            &self.model,
            self.radars,
            &self.prior,
            self.centre,
            JointSettings {
                form,
                ..self.settings
            },
        )?;
        Self::pass(f, &mut &plots[..], &TrackSizes::of(plots))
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
        let mut f = self.filter()?.linearised_at(truth)?;
        let mut countdown = TrackSizes::of(plots).countdown();
        for (p, u) in plots.iter().zip(&targets) {
            f.update_along(p, u)?;
            if countdown.last(p.track) {
                f.end_track(p.track)?;
            }
        }
        Ok(f.bias_covariance())
    }

    /// The MAP estimate from `plots` (in time order per track).
    pub fn estimate(&self, plots: &[TimedPlot<'_>]) -> Result<JointSolution, FilterError> {
        self.estimate_from(&mut &plots[..], &TrackSizes::of(plots))
    }

    /// The MAP estimate from the plots of `source`, whose tracks have `sizes` plots (a track
    /// missing from `sizes` stays in the filters until the end of each pass). Reads the plots
    /// once per iteration, and once more for the start.
    pub fn estimate_from<S: PlotSource>(
        &self,
        source: &mut S,
        sizes: &TrackSizes,
    ) -> Result<JointSolution, S::Error> {
        self.estimate_observed(source, sizes, &mut |_| {})
    }

    /// [`JointSmoother::estimate_from`], showing `observe` each iteration's start and then, for
    /// every plot in the source's order, its fit at the iteration's constants (the per-track
    /// filters' NIS, the terms of [`JointSolution::misfit`]; the last iteration's are the
    /// solution's).
    pub fn estimate_observed<S: PlotSource>(
        &self,
        source: &mut S,
        sizes: &TrackSizes,
        observe: &mut dyn FnMut(Progress),
    ) -> Result<JointSolution, S::Error> {
        let mut state = Self::pass(self.filter()?, source, sizes)?
            .bias_state()
            .to_vec();
        let nc = state.len();
        let mut iterations = 0;
        // Maximum likelihood starts from the converged MAP estimate: from the filter's start
        // its first steps, unbounded by the prior, can leave for a far linearisation point.
        let mut likelihood = false;
        loop {
            observe(Progress::Iteration(iterations + 1));
            let (f, smoother) = self.linearised_pass(source, sizes, &state, observe)?;
            iterations += 1;
            let (next, p) = if likelihood {
                self.likelihood_step(&state, &f)?
            } else {
                (f.bias_state().to_vec(), f.bias_covariance())
            };
            let largest = (0..nc)
                .map(|k| (next[k] - state[k]).abs() / p[(k, k)].sqrt())
                .fold(0.0, f64::max);
            state = next;
            if largest < self.options.step_tolerance && self.ml && !likelihood {
                likelihood = true;
            } else if largest < self.options.step_tolerance {
                return Ok(JointSolution {
                    state,
                    covariance: p,
                    mean_nis: f.mean_nis(),
                    updates: f.updates(),
                    iterations,
                    misfit: smoother.misfit,
                    misfit_updates: smoother.updates,
                });
            }
            if iterations >= self.options.max_iterations {
                return Err(FilterError::NotConverged {
                    iterations,
                    step_sigmas: largest,
                }
                .into());
            }
        }
    }

    /// The maximum-likelihood step from the MAP pass `f` linearised at `at`: with `P` its
    /// covariance, `b` its estimate and `P₀` the prior's (zero mean), the data's information is
    /// `J = P⁻¹ − P₀⁻¹` and their gradient `g = P⁻¹ (b − at) + P₀⁻¹ at`, so the step of the same
    /// linearised problem without the prior is `at + J⁻¹ g`, with covariance `J⁻¹`.
    fn likelihood_step(
        &self,
        at: &[f64],
        f: &JointFilter,
    ) -> Result<(Vec<f64>, DMatrix<f64>), FilterError> {
        let n = at.len();
        let mut p0 = self.model.prior_variances(&self.prior)?;
        if let Some(sd) = self.settings.clock_offsets {
            p0.extend(std::iter::repeat_n(sd * sd, n - p0.len()));
        }
        let unobservable = || {
            FilterError::NotObservable(
                "the plots do not determine every component without the prior: maximum \
                 likelihood has no solution (MAP, estimator = \"map\", has)"
                    .into(),
            )
        };
        let p_inv = f
            .bias_covariance()
            .cholesky()
            .ok_or(FilterError::NotPositiveDefinite {
                which: "state",
                update: f.updates(),
            })?
            .inverse();
        let mut j = p_inv.clone();
        for (k, v) in p0.iter().enumerate() {
            j[(k, k)] -= 1.0 / v;
        }
        // The data's information relative to the prior's: a direction where it is below
        // round-off's reach of the subtraction is undetermined by the plots.
        let scaled = DMatrix::from_fn(n, n, |r, c| j[(r, c)] * (p0[r] * p0[c]).sqrt());
        let least = scaled
            .symmetric_eigenvalues()
            .iter()
            .fold(f64::INFINITY, |a, v| a.min(*v));
        if least.is_nan() || least <= UNDETERMINED {
            return Err(unobservable());
        }
        let chol = j.cholesky().ok_or_else(unobservable)?;
        let b = DVector::from_column_slice(f.bias_state());
        let a = DVector::from_column_slice(at);
        let mut g = &p_inv * (b - &a);
        for (k, v) in p0.iter().enumerate() {
            g[k] += a[k] / v;
        }
        let next = a + chol.solve(&g);
        if next.iter().any(|v| !v.is_finite()) {
            return Err(unobservable());
        }
        Ok((next.as_slice().to_vec(), chol.inverse()))
    }

    /// One Gauss–Newton pass at the constants `state`: the smoother on this thread, the joint
    /// filter linearised along its targets on another (they take turns on one core's worth of
    /// work each; the filter sees the plots in the smoother's order either way).
    fn linearised_pass<S: PlotSource>(
        &self,
        source: &mut S,
        sizes: &TrackSizes,
        state: &[f64],
        observe: &mut dyn FnMut(Progress),
    ) -> Result<(JointFilter, TrackSmoother), S::Error> {
        let mut smoother = TrackSmoother::new(self.fits(state, None)?, self.settings.smoothing_lag);
        let f = self.filter()?.linearised_at(state)?;
        let mut countdown = sizes.countdown();
        let (f, ()) = on_own_thread(f, |emit| {
            let mut along = |p: &TimedPlot<'_>, u: &Vector6<f64>, last: bool| {
                emit(p, Some(u), last);
                Ok(())
            };
            source
                .replay(&mut |p| {
                    let last = countdown.last(p.track);
                    observe(Progress::Plot(smoother.push(p, last, &mut along)?));
                    Ok(())
                })
                .and_then(|()| smoother.finish(&mut along).map_err(S::Error::from))
        })?;
        Ok((f, smoother))
    }

    /// Per-track filters at the constants `state` (as in [`JointSolution::state`]): each plot's
    /// NIS given its track's earlier plots with the biases and clock offsets taken as known
    /// ([`TrackFits::fit`]; the per-plot terms of [`JointSolution::misfit`]). With `sizes`, a
    /// track's filter leaves after its last plot.
    pub fn fits(
        &self,
        state: &[f64],
        sizes: Option<&TrackSizes>,
    ) -> Result<TrackFits, FilterError> {
        let n = self.model.len();
        let offsets = if self.settings.clock_offsets.is_some() {
            self.radars - 1
        } else {
            0
        };
        if state.len() != n + offsets {
            return Err(FilterError::InvalidObservation(format!(
                "the track filters need {} constants, got {}",
                n + offsets,
                state.len()
            )));
        }
        let biases = biases_of(self.model.components(), &state[..n], self.radars)?;
        // Radar 1's clock is the reference; the others' offsets follow the biases.
        let clock: Vec<f64> = std::iter::once(0.0)
            .chain(state[n..].iter().copied())
            .chain(std::iter::repeat(0.0))
            .take(self.radars)
            .collect();
        Ok(TrackFits::new(
            self.centre,
            self.settings,
            biases,
            clock,
            sizes,
        ))
    }
}
