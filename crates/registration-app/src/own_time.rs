//! `estimate` with `timing = "own"`: every plot at its own time, through the joint smoother
//! ([`registration_estimators::JointSmoother`]: batch MAP over the biases and every track's
//! trajectory, constant velocity with white-noise acceleration, in the fusion centre's frame).
//!
//! The plots of every radar are streamed in time order ([`recording::for_each_plot`]) with their
//! radar's frame at the plot's time (its navigation interpolated there, as for pairs) and the
//! radar's velocity from the frames of its neighbouring plots: from the files in the smoother's
//! first pass, which also writes them to a binary temporary copy that the later passes and the
//! residuals read ([`recording::CachedPlots`], 96 bytes per plot on disk). Memory holds the
//! tracks in progress, not the plots (the survey counts each track's plots, so that a track
//! leaves the filters after its last). No plots are paired, so the outlier gate
//! does not apply. With `clock_offsets = true` the clock offsets of radars 2.. are estimated too
//! (radar 1's clock is the reference, the navigation's time).

use crate::config::{Config, OwnTiming};
use crate::error::Error;
use crate::estimate::Outcome;
use crate::recording::{self, Survey};
use crate::reporter::Reporter;
use crate::text::toml_float;
use nalgebra::Vector3;
use registration_estimators::{
    Estimate, FilterError, JointSettings, JointSmoother, Method, OutlierGate, PlotSource, Progress,
    TimedPlot,
};
use registration_recording::{FitCounter, History, Located, NisBlocks};
use std::fmt::Write as _;
use std::io::{Read as _, Seek as _, SeekFrom, Write as _};
use std::path::Path;
use std::sync::Arc;

/// What the estimate with every plot at its own time adds to an [`Outcome`].
#[derive(Debug, Clone, PartialEq)]
pub struct OwnTimeResult {
    /// The targets' process noise used (m²/s³ per axis).
    pub process_noise: [f64; 3],
    /// The clock offsets, if estimated.
    pub clock_offsets: Option<ClockOffsets>,
    /// Plots used as updates: every plot but each track's first (which starts the track).
    pub plots_used: usize,
    /// Every plot's NIS in the last iteration, in time order (NaN for a track's first plot).
    pub nis: StoredNis,
    /// The plots in that order (their copy, for the residuals).
    pub plots: recording::CachedPlots,
    /// Gauss–Newton iterations.
    pub iterations: usize,
    /// The plots' misfit at the estimate, the trajectories eliminated with their dynamics
    /// ([`registration_estimators::JointSolution::misfit`]), over `misfit_plots` plots.
    pub misfit: f64,
    /// The plots in `misfit`.
    pub misfit_plots: usize,
    /// What the plots tell of the model's components, `P_b⁻¹ − P₀⁻¹` (`P_b` their covariance,
    /// the clock offsets marginalised; `P₀` the prior), row-major, internal units.
    pub information: Vec<f64>,
}

/// The clock offsets of radars 2.. and their prior.
#[derive(Debug, Clone, PartialEq)]
pub struct ClockOffsets {
    /// The prior 1σ used, s.
    pub prior_s: f64,
    /// Per radar 2.., its estimate.
    pub estimates: Vec<ClockOffset>,
}

/// One radar's clock offset (its clock minus radar 1's).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClockOffset {
    /// The radar (1 for radar 2).
    pub radar: usize,
    /// The estimate, s.
    pub value_s: f64,
    /// Its 1σ, s.
    pub sigma_s: f64,
    /// Its 1σ were the biases and the other offsets known, s (`1/√(P⁻¹)_kk`): much below
    /// `sigma_s` when the data cannot tell the offset from the biases.
    pub sigma_alone_s: f64,
}

/// Every plot's NIS in the smoother's last iteration, kept in an anonymous temporary file (8
/// bytes per plot, not memory), in the order of [`recording::for_each_plot`].
#[derive(Debug, Clone)]
pub struct StoredNis(Arc<std::fs::File>);

impl PartialEq for StoredNis {
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.0, &other.0)
    }
}

/// Writes each iteration's NIS over the previous iteration's.
struct NisWriter {
    file: Arc<std::fs::File>,
    out: Option<std::io::BufWriter<std::fs::File>>,
    error: Option<std::io::Error>,
}

impl NisWriter {
    fn new() -> Result<Self, Error> {
        let file = tempfile::tempfile()
            .map_err(|e| Error::Failure(format!("a temporary file for the plots' NIS: {e}")))?;
        Ok(Self {
            file: Arc::new(file),
            out: None,
            error: None,
        })
    }

    /// Starts an iteration: its NIS go from the file's start (through a second handle of the
    /// same file).
    fn restart(&mut self) {
        self.finish_pass();
        let handle = self.file.try_clone().and_then(|mut f| {
            f.seek(SeekFrom::Start(0))?;
            Ok(f)
        });
        match handle {
            Ok(f) => self.out = Some(std::io::BufWriter::with_capacity(1 << 16, f)),
            Err(e) => {
                self.error.get_or_insert(e);
            }
        }
    }

    fn push(&mut self, nis: Option<f64>) {
        if let Some(w) = self.out.as_mut()
            && let Err(e) = w.write_all(&nis.unwrap_or(f64::NAN).to_le_bytes())
        {
            self.error.get_or_insert(e);
        }
    }

    fn finish_pass(&mut self) {
        if let Some(mut w) = self.out.take()
            && let Err(e) = w.flush()
        {
            self.error.get_or_insert(e);
        }
    }

    fn into_stored(mut self) -> Result<StoredNis, Error> {
        self.finish_pass();
        match self.error.take() {
            Some(e) => Err(Error::Failure(format!(
                "writing the plots' NIS to a temporary file: {e}"
            ))),
            None => Ok(StoredNis(self.file.clone())),
        }
    }
}

/// A clock offset whose σ exceeds this many times its σ with the biases known is reported as
/// not separable from them (its variance inflated a hundredfold by their uncertainty).
pub const INSEPARABLE_RATIO: f64 = 10.0;

impl ClockOffset {
    /// Whether the data cannot tell it from the biases: its σ over [`INSEPARABLE_RATIO`] times
    /// its σ with the biases known.
    pub fn inseparable(&self) -> bool {
        self.sigma_s > INSEPARABLE_RATIO * self.sigma_alone_s
    }

    /// Its key, `time_offset_N_s` ([`registration_estimators::clock_offset_key`]).
    pub fn key(&self) -> String {
        registration_estimators::clock_offset_key(self.radar)
    }
}

/// The plots of a recording for the joint smoother: the first pass streams the files, the
/// later ones their binary copy ([`recording::CachedPlots`]).
struct Plots<'a> {
    cfg: &'a Config,
    survey: &'a Survey,
    ui: &'a dyn Reporter,
    pass: usize,
    cached: recording::CachedPlots,
}

impl PlotSource for Plots<'_> {
    type Error = Error;
    fn replay(
        &mut self,
        visit: &mut dyn FnMut(&TimedPlot<'_>) -> Result<(), Error>,
    ) -> Result<(), Error> {
        self.pass += 1;
        let label = format!("estimating, pass {}", self.pass);
        let cfg = self.cfg;
        self.cached
            .for_each_plot(cfg, self.survey, self.ui, &label, |radar, l, velocity| {
                visit(&timed(cfg, radar, l, velocity))
            })
    }
}

/// A located plot of radar `radar` as the joint smoother's.
fn timed<'l>(cfg: &Config, radar: usize, l: &'l Located, velocity: Vector3<f64>) -> TimedPlot<'l> {
    TimedPlot {
        radar,
        time_s: l.plot.time_s,
        track: l.plot.track,
        observation: l.observation(cfg.radars[radar].noise),
        site_velocity_mps: velocity,
    }
}

/// The joint smoother of `cfg`'s model with `own`'s settings.
fn smoother(cfg: &Config, survey: &Survey, own: &OwnTiming) -> Result<JointSmoother, Error> {
    let centre = crate::estimate::fusion_centre(cfg, survey)?;
    Ok(JointSmoother {
        settings: JointSettings {
            process_noise: own.process_noise,
            clock_offsets: own.clock_offset_sigma_s,
            ..JointSettings::default()
        },
        ml: cfg.method == Method::Ml,
        ..JointSmoother::new(&cfg.model, &cfg.prior, cfg.radars.len(), centre)
    })
}

/// The estimate of `cfg`'s model from every plot of `survey` at its own time.
pub fn estimate(
    cfg: &Config,
    survey: &Survey,
    ui: &dyn Reporter,
    own: &OwnTiming,
) -> Result<Outcome, Error> {
    let radars = cfg.radars.len();
    let plots: u64 = survey.plots.iter().sum();
    let smoother = smoother(cfg, survey, own)?;
    let mut source = Plots {
        cfg,
        survey,
        ui,
        pass: 0,
        cached: recording::CachedPlots::new(),
    };
    // The fit of the last iteration's plots, at its constants (the biases taken as known).
    let mut fit = FitCounter::new(0);
    let mut stored = NisWriter::new()?;
    let mut run = |smoother: &JointSmoother| {
        smoother.estimate_observed(&mut source, &survey.track_plots, &mut |p| match p {
            Progress::Iteration(_) => {
                fit = FitCounter::new(plots - survey.track_plots.len() as u64);
                stored.restart();
            }
            Progress::Plot(nis) => {
                if let Some(v) = nis {
                    fit.add(v, 3);
                }
                stored.push(nis);
            }
        })
    };
    // Maximum likelihood has no solution where the plots leave a component undetermined, and
    // may not converge where they determine it weakly: MAP is then reported, and said so.
    let (solution, method) = match run(&smoother) {
        Err(Error::Estimator(
            e @ (FilterError::NotObservable(_) | FilterError::NotConverged { .. }),
        )) if smoother.ml => {
            ui.warn(&format!(
                "estimator \"ml\" failed ({e}); the joint smoother's MAP estimate (estimator = \
                 \"map\") is reported instead"
            ));
            let map = JointSmoother {
                ml: false,
                ..smoother.clone()
            };
            (run(&map), Method::Map)
        }
        r => (r, cfg.method.clone()),
    };
    let solution = solution.map_err(|e| match e {
        Error::Estimator(e) => {
            Error::Failure(format!("the joint smoother failed on {plots} plots: {e}"))
        }
        e => e,
    })?;
    let n = cfg.model.len();
    let estimates = Estimate::all_of(
        cfg.model.components(),
        &solution.state,
        &solution.covariance,
    );
    let clock_offsets = own.clock_offset_sigma_s.map(|prior_s| {
        let information = solution.covariance.clone().try_inverse();
        ClockOffsets {
            prior_s,
            estimates: (1..radars)
                .map(|radar| {
                    let k = n + radar - 1;
                    ClockOffset {
                        radar,
                        value_s: solution.state[k],
                        sigma_s: solution.covariance[(k, k)].max(0.0).sqrt(),
                        sigma_alone_s: information
                            .as_ref()
                            .map_or(f64::NAN, |i| 1.0 / i[(k, k)].max(0.0).sqrt()),
                    }
                })
                .collect(),
        }
    });
    for c in clock_offsets.iter().flat_map(|c| &c.estimates) {
        if c.inseparable() {
            ui.warn(&format!(
                "{} = {:.3} ± {:.3} s cannot be told apart from the biases: its σ would be \
                 {:.3} s were they known. One target on a straight course moves a radar's view \
                 of it by a constant when its clock is offset, which the radar's offsets absorb; \
                 targets on other courses (or turning) separate it",
                c.key(),
                c.value_s,
                c.sigma_s,
                c.sigma_alone_s
            ));
        }
    }
    // A batch estimate has no history: the solution from the first plot to the last.
    let span = survey
        .span_s
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |a, s| {
            (a.0.min(s.0), a.1.max(s.1))
        });
    let history = History {
        time_s: vec![span.0, span.1],
        values: estimates.iter().map(|e| vec![e.value; 2]).collect(),
        sigmas: estimates.iter().map(|e| vec![e.sigma; 2]).collect(),
        nis: Vec::new(),
    };
    let pb = solution.covariance.view((0, 0), (n, n)).into_owned();
    let information = match pb.try_inverse() {
        Some(i) => {
            let mut v = Vec::with_capacity(n * n);
            for r in 0..n {
                for c in 0..n {
                    // ML's covariance is the data's information alone.
                    let prior = if r == c && method != Method::Ml {
                        cfg.model.components()[r].prior_sigma(&cfg.prior).powi(-2)
                    } else {
                        0.0
                    };
                    v.push(i[(r, c)] - prior);
                }
            }
            v
        }
        None => vec![0.0; n * n],
    };
    let mut survey = survey.clone();
    survey.tracks = survey.track_plots.len();

    Ok(Outcome {
        survey,
        model: cfg.model.clone(),
        method,
        estimates,
        covariance: (0..n)
            .map(|i| (0..n).map(|j| solution.covariance[(i, j)]).collect())
            .collect(),
        state: solution.state[..n].to_vec(),
        mean_nis: solution.mean_nis,
        mean_nis_per_row: solution.mean_nis / 3.0,
        history,
        fit: fit.fit(),
        gate: OutlierGate::off(),
        rejected: Vec::new(),
        own_time: Some(OwnTimeResult {
            process_noise: own.process_noise,
            clock_offsets,
            plots_used: solution.updates,
            nis: stored.into_stored()?,
            plots: source.cached.clone(),
            iterations: solution.iterations,
            misfit: solution.misfit,
            misfit_plots: solution.misfit_updates,
            information,
        }),
    })
}

/// The header of `residuals.csv` with every plot at its own time.
pub const OWN_RESIDUALS_HEADER: &str = "plot,radar,line,time_s,track,nis,dof\n";

/// Calls `f(radar, plot, nis)` for every plot of `o`'s recording in time order, `nis` its NIS (3
/// degrees of freedom) in the smoother's last iteration: given its track's earlier plots at that
/// iteration's constants (within 10⁻² σ of the estimate), the biases and clock offsets taken as
/// known (the per-track filters of [`registration_estimators::TrackFits`], the terms of the
/// smoother's misfit); `None` for a track's first plot, which starts it.
pub fn for_each_fit(
    cfg: &Config,
    o: &Outcome,
    ui: &dyn Reporter,
    own: &OwnTimeResult,
    mut f: impl FnMut(usize, &Located, Option<f64>) -> Result<(), Error>,
) -> Result<(), Error> {
    let fail = |e: std::io::Error| Error::Failure(format!("reading the plots' NIS back: {e}"));
    let mut file = own.nis.0.try_clone().map_err(fail)?;
    file.seek(SeekFrom::Start(0)).map_err(fail)?;
    let mut stored = std::io::BufReader::with_capacity(1 << 16, file);
    own.plots
        .replay(cfg, &o.survey, ui, "writing residuals", |radar, l, _| {
            let mut bytes = [0u8; 8];
            stored.read_exact(&mut bytes).map_err(fail)?;
            let v = f64::from_le_bytes(bytes);
            f(radar, l, (!v.is_nan()).then_some(v))
        })
}

/// Writes `residuals.csv` with every plot at its own time: per plot in time order, its radar
/// (1..), its line in its file, time, track, NIS at the estimate ([`for_each_fit`]) and its
/// degrees of freedom (empty and 0 for a track's first plot); the NIS also go into `blocks` for
/// the figure.
pub fn write_residuals(
    cfg: &Config,
    o: &Outcome,
    ui: &dyn Reporter,
    path: &Path,
    blocks: &mut NisBlocks,
) -> Result<(), Error> {
    let own = o
        .own_time
        .as_ref()
        .expect("an estimate with timing = \"own\"");
    let file = std::fs::File::create(path).map_err(|e| Error::write(path, e))?;
    let mut w = std::io::BufWriter::with_capacity(1 << 17, file);
    let io = |e: std::io::Error| Error::write(path, e);
    w.write_all(OWN_RESIDUALS_HEADER.as_bytes()).map_err(io)?;
    let mut line = String::with_capacity(96);
    let mut k = 0u64;
    for_each_fit(cfg, o, ui, own, |radar, l, nis| {
        k += 1;
        if let Some(v) = nis {
            blocks.add(l.plot.time_s, v, 3);
        }
        line.clear();
        let _ = writeln!(
            line,
            "{k},{},{},{},{},{},{}",
            radar + 1,
            l.plot.line,
            toml_float(l.plot.time_s),
            l.plot.track,
            nis.map_or(String::new(), toml_float),
            if nis.is_some() { 3 } else { 0 }
        );
        w.write_all(line.as_bytes()).map_err(io)
    })?;
    w.flush().map_err(io)
}
