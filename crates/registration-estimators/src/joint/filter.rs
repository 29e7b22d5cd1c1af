//! [`JointFilter`]: the state, its predictions and its tracks (see [`super`] for the model; the
//! updates are in `extended` and `unscented`).
//!
//! An update touches few states: the plot's radar's biases, its clock offset and its track's six
//! states (at most 14 columns of `H`). `P Hᵀ` is formed from those columns only and `P` is
//! updated as `P − W Wᵀ` with `W = P Hᵀ L⁻ᵀ` (`S = L Lᵀ`), so one update costs `O(n)` per
//! iteration and `O(n²)` once, `n` the state's size; a finished track's states are removed
//! ([`JointFilter::end_track`]: in covariance form deleting its rows and columns marginalises
//! it exactly), so `n` holds the constants and the tracks in progress only.

use super::unscented::remove_block;
use super::{
    JointForm, JointSettings, JointUpdate, TimedPlot, plot_covariance, rectified_in_centre,
};
use crate::exact::{Reference, StateMap};
use crate::unscented::factor::cholesky;
use crate::{BiasModel, Estimate, FilterError, PriorSigmas, TrueBiases, biases_of};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3, Vector6};
use registration_frames::EnuFrame;

#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct TrackSlot {
    id: u32,
    /// Index of the track's first state (its position's east).
    at: usize,
    /// Time of its last plot, seconds.
    time_s: f64,
}

/// The joint target-and-bias filter (see the module docs of `joint`).
#[derive(Debug, Clone)]
pub struct JointFilter {
    pub(super) model: BiasModel,
    pub(super) radars: usize,
    /// Clock offsets in the state (radars − 1, or 0).
    pub(super) offsets: usize,
    pub(super) map: StateMap,
    pub(super) centre: EnuFrame,
    pub(super) reference: Reference,
    pub(super) settings: JointSettings,
    pub(super) x: DVector<f64>,
    pub(super) p: DMatrix<f64>,
    pub(super) tracks: Vec<TrackSlot>,
    pub(super) updates: usize,
    pub(super) nis_sum: f64,
    /// Where the constants are linearised, if fixed (a previous pass's estimate), and the
    /// radars' biases there.
    pub(super) at_constants: Option<(Vec<f64>, Vec<TrueBiases>)>,
    /// Space for `P Hᵀ` (n × 3), kept between updates.
    pub(super) scratch: DMatrix<f64>,
    /// Whether `p` holds the lower factor `S` of the covariance (`P = S Sᵀ`; the square-root
    /// form) rather than `P`.
    pub(super) factor: bool,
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
        let factor = settings.form == JointForm::SquareRootUnscented;
        if factor {
            v.iter_mut().for_each(|x| *x = x.sqrt());
        }
        Ok(Self {
            model: model.clone(),
            radars,
            offsets,
            map: StateMap::new(model, radars),
            centre,
            reference: Reference::of(&centre),
            settings,
            x: DVector::zeros(v.len()),
            p: DMatrix::from_diagonal(&DVector::from_vec(v)),
            tracks: Vec::new(),
            updates: 0,
            nis_sum: 0.0,
            at_constants: None,
            scratch: DMatrix::zeros(0, 0),
            factor,
        })
    }

    /// Linearises every update in the constants (biases, clock offsets) at `state` (the
    /// model's order, m, 1, rad; then s; e.g. a first pass's estimate) instead of at the running
    /// estimate, and starts tracks from plots rectified there (corrected to first order to the
    /// running estimate). Jacobians that do not change from plot to plot keep the filter from
    /// gaining information it does not have in weakly observable directions (the running
    /// estimate's early errors otherwise enter every Jacobian).
    pub fn linearised_at(mut self, state: &[f64]) -> Result<Self, FilterError> {
        self.extended_only("a fixed linearisation point")?;
        if state.len() != self.constants() || state.iter().any(|v| !v.is_finite()) {
            return Err(FilterError::InvalidObservation(format!(
                "joint filter: a linearisation point of {} finite values is needed",
                self.constants()
            )));
        }
        let biases = biases_of(
            self.model.components(),
            &state[..self.model.len()],
            self.radars,
        )?;
        self.at_constants = Some((state.to_vec(), biases));
        Ok(self)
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
        self.covariance_block(0, self.constants())
    }

    /// The covariance of states `at..at + len`.
    fn covariance_block(&self, at: usize, len: usize) -> DMatrix<f64> {
        if self.factor {
            let rows = self.p.rows(at, len);
            rows * rows.transpose()
        } else {
            self.p.view((at, at), (len, len)).into_owned()
        }
    }

    /// Refuses what only the extended form does.
    fn extended_only(&self, what: &str) -> Result<(), FilterError> {
        if self.settings.form == JointForm::Extended {
            Ok(())
        } else {
            Err(FilterError::InvalidObservation(format!(
                "joint filter: {what} is for the extended form; the unscented forms take their \
                 sigma points about the running estimate"
            )))
        }
    }

    /// Each component's estimate and 1σ (display units).
    pub fn estimates(&self) -> Vec<Estimate> {
        Estimate::all_of(
            self.model.components(),
            self.x.as_slice(),
            &self.bias_covariance(),
        )
    }

    /// Track `id`'s position (m) and velocity (m/s) in the centre's ENU frame at its last plot,
    /// with their 6 × 6 covariance (`None` for a track not in progress).
    pub fn track(&self, id: u32) -> Option<(Vector3<f64>, Vector3<f64>, DMatrix<f64>)> {
        let t = self.tracks.iter().find(|t| t.id == id)?;
        let a = t.at;
        Some((
            Vector3::new(self.x[a], self.x[a + 1], self.x[a + 2]),
            Vector3::new(self.x[a + 3], self.x[a + 4], self.x[a + 5]),
            self.covariance_block(a, 6),
        ))
    }

    /// Tracks in the state (started and not ended).
    pub fn tracks_in_progress(&self) -> usize {
        self.tracks.len()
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

    /// Uses one plot, linearised at the running estimate of its track (iterated, see
    /// [`JointSettings::iterations`]). Plots of a track must come in non-decreasing time.
    pub fn update(&mut self, plot: &TimedPlot<'_>) -> Result<JointUpdate, FilterError> {
        self.update_with(plot, None)
    }

    /// Uses one plot, linearised at the target `along` (position and velocity in the centre's
    /// ENU frame, m and m/s, at the plot's stamped time; e.g. a smoother's estimate or the
    /// truth): with [`JointFilter::linearised_at`] the update is then linear.
    pub fn update_along(
        &mut self,
        plot: &TimedPlot<'_>,
        along: &Vector6<f64>,
    ) -> Result<JointUpdate, FilterError> {
        self.extended_only("an update along a given target")?;
        self.update_with(plot, Some(along))
    }

    /// Ends track `id`: its states leave the filter (marginalised), and a later plot of the
    /// same id starts a new track. Returns whether it was in progress; fails only in the
    /// square-root form, when the remaining covariance is singular.
    pub fn end_track(&mut self, id: u32) -> Result<bool, FilterError> {
        let Some(k) = self.tracks.iter().position(|t| t.id == id) else {
            return Ok(false);
        };
        let at = self.tracks[k].at;
        let p = if self.factor {
            remove_block(&self.p, at).ok_or(FilterError::NotPositiveDefinite {
                which: "state (a track's end)",
                update: self.updates,
            })?
        } else {
            let p = std::mem::replace(&mut self.p, DMatrix::zeros(0, 0));
            p.remove_rows(at, 6).remove_columns(at, 6)
        };
        self.p = p;
        self.tracks.remove(k);
        let x = std::mem::replace(&mut self.x, DVector::zeros(0));
        self.x = x.remove_rows(at, 6);
        for t in self.tracks.iter_mut().filter(|t| t.at > at) {
            t.at -= 6;
        }
        Ok(true)
    }

    fn update_with(
        &mut self,
        plot: &TimedPlot<'_>,
        along: Option<&Vector6<f64>>,
    ) -> Result<JointUpdate, FilterError> {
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
        if self.factor {
            self.predict_factor(at, dt)?;
        } else {
            self.predict(at, dt);
        }
        self.tracks[k].time_s = plot.time_s;
        let nis = match self.settings.form {
            JointForm::Extended => self.correct(plot, at, along)?,
            _ => self.correct_unscented(plot, at)?,
        };
        self.updates += 1;
        self.nis_sum += nis;
        Ok(JointUpdate { nis, rows: 3 })
    }

    /// Where radar `radar`'s clock offset sits in the state, if it is estimated.
    pub(super) fn clock_slot(&self, radar: usize) -> Option<usize> {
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

    /// Starts a track at `plot` (see [`super`], 3).
    fn start_track(&mut self, plot: &TimedPlot<'_>) -> Result<(), FilterError> {
        let n = self.model.len();
        let nc = self.constants();
        let running;
        let (point, biases): (&[f64], &[TrueBiases]) = match &self.at_constants {
            Some((c, b)) => (c, b),
            None => {
                running = biases_of(
                    self.model.components(),
                    &self.x.as_slice()[..n],
                    self.radars,
                )?;
                (&self.x.as_slice()[..nc], &running)
            }
        };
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
        let shift = &g * (self.x.rows(0, nc) - DVector::from_column_slice(point));
        let position =
            position - site_velocity * delta + Vector3::new(shift[0], shift[1], shift[2]);
        let old = self.x.len();
        let at = old;
        // Cross-covariances: the position is g(m; b) − v_s δ, so P_p· = G P_c· over every old
        // state (c: the constants); with the factor, its new rows G S_c (see `unscented`).
        let cross = &g * self.p.rows(0, nc); // 3 × old
        let v = self.settings.velocity_sigma_mps.powi(2);
        // The start's covariance beyond what the constants explain: the plot's noise, and the
        // clock offset's share of the unknown velocity.
        let own = plot_covariance(&(rot * jac.measurement), o)
            + Matrix3::identity() * (delta * delta * v);
        let pp = if self.factor {
            own
        } else {
            &g * self.p.view((0, 0), (nc, nc)) * g.transpose() + own
        };
        let x = std::mem::replace(&mut self.x, DVector::zeros(0));
        self.x = x.resize_vertically(old + 6, 0.0);
        self.x.fixed_rows_mut::<3>(at).copy_from(&position);
        let p = std::mem::replace(&mut self.p, DMatrix::zeros(0, 0));
        self.p = p.resize(old + 6, old + 6, 0.0);
        self.p.view_mut((at, 0), (3, old)).copy_from(&cross);
        if !self.factor {
            self.p
                .view_mut((0, at), (old, 3))
                .copy_from(&cross.transpose());
        }
        let mut d = DMatrix::zeros(6, 6);
        d.view_mut((0, 0), (3, 3)).copy_from(&pp);
        for a in 0..3 {
            d[(3 + a, 3 + a)] = v;
            d[(a, 3 + a)] = delta * v;
            d[(3 + a, a)] = delta * v;
        }
        if self.factor {
            d = cholesky(&d).ok_or(FilterError::NotPositiveDefinite {
                which: "state (a new track)",
                update: self.updates,
            })?;
        }
        self.p.view_mut((at, at), (6, 6)).copy_from(&d);
        self.tracks.push(TrackSlot {
            id: plot.track,
            at,
            time_s: plot.time_s,
        });
        Ok(())
    }
}
