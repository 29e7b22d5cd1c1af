//! `estimate`: the biases of N radars from a recording.
//!
//! 1. The configuration and the whole recording are validated ([`recording::survey`]).
//! 2. The plots are grouped into epochs by time and track and streamed through the configured
//!    estimator of the configured bias model (`registration-estimators`'s [`Method`]: MAP on the
//!    exact model by default, a Gauss–Newton pass per iteration; the Kalman filter in one pass,
//!    two with `linearisation = "iterated"`), each radar's ENU frame taken at its own plot time.
//! 3. Into a temporary folder: `biases.toml`, each radar's rectified plots (a third streaming pass,
//!    every radar at once), and the estimate history figure; then the folder is renamed into
//!    place.

use crate::compare::Comparison;
use crate::config::{Config, SiteInput};
use crate::error::Error;
use crate::figure;
use crate::output;
use crate::recording::{self, Survey};
use crate::reporter::{Reporter, Unit};
use registration_estimators::{
    BiasModel, Correction, Epoch, EpochSource, Estimate, Estimator, FilterError, Linearisation,
    Method, OutlierGate, TrueBiases, estimate_gated,
};
use registration_frames::{EnuFrame, Geodetic};
use registration_recording::{Event, History, NisFit};
use std::path::Path;

mod rectified;
mod residuals;

pub use rectified::{
    RECTIFIED_HEADER, RECTIFIED_UTC_COLUMN, RECTIFIED_VALUES, RectifiedPlot, for_each_rectified,
    rectify_file,
};
pub use residuals::{RESIDUALS_HEADER, RejectedPair};
use residuals::{rejected_pairs, write_residuals};

/// Plots (all radars) from which the rectification shows a progress bar.
const PROGRESS_MIN_PLOTS: u64 = 100_000;

/// Most points kept of the estimate history (for the figure).
pub const MAX_HISTORY: u64 = 2000;

/// The files `estimate` writes for `radars` radars: `biases.toml` and `biases.json`,
/// `history.csv` (the estimates over the last pass), `residuals.csv` (every pair's NIS and
/// misfit), `rejected.csv` (the pairs the outlier gate left out), `rectified_radarN.csv` per
/// radar, the figure as SVG and PNG.
pub fn output_files(radars: usize) -> Vec<String> {
    let mut v: Vec<String> = [
        "biases.toml",
        "biases.json",
        "history.csv",
        "residuals.csv",
        "rejected.csv",
    ]
    .map(String::from)
    .to_vec();
    v.extend((1..=radars).map(|i| format!("rectified_radar{i}.csv")));
    v.extend(["estimates.svg".to_string(), "estimates.png".to_string()]);
    v
}

/// What `estimate` found.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// The validation pass's counts.
    pub survey: Survey,
    /// The model estimated.
    pub model: BiasModel,
    /// The estimator that gave the estimate (the configured one, or the Kalman fallback).
    pub method: Method,
    /// Each component's final estimate and 1σ (display units).
    pub estimates: Vec<Estimate>,
    /// The final covariance (internal units m, 1, rad), in component order.
    pub covariance: Vec<Vec<f64>>,
    /// The final estimate (m, 1, rad), in component order.
    pub state: Vec<f64>,
    /// Mean normalised innovation squared per epoch (about 3 for two radars when consistent).
    pub mean_nis: f64,
    /// Mean NIS per scalar measurement (about 1 when consistent, whatever the number of radars).
    pub mean_nis_per_row: f64,
    /// The estimate history (decimated).
    pub history: History,
    /// Whether the data fit the model (the last pass's innovations).
    pub fit: NisFit,
    /// The outlier gate used.
    pub gate: OutlierGate,
    /// The pairs it left out.
    pub rejected: Vec<RejectedPair>,
    /// With `timing = "own"`: the clock offsets and every plot's NIS.
    pub own_time: Option<crate::own_time::OwnTimeResult>,
}

impl Outcome {
    /// The correction of each radar's plots by the estimate, with its uncertainty.
    pub fn correction(&self) -> Result<Correction, Error> {
        let n = self.state.len();
        let p = nalgebra::DMatrix::from_fn(n, n, |i, j| self.covariance[i][j]);
        Correction::new(&self.model, &self.state, &p, self.survey.plots.len())
            .map_err(|e| Error::Failure(format!("the estimates cannot rectify: {e}")))
    }

    /// The biases that rectify each radar's plots (yaw folded into the azimuth; what the model
    /// does not estimate is zero).
    pub fn corrections(&self) -> Result<Vec<TrueBiases>, Error> {
        registration_estimators::corrections_of(
            self.model.components(),
            &self.state,
            self.survey.plots.len(),
        )
        .map_err(|e| Error::Failure(format!("the estimates cannot rectify: {e}")))
    }
}

/// Runs `estimate --config CONFIG --out OUT`.
pub fn run(
    config: &Path,
    out: &Path,
    ui: &dyn Reporter,
    compare: bool,
) -> Result<(Outcome, Option<Comparison>), Error> {
    let cfg = Config::from_file(config)?;
    let files = output_files(cfg.radars.len());
    let mut names: Vec<&str> = files.iter().map(String::as_str).collect();
    if compare {
        names.push("models.csv");
    }
    let staged = output::stage(out, &names, ui)?;
    let survey = recording::survey(&cfg, ui)?;
    let outcome = estimate(&cfg, &survey, ui)?;
    let comparison = if compare {
        Some(crate::compare::compare(&cfg, &survey, ui, &outcome)?)
    } else {
        None
    };
    let correction = outcome.correction()?;
    let centre = fusion_centre(&cfg, &survey)?;
    staged.write(|dir| {
        let biases = dir.join("biases.toml");
        std::fs::write(&biases, crate::results::biases_toml(&cfg, &outcome))
            .map_err(|e| Error::write(&biases, e))?;
        for (name, text) in [
            ("biases.json", crate::results::biases_json(&cfg, &outcome)),
            ("history.csv", crate::results::history_csv(&outcome)),
            (
                "rejected.csv",
                crate::results::rejected_csv(&cfg, &outcome.rejected),
            ),
        ] {
            let path = dir.join(name);
            std::fs::write(&path, text).map_err(|e| Error::write(&path, e))?;
        }
        if let Some(c) = &comparison {
            let path = dir.join("models.csv");
            std::fs::write(&path, crate::compare::csv(c)).map_err(|e| Error::write(&path, e))?;
        }
        let plots: u64 = outcome.survey.plots.iter().sum();
        let bar = &*ui.progress(
            plots,
            "rectifying",
            Unit::Plots,
            plots >= PROGRESS_MIN_PLOTS,
        );
        let written = std::thread::scope(|s| -> Result<(), Error> {
            let jobs: Vec<_> = (0..cfg.radars.len())
                .map(|i| {
                    let path = dir.join(&files[5 + i]);
                    let survey = &outcome.survey;
                    let (correction, centre) = (&correction, &centre);
                    let noise = &cfg.radars[i].noise;
                    s.spawn(move || rectify_file(survey, i, correction, noise, centre, &path, bar))
                })
                .collect();
            // The residuals while the plots are rectified (their own pass: over the files, or
            // over the copy of the plots that own timing kept).
            let nis_blocks = write_residuals(&cfg, &outcome, ui, &dir.join("residuals.csv"));
            let nis_blocks = match nis_blocks {
                Ok(b) => b,
                Err(e) => {
                    for j in jobs {
                        let _ = j.join();
                    }
                    return Err(e);
                }
            };
            let used = match &outcome.own_time {
                Some(_) => format!(
                    "{} plots at their own times",
                    outcome.survey.plots.iter().sum::<u64>()
                ),
                None => format!("{} pairs", outcome.survey.pairs),
            };
            let title = format!(
                "radar-registration: {} estimates with ±1σ ({used})",
                cfg.model.name(),
            );
            let h = &outcome.history;
            let per_block = nis_blocks.per_block();
            let blocks = nis_blocks.finish();
            let first_time_s = outcome
                .survey
                .span_s
                .iter()
                .map(|s| s.0)
                .fold(f64::INFINITY, f64::min);
            let fig = figure::draw_estimates(
                &dir.join("estimates.svg"),
                &dir.join("estimates.png"),
                &figure::FigureInput {
                    title: &title,
                    components: cfg.model.components(),
                    time_s: &h.time_s,
                    values: &h.values,
                    sigmas: &h.sigmas,
                    nis: (&blocks, per_block),
                    utc: outcome.survey.utc_times,
                    first_time_s,
                    batch: matches!(outcome.method, Method::Map | Method::Ml),
                    unit_of_nis: if outcome.own_time.is_some() {
                        "plot"
                    } else {
                        "pair"
                    },
                },
            );
            for j in jobs {
                j.join().expect("rectification thread panicked")?;
            }
            fig
        });
        bar.finish();
        written
    })?;
    Ok((outcome, comparison))
}

/// The recording's files as an [`EpochSource`]: each replay streams every file again, with a
/// progress bar per pass.
struct Files<'a> {
    cfg: &'a Config,
    survey: &'a Survey,
    ui: &'a dyn Reporter,
    pass: usize,
    passes: Option<usize>,
}

impl EpochSource for Files<'_> {
    type Error = Error;
    fn replay(
        &mut self,
        visit: &mut dyn FnMut(&Epoch<'_>) -> Result<(), Error>,
    ) -> Result<(), Error> {
        self.pass += 1;
        let label = match self.passes {
            Some(1) => "estimating".to_string(),
            Some(n) => format!("estimating, pass {} of {n}", self.pass),
            None => format!("estimating, pass {}", self.pass),
        };
        let files: Vec<&str> = self
            .cfg
            .radars
            .iter()
            .map(|r| r.plots_file.as_str())
            .collect();
        recording::for_each_epoch(self.cfg, self.survey, self.ui, &label, |_, event| {
            if let Event::Epoch { epoch, plots } = event {
                visit(epoch).map_err(|e| match e {
                    Error::Failure(_) | Error::Estimator(_) => {
                        let m = e.to_string();
                        let at: Vec<String> = plots
                            .iter()
                            .map(|(r, p)| format!("{}:{}", files[*r], p.plot.line))
                            .collect();
                        Error::Failure(format!(
                            "the filter failed at the pair {}: {m}",
                            at.join(" / ")
                        ))
                    }
                    e => e,
                })?;
            }
            Ok(())
        })
    }
}

/// The result of one estimate (one round of the gate).
struct Round {
    method: Method,
    solution: registration_estimators::Solution,
    history: History,
    fit: NisFit,
    /// Why the configured estimator was not used (its error), if it was not.
    failed: Option<FilterError>,
}

/// Pass 2: the configured estimator over every epoch (as many passes as it needs), gated
/// (`registration_estimators::estimate_gated`): rounds without the pairs that do not fit the
/// estimate until the rejected set settles.
pub fn estimate(cfg: &Config, survey: &Survey, ui: &dyn Reporter) -> Result<Outcome, Error> {
    if let crate::config::Timing::Own(own) = &cfg.timing {
        return crate::own_time::estimate(cfg, survey, ui, own);
    }
    let radars = cfg.radars.len();
    let batch = cfg.method.batch(&cfg.model, &cfg.prior, radars);
    let mut files = Files {
        cfg,
        survey,
        ui,
        pass: 0,
        // Gating adds passes (its checks, maybe more rounds): their number is not known.
        passes: if cfg.gate.is_on() {
            None
        } else {
            batch.passes()
        },
    };
    let gated = estimate_gated(
        &mut files,
        &cfg.gate,
        &cfg.model,
        radars,
        |src, rejected| {
            let epochs = survey.pairs - rejected as u64;
            let stride = epochs.div_ceil(MAX_HISTORY).max(1);
            let mut attempt = |method: &Method| {
                let batch = method.batch(&cfg.model, &cfg.prior, radars);
                registration_recording::estimate_with_history(
                    &batch,
                    cfg.model.len(),
                    &mut *src,
                    epochs,
                    stride,
                )
            };
            // Maximum likelihood and MAP can fail to converge where the data determine the model
            // only weakly or do not fit it: the two-pass Kalman estimate is then reported, and said so.
            let round = match attempt(&cfg.method) {
                Err(Error::Estimator(
                    e @ (FilterError::NotConverged { .. } | FilterError::NotObservable(_)),
                )) if matches!(cfg.method, Method::Map | Method::Ml) => {
                    let method = Method::Kalman(Linearisation::Iterated);
                    let (solution, history, fit) = attempt(&method)?;
                    Round {
                        method,
                        solution,
                        history,
                        fit,
                        failed: Some(e),
                    }
                }
                r => {
                    let (solution, history, fit) = r?;
                    Round {
                        method: cfg.method.clone(),
                        solution,
                        history,
                        fit,
                        failed: None,
                    }
                }
            };
            let state = round.solution.state.clone();
            Ok((round, state))
        },
    )?;
    let round = gated.result;
    if let Some(e) = &round.failed {
        ui.warn(&format!(
            "estimator \"{}\" failed ({e}); the two-pass Kalman estimate \
             (estimator = \"kalman\", linearisation = \"iterated\") is reported instead",
            cfg.method.name()
        ));
    }
    if let Some(why) = &gated.stopped {
        ui.warn(&format!(
            "the outlier gate stopped after {} estimates: the exact model cannot be evaluated at \
             the last one ({why}); the estimate before it is reported, with {} pairs rejected — \
             the data may not fit the model",
            gated.rounds,
            gated.rejected.len()
        ));
    } else if !gated.settled {
        ui.warn(&format!(
            "the outlier gate did not settle in {} estimates: the {} pairs rejected by the last \
             are left out (see rejected.csv); the data may not fit the model",
            gated.rounds,
            gated.rejected.len()
        ));
    }
    let rejected = rejected_pairs(cfg, survey, ui, &gated.rejected)?;
    let kept = survey.pairs as usize - rejected.len();
    let solution = &round.solution;
    if solution.updates < kept {
        ui.warn(&format!(
            "{} of {kept} pairs left out: the exact model cannot predict them at the estimator's \
             starting point (plots at the zenith, or data that do not fit the model)",
            kept - solution.updates,
        ));
    }
    let n = solution.state.len();
    Ok(Outcome {
        survey: survey.clone(),
        model: cfg.model.clone(),
        method: round.method.clone(),
        estimates: solution.estimates(),
        covariance: (0..n)
            .map(|i| (0..n).map(|j| solution.covariance[(i, j)]).collect())
            .collect(),
        state: solution.state.clone(),
        mean_nis: solution.mean_nis,
        mean_nis_per_row: solution.mean_nis_per_row,
        history: round.history,
        fit: round.fit,
        gate: cfg.gate,
        rejected,
        own_time: None,
    })
}

/// The fusion centre: radar 1's site at its first navigation fix (or its fixed site), the ENU
/// frame every radar's rectified plots are also given in.
pub fn fusion_centre(cfg: &Config, survey: &Survey) -> Result<EnuFrame, Error> {
    let g = match (&cfg.radars[0].site, &survey.navigation[0]) {
        (SiteInput::Fixed(g), _) => *g,
        (_, Some(nav)) => {
            let f = &nav.first;
            Geodetic::from_degrees(f.lat_deg, f.lon_deg, f.height_m)
                .map_err(|e| Error::Failure(format!("the fusion centre: {e}")))?
        }
        (_, None) => return Err(Error::Failure("radar 1 has no site".into())),
    };
    Ok(EnuFrame::at(g))
}
