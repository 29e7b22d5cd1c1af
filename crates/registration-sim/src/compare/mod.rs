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
//! positions ([`registration_estimators::FisherInformation`]), per run; per component the root
//! mean over runs of the per-run variance bound (CRLB), and of the Bayesian bound with the prior.
//!
//! Recursive estimators run once per recording; batch estimators (two-pass Kalman, ML, MAP) are
//! solved again on the recording up to each checkpoint (ML warm-started from the previous one);
//! an estimate that fails (ML before the data determine the model, or not converging) is left
//! out of that checkpoint's statistics and counted. Runs are independent and summed in run
//! order, so the result does not depend on the number of threads.

use crate::{SimError, Study};
use rayon::prelude::*;
use registration_estimators::{
    AnyBatch, BiasModel, Component, Linearisation, Method, PriorSigmas, UnscentedBatch,
    UnscentedForm, UnscentedOptions,
};

mod efficiency;
mod run;

pub use efficiency::{Efficiency, EfficiencySums};
use run::one_run;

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
pub(crate) struct Sums {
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
pub(crate) struct RunSums {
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
