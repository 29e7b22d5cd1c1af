//! The joint target-and-bias filter: asynchronous plots, each at its own time.
//!
//! Radars do not scan together. Instead of pairing plots that are nearly simultaneous (and
//! leaving the target's motion between them out of every covariance), this filter carries the
//! targets in its state: each track's position and velocity in one fixed ENU frame (the fusion
//! centre's), next to the biases of the model,
//!
//! ```text
//! x = [b (n biases) | δ₂ … δ_R | p₁ v₁ | p₂ v₂ | …]   (m, 1, rad; s; m, m/s)
//! ```
//!
//! (the clock offsets `δ_k` of radars 2 to R only with [`JointSettings::clock_offsets`]; radar
//! 1's clock is the reference, the navigation's time),
//! with the cross-covariance between targets and biases kept. Every plot, in time order, is one
//! update with the exact measurement model of its radar at its own time (the sensor's forward
//! model `h`, eqs 1–8, at the radar's frame at that time; [`crate::exact`]):
//!
//! 1. **Prediction** of the plot's track from its last time `t₀` to the plot's `t`
//!    (`Δt = t − t₀ ≥ 0`): constant velocity, `p ← p + Δt v`, with white-noise acceleration of
//!    spectral density `q` per axis (`Q = q [Δt³/3, Δt²/2; Δt²/2, Δt]` per axis); the other tracks
//!    and the biases are constant, so only the track's rows and columns of `P` change.
//! 2. **Update**: the whitened residual `r = Σ^{-1/2}(m − h(x))` with the Jacobian
//!    `H = [E | F 0]` (biases; position; velocity), the iterated extended Kalman filter (Gauss–Newton
//!    on the posterior, relinearised at each iterate, at most [`JointSettings::iterations`] times,
//!    until the step is below 1e-6 of the state's σ), the Joseph form for `P`. The NIS is the
//!    innovation's `rᵀS⁻¹r` at the prediction, `S = HPHᵀ + I`.
//! 3. **A new track** starts at its first plot: the position is the plot rectified with the
//!    current bias estimate, `p = g(m; b)` in the centre's frame, with the exact first-order
//!    covariance `P_pp = G_m Σ G_mᵀ + G_b P_bb G_bᵀ` and cross-covariances `P_p· = G_b P_b·`
//!    (the position depends on the biases it was rectified with); the velocity is zero with
//!    [`JointSettings::velocity_sigma_mps`] per axis, uncorrelated. This plot updates nothing
//!    else: its information is in the track's start.
//!
//! A track that is never seen again costs only its six states.
//!
//! **Clock offsets.** Radar `k`'s clock runs `δ_k` ahead of true time (measured = true + bias:
//! its plot stamped `t` was made at `τ = t − δ_k`), and its site is looked up at `t`. The track
//! is carried at the stamped time `t`; the target and the site at `τ` are `p − vδ_k` and
//! `s(t) − v_s δ_k` to first order in `δ_k` (constant velocity over the offset; `v_s` the
//! site's velocity, [`TimedPlot::site_velocity_mps`]), so the plot is predicted at the target
//! `u = p − (v − v_s) δ_k` relative to the site at `t`, with Jacobians `F` in `p`, `−F δ_k` in
//! `v` and `−F (v − v_s)` in `δ_k`. A new track starts at `p = g(m; b) − v_s δ_k + δ_k v` (its
//! velocity `v` the new zero-mean state), which adds `δ_k² σ_v²` to `P_pp` and `δ_k σ_v²` to
//! `P_pv`. What separates `δ_k` from the other biases is the target's motion: a target flying
//! radially from radar `k` makes `δ_k` a range offset.

use crate::exact::{EpochTerms, StateMap, linearise_exact_in};
use crate::{
    BiasModel, Epoch, Estimate, FilterError, PriorSigmas, RadarObservation, Sighting, TrueBiases,
    biases_of,
};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3, Vector6};
use registration_frames::EnuFrame;
use registration_sensor::{RectifyJacobian, rectify_with_jacobian};

mod batch;
mod smooth;

pub use batch::{JointSmoother, JointSolution};

/// The rotation from the ENU frame `site` to the centre's.
fn to_centre(centre: &EnuFrame, site: &EnuFrame) -> Matrix3<f64> {
    centre
        .enu_to_ecef_rotation()
        .tr_mul(&site.enu_to_ecef_rotation())
}

/// `plot` rectified with its radar's biases `b`: the target in the centre's ENU frame, the
/// rotation from the radar's ENU frame at the plot's time to the centre's, and the
/// rectification's Jacobians (in the radar's frame).
fn rectified_in_centre(
    centre: &EnuFrame,
    plot: &TimedPlot<'_>,
    b: &TrueBiases,
) -> (Vector3<f64>, Matrix3<f64>, RectifyJacobian) {
    let o = &plot.observation;
    let jac = rectify_with_jacobian(&o.measurement, &b.offset, &b.attitude);
    let rot = to_centre(centre, o.site);
    let position = centre.point_from_ecef(&o.site.point(jac.x).to_ecef()).xyz();
    (position, rot, jac)
}

/// `plot` linearised on the exact model at `biases` and the target `u` (centre ENU, m): an
/// epoch of its one sighting ([`linearise_exact_in`]).
fn linearise_plot(
    centre: &EnuFrame,
    plot: &TimedPlot<'_>,
    biases: &[TrueBiases],
    u: &Vector3<f64>,
    map: &StateMap,
    states: usize,
) -> Result<EpochTerms, FilterError> {
    let sighting = [Sighting {
        radar: plot.radar,
        observation: plot.observation,
    }];
    let epoch = Epoch {
        track: plot.track,
        time_s: plot.time_s,
        sightings: &sighting,
    };
    linearise_exact_in(centre, &epoch, biases, u, map, states)
}

/// The covariance `G_m Σ G_mᵀ` of a rectified plot from its noise, `gm` its Jacobian in the
/// measurement (centre's frame).
fn plot_covariance(gm: &Matrix3<f64>, o: &RadarObservation<'_>) -> Matrix3<f64> {
    let sigma = [
        o.noise.range_m(),
        o.noise.azimuth_rad(),
        o.noise.elevation_rad(),
    ];
    let mut pp = Matrix3::zeros();
    for (c, s) in sigma.iter().enumerate() {
        let g = gm.column(c);
        pp += g * g.transpose() * (s * s);
    }
    pp
}

/// The settings of the joint filter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointSettings {
    /// A new track's velocity 1σ per axis, m/s (its velocity is unknown at its first plot).
    pub velocity_sigma_mps: f64,
    /// The targets' white-noise acceleration, spectral density per axis (east, north, up),
    /// m²/s³ (the variance of the velocity grows by `q Δt`).
    pub process_noise: [f64; 3],
    /// Most Gauss–Newton iterations of one update (1: the extended Kalman filter).
    pub iterations: usize,
    /// `Some(σ)`: estimate the clock offsets of radars 2 to R (s, radar 1 the reference) with
    /// this zero-mean prior 1σ (s); `None`: every clock keeps the navigation's time.
    pub clock_offsets: Option<f64>,
}

impl Default for JointSettings {
    fn default() -> Self {
        Self {
            velocity_sigma_mps: 300.0,
            process_noise: [1.0, 1.0, 0.1],
            iterations: 5,
            clock_offsets: None,
        }
    }
}

/// One plot for the joint filter: its radar, time and track.
#[derive(Debug, Clone, Copy)]
pub struct TimedPlot<'a> {
    /// The radar's index (0 for radar 1).
    pub radar: usize,
    /// The plot's time, seconds (the plots' common clock).
    pub time_s: f64,
    /// The target's track id.
    pub track: u32,
    /// The plot, its radar's frame at the plot's time and its noise.
    pub observation: RadarObservation<'a>,
    /// The radar's velocity in its ENU frame at the plot's time, m/s (used with clock offsets;
    /// zero if unknown).
    pub site_velocity_mps: Vector3<f64>,
}

/// What one plot did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointUpdate {
    /// Its normalised innovation squared (0 for a track's first plot).
    pub nis: f64,
    /// Measurement rows used: 3, or 0 for a track's first plot (it starts the track).
    pub rows: usize,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct TrackSlot {
    id: u32,
    /// Index of the track's first state (its position's east).
    at: usize,
    /// Time of its last plot, seconds.
    time_s: f64,
}

/// The joint target-and-bias filter (see the module docs).
#[derive(Debug, Clone)]
pub struct JointFilter {
    model: BiasModel,
    radars: usize,
    /// Clock offsets in the state (radars − 1, or 0).
    offsets: usize,
    map: StateMap,
    centre: EnuFrame,
    settings: JointSettings,
    x: DVector<f64>,
    p: DMatrix<f64>,
    tracks: Vec<TrackSlot>,
    updates: usize,
    nis_sum: f64,
    /// Where the biases are linearised, if fixed (a previous pass's estimate).
    at_biases: Option<Vec<f64>>,
    /// Where each plot's target is linearised, if fixed (position and velocity, centre ENU, m
    /// and m/s; by plot, in the order of [`JointFilter::update`]'s calls).
    at_targets: Option<Vec<Vector6<f64>>>,
    /// Plots given so far (track starts included).
    plots: usize,
}

impl JointFilter {
    /// A filter of `model`'s biases for data of `radars` radars, starting from the zero-mean
    /// prior `prior`, the targets in the ENU frame `centre`.
    pub fn new(
        model: &BiasModel,
        radars: usize,
        prior: &PriorSigmas,
        centre: EnuFrame,
        settings: JointSettings,
    ) -> Result<Self, FilterError> {
        model.check_radars(radars)?;
        let mut v = model.prior_variances(prior)?;
        let bad = |what: &str| FilterError::InvalidObservation(format!("joint filter: {what}"));
        let mut offsets = 0;
        if let Some(sd) = settings.clock_offsets {
            if !(sd.is_finite() && sd > 0.0) {
                return Err(bad("the clock offsets' prior σ must be finite and > 0 s"));
            }
            offsets = radars - 1;
            v.extend(std::iter::repeat_n(sd * sd, offsets));
        }
        if !(settings.velocity_sigma_mps.is_finite() && settings.velocity_sigma_mps > 0.0) {
            return Err(bad("the velocity σ of a new track must be finite and > 0"));
        }
        if settings
            .process_noise
            .iter()
            .any(|q| !(q.is_finite() && *q >= 0.0))
        {
            return Err(bad("the process noise must be finite and >= 0"));
        }
        if settings.iterations == 0 {
            return Err(bad("at least one iteration per update"));
        }
        Ok(Self {
            model: model.clone(),
            radars,
            offsets,
            map: StateMap::new(model, radars),
            centre,
            settings,
            x: DVector::zeros(v.len()),
            p: DMatrix::from_diagonal(&DVector::from_vec(v)),
            tracks: Vec::new(),
            updates: 0,
            nis_sum: 0.0,
            at_biases: None,
            at_targets: None,
            plots: 0,
        })
    }

    /// Linearises every update in the biases at `state` (the model's order, m, 1, rad; e.g. a
    /// first pass's estimate) instead of at the running estimate, and starts tracks from plots
    /// rectified there (corrected to first order to the running estimate). Jacobians that do not
    /// change from plot to plot keep the filter from gaining information it does not have in
    /// weakly observable directions (the running estimate's early errors otherwise enter every
    /// Jacobian): the second pass of [`JointFilter`]'s two-pass use.
    pub fn linearised_at(mut self, state: &[f64]) -> Result<Self, FilterError> {
        if state.len() != self.constants() || state.iter().any(|v| !v.is_finite()) {
            return Err(FilterError::InvalidObservation(format!(
                "joint filter: a linearisation point of {} finite values is needed",
                self.constants()
            )));
        }
        biases_of(
            self.model.components(),
            &state[..self.model.len()],
            self.radars,
        )?;
        self.at_biases = Some(state.to_vec());
        Ok(self)
    }

    /// Linearises every plot's target at `targets` (position and velocity, centre ENU, m and
    /// m/s; one per plot in the order the plots will be given, e.g. a smoother's estimates),
    /// each update then linear.
    pub fn linearised_along(mut self, targets: Vec<Vector6<f64>>) -> Self {
        self.at_targets = Some(targets);
        self
    }

    /// The model.
    pub fn model(&self) -> &BiasModel {
        &self.model
    }

    /// The constants of the state: the model's biases, then the clock offsets if estimated.
    pub fn constants(&self) -> usize {
        self.model.len() + self.offsets
    }

    /// The estimate of the constants (m, 1, rad; s): the model's components in its order, then
    /// the clock offsets of radars 2 to R if estimated.
    pub fn bias_state(&self) -> &[f64] {
        &self.x.as_slice()[..self.constants()]
    }

    /// The constants' covariance (m, 1, rad; s).
    pub fn bias_covariance(&self) -> DMatrix<f64> {
        let n = self.constants();
        self.p.view((0, 0), (n, n)).into_owned()
    }

    /// Each component's estimate and 1σ (display units).
    pub fn estimates(&self) -> Vec<Estimate> {
        Estimate::all_of(self.model.components(), self.x.as_slice(), &self.p)
    }

    /// Track `id`'s position (m) and velocity (m/s) in the centre's ENU frame at its last plot,
    /// with their 6 × 6 covariance.
    pub fn track(&self, id: u32) -> Option<(Vector3<f64>, Vector3<f64>, DMatrix<f64>)> {
        let t = self.tracks.iter().find(|t| t.id == id)?;
        let a = t.at;
        Some((
            Vector3::new(self.x[a], self.x[a + 1], self.x[a + 2]),
            Vector3::new(self.x[a + 3], self.x[a + 4], self.x[a + 5]),
            self.p.view((a, a), (6, 6)).into_owned(),
        ))
    }

    /// Updates (plots that were not a track's first).
    pub fn updates(&self) -> usize {
        self.updates
    }

    /// Mean NIS per update (about 3 when consistent).
    pub fn mean_nis(&self) -> f64 {
        if self.updates == 0 {
            f64::NAN
        } else {
            self.nis_sum / self.updates as f64
        }
    }

    /// Uses one plot. Plots of a track must come in non-decreasing time.
    pub fn update(&mut self, plot: &TimedPlot<'_>) -> Result<JointUpdate, FilterError> {
        if plot.radar >= self.radars {
            return Err(FilterError::InvalidObservation(format!(
                "radar {} of a recording of {} radars",
                plot.radar + 1,
                self.radars
            )));
        }
        if !plot.time_s.is_finite() {
            return Err(FilterError::InvalidObservation(format!(
                "plot time must be finite, got {}",
                plot.time_s
            )));
        }
        let index = self.plots;
        self.plots += 1;
        let Some(k) = self.tracks.iter().position(|t| t.id == plot.track) else {
            self.start_track(plot)?;
            return Ok(JointUpdate { nis: 0.0, rows: 0 });
        };
        let dt = plot.time_s - self.tracks[k].time_s;
        if dt < 0.0 {
            return Err(FilterError::InvalidObservation(format!(
                "track {}: plot at {} s before its last at {} s; plots must be in time order",
                plot.track, plot.time_s, self.tracks[k].time_s
            )));
        }
        let at = self.tracks[k].at;
        self.predict(at, dt);
        self.tracks[k].time_s = plot.time_s;
        let nis = self.correct(plot, at, index)?;
        self.updates += 1;
        self.nis_sum += nis;
        Ok(JointUpdate { nis, rows: 3 })
    }

    /// Where radar `radar`'s clock offset sits in the state, if it is estimated.
    fn clock_slot(&self, radar: usize) -> Option<usize> {
        (self.offsets > 0 && radar > 0).then(|| self.model.len() + radar - 1)
    }

    /// The constant-velocity prediction of the track at `at` by `dt` seconds.
    fn predict(&mut self, at: usize, dt: f64) {
        if dt == 0.0 {
            return;
        }
        let n = self.x.len();
        for a in 0..3 {
            self.x[at + a] += dt * self.x[at + 3 + a];
        }
        // P ← F P Fᵀ with F = I + dt·(position ← velocity): rows, then columns.
        for a in 0..3 {
            let (pr, vr) = (at + a, at + 3 + a);
            for j in 0..n {
                let v = self.p[(vr, j)];
                self.p[(pr, j)] += dt * v;
            }
            for i in 0..n {
                let v = self.p[(i, vr)];
                self.p[(i, pr)] += dt * v;
            }
        }
        for (a, q) in self.settings.process_noise.iter().enumerate() {
            let (pr, vr) = (at + a, at + 3 + a);
            self.p[(pr, pr)] += q * dt.powi(3) / 3.0;
            self.p[(pr, vr)] += q * dt * dt / 2.0;
            self.p[(vr, pr)] += q * dt * dt / 2.0;
            self.p[(vr, vr)] += q * dt;
        }
    }

    /// The whitened residual and Jacobian of `plot` at the state `x` (its biases replaced by the
    /// fixed linearisation point, if there is one).
    fn linearise(
        &self,
        plot: &TimedPlot<'_>,
        at: usize,
        x: &DVector<f64>,
    ) -> Result<(DVector<f64>, DMatrix<f64>), FilterError> {
        let n = self.model.len();
        let biases = biases_of(self.model.components(), &x.as_slice()[..n], self.radars)?;
        let p = Vector3::new(x[at], x[at + 1], x[at + 2]);
        let v = Vector3::new(x[at + 3], x[at + 4], x[at + 5]);
        let clock = self.clock_slot(plot.radar);
        let delta = clock.map_or(0.0, |c| x[c]);
        let relative = v - to_centre(&self.centre, plot.observation.site) * plot.site_velocity_mps;
        let u = p - relative * delta;
        let t = linearise_plot(&self.centre, plot, &biases, &u, &self.map, n)?;
        let mut h = DMatrix::zeros(3, x.len());
        h.view_mut((0, 0), (3, n)).copy_from(&t.e);
        h.view_mut((0, at), (3, 3)).copy_from(&t.f);
        if let Some(c) = clock {
            h.view_mut((0, at + 3), (3, 3)).copy_from(&(&t.f * -delta));
            h.column_mut(c).copy_from(&(&t.f * -relative));
        }
        Ok((t.r, h))
    }

    /// The iterated update with `plot` of the track at `at`; returns the NIS.
    fn correct(
        &mut self,
        plot: &TimedPlot<'_>,
        at: usize,
        index: usize,
    ) -> Result<f64, FilterError> {
        let prior = self.x.clone();
        let sd: DVector<f64> = self.p.diagonal().map(|v| v.max(0.0).sqrt());
        let mut x = prior.clone();
        let mut nis = f64::NAN;
        let mut gain = DMatrix::zeros(0, 0);
        let mut jac = DMatrix::zeros(0, 0);
        for i in 0..self.settings.iterations {
            // The point the plot is linearised at: the iterate, its biases at the fixed
            // linearisation point if there is one.
            let mut point = x.clone();
            if let Some(b) = &self.at_biases {
                point.rows_mut(0, b.len()).copy_from_slice(b);
            }
            if let Some(u) = self.at_targets.as_ref().and_then(|t| t.get(index)) {
                point.fixed_rows_mut::<6>(at).copy_from(u);
            }
            let (r, h) = self.linearise(plot, at, &point)?;
            let ph = &self.p * h.transpose();
            let s = &h * &ph + DMatrix::identity(3, 3);
            let chol = s.cholesky().ok_or(FilterError::NotPositiveDefinite {
                which: "innovation covariance",
                update: self.updates + 1,
            })?;
            // The innovation of the linearisation at `point`: r − H (prior − point).
            let y = &r - &h * (&prior - &point);
            if i == 0 {
                nis = y.dot(&chol.solve(&y));
            }
            let k = chol.solve(&ph.transpose()).transpose();
            let next = &prior + &k * y;
            let step = (&next - &x)
                .iter()
                .zip(sd.iter())
                .map(|(d, s)| if *s > 0.0 { (d / s).abs() } else { 0.0 })
                .fold(0.0, f64::max);
            x = next;
            gain = k;
            jac = h;
            if step < 1e-6 {
                break;
            }
        }
        let size = x.len();
        let ikh = DMatrix::identity(size, size) - &gain * &jac;
        let p = &ikh * &self.p * ikh.transpose() + &gain * gain.transpose();
        self.p = (&p + p.transpose()) * 0.5;
        self.x = x;
        Ok(nis)
    }

    /// Starts a track at `plot` (see the module docs, 3).
    fn start_track(&mut self, plot: &TimedPlot<'_>) -> Result<(), FilterError> {
        let n = self.model.len();
        let nc = self.constants();
        let point = self
            .at_biases
            .clone()
            .unwrap_or_else(|| self.bias_state().to_vec());
        let biases = biases_of(self.model.components(), &point[..n], self.radars)?;
        let b = biases[plot.radar];
        let o = &plot.observation;
        let (position, rot, jac) = rectified_in_centre(&self.centre, plot, &b);
        // G: the start's Jacobian in the constants (biases, then the plot's clock offset).
        let mut g = DMatrix::zeros(3, nc);
        if let Some(slots) = self.map.slots(plot.radar) {
            for (s, slot) in slots.iter().enumerate() {
                if let Some(col) = slot {
                    let d = if s < 4 {
                        jac.offsets.column(s).into_owned()
                    } else {
                        jac.attitude.column(s - 4).into_owned()
                    };
                    g.column_mut(*col).copy_from(&(rot * d));
                }
            }
        }
        let site_velocity = rot * plot.site_velocity_mps;
        let clock = self.clock_slot(plot.radar);
        let delta = clock.map_or(0.0, |c| point[c]);
        if let Some(c) = clock {
            g.column_mut(c).copy_from(&-site_velocity);
        }
        // Rectified at the linearisation point, moved to first order to the running estimate.
        let shift = &g * (self.x.rows(0, nc) - DVector::from_column_slice(&point));
        let position =
            position - site_velocity * delta + Vector3::new(shift[0], shift[1], shift[2]);
        let old = self.x.len();
        let at = old;
        let mut x = DVector::zeros(old + 6);
        x.rows_mut(0, old).copy_from(&self.x);
        x.fixed_rows_mut::<3>(at).copy_from(&position);
        let mut p = DMatrix::zeros(old + 6, old + 6);
        p.view_mut((0, 0), (old, old)).copy_from(&self.p);
        // Cross-covariances: the position is g(m; b) − v_s δ, so P_p· = G P_c· over every old
        // state (c: the constants).
        let cross = &g * self.p.rows(0, nc); // 3 × old
        p.view_mut((at, 0), (3, old)).copy_from(&cross);
        p.view_mut((0, at), (old, 3)).copy_from(&cross.transpose());
        let v = self.settings.velocity_sigma_mps.powi(2);
        let pp = &g * self.p.view((0, 0), (nc, nc)) * g.transpose()
            + plot_covariance(&(rot * jac.measurement), o)
            + Matrix3::identity() * (delta * delta * v);
        p.view_mut((at, at), (3, 3)).copy_from(&pp);
        for a in 0..3 {
            p[(at + 3 + a, at + 3 + a)] = v;
            p[(at + a, at + 3 + a)] = delta * v;
            p[(at + 3 + a, at + a)] = delta * v;
        }
        self.x = x;
        self.p = p;
        self.tracks.push(TrackSlot {
            id: plot.track,
            at,
            time_s: plot.time_s,
        });
        Ok(())
    }
}
