//! Estimators on recordings with real timing (radars at their own times, missed detections,
//! clock offsets: [`record`]) compared with the bound for asynchronous data.
//!
//! Each run's plots are given, in time order, to the joint estimators of
//! `registration_estimators`: the joint smoother (`joint-map`, batch MAP over the biases and
//! every track's trajectory) and the joint filter (`joint-ekf`, two passes: the second
//! linearised in the biases at the first's estimate). A plot's radar frame is its ship's
//! navigation interpolated linearly at the plot's stamped time, its velocity the slope between
//! the fixes, as a user has them. The biases are the merged model's, stated in the exact merged
//! parametrisation ([`BiasModel::true_state`]); when the scenario's clocks differ the clock
//! offsets of radars 2.. are estimated too (and reported apart).
//!
//! The bound ([`JointSmoother::bound`]): the covariance of the problem linearised at the true
//! biases, clock offsets and target trajectories, the tracks eliminated with their dynamics
//! (the scenario's target process noise) and the prior included; per component the root mean
//! over runs of the per-run variance. Statistics are taken at ten checkpoints, the plots up to
//! `k/10` of the recording's span; runs are independent and summed in run order, so the result
//! does not depend on the number of threads.

use crate::{Fix, Scenario, SimError, record};
use nalgebra::{Vector3, Vector6};
use rayon::prelude::*;
use registration_estimators::{
    BiasModel, Component, FilterError, JointForm, JointSettings, JointSmoother, RadarObservation,
    TimedPlot, TrueBiases,
};
use registration_frames::{Ecef, EnuFrame};
use registration_sensor::{Measurement, MeasurementNoise, Radar};
use std::time::Instant;

/// The estimators compared on asynchronous data.
pub const ASYNC_CONTENDERS: [&str; 4] = ["joint-map", "joint-ml", "joint-ekf", "joint-ukf"];

/// The contender judged against the Cramér–Rao bound without the prior (the others against the
/// bound with it).
pub const AGAINST_CRLB: &str = "joint-ml";

/// Checkpoints: the plots up to `k / CHECKPOINTS` of the span, `k = 1..=CHECKPOINTS`.
pub const CHECKPOINTS: usize = 10;

/// One plot of a run, with what its estimate and its bound need.
#[derive(Debug, Clone, Copy)]
pub struct RunPlot {
    /// Its radar (0-based).
    pub radar: usize,
    /// Its stamped time (the radar's clock), seconds.
    pub time_s: f64,
    /// Its track.
    pub track: u32,
    /// What the radar reported.
    pub measurement: Measurement,
    /// The radar's frame at the stamped time, from its navigation (linear between fixes).
    pub site: EnuFrame,
    /// The radar's velocity there (its ENU frame), m/s.
    pub site_velocity_mps: Vector3<f64>,
    /// The true target position and velocity at the stamped time (centre ENU, m, m/s).
    pub truth: Vector6<f64>,
}

impl RunPlot {
    /// As the joint estimators take it, with its radar's `noise`.
    pub fn timed(&self, noise: MeasurementNoise) -> TimedPlot<'_> {
        TimedPlot {
            radar: self.radar,
            time_s: self.time_s,
            track: self.track,
            observation: RadarObservation {
                measurement: self.measurement,
                site: &self.site,
                noise,
            },
            site_velocity_mps: self.site_velocity_mps,
        }
    }
}

/// The ship's site and velocity (its ENU frame, m/s) at `t` from its navigation, linear
/// between the fixes.
fn site_at(nav: &[Fix], t: f64, run: usize) -> Result<(EnuFrame, Vector3<f64>), SimError> {
    let k = nav
        .partition_point(|f| f.time_s <= t)
        .clamp(1, nav.len().max(2) - 1);
    let (a, b) = (&nav[k - 1], &nav[k]);
    let (pa, pb) = (a.position.to_ecef().vector(), b.position.to_ecef().vector());
    let rate = (pb - pa) / (b.time_s - a.time_s);
    let at = Ecef::from_vector(pa + rate * (t - a.time_s));
    let frame = EnuFrame::at(at.to_geodetic().map_err(|source| SimError::Frame {
        run,
        scan: 0,
        source,
    })?);
    let velocity = frame.enu_to_ecef_rotation().transpose() * rate;
    Ok((frame, velocity))
}

/// Run `run`'s plots ([`record`]) in time order with their true targets in the frame `centre`
/// (at the stamped time: the true position moved by the clock offset at the target's velocity,
/// from the track's plots on either side).
pub fn run_plots(sc: &Scenario, run: usize, centre: &EnuFrame) -> Result<Vec<RunPlot>, SimError> {
    let rec = record(sc, run)?;
    let mut all = Vec::new();
    for (i, plots) in rec.plots.iter().enumerate() {
        for p in plots {
            all.push((i, *p));
        }
    }
    all.sort_by(|a, b| a.1.time_s.total_cmp(&b.1.time_s).then(a.0.cmp(&b.0)));
    let true_at: Vec<Vector3<f64>> = all
        .iter()
        .map(|(_, p)| {
            let site = EnuFrame::at(p.site);
            centre
                .point_from_ecef(&site.point(p.target_enu_m).to_ecef())
                .xyz()
        })
        .collect();
    let mut out = Vec::with_capacity(all.len());
    for (k, (radar, p)) in all.iter().enumerate() {
        let same = |j: &usize| all[*j].1.track == p.track;
        let before = (0..k).rev().find(same);
        let after = (k + 1..all.len()).find(same);
        let (a, b) = match (before, after) {
            (Some(a), Some(b)) => (a, b),
            (Some(a), None) => (a, k),
            (None, Some(b)) => (k, b),
            (None, None) => (k, k),
        };
        let dt = all[b].1.true_time_s - all[a].1.true_time_s;
        let v = if dt > 0.0 {
            (true_at[b] - true_at[a]) / dt
        } else {
            Vector3::zeros()
        };
        let x = true_at[k] + v * (p.time_s - p.true_time_s);
        let (site, site_velocity_mps) = site_at(&rec.navigation[*radar], p.time_s, run)?;
        out.push(RunPlot {
            radar: *radar,
            time_s: p.time_s,
            track: p.track as u32,
            measurement: p.measurement,
            site,
            site_velocity_mps,
            truth: Vector6::new(x[0], x[1], x[2], v[0], v[1], v[2]),
        });
    }
    Ok(out)
}

/// One estimator's statistics over the runs.
#[derive(Debug, Clone, PartialEq)]
pub struct AsyncContender {
    /// Its name ([`ASYNC_CONTENDERS`]).
    pub name: String,
    /// Per checkpoint, per component: RMSE over the runs with an estimate (m, 1, rad).
    pub rmse: Vec<Vec<f64>>,
    /// Per checkpoint, per clock offset (radars 2..): RMSE, s (empty without clock offsets).
    pub clock_rmse: Vec<Vec<f64>>,
    /// Per checkpoint: mean NEES of the biases and clock offsets.
    pub mean_nees: Vec<f64>,
    /// Per checkpoint: the share of estimates (components and offsets) within 3σ.
    pub within_3_sigma: Vec<f64>,
    /// Per checkpoint: runs with an estimate.
    pub runs_used: Vec<usize>,
    /// Wall-clock seconds of one estimate over a whole recording, averaged over runs.
    pub seconds_per_run: f64,
    /// Whether its bound is the Cramér–Rao bound without the prior ([`AGAINST_CRLB`]).
    pub against_crlb: bool,
}

/// The outcome of [`compare_async`].
#[derive(Debug, Clone, PartialEq)]
pub struct AsyncComparison {
    /// The scenario's name.
    pub scenario: String,
    /// Runs made.
    pub runs: usize,
    /// The checkpoints' times (the last plot time used), seconds, from the first run.
    pub times_s: Vec<f64>,
    /// Plots per run, mean over runs.
    pub plots_per_run: f64,
    /// The merged model's components.
    pub components: Vec<Component>,
    /// Whether clock offsets were estimated (the scenario's clocks differ).
    pub clock_offsets: bool,
    /// Per checkpoint, per component: the root mean bound variance (m, 1, rad).
    pub bound_sd: Vec<Vec<f64>>,
    /// Per checkpoint, per clock offset: the root mean bound variance, s.
    pub clock_bound_sd: Vec<Vec<f64>>,
    /// Per checkpoint, per component: the root mean variance of the Cramér–Rao bound without
    /// the prior, `(B⁻¹ − P₀⁻¹)⁻¹` of the bound `B` (NaN where the plots leave it undetermined).
    pub crlb_sd: Vec<Vec<f64>>,
    /// The same per clock offset, s.
    pub clock_crlb_sd: Vec<Vec<f64>>,
    /// The estimators, in [`ASYNC_CONTENDERS`] order.
    pub contenders: Vec<AsyncContender>,
}

impl AsyncComparison {
    /// The 1σ bound `e` is judged against at checkpoint `i` for component `k` (the clock
    /// offsets after the components): the Cramér–Rao bound without the prior for
    /// [`AGAINST_CRLB`], the bound with it for the others.
    pub fn bound_for(&self, e: &AsyncContender, i: usize, k: usize) -> f64 {
        let nb = self.components.len();
        match (e.against_crlb, k < nb) {
            (false, true) => self.bound_sd[i][k],
            (false, false) => self.clock_bound_sd[i][k - nb],
            (true, true) => self.crlb_sd[i][k],
            (true, false) => self.clock_crlb_sd[i][k - nb],
        }
    }
}

/// Per-run sums: per contender per checkpoint its squared errors, NEES, within-3σ count,
/// whether it gave an estimate; the bounds' variances; seconds per contender.
struct RunSums {
    sq: Vec<Vec<Vec<f64>>>,
    nees: Vec<Vec<f64>>,
    within: Vec<Vec<usize>>,
    used: Vec<Vec<bool>>,
    bound: Vec<Vec<f64>>,
    crlb: Vec<Vec<f64>>,
    seconds: Vec<f64>,
    plots: usize,
    times_s: Vec<f64>,
}

fn one_run(sc: &Scenario, run: usize, setup: &JointSetup) -> Result<RunSums, SimError> {
    let (truth, est) = (&setup.truth, &setup.smoother);
    let all = setup.run_plots(sc, run)?;
    let ml = JointSmoother {
        ml: true,
        ..est.clone()
    };
    let timed = setup.timed(&all);
    let (first, last) = (
        timed.first().map_or(0.0, |p| p.time_s),
        timed.last().map_or(0.0, |p| p.time_s),
    );
    let n = truth.len();
    let m = ASYNC_CONTENDERS.len();
    let mut s = RunSums {
        sq: vec![Vec::new(); m],
        nees: vec![Vec::new(); m],
        within: vec![Vec::new(); m],
        used: vec![Vec::new(); m],
        bound: Vec::new(),
        crlb: Vec::new(),
        seconds: vec![0.0; m],
        plots: timed.len(),
        times_s: Vec::new(),
    };
    let filter_err = |e: FilterError| SimError::Filter {
        run,
        scan: 0,
        source: e,
    };
    for k in 1..=CHECKPOINTS {
        let until = first + (last - first) * k as f64 / CHECKPOINTS as f64;
        let count = timed.partition_point(|p| p.time_s <= until);
        let part = &timed[..count];
        s.times_s.push(part.last().map_or(first, |p| p.time_s));
        let targets: Vec<Vector6<f64>> = all[..count].iter().map(|p| p.truth).collect();
        let bound = est.bound(part, truth, targets).map_err(filter_err)?;
        s.bound.push((0..n).map(|i| bound[(i, i)]).collect());
        s.crlb.push(without_prior(&bound, &setup.prior_variances));
        for (c, name) in ASYNC_CONTENDERS.iter().enumerate() {
            let t = Instant::now();
            let result = match *name {
                "joint-map" => est.estimate(part).map(|x| (x.state, x.covariance)),
                "joint-ml" => ml.estimate(part).map(|x| (x.state, x.covariance)),
                "joint-ukf" => est
                    .filter_once(part, JointForm::Unscented)
                    .map(|f| (f.bias_state().to_vec(), f.bias_covariance())),
                _ => est
                    .two_pass_filter(part)
                    .map(|f| (f.bias_state().to_vec(), f.bias_covariance())),
            };
            if k == CHECKPOINTS {
                s.seconds[c] = t.elapsed().as_secs_f64();
            }
            let Ok((x, p)) = result else {
                s.sq[c].push(vec![0.0; n]);
                s.nees[c].push(0.0);
                s.within[c].push(0);
                s.used[c].push(false);
                continue;
            };
            let e = nalgebra::DVector::from_iterator(n, (0..n).map(|i| x[i] - truth[i]));
            let nees = p
                .clone()
                .cholesky()
                .map_or(f64::NAN, |ch| e.dot(&ch.solve(&e)));
            s.sq[c].push(e.iter().map(|v| v * v).collect());
            s.nees[c].push(nees);
            s.within[c].push(
                (0..n)
                    .filter(|&i| e[i].abs() <= 3.0 * p[(i, i)].max(0.0).sqrt())
                    .count(),
            );
            s.used[c].push(true);
        }
    }
    Ok(s)
}

/// The diagonal of `(B⁻¹ − P₀⁻¹)⁻¹`: the bound `B` (prior included) without the prior's
/// information `P₀⁻¹ = diag(1/prior_variances)`; NaN where that leaves no information.
fn without_prior(bound: &nalgebra::DMatrix<f64>, prior_variances: &[f64]) -> Vec<f64> {
    let n = bound.nrows();
    let undetermined = vec![f64::NAN; n];
    let Some(info) = bound.clone().try_inverse() else {
        return undetermined;
    };
    let mut j = info;
    for (k, v) in prior_variances.iter().enumerate() {
        j[(k, k)] -= 1.0 / v;
    }
    match j.cholesky() {
        Some(c) => c.inverse().diagonal().iter().copied().collect(),
        None => undetermined,
    }
}

/// What the joint estimators of a scenario with real timing are run with: its radars, the
/// merged model, the truth in its parametrisation, and the joint smoother set up from the
/// scenario (its prior, its targets' process noise, the clock offsets when the clocks differ).
#[derive(Debug, Clone)]
pub struct JointSetup {
    /// The scenario's radars, in ship order (their noise is the plots').
    pub radars: Vec<Radar>,
    /// The merged model for these radars.
    pub model: BiasModel,
    /// The true constants in [`registration_estimators::JointSolution::state`]'s order: the
    /// model's components, then radars 2..'s clock offsets relative to radar 1 (when estimated).
    pub truth: Vec<f64>,
    /// Whether the clocks differ (then their offsets are estimated, zero-mean prior σ 5 s).
    pub clock_offsets: bool,
    /// The joint smoother (MAP; `ml = true` for maximum likelihood).
    pub smoother: JointSmoother,
    /// The prior's variance of every constant, in `truth`'s order.
    pub prior_variances: Vec<f64>,
}

impl JointSetup {
    /// The set-up of the scenario `sc` (validated).
    ///
    /// # Errors
    ///
    /// An invalid scenario, a radar that cannot be built, or a fusion centre off the ellipsoid's
    /// domain.
    pub fn of(sc: &Scenario) -> Result<Self, SimError> {
        sc.validate()?;
        let radars: Vec<Radar> = sc
            .ships
            .iter()
            .map(|s| s.radar.radar())
            .collect::<Result<_, _>>()
            .map_err(|source| SimError::Sensor {
                run: 0,
                scan: 0,
                source,
            })?;
        let model = BiasModel::merged_for(radars.len());
        let biases: Vec<TrueBiases> = radars.iter().map(TrueBiases::of).collect();
        let mut truth = model.true_state(&biases);
        let clocks: Vec<f64> = sc.timings().iter().map(|t| t.clock_offset_s).collect();
        let clock_offsets = clocks.iter().any(|c| *c != clocks[0]);
        if clock_offsets {
            truth.extend(clocks[1..].iter().map(|c| c - clocks[0]));
        }
        let centre = EnuFrame::at(sc.fusion_centre().map_err(|source| SimError::Frame {
            run: 0,
            scan: 0,
            source,
        })?);
        let mut smoother = JointSmoother::new(&model, &sc.estimator.prior(), radars.len(), centre);
        // White-noise acceleration equivalent to σ_a drawn per grid step T: q = σ_a² T per axis.
        let mut q = [0.0f64; 3];
        for t in sc.all_targets() {
            for (a, s) in t.process_noise_mps2.iter().enumerate() {
                q[a] = q[a].max(s * s * sc.period_s);
            }
        }
        smoother.settings = JointSettings {
            process_noise: q,
            clock_offsets: clock_offsets.then_some(5.0),
            ..JointSettings::default()
        };
        let mut prior_variances =
            model
                .prior_variances(&smoother.prior)
                .map_err(|source| SimError::Filter {
                    run: 0,
                    scan: 0,
                    source,
                })?;
        if let Some(sd) = smoother.settings.clock_offsets {
            prior_variances.extend(std::iter::repeat_n(
                sd * sd,
                truth.len() - prior_variances.len(),
            ));
        }
        Ok(Self {
            radars,
            model,
            truth,
            clock_offsets,
            smoother,
            prior_variances,
        })
    }

    /// Run `run`'s plots in time order ([`run_plots`] in the smoother's centre frame).
    ///
    /// # Errors
    ///
    /// As [`run_plots`].
    pub fn run_plots(&self, sc: &Scenario, run: usize) -> Result<Vec<RunPlot>, SimError> {
        run_plots(sc, run, &self.smoother.centre)
    }

    /// `plots` as the joint estimators take them, each with its radar's noise.
    pub fn timed<'a>(&self, plots: &'a [RunPlot]) -> Vec<TimedPlot<'a>> {
        plots
            .iter()
            .map(|p| p.timed(self.radars[p.radar].noise))
            .collect()
    }
}

/// Compares the joint estimators with the bound over the scenario's runs (see the module
/// docs). The scenario must have targets that two radars see; every run must give plots.
pub fn compare_async(sc: &Scenario) -> Result<AsyncComparison, SimError> {
    let setup = JointSetup::of(sc)?;
    let runs: Vec<Result<RunSums, SimError>> = (0..sc.runs)
        .into_par_iter()
        .map(|run| one_run(sc, run, &setup))
        .collect();
    let (truth, model, clock_offsets) = (&setup.truth, &setup.model, setup.clock_offsets);
    let (n, nb) = (truth.len(), model.len());
    let m = ASYNC_CONTENDERS.len();
    let mut sq = vec![vec![vec![0.0; n]; CHECKPOINTS]; m];
    let mut nees = vec![vec![0.0; CHECKPOINTS]; m];
    let mut within = vec![vec![0usize; CHECKPOINTS]; m];
    let mut used = vec![vec![0usize; CHECKPOINTS]; m];
    let mut bound = vec![vec![0.0; n]; CHECKPOINTS];
    let mut crlb = vec![vec![0.0; n]; CHECKPOINTS];
    let mut seconds = vec![0.0; m];
    let mut plots = 0usize;
    let mut times_s = Vec::new();
    for (r, run) in runs.into_iter().enumerate() {
        let run = run?;
        if r == 0 {
            times_s = run.times_s.clone();
        }
        plots += run.plots;
        let add = |to: &mut [f64], from: &[f64]| to.iter_mut().zip(from).for_each(|(a, b)| *a += b);
        for k in 0..CHECKPOINTS {
            add(&mut bound[k], &run.bound[k]);
            add(&mut crlb[k], &run.crlb[k]);
            for c in 0..m {
                if run.used[c][k] {
                    used[c][k] += 1;
                    nees[c][k] += run.nees[c][k];
                    within[c][k] += run.within[c][k];
                    add(&mut sq[c][k], &run.sq[c][k]);
                }
            }
        }
        add(&mut seconds, &run.seconds);
    }
    let runs_f = sc.runs.max(1) as f64;
    let root = |v: &[f64], count: f64| -> Vec<f64> {
        v.iter().map(|x| (x / count.max(1.0)).sqrt()).collect()
    };
    let bound_sd: Vec<Vec<f64>> = bound.iter().map(|b| root(b, runs_f)).collect();
    let crlb_sd: Vec<Vec<f64>> = crlb.iter().map(|b| root(b, runs_f)).collect();
    let contenders = ASYNC_CONTENDERS
        .iter()
        .enumerate()
        .map(|(c, name)| {
            let rmse: Vec<Vec<f64>> = (0..CHECKPOINTS)
                .map(|k| root(&sq[c][k], used[c][k] as f64))
                .collect();
            AsyncContender {
                name: name.to_string(),
                clock_rmse: rmse.iter().map(|r| r[nb..].to_vec()).collect(),
                rmse: rmse.iter().map(|r| r[..nb].to_vec()).collect(),
                mean_nees: (0..CHECKPOINTS)
                    .map(|k| nees[c][k] / (used[c][k] as f64).max(1.0))
                    .collect(),
                within_3_sigma: (0..CHECKPOINTS)
                    .map(|k| within[c][k] as f64 / ((used[c][k] * n) as f64).max(1.0))
                    .collect(),
                runs_used: used[c].clone(),
                seconds_per_run: seconds[c] / runs_f,
                against_crlb: *name == AGAINST_CRLB,
            }
        })
        .collect();
    Ok(AsyncComparison {
        scenario: sc.name.clone(),
        runs: sc.runs,
        times_s,
        plots_per_run: plots as f64 / runs_f,
        components: model.components().to_vec(),
        clock_offsets,
        clock_bound_sd: bound_sd.iter().map(|b| b[nb..].to_vec()).collect(),
        bound_sd: bound_sd.iter().map(|b| b[..nb].to_vec()).collect(),
        clock_crlb_sd: crlb_sd.iter().map(|b| b[nb..].to_vec()).collect(),
        crlb_sd: crlb_sd.iter().map(|b| b[..nb].to_vec()).collect(),
        contenders,
    })
}
