//! `estimate` with `timing = "own"`: every plot at its own time, through the joint smoother
//! ([`registration_estimators::JointSmoother`]: batch MAP over the biases and every track's
//! trajectory, constant velocity with white-noise acceleration, in the fusion centre's frame).
//!
//! The plots of every radar are read into memory with their radar's frame at the plot's time
//! (its navigation interpolated there, as for pairs) and the radar's velocity from the frames of
//! its neighbouring plots; they are used in time order. No plots are paired, so the outlier gate
//! does not apply. With `clock_offsets = true` the clock offsets of radars 2.. are estimated too
//! (radar 1's clock is the reference, the navigation's time).

use crate::config::{EstimateConfig, OwnTiming};
use crate::error::Error;
use crate::estimate::Outcome;
use crate::recording::{self, Survey};
use crate::text::toml_float;
use crate::ui::Ui;
use nalgebra::Vector3;
use registration_estimators::{
    Estimate, JointSettings, JointSmoother, Method, OutlierGate, TimedPlot,
};
use registration_recording::{FitCounter, History, Located, NisBlocks};
use std::fmt::Write as _;

/// What the estimate with every plot at its own time adds to an [`Outcome`].
#[derive(Debug, Clone, PartialEq)]
pub struct OwnTimeResult {
    /// The targets' process noise used (m²/s³ per axis).
    pub process_noise: [f64; 3],
    /// The clock offsets, if estimated.
    pub clock_offsets: Option<ClockOffsets>,
    /// Every plot in time order: its radar (index), line, time, track and NIS in the last
    /// iteration (`None` for a track's first plot, which starts the track).
    pub plots: Vec<PlotResidual>,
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

/// A clock offset whose σ exceeds this many times its σ with the biases known is reported as
/// not separable from them (its variance inflated a hundredfold by their uncertainty).
pub const INSEPARABLE_RATIO: f64 = 10.0;

impl ClockOffset {
    /// Whether the data cannot tell it from the biases: its σ over [`INSEPARABLE_RATIO`] times
    /// its σ with the biases known.
    pub fn inseparable(&self) -> bool {
        self.sigma_s > INSEPARABLE_RATIO * self.sigma_alone_s
    }

    /// Its key, `time_offset_N_s`.
    pub fn key(&self) -> String {
        format!("time_offset_{}_s", self.radar + 1)
    }
}

/// One plot's NIS in the joint smoother's last iteration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlotResidual {
    /// Its radar (0 for radar 1).
    pub radar: usize,
    /// Its line in the plot file.
    pub line: u64,
    /// Its time, seconds.
    pub time_s: f64,
    /// Its track.
    pub track: u32,
    /// Its NIS (3 degrees of freedom), `None` for a track's first plot.
    pub nis: Option<f64>,
}

/// Every located plot of every radar, in time order (radar order at one time), with its
/// radar's velocity in its frame (m/s; from the frames of the radar's neighbouring plots).
fn read_all(survey: &Survey) -> Result<Vec<(usize, Located, Vector3<f64>)>, Error> {
    let mut all = Vec::new();
    for radar in 0..survey.plots.len() {
        let mut next = recording::located_plots(survey, radar)?;
        let mut mine: Vec<Located> = Vec::new();
        while let Some(l) = next()? {
            mine.push(l);
        }
        let n = mine.len();
        for k in 0..n {
            let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
            let dt = mine[b].plot.time_s - mine[a].plot.time_s;
            let velocity = if dt > 0.0 {
                let d = mine[b].frame.origin_ecef().vector() - mine[a].frame.origin_ecef().vector();
                mine[k].frame.enu_to_ecef_rotation().transpose() * (d / dt)
            } else {
                Vector3::zeros()
            };
            all.push((radar, mine[k], velocity));
        }
    }
    all.sort_by(|x, y| {
        x.1.plot
            .time_s
            .total_cmp(&y.1.plot.time_s)
            .then(x.0.cmp(&y.0))
    });
    Ok(all)
}

/// The estimate of `cfg`'s model from every plot of `survey` at its own time.
pub fn estimate(
    cfg: &EstimateConfig,
    survey: &Survey,
    ui: &Ui,
    own: &OwnTiming,
) -> Result<Outcome, Error> {
    let radars = cfg.radars.len();
    let all = read_all(survey)?;
    let plots: Vec<TimedPlot<'_>> = all
        .iter()
        .map(|(radar, l, velocity)| TimedPlot {
            radar: *radar,
            time_s: l.plot.time_s,
            track: l.plot.track,
            observation: l.observation(cfg.radars[*radar].noise),
            site_velocity_mps: *velocity,
        })
        .collect();
    let centre = crate::estimate::fusion_centre(cfg, survey)?;
    let smoother = JointSmoother {
        settings: JointSettings {
            process_noise: own.process_noise,
            clock_offsets: own.clock_offset_sigma_s,
            ..JointSettings::default()
        },
        ..JointSmoother::new(&cfg.model, &cfg.prior, radars, centre)
    };
    let solution = smoother.estimate(&plots).map_err(|e| {
        Error::Failure(format!(
            "the joint smoother failed on {} plots: {e}",
            plots.len()
        ))
    })?;
    let n = cfg.model.len();
    let estimates = Estimate::all_of(
        cfg.model.components(),
        &solution.state,
        &solution.covariance,
    );
    let mut fit = FitCounter::new(solution.updates as u64);
    let mut residuals = Vec::with_capacity(plots.len());
    for ((radar, l, _), u) in all.iter().zip(&solution.plots) {
        let nis = (u.rows > 0).then_some(u.nis);
        if let Some(v) = nis {
            fit.add(v, u.rows);
        }
        residuals.push(PlotResidual {
            radar: *radar,
            line: l.plot.line,
            time_s: l.plot.time_s,
            track: l.plot.track,
            nis,
        });
    }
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
    let span = (
        plots.first().map_or(0.0, |p| p.time_s),
        plots.last().map_or(0.0, |p| p.time_s),
    );
    let history = History {
        time_s: vec![span.0, span.1],
        values: estimates.iter().map(|e| vec![e.value; 2]).collect(),
        sigmas: estimates.iter().map(|e| vec![e.sigma; 2]).collect(),
        nis: solution
            .plots
            .iter()
            .filter(|u| u.rows > 0)
            .map(|u| u.nis)
            .collect(),
    };
    let pb = solution.covariance.view((0, 0), (n, n)).into_owned();
    let information = match pb.try_inverse() {
        Some(i) => {
            let mut v = Vec::with_capacity(n * n);
            for r in 0..n {
                for c in 0..n {
                    let prior = if r == c {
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
    let mut tracks: Vec<u32> = all.iter().map(|(_, l, _)| l.plot.track).collect();
    tracks.sort_unstable();
    tracks.dedup();
    survey.tracks = tracks.len();
    Ok(Outcome {
        survey,
        model: cfg.model.clone(),
        method: Method::Map,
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
            plots: residuals,
            iterations: solution.iterations,
            misfit: solution.misfit,
            misfit_plots: solution.misfit_updates,
            information,
        }),
    })
}

/// The header of `residuals.csv` with every plot at its own time.
pub const OWN_RESIDUALS_HEADER: &str = "plot,radar,line,time_s,track,nis,dof\n";

/// `residuals.csv` with every plot at its own time: per plot in time order, its radar (1..), its line
/// in its file, time, track, NIS in the smoother's last iteration and its degrees of freedom
/// (empty and 0 for a track's first plot); the NIS also go into `blocks` for the figure.
pub fn residuals_csv(own: &OwnTimeResult, blocks: &mut NisBlocks) -> String {
    let mut s = String::with_capacity(64 * (own.plots.len() + 1));
    s.push_str(OWN_RESIDUALS_HEADER);
    for (k, p) in own.plots.iter().enumerate() {
        if let Some(v) = p.nis {
            blocks.add(p.time_s, v, 3);
        }
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{}",
            k + 1,
            p.radar + 1,
            p.line,
            toml_float(p.time_s),
            p.track,
            p.nis.map_or(String::new(), toml_float),
            if p.nis.is_some() { 3 } else { 0 }
        );
    }
    s
}
