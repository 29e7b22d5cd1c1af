//! The targets' trajectories at fixed constants (biases and clock offsets): a constant-velocity
//! Kalman filter per track on the exact measurement model ([`TrackFits`]) and its
//! Rauch–Tung–Striebel smoother over a lag ([`TrackSmoother`]).
//!
//! **The lag.** The smoother holds each track's filtered plots. When a track holds
//! `2 L` plots (`L` = [`super::JointSettings::smoothing_lag`]), the backward pass runs over them
//! and the oldest `L` leave with their smoothed targets: each plot is smoothed with at least `L`
//! and fewer than `2 L` later plots of its track (all of them near its end), and memory does not
//! grow with the track. The smoothed targets are only the points the joint filter is linearised
//! at; a lag's difference from the full smoother moves the estimate to second order in it.

use super::source::HeldPlot;
use super::{JointSettings, TimedPlot, plot_covariance, rectified_in_centre, to_centre};
use crate::exact::{Reference, linearise_sighting};
use crate::{FilterError, Sighting, TrueBiases};
use nalgebra::{Matrix3, Matrix6, SMatrix, Vector3, Vector6};
use registration_frames::EnuFrame;

/// The constant-velocity transition over `dt` and its white-noise-acceleration covariance.
fn transition(dt: f64, q: &[f64; 3]) -> (Matrix6<f64>, Matrix6<f64>) {
    let mut f = Matrix6::identity();
    let mut qm = Matrix6::zeros();
    for a in 0..3 {
        f[(a, a + 3)] = dt;
        qm[(a, a)] = q[a] * dt.powi(3) / 3.0;
        qm[(a, a + 3)] = q[a] * dt * dt / 2.0;
        qm[(a + 3, a)] = q[a] * dt * dt / 2.0;
        qm[(a + 3, a + 3)] = q[a] * dt;
    }
    (f, qm)
}

/// A track's prediction to a plot from its previous one.
#[derive(Debug, Clone, Copy)]
struct Predicted {
    x: Vector6<f64>,
    p: Matrix6<f64>,
    f: Matrix6<f64>,
}

/// One filtered plot.
#[derive(Debug, Clone, Copy)]
struct Filtered {
    /// State (position, velocity; centre ENU) and covariance after the plot.
    x: Vector6<f64>,
    p: Matrix6<f64>,
    /// The prediction to it (`None` for a track's first plot).
    predicted: Option<Predicted>,
    /// Its NIS (`None` for a track's first plot).
    nis: Option<f64>,
}

/// Per-track filters at fixed constants: each plot's NIS given its track's earlier plots, the
/// constants taken as known (the plot's misfit, [`super::JointSolution::misfit`]). Tracks end
/// after their last plot ([`super::TrackSizes`]), so memory holds the tracks in progress.
#[derive(Debug, Clone)]
pub struct TrackFits {
    centre: EnuFrame,
    reference: Reference,
    settings: JointSettings,
    biases: Vec<TrueBiases>,
    /// Per radar, its clock's offset from radar 1's, s.
    clock: Vec<f64>,
    /// Per track in progress: its id, time and last filtered state.
    last: Vec<(u32, f64, Vector6<f64>, Matrix6<f64>)>,
    countdown: Option<super::source::Countdown>,
}

impl TrackFits {
    pub(super) fn new(
        centre: EnuFrame,
        settings: JointSettings,
        biases: Vec<TrueBiases>,
        clock: Vec<f64>,
        sizes: Option<&super::TrackSizes>,
    ) -> Self {
        Self {
            centre,
            reference: Reference::of(&centre),
            settings,
            biases,
            clock,
            last: Vec::new(),
            countdown: sizes.map(super::TrackSizes::countdown),
        }
    }

    /// The NIS of `plot` (3 degrees of freedom) given its track's earlier plots, `None` for a
    /// track's first plot (which starts it). Plots must come in time order per track.
    pub fn fit(&mut self, plot: &TimedPlot<'_>) -> Result<Option<f64>, FilterError> {
        let f = self.step(plot)?;
        if self.countdown.as_mut().is_some_and(|c| c.last(plot.track)) {
            self.end(plot.track);
        }
        Ok(f.nis)
    }

    /// Forgets track `id`.
    fn end(&mut self, id: u32) {
        self.last.retain(|t| t.0 != id);
    }

    /// The filter's step with `plot`: a new track, or the prediction and the iterated update.
    fn step(&mut self, plot: &TimedPlot<'_>) -> Result<Filtered, FilterError> {
        let (centre, settings) = (&self.centre, &self.settings);
        let b = self.biases.get(plot.radar).copied().unwrap_or_default();
        let delta = self.clock.get(plot.radar).copied().unwrap_or(0.0);
        let site_velocity = to_centre(centre, plot.observation.site) * plot.site_velocity_mps;
        let Some(slot) = self.last.iter().position(|t| t.0 == plot.track) else {
            let (position, rot, jac) = rectified_in_centre(centre, plot, &b);
            let pp = plot_covariance(&(rot * jac.measurement), &plot.observation);
            // p = g(m; b) − v_s δ + δ v, the velocity v zero-mean.
            let mut p = Matrix6::zeros();
            let v = settings.velocity_sigma_mps.powi(2);
            p.fixed_view_mut::<3, 3>(0, 0)
                .copy_from(&(pp + Matrix3::identity() * (delta * delta * v)));
            for a in 0..3 {
                p[(a + 3, a + 3)] = v;
                p[(a, a + 3)] = delta * v;
                p[(a + 3, a)] = delta * v;
            }
            let mut x = Vector6::zeros();
            x.fixed_rows_mut::<3>(0)
                .copy_from(&(position - site_velocity * delta));
            self.last.push((plot.track, plot.time_s, x, p));
            return Ok(Filtered {
                x,
                p,
                predicted: None,
                nis: None,
            });
        };
        let (_, t0, x0, p0) = self.last[slot];
        let dt = plot.time_s - t0;
        if dt < 0.0 {
            return Err(FilterError::InvalidObservation(format!(
                "track {}: plot at {} s before its last at {} s; plots must be in time order",
                plot.track, plot.time_s, t0
            )));
        }
        let (f, q) = transition(dt, &settings.process_noise);
        let prior = f * x0;
        let pp = f * p0 * f.transpose() + q;
        let sighting = Sighting {
            radar: plot.radar,
            observation: plot.observation,
        };
        let mut x = prior;
        let mut gain = SMatrix::<f64, 6, 3>::zeros();
        let mut h = SMatrix::<f64, 3, 6>::zeros();
        let mut nis = 0.0;
        // A point moved by d changes the exact model's Jacobians by about d / range (its second
        // derivatives are of order 1 / range), so the next iterate would move by about
        // d² / range: below a tenth of the tolerance of the smallest position σ, the iteration
        // has converged without another linearisation.
        let sd = (0..3)
            .map(|k| pp[(k, k)])
            .fold(f64::INFINITY, f64::min)
            .sqrt();
        let converged_d2 = 0.1
            * super::extended::ITERATION_TOLERANCE
            * sd
            * plot.observation.measurement.range_m();
        for _ in 0..settings.iterations {
            let relative = x.fixed_rows::<3>(3) - site_velocity;
            let u = x.fixed_rows::<3>(0) - relative * delta;
            let t = linearise_sighting(&self.reference, &sighting, &b, &u)?;
            h.fixed_view_mut::<3, 3>(0, 0).copy_from(&t.hu);
            h.fixed_view_mut::<3, 3>(0, 3).copy_from(&(t.hu * -delta));
            let y: Vector3<f64> = t.r - h * (prior - x);
            let s = h * pp * h.transpose() + Matrix3::identity();
            let chol = s.cholesky().ok_or(FilterError::NotPositiveDefinite {
                which: "a track's innovation covariance",
                update: 0,
            })?;
            let s_inv = chol.inverse();
            nis = (y.transpose() * s_inv * y)[(0, 0)];
            gain = pp * h.transpose() * s_inv;
            let next = prior + gain * y;
            let moved = (0..6)
                .map(|k| (next[k] - x[k]).abs() / pp[(k, k)].max(f64::MIN_POSITIVE).sqrt())
                .fold(0.0, f64::max);
            // How far the linearisation point moved (position, and velocity times the offset).
            let step = next - x;
            let d = (step.fixed_rows::<3>(0) - step.fixed_rows::<3>(3) * delta).norm();
            x = next;
            if moved < super::extended::ITERATION_TOLERANCE {
                break;
            }
            if d * d < converged_d2 {
                break;
            }
        }
        let ikh = Matrix6::identity() - gain * h;
        let p = ikh * pp * ikh.transpose() + gain * gain.transpose();
        let p = (p + p.transpose()) * 0.5;
        self.last[slot] = (plot.track, plot.time_s, x, p);
        Ok(Filtered {
            x,
            p,
            predicted: Some(Predicted { x: prior, p: pp, f }),
            nis: Some(nis),
        })
    }
}

/// A plot the smoother holds, filtered.
#[derive(Debug, Clone, Copy)]
struct Held {
    plot: HeldPlot,
    filtered: Filtered,
}

/// What the smoother gives out: a plot, its smoothed target (position and velocity, centre
/// ENU, m and m/s, at its stamped time) and whether it is its track's last.
pub(super) type Emit<'e> =
    dyn FnMut(&TimedPlot<'_>, &Vector6<f64>, bool) -> Result<(), FilterError> + 'e;

/// The per-track filters with the smoother over a lag (see the module docs).
#[derive(Debug, Clone)]
pub(super) struct TrackSmoother {
    fits: TrackFits,
    lag: usize,
    /// Per track in progress, in order of their first plots: its id and held plots.
    held: Vec<(u32, Vec<Held>)>,
    /// Σ NIS of the filters' updates, and their number.
    pub(super) misfit: f64,
    pub(super) updates: usize,
}

impl TrackSmoother {
    pub(super) fn new(fits: TrackFits, lag: usize) -> Self {
        Self {
            fits,
            lag: lag.max(1),
            held: Vec::new(),
            misfit: 0.0,
            updates: 0,
        }
    }

    /// Filters `plot` (the last of its track if `last`) and gives out what is smoothed; returns
    /// the plot's NIS (`None` for a track's first plot).
    pub(super) fn push(
        &mut self,
        plot: &TimedPlot<'_>,
        last: bool,
        emit: &mut Emit<'_>,
    ) -> Result<Option<f64>, FilterError> {
        let filtered = self.fits.step(plot)?;
        if let Some(v) = filtered.nis {
            self.misfit += v;
            self.updates += 1;
        }
        let k = match self.held.iter().position(|h| h.0 == plot.track) {
            Some(k) => k,
            None => {
                self.held.push((plot.track, Vec::new()));
                self.held.len() - 1
            }
        };
        self.held[k].1.push(Held {
            plot: HeldPlot::of(plot),
            filtered,
        });
        if last {
            let (_, plots) = self.held.remove(k);
            self.fits.end(plot.track);
            give_out(&plots, plots.len(), true, emit)?;
        } else {
            let plots = &mut self.held[k].1;
            if plots.len() >= 2 * self.lag {
                let out = plots.len() - self.lag;
                give_out(plots, out, false, emit)?;
                plots.drain(..out);
            }
        }
        Ok(filtered.nis)
    }

    /// Gives out every plot still held (the end of a pass), track by track.
    pub(super) fn finish(&mut self, emit: &mut Emit<'_>) -> Result<(), FilterError> {
        for (id, plots) in std::mem::take(&mut self.held) {
            self.fits.end(id);
            give_out(&plots, plots.len(), true, emit)?;
        }
        Ok(())
    }
}

/// The backward pass over a track's held plots, then the first `count` given out (the last of
/// them marked as the track's last if `ends`).
fn give_out(
    plots: &[Held],
    count: usize,
    ends: bool,
    emit: &mut Emit<'_>,
) -> Result<(), FilterError> {
    let m = plots.len();
    let mut smoothed = vec![Vector6::zeros(); m];
    smoothed[m - 1] = plots[m - 1].filtered.x;
    for i in (0..m - 1).rev() {
        let here = &plots[i].filtered;
        let next = plots[i + 1]
            .filtered
            .predicted
            .expect("a track's later plots are predicted");
        // x̂ᵢ = xᵢ + Pᵢ Fᵀ P⁻¹ (x̂ᵢ₊₁ − x⁻ᵢ₊₁), P the prediction's covariance.
        let chol = next.p.cholesky().ok_or(FilterError::NotPositiveDefinite {
            which: "a track's predicted covariance",
            update: 0,
        })?;
        let g = chol.solve(&(smoothed[i + 1] - next.x));
        smoothed[i] = here.x + here.p * (next.f.transpose() * g);
    }
    for (i, (h, u)) in plots.iter().zip(&smoothed).take(count).enumerate() {
        emit(&h.plot.timed(), u, ends && i + 1 == m)?;
    }
    Ok(())
}
