//! `estimate --compare`: every candidate model (`registration_recording::advice`) estimated on
//! the recording with the configured estimator and gate, scored, and a recommendation.

use crate::config::{Config, DEFAULT_PRIOR_CLOCK_OFFSET_S, OwnTiming, Timing};
use crate::error::Error;
use crate::estimate::{self, Outcome};
use crate::recording::{self, Survey};
use crate::reporter::Reporter;
use crate::text::toml_float;
use registration_estimators::{Gramian, Linearisation, MisfitModel, Observation};
use registration_recording::{Event, ModelScore, candidate_models, recommend};
use std::fmt::Write as _;

/// What `--compare` found.
#[derive(Debug, Clone)]
pub struct Comparison {
    /// One score per candidate model.
    pub scores: Vec<ModelScore>,
    /// The recommended model's index and the reason.
    pub recommendation: Option<(usize, String)>,
    /// Whether every plot was at its own time (the misfit is then the joint smoother's).
    pub own_time: bool,
}

/// Estimates every candidate model and scores it (one more pass over the recording for the
/// misfits and the Gramians of all of them at once); `configured` is the estimate of the
/// configured model, reused where that model is a candidate.
pub fn compare(
    cfg: &Config,
    survey: &Survey,
    ui: &dyn Reporter,
    configured: &Outcome,
) -> Result<Comparison, Error> {
    if let Timing::Own(own) = &cfg.timing {
        return compare_own(cfg, survey, own, configured);
    }
    let radars = cfg.radars.len();
    let models = candidate_models(radars);
    let mut outcomes: Vec<Result<Outcome, String>> = Vec::new();
    for m in &models {
        if m.components() == cfg.model.components() {
            outcomes.push(Ok(configured.clone()));
            continue;
        }
        let mut c = cfg.clone();
        c.model = m.clone();
        outcomes.push(
            estimate::estimate(&c, survey, &crate::reporter::Quiet).map_err(|e| e.to_string()),
        );
    }
    let at: Vec<Option<MisfitModel>> = models
        .iter()
        .zip(&outcomes)
        .map(|(m, o)| {
            o.as_ref()
                .ok()
                .and_then(|o| MisfitModel::new(m, &o.state, radars).ok())
        })
        .collect();
    let rejected: Vec<std::collections::HashSet<usize>> = outcomes
        .iter()
        .map(|o| {
            o.as_ref()
                .map(|o| o.rejected.iter().map(|r| r.rejection.epoch).collect())
                .unwrap_or_default()
        })
        .collect();
    let mut sums = vec![(0.0f64, 0u64); models.len()];
    let mut gramians: Vec<Gramian> = models.iter().map(|m| Gramian::new(m, true)).collect();
    let fail = |e: registration_estimators::FilterError| Error::Failure(format!("compare: {e}"));
    recording::for_each_epoch(cfg, survey, ui, "comparing models", |k, event| {
        let Event::Epoch { epoch, .. } = event else {
            return Ok(());
        };
        let obs = Observation::linearise(epoch, &Linearisation::Measured, &[]).map_err(fail)?;
        for g in gramians.iter_mut() {
            g.add_observation(&obs).map_err(fail)?;
        }
        if rejected.iter().any(|r| r.contains(&(k as usize))) {
            return Ok(());
        }
        for (s, a) in sums.iter_mut().zip(&at) {
            if let Some(m) = a.as_ref().and_then(|a| a.misfit(epoch).ok().flatten()) {
                s.0 += m.chi2;
                s.1 += m.dof as u64;
            }
        }
        Ok(())
    })?;
    let mut scores = Vec::new();
    for (((m, o), (misfit, rows)), g) in models.iter().zip(&outcomes).zip(sums).zip(&gramians) {
        let null_directions = g
            .report()
            .map(|r| r.null_space.iter().map(|d| d.label.clone()).collect())
            .map_err(fail)?;
        scores.push(match o {
            Ok(o) => ModelScore {
                occam: occam(m, o, &cfg.prior),
                name: m.name().to_string(),
                components: m.len(),
                misfit,
                rows,
                fit_good: o.fit.good(),
                mean_nis_per_row: o.mean_nis_per_row,
                rejected: o.rejected.len(),
                null_directions,
                failed: None,
            },
            Err(e) => ModelScore::failed(m.name(), m.len(), null_directions, e.clone()),
        });
    }
    let recommendation = recommend(&scores);
    Ok(Comparison {
        scores,
        recommendation,
        own_time: false,
    })
}

/// The suffix of a candidate model's name with the clock offsets of radars 2.. estimated too.
pub const WITH_CLOCKS: &str = "+clocks";

/// `--compare` with every plot at its own time: each candidate model without and with the
/// clock offsets of radars 2.. (named with [`WITH_CLOCKS`]), through the joint smoother. The
/// misfit is the smoother's (the plots' `−2 log L` at the estimate, the trajectories eliminated
/// with their dynamics; 3 rows per plot); a model's observability is that of the information
/// its plots add to the prior (`P_b⁻¹ − P₀⁻¹`), and a clock offset the data cannot tell from
/// the biases ([`crate::own_time::ClockOffset::inseparable`]) counts as not separable.
fn compare_own(
    cfg: &Config,
    survey: &Survey,
    own: &OwnTiming,
    configured: &Outcome,
) -> Result<Comparison, Error> {
    let radars = cfg.radars.len();
    let sigma_s = own
        .clock_offset_sigma_s
        .unwrap_or(DEFAULT_PRIOR_CLOCK_OFFSET_S);
    let fail = |e: registration_estimators::FilterError| Error::Failure(format!("compare: {e}"));
    let mut scores = Vec::new();
    for m in candidate_models(radars) {
        for clocks in [false, true] {
            let variant = OwnTiming {
                clock_offset_sigma_s: clocks.then_some(sigma_s),
                ..*own
            };
            let name = format!("{}{}", m.name(), if clocks { WITH_CLOCKS } else { "" });
            let components = m.len() + if clocks { radars - 1 } else { 0 };
            let outcome = if m.components() == cfg.model.components() && variant == *own {
                Ok(configured.clone())
            } else {
                let mut c = cfg.clone();
                c.model = m.clone();
                c.timing = Timing::Own(variant);
                estimate::estimate(&c, survey, &crate::reporter::Quiet)
            };
            let o = match outcome {
                Ok(o) => o,
                Err(e) => {
                    scores.push(ModelScore::failed(
                        &name,
                        components,
                        Vec::new(),
                        e.to_string(),
                    ));
                    continue;
                }
            };
            let t = o
                .own_time
                .as_ref()
                .expect("an estimate with timing = \"own\"");
            let mut null_directions: Vec<String> = Gramian::from_information(&m, &t.information)
                .and_then(|g| g.report())
                .map_err(fail)?
                .null_space
                .into_iter()
                .map(|d| d.label)
                .collect();
            let mut occam = occam(&m, &o, &cfg.prior);
            for c in t.clock_offsets.iter().flat_map(|c| &c.estimates) {
                if c.inseparable() {
                    null_directions.push(format!("{} from the biases", c.key()));
                }
                occam += (c.value_s / sigma_s).powi(2) + 2.0 * (sigma_s / c.sigma_s).ln();
            }
            scores.push(ModelScore {
                name,
                components,
                misfit: t.misfit,
                rows: 3 * t.misfit_plots as u64,
                fit_good: o.fit.good(),
                mean_nis_per_row: o.mean_nis_per_row,
                rejected: 0,
                null_directions,
                failed: None,
                occam,
            });
        }
    }
    let recommendation = recommend(&scores);
    Ok(Comparison {
        scores,
        recommendation,
        own_time: true,
    })
}

/// `b̂ᵀP₀⁻¹b̂ + ln det P₀ − ln det P` of an estimate (see [`ModelScore::occam`]).
fn occam(
    m: &registration_estimators::BiasModel,
    o: &Outcome,
    prior: &registration_estimators::PriorSigmas,
) -> f64 {
    let n = m.len();
    let p = nalgebra::DMatrix::from_fn(n, n, |i, j| o.covariance[i][j]);
    let Some(ch) = p.cholesky() else {
        return f64::NAN;
    };
    let log_det_p: f64 = ch.l().diagonal().iter().map(|d| 2.0 * d.ln()).sum();
    let mut s = -log_det_p;
    for (c, x) in m.components().iter().zip(&o.state) {
        let sd = c.prior_sigma(prior);
        s += (x / sd).powi(2) + 2.0 * sd.ln();
    }
    s
}

/// The comparison as a table for the terminal.
pub fn text(c: &Comparison) -> String {
    let mut s = String::from(if c.own_time {
        "\nmodels compared (every plot at its own time, the joint smoother on each, without and \
         with the clock offsets; misfit: the plots' −2 log L at the estimate, the targets' \
         trajectories eliminated):\n"
    } else {
        "\nmodels compared (the configured estimator and gate on each; misfit over the pairs no \
         model rejected):\n"
    });
    let _ = writeln!(
        s,
        "  {:<14} {:>10} {:>12} {:>10} {:>10} {:>5} {:>9} {:>9}  observability",
        "model", "components", "misfit", "BIC", "evidence", "fit", "NIS/meas", "rejected"
    );
    for m in &c.scores {
        let obs = if m.null_directions.is_empty() {
            "all components".to_string()
        } else {
            format!("cannot separate {}", m.null_directions.join(", "))
        };
        match &m.failed {
            Some(e) => {
                let _ = writeln!(s, "  {:<14} {:>10}  failed: {e}", m.name, m.components);
            }
            None => {
                let _ = writeln!(
                    s,
                    "  {:<14} {:>10} {:>12.1} {:>10.1} {:>10.1} {:>5} {:>9.3} {:>9}  {obs}",
                    m.name,
                    m.components,
                    m.misfit,
                    m.bic(),
                    m.evidence(),
                    if m.fit_good { "good" } else { "poor" },
                    m.mean_nis_per_row,
                    m.rejected
                );
            }
        }
    }
    match &c.recommendation {
        Some((_, why)) => {
            let _ = writeln!(s, "recommended: {why}");
        }
        None => s.push_str("recommended: none (no candidate model is observable here)\n"),
    }
    s
}

/// The comparison as `models.csv`.
pub fn csv(c: &Comparison) -> String {
    let mut s = String::from(
        "model,components,misfit,rows,bic,fit,mean_nis_per_measurement,rejected_pairs,\
         null_directions,recommended,failed\n",
    );
    for (i, m) in c.scores.iter().enumerate() {
        let quote = |t: &str| format!("\"{}\"", t.replace('"', "\"\""));
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{}",
            m.name,
            m.components,
            toml_float(m.misfit),
            m.rows,
            toml_float(m.bic()),
            if m.fit_good { "good" } else { "poor" },
            toml_float(m.mean_nis_per_row),
            m.rejected,
            quote(&m.null_directions.join("; ")),
            u8::from(c.recommendation.as_ref().is_some_and(|r| r.0 == i)),
            quote(m.failed.as_deref().unwrap_or(""))
        );
    }
    s
}
