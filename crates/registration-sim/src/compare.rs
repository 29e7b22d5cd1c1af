//! Estimators compared with the Cramér–Rao bound over the Monte Carlo runs of a scenario.
//!
//! Every run's recording ([`Study::recording`]) is given to each [`Contender`]; at a set of
//! checkpoint scans (about twenty, and the last) each one's estimate is compared with the truth
//! on the merged model's components (range offset, gain, `Δθ−Δφ`, elevation, pitch, roll of
//! every radar), stated in the exact merged parametrisation ([`BiasModel::true_state`]).
//! Estimators of another parametrisation report the same quantities: one that estimates azimuth
//! and yaw apart (AAM, ABCM) is turned into the merged angles exactly
//! ([`registration_sensor::merged_equivalent`]); one without pitch and roll (OBEM) reports its
//! `Δθ−Δφ` against its own (first-order) truth and leaves pitch and roll out.
//!
//! The bound: the Fisher information of the merged model at the true biases and target
//! positions ([`FisherInformation`]), per run; per component the root mean over runs of the
//! per-run variance bound (CRLB), and of the Bayesian bound with the prior.
//!
//! Recursive estimators run once per recording; batch estimators (two-pass Kalman, ML, MAP) are
//! solved again on the recording up to each checkpoint (ML warm-started from the previous one);
//! an estimate that fails (ML before the data determine the model, or not converging) is left
//! out of that checkpoint's statistics and counted. Runs are independent and summed in run
//! order, so the result does not depend on the number of threads.

use crate::{ScanRecord, SimError, Study};
use rayon::prelude::*;
use registration_estimators::{
    AnyBatch, BatchEstimator, BiasFilter, BiasModel, Component, ComponentKind, Epoch, EpochSlice,
    Estimator, FilterError, FisherInformation, Linearisation, MaximumLikelihood, Method,
    PriorSigmas, RecursiveEstimator, UnscentedBatch, UnscentedFilter, UnscentedForm,
    UnscentedOptions, WarmStart, biases_of,
};
use registration_frames::EnuFrame;
use registration_sensor::{merged_equivalent, rectify};
use std::time::Instant;

/// How a contender estimates.
#[derive(Debug, Clone, PartialEq)]
pub enum Approach {
    /// The Kalman filter, one pass, linearised as given.
    Kalman(Linearisation),
    /// The two-pass Kalman estimate (relinearised at the first pass's estimate).
    KalmanIterated,
    /// An unscented filter.
    Unscented(UnscentedOptions),
    /// Maximum likelihood (`false`) or MAP (`true`).
    Likelihood {
        /// With the prior.
        map: bool,
    },
}

/// One estimator of a comparison.
#[derive(Debug, Clone, PartialEq)]
pub struct Contender {
    /// Its name in files (`kf-aam`, `ml`, ...).
    pub name: String,
    /// Its model.
    pub model: BiasModel,
    /// How it estimates.
    pub approach: Approach,
}

impl Contender {
    /// The standard contenders for `radars` radars: `kf-aam`, `kf-obem` (the paper's filters,
    /// linearised at the measurements), `kf-merged` (fused), `kf-merged-iterated`,
    /// `ukf-merged`, `srukf-merged`, `abcm-srukf`, `ml`, `map` (on the merged model).
    pub fn standard(radars: usize) -> Vec<Contender> {
        let merged = BiasModel::merged_for(radars);
        let c = |name: &str, model: &BiasModel, approach| Contender {
            name: name.into(),
            model: model.clone(),
            approach,
        };
        let unscented = |form| UnscentedOptions {
            form,
            ..UnscentedOptions::default()
        };
        vec![
            c(
                "kf-aam",
                &BiasModel::aam_for(radars),
                Approach::Kalman(Linearisation::Measured),
            ),
            c(
                "kf-obem",
                &BiasModel::obem_for(radars),
                Approach::Kalman(Linearisation::Measured),
            ),
            c("kf-merged", &merged, Approach::Kalman(Linearisation::Fused)),
            c("kf-merged-iterated", &merged, Approach::KalmanIterated),
            c(
                "ukf-merged",
                &merged,
                Approach::Unscented(unscented(UnscentedForm::Ukf)),
            ),
            c(
                "srukf-merged",
                &merged,
                Approach::Unscented(unscented(UnscentedForm::SquareRoot)),
            ),
            c(
                "abcm-srukf",
                &BiasModel::aam_for(radars),
                Approach::Unscented(UnscentedOptions::abcm()),
            ),
            c("ml", &merged, Approach::Likelihood { map: false }),
            c("map", &merged, Approach::Likelihood { map: true }),
        ]
    }
}

impl Contender {
    /// The contender as a batch estimator over a whole recording, with the prior `prior`, for
    /// data of `radars` radars (recursive filters make one pass).
    pub fn batch(&self, prior: &PriorSigmas, radars: usize) -> AnyBatch {
        let method = match &self.approach {
            Approach::Kalman(l) => Method::Kalman(l.clone()),
            Approach::KalmanIterated => Method::Kalman(Linearisation::Iterated),
            Approach::Likelihood { map: true } => Method::Map,
            Approach::Likelihood { map: false } => Method::Ml,
            Approach::Unscented(o) => {
                return AnyBatch::Unscented(UnscentedBatch {
                    model: self.model.clone(),
                    prior: *prior,
                    options: *o,
                    radars,
                });
            }
        };
        method.batch(&self.model, prior, radars)
    }
}

/// One contender's statistics over the runs.
#[derive(Debug, Clone, PartialEq)]
pub struct ContenderResult {
    /// Its name.
    pub name: String,
    /// Its number of states (the NEES's degrees of freedom).
    pub states: usize,
    /// Per checkpoint, per merged key: RMSE over the runs with an estimate (m, 1, rad); `None`
    /// where the contender has no such component or no run gave an estimate.
    pub rmse: Vec<Vec<Option<f64>>>,
    /// Per checkpoint: mean NEES in its own model over the runs with an estimate.
    pub mean_nees: Vec<Option<f64>>,
    /// Per checkpoint: runs with an estimate.
    pub runs_used: Vec<usize>,
    /// Radar 1's plots of every scan rectified with the final estimate, against the true target
    /// position in radar 1's ENU frame: RMSE per axis (east, north, up) over scans and runs,
    /// metres.
    pub rectified_radar1_m: [f64; 3],
    /// Wall-clock seconds of one estimate over a whole recording, averaged over runs (ML and
    /// MAP warm-started from the previous checkpoint's solution; criterion benches time cold
    /// starts).
    pub seconds_per_run: f64,
    /// Per merged key: the final errors against each run's own bound; `None` where the
    /// contender has no such component or no run has both an estimate and a finite bound.
    pub final_efficiency: Vec<Option<Efficiency>>,
}

/// One component's final errors `e` against each run's own Cramér–Rao bound `c` (its variance),
/// over the runs with an estimate and a finite bound.
///
/// `(RMSE/√CRLB)²` of [`ContenderResult::rmse`] over [`Comparison::crlb_sd`] is `Σe²/Σc`
/// ([`Efficiency::pooled`]): where the runs' bounds differ by tens of times, a few runs decide it
/// ([`Efficiency::effective_runs`]), so it comes here with its Monte Carlo standard error, and
/// beside it the run-by-run mean of `e²/c`, which weighs every run alike. Both are 1 for an
/// efficient estimator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Efficiency {
    /// Runs counted.
    pub runs: usize,
    /// Mean over runs of `e²/c`.
    pub run_by_run: f64,
    /// Its Monte Carlo standard error (the runs' spread over `√runs`).
    pub run_by_run_se: f64,
    /// `Σe²/Σc`.
    pub pooled: f64,
    /// Its Monte Carlo standard error (delta method: `√Σ(e² − pooled·c)² / Σc`).
    pub pooled_se: f64,
    /// `(Σc)²/Σc²`: the number of equally bounded runs that would give `pooled` the same
    /// precision.
    pub effective_runs: f64,
}

/// Sums over runs for an [`Efficiency`]: [`EfficiencySums::push`] each run's squared error and
/// bound, then [`EfficiencySums::efficiency`].
#[derive(Debug, Clone, Copy, Default)]
pub struct EfficiencySums {
    runs: usize,
    z2: f64,
    z2_sq: f64,
    e2: f64,
    e4: f64,
    c: f64,
    c2: f64,
    e2c: f64,
}

impl EfficiencySums {
    /// Adds one run: its squared error `e2` and its bound `c` (a variance, finite and > 0).
    pub fn push(&mut self, e2: f64, c: f64) {
        self.runs += 1;
        self.z2 += e2 / c;
        self.z2_sq += (e2 / c).powi(2);
        self.e2 += e2;
        self.e4 += e2 * e2;
        self.c += c;
        self.c2 += c * c;
        self.e2c += e2 * c;
    }

    fn add(&mut self, o: &EfficiencySums) {
        self.runs += o.runs;
        self.z2 += o.z2;
        self.z2_sq += o.z2_sq;
        self.e2 += o.e2;
        self.e4 += o.e4;
        self.c += o.c;
        self.c2 += o.c2;
        self.e2c += o.e2c;
    }

    /// The statistics of the runs pushed; `None` before any.
    pub fn efficiency(&self) -> Option<Efficiency> {
        if self.runs == 0 || self.c <= 0.0 {
            return None;
        }
        let n = self.runs as f64;
        let mean = self.z2 / n;
        // Sample variances (n − 1), zero for one run.
        let spread = if self.runs > 1 {
            ((self.z2_sq - n * mean * mean) / (n - 1.0)).max(0.0)
        } else {
            0.0
        };
        let pooled = self.e2 / self.c;
        let resid = (self.e4 - 2.0 * pooled * self.e2c + pooled * pooled * self.c2).max(0.0);
        Some(Efficiency {
            runs: self.runs,
            run_by_run: mean,
            run_by_run_se: (spread / n).sqrt(),
            pooled,
            pooled_se: resid.sqrt() / self.c,
            effective_runs: self.c * self.c / self.c2,
        })
    }
}

/// The outcome of a comparison.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// The scenario's name.
    pub scenario: String,
    /// Runs made.
    pub runs: usize,
    /// The checkpoint scans (0-based) and their times, seconds.
    pub checkpoints: Vec<usize>,
    /// The checkpoints' times, seconds.
    pub times_s: Vec<f64>,
    /// The merged model's components (the keys compared).
    pub components: Vec<Component>,
    /// Per checkpoint, per component: root mean CRLB variance (m, 1, rad); NaN while singular.
    pub crlb_sd: Vec<Vec<f64>>,
    /// Per checkpoint, per component: root mean Bayesian bound (with the prior).
    pub bayes_sd: Vec<Vec<f64>>,
    /// The contenders, in the order given.
    pub contenders: Vec<ContenderResult>,
}

/// Sums of one contender over runs.
#[derive(Debug, Clone, Default)]
struct Sums {
    sq: Vec<Vec<f64>>,
    count: Vec<Vec<usize>>,
    nees: Vec<f64>,
    nees_runs: Vec<usize>,
    rectified: [f64; 3],
    rectified_runs: usize,
    seconds: f64,
    /// Per merged key, at the final checkpoint.
    efficiency: Vec<EfficiencySums>,
}

impl Sums {
    fn new(checkpoints: usize, keys: usize) -> Self {
        Self {
            sq: vec![vec![0.0; keys]; checkpoints],
            count: vec![vec![0; keys]; checkpoints],
            nees: vec![0.0; checkpoints],
            nees_runs: vec![0; checkpoints],
            efficiency: vec![EfficiencySums::default(); keys],
            ..Self::default()
        }
    }
    fn add(&mut self, o: &Sums) {
        for (a, b) in self.sq.iter_mut().zip(&o.sq) {
            a.iter_mut().zip(b).for_each(|(x, y)| *x += y);
        }
        for (a, b) in self.count.iter_mut().zip(&o.count) {
            a.iter_mut().zip(b).for_each(|(x, y)| *x += y);
        }
        self.nees.iter_mut().zip(&o.nees).for_each(|(x, y)| *x += y);
        self.nees_runs
            .iter_mut()
            .zip(&o.nees_runs)
            .for_each(|(x, y)| *x += y);
        for a in 0..3 {
            self.rectified[a] += o.rectified[a];
        }
        self.rectified_runs += o.rectified_runs;
        self.seconds += o.seconds;
        for (a, b) in self.efficiency.iter_mut().zip(&o.efficiency) {
            a.add(b);
        }
    }
}

/// What one run gives: per contender its sums, and the bounds' variances.
struct RunSums {
    contenders: Vec<Sums>,
    crlb: Vec<Vec<f64>>,
    bayes: Vec<Vec<f64>>,
}

/// The checkpoint scans of a study of `scans` scans: every ⌈scans/20⌉-th and the last.
pub fn checkpoints(scans: usize) -> Vec<usize> {
    let stride = scans.div_ceil(20).max(1);
    let mut v: Vec<usize> = (stride - 1..scans).step_by(stride).collect();
    if v.last() != Some(&(scans.saturating_sub(1))) && scans > 0 {
        v.push(scans - 1);
    }
    v
}

/// The merged-model view of an estimate: per merged component, its value (m, 1, rad) and true
/// value, if the contender's model gives it.
fn merged_view(
    model: &BiasModel,
    state: &[f64],
    own_truth: &[f64],
    merged: &[Component],
    merged_truth: &[f64],
    radars: usize,
) -> Vec<Option<(f64, f64)>> {
    let physical = biases_of(model.components(), state, radars).ok();
    merged
        .iter()
        .zip(merged_truth)
        .map(|(c, t)| {
            if let Some(i) = model.position(*c) {
                return Some((state[i], own_truth[i]));
            }
            let has = |k| model.position(Component::new(k, c.radar)).is_some();
            let separate = has(ComponentKind::Azimuth)
                && has(ComponentKind::Yaw)
                && has(ComponentKind::Pitch)
                && has(ComponentKind::Roll);
            let b = physical.as_ref()?.get(c.radar)?;
            if !separate {
                return None;
            }
            let m = merged_equivalent(b.offset.azimuth_rad(), &b.attitude);
            let v = match c.kind {
                ComponentKind::AzimuthMinusYaw => m.azimuth_minus_yaw_rad,
                ComponentKind::Pitch => m.pitch_rad,
                ComponentKind::Roll => m.roll_rad,
                _ => return None,
            };
            Some((v, *t))
        })
        .collect()
}

/// Compares `contenders` over every run of `study`.
pub fn compare(study: &Study, contenders: &[Contender]) -> Result<Comparison, SimError> {
    let sc = study.scenario();
    let radars = study.radars().len();
    let merged = BiasModel::merged_for(radars);
    let checkpoints = checkpoints(sc.scans);
    let per_run: Vec<Result<RunSums, SimError>> = (0..sc.runs)
        .into_par_iter()
        .map(|run| one_run(study, contenders, &merged, &checkpoints, run))
        .collect();
    let n = merged.len();
    let mut total: Vec<Sums> = contenders
        .iter()
        .map(|_| Sums::new(checkpoints.len(), n))
        .collect();
    let mut crlb = vec![vec![0.0; n]; checkpoints.len()];
    let mut bayes = vec![vec![0.0; n]; checkpoints.len()];
    for r in per_run {
        let r = r?;
        for (t, s) in total.iter_mut().zip(&r.contenders) {
            t.add(s);
        }
        for (a, b) in crlb.iter_mut().zip(&r.crlb) {
            a.iter_mut().zip(b).for_each(|(x, y)| *x += y);
        }
        for (a, b) in bayes.iter_mut().zip(&r.bayes) {
            a.iter_mut().zip(b).for_each(|(x, y)| *x += y);
        }
    }
    let runs = sc.runs.max(1) as f64;
    let root_mean = |v: Vec<Vec<f64>>| -> Vec<Vec<f64>> {
        v.into_iter()
            .map(|row| row.into_iter().map(|x| (x / runs).sqrt()).collect())
            .collect()
    };
    let results = contenders
        .iter()
        .zip(total)
        .map(|(c, s)| ContenderResult {
            name: c.name.clone(),
            states: c.model.len(),
            rmse: s
                .sq
                .iter()
                .zip(&s.count)
                .map(|(sq, k)| {
                    sq.iter()
                        .zip(k)
                        .map(|(x, k)| (*k > 0).then(|| (x / *k as f64).sqrt()))
                        .collect()
                })
                .collect(),
            mean_nees: s
                .nees
                .iter()
                .zip(&s.nees_runs)
                .map(|(x, k)| (*k > 0).then(|| x / *k as f64))
                .collect(),
            runs_used: s.nees_runs.clone(),
            rectified_radar1_m: s
                .rectified
                .map(|x| (x / s.rectified_runs.max(1) as f64).sqrt()),
            seconds_per_run: s.seconds / runs,
            final_efficiency: s
                .efficiency
                .iter()
                .map(EfficiencySums::efficiency)
                .collect(),
        })
        .collect();
    Ok(Comparison {
        scenario: sc.name.clone(),
        runs: sc.runs,
        times_s: checkpoints
            .iter()
            .map(|k| *k as f64 * sc.period_s)
            .collect(),
        checkpoints,
        components: merged.components().to_vec(),
        crlb_sd: root_mean(crlb),
        bayes_sd: root_mean(bayes),
        contenders: results,
    })
}

fn one_run(
    study: &Study,
    contenders: &[Contender],
    merged: &BiasModel,
    checkpoints: &[usize],
    run: usize,
) -> Result<RunSums, SimError> {
    let sc = study.scenario();
    let radars = study.radars().len();
    let records = study.recording(run)?;
    let sites: Vec<Vec<EnuFrame>> = records.iter().map(|r| r.sites()).collect();
    let ferr = |source| filter_error(run, sc.scans, source);
    let sightings: Vec<Vec<crate::Sightings<'_>>> = records
        .iter()
        .zip(&sites)
        .map(|(r, s)| {
            (0..r.measurements.len())
                .map(|t| r.sightings(t, s, study.radars()))
                .collect()
        })
        .collect();
    let mut epochs = Vec::new();
    let mut upto = Vec::with_capacity(records.len());
    let mut targets = Vec::new();
    for ((r, per_track), site) in records.iter().zip(&sightings).zip(&sites) {
        for (t, s) in per_track.iter().enumerate() {
            if s.len() >= 2 {
                epochs.push(Epoch {
                    track: t as u32,
                    time_s: r.scan as f64 * sc.period_s,
                    sightings: s,
                });
                targets.push(site[0].point(r.target_enu_m[t][0]).to_ecef());
            }
        }
        upto.push(epochs.len());
    }
    // The bound, checkpoint by checkpoint.
    let merged_truth = merged.true_state(study.truth());
    let prior = sc.estimator.prior();
    let n = merged.len();
    let mut fisher = FisherInformation::new(merged, radars).map_err(ferr)?;
    let mut crlb = Vec::with_capacity(checkpoints.len());
    let mut bayes = Vec::with_capacity(checkpoints.len());
    let mut done = 0;
    for &k in checkpoints {
        while done < upto[k] {
            fisher
                .add(&epochs[done], &merged_truth, &targets[done])
                .map_err(ferr)?;
            done += 1;
        }
        crlb.push(
            fisher
                .crlb()
                .map_or(vec![f64::NAN; n], |c| (0..n).map(|i| c[(i, i)]).collect()),
        );
        let b = fisher.bayesian_bound(&prior).map_err(ferr)?;
        bayes.push((0..n).map(|i| b[(i, i)]).collect());
    }
    let mut out = Vec::with_capacity(contenders.len());
    let fin = checkpoints.len().saturating_sub(1);
    for c in contenders {
        let mut sums = contender_run(
            study,
            c,
            merged,
            &merged_truth,
            checkpoints,
            &epochs,
            &upto,
            &records,
            run,
        )?;
        if let Some(bound) = crlb.get(fin) {
            for (k, &b) in bound.iter().enumerate() {
                if sums.count[fin][k] == 1 && b.is_finite() && b > 0.0 {
                    let e2 = sums.sq[fin][k];
                    sums.efficiency[k].push(e2, b);
                }
            }
        }
        out.push(sums);
    }
    // A CRLB still singular at a checkpoint is NaN there, and so is its mean over runs.
    Ok(RunSums {
        contenders: out,
        crlb,
        bayes,
    })
}

#[allow(clippy::too_many_arguments)]
fn contender_run(
    study: &Study,
    c: &Contender,
    merged: &BiasModel,
    merged_truth: &[f64],
    checkpoints: &[usize],
    epochs: &[Epoch<'_>],
    upto: &[usize],
    records: &[ScanRecord],
    run: usize,
) -> Result<Sums, SimError> {
    let sc = study.scenario();
    let radars = study.radars().len();
    let prior = sc.estimator.prior();
    let own_truth = c.model.true_state(study.truth());
    let mut sums = Sums::new(checkpoints.len(), merged.len());
    let mut record = |i: usize, e: &dyn Estimator| {
        let view = merged_view(
            &c.model,
            e.state(),
            &own_truth,
            merged.components(),
            merged_truth,
            radars,
        );
        for (k, v) in view.iter().enumerate() {
            if let Some((x, t)) = v {
                sums.sq[i][k] += (x - t).powi(2);
                sums.count[i][k] += 1;
            }
        }
        let nees = e.nees(study.truth());
        if nees.is_finite() {
            sums.nees[i] += nees;
            sums.nees_runs[i] += 1;
        }
    };
    let mut last: Option<Vec<f64>> = None;
    let start = Instant::now();
    let mut seconds = 0.0;
    match &c.approach {
        Approach::Kalman(_) | Approach::Unscented(_) => {
            let mut f: Box<dyn RecursiveEstimator> = match &c.approach {
                Approach::Kalman(l) => Box::new(
                    BiasFilter::new(&c.model, &prior, l.clone(), radars)
                        .map_err(|e| filter_error(run, 0, e))?,
                ),
                Approach::Unscented(o) => Box::new(
                    UnscentedFilter::new(&c.model, &prior, *o, radars)
                        .map_err(|e| filter_error(run, 0, e))?,
                ),
                _ => unreachable!("matched above"),
            };
            let mut done = 0;
            for (i, &k) in checkpoints.iter().enumerate() {
                while done < upto[k] {
                    f.update(&epochs[done])
                        .map_err(|e| filter_error(run, records[k].scan, e))?;
                    done += 1;
                }
                record(i, f.as_ref());
            }
            seconds = start.elapsed().as_secs_f64();
            last = Some(f.state().to_vec());
        }
        Approach::KalmanIterated | Approach::Likelihood { .. } => {
            let mut warm = WarmStart::default();
            for (i, &k) in checkpoints.iter().enumerate() {
                let prefix = &epochs[..upto[k]];
                let mut src = EpochSlice(prefix);
                let t0 = Instant::now();
                let result = match &c.approach {
                    Approach::KalmanIterated => {
                        c.batch(&prior, radars).estimate(&mut src, &mut |_| {})
                    }
                    Approach::Likelihood { map } => {
                        let m = if *map {
                            MaximumLikelihood::map(&c.model, &prior, radars)
                        } else {
                            MaximumLikelihood::ml(&c.model, radars)
                        };
                        // From the previous checkpoint's solution, else from the Kalman start.
                        let r = m.estimate_from(&mut src, &warm, &mut |_| {}).or_else(|_| {
                            m.estimate_from(&mut src, &WarmStart::default(), &mut |_| {})
                        });
                        r.map(|(s, w)| {
                            warm = w;
                            s
                        })
                    }
                    _ => unreachable!("matched above"),
                };
                if i + 1 == checkpoints.len() {
                    seconds = t0.elapsed().as_secs_f64();
                }
                if let Ok(s) = result {
                    record(i, &s);
                    if i + 1 == checkpoints.len() {
                        last = Some(s.state.clone());
                    }
                }
            }
        }
    }
    sums.seconds = seconds;
    // Radar 1's plots of every scan, rectified with the final estimate on the exact model.
    if let Some(state) = last
        && let Ok(b) = biases_of(c.model.components(), &state, radars)
    {
        let mut s = [0.0; 3];
        let mut k = 0;
        for rec in records {
            for (t, row) in rec.measurements.iter().enumerate() {
                if let Some(Some(m)) = row.first() {
                    let x = rectify(m, &b[0].offset, &b[0].attitude) - rec.target_enu_m[t][0];
                    for (a, v) in s.iter_mut().zip(x.iter()) {
                        *a += v * v;
                    }
                    k += 1;
                }
            }
        }
        if k > 0 {
            sums.rectified = s.map(|v| v / k as f64);
            sums.rectified_runs = 1;
        }
    }
    Ok(sums)
}

fn filter_error(run: usize, scan: usize, source: FilterError) -> SimError {
    SimError::Filter { run, scan, source }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, LogNormal, StandardNormal};

    #[test]
    fn efficiency_of_errors_at_their_bounds_is_one() {
        let mut s = EfficiencySums::default();
        for c in [1.0, 4.0, 0.25, 100.0] {
            s.push(c, c);
        }
        let f = s.efficiency().unwrap();
        assert_eq!((f.runs, f.pooled, f.run_by_run), (4, 1.0, 1.0));
        assert_eq!((f.pooled_se, f.run_by_run_se), (0.0, 0.0));
        // One run of bound 100 among three of 1: about one effective run.
        let mut s = EfficiencySums::default();
        for c in [1.0, 1.0, 1.0, 100.0] {
            s.push(c, c);
        }
        assert!((s.efficiency().unwrap().effective_runs - 103.0 * 103.0 / 10003.0).abs() < 1e-12);
        assert!(EfficiencySums::default().efficiency().is_none());
    }

    #[test]
    fn the_intervals_cover_one_for_efficient_errors_with_uneven_bounds() {
        // Bounds spread log-normally (σ = 1: a third of the runs effective), errors at them:
        // the 95% intervals of both ratios contain 1 about 95% of the time (on 300 runs the
        // pooled one covers only about 92%: its errors are heavy-tailed).
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        let spread = LogNormal::new(0.0, 1.0).unwrap();
        let (trials, runs) = (400, 1000);
        let (mut pooled, mut by_run) = (0, 0);
        for _ in 0..trials {
            let mut s = EfficiencySums::default();
            for _ in 0..runs {
                let c: f64 = spread.sample(&mut rng);
                let z: f64 = StandardNormal.sample(&mut rng);
                s.push(c * z * z, c);
            }
            let f = s.efficiency().unwrap();
            pooled += usize::from((f.pooled - 1.0).abs() <= 1.96 * f.pooled_se);
            by_run += usize::from((f.run_by_run - 1.0).abs() <= 1.96 * f.run_by_run_se);
        }
        // Binomial(400, 0.95): 3.3 standard deviations either side of 380.
        for covered in [pooled, by_run] {
            assert!(
                (366..=394).contains(&covered),
                "covered {pooled}, {by_run} of {trials}"
            );
        }
    }
}
