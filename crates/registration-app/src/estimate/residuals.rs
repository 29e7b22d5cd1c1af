//! `residuals.csv` (every pair's NIS and misfit) and the pairs the outlier gate rejected.

use super::Outcome;
use crate::config::Config;
use crate::error::Error;
use crate::recording::{self, Survey};
use crate::reporter::Reporter;
use crate::text::toml_float;
use registration_estimators::Rejection;
use registration_recording::{Event, NisBlocks};
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;

/// The header of `residuals.csv`.
pub const RESIDUALS_HEADER: &str = "pair,time_s,track,nis,misfit,dof,rejected\n";

/// Writes `residuals.csv`: per pair of the recording, its NIS in the last pass (empty for a
/// rejected pair), its misfit at the final estimate (the gate's statistic; empty where the exact
/// model cannot predict it) with its degrees of freedom, and whether the gate rejected it.
/// Writes `residuals.csv`, and returns the last pass's NIS in blocks for the figure (at most
/// [`NIS_FIGURE_POINTS`] blocks, rejected pairs left out).
pub(super) fn write_residuals(
    cfg: &Config,
    o: &Outcome,
    ui: &dyn Reporter,
    path: &Path,
) -> Result<NisBlocks, Error> {
    let mut blocks = NisBlocks::new(o.history.nis.len() as u64, NIS_FIGURE_POINTS);
    if let Some(own) = &o.own_time {
        let mut blocks = NisBlocks::new(own.plots_used as u64, NIS_FIGURE_POINTS);
        crate::own_time::write_residuals(cfg, o, ui, path, &mut blocks)?;
        return Ok(blocks);
    }
    let file = std::fs::File::create(path).map_err(|e| Error::write(path, e))?;
    let mut w = std::io::BufWriter::with_capacity(1 << 17, file);
    let io = |e: std::io::Error| Error::write(path, e);
    w.write_all(RESIDUALS_HEADER.as_bytes()).map_err(io)?;
    let at = registration_estimators::MisfitModel::new(&o.model, &o.state, cfg.radars.len())
        .map_err(|e| Error::Failure(format!("the estimate cannot be evaluated: {e}")))?;
    let mut rejected = o.rejected.iter().map(|r| r.rejection.epoch).peekable();
    let mut used = 0usize;
    let mut line = String::with_capacity(128);
    recording::for_each_epoch(cfg, &o.survey, ui, "writing residuals", |k, event| {
        let Event::Epoch { epoch, .. } = event else {
            return Ok(());
        };
        let is_rejected = rejected.next_if(|&r| r as u64 == k).is_some();
        let nis = if is_rejected {
            String::new()
        } else {
            used += 1;
            o.history
                .nis
                .get(used - 1)
                .filter(|v| v.is_finite())
                .map_or(String::new(), |v| toml_float(*v))
        };
        if !is_rejected && let Some(v) = o.history.nis.get(used - 1) {
            blocks.add(epoch.time_s, *v, 3 * (epoch.sightings.len() - 1));
        }
        let m = at.misfit(epoch)?;
        line.clear();
        let _ = writeln!(
            line,
            "{},{},{},{nis},{},{},{}",
            k + 1,
            toml_float(epoch.time_s),
            epoch.track,
            m.map_or(String::new(), |m| toml_float(m.chi2)),
            3 * (epoch.sightings.len() - 1),
            u8::from(is_rejected)
        );
        w.write_all(line.as_bytes()).map_err(io)
    })?;
    w.flush().map_err(io)?;
    Ok(blocks)
}

/// At most this many NIS points in the figure (blocks of consecutive pairs).
const NIS_FIGURE_POINTS: u64 = 400;

/// A pair the outlier gate left out.
#[derive(Debug, Clone, PartialEq)]
pub struct RejectedPair {
    /// The pair's time (its first plot's), seconds.
    pub time_s: f64,
    /// Its track.
    pub track: u32,
    /// Its plots: radar index and line in that radar's plot file.
    pub plots: Vec<(usize, u64)>,
    /// What the gate found.
    pub rejection: Rejection,
}

/// The rejected pairs with their plots' lines (one more grouping pass, only if there are any).
pub(super) fn rejected_pairs(
    cfg: &Config,
    survey: &Survey,
    ui: &dyn Reporter,
    rejected: &[Rejection],
) -> Result<Vec<RejectedPair>, Error> {
    let mut out = Vec::with_capacity(rejected.len());
    if rejected.is_empty() {
        return Ok(out);
    }
    let mut next = rejected.iter().peekable();
    recording::for_each_epoch(cfg, survey, ui, "listing rejected pairs", |k, event| {
        if let Event::Epoch { epoch, plots } = event
            && let Some(r) = next.next_if(|r| r.epoch as u64 == k)
        {
            out.push(RejectedPair {
                time_s: epoch.time_s,
                track: epoch.track,
                plots: plots.iter().map(|(i, p)| (*i, p.plot.line)).collect(),
                rejection: *r,
            });
        }
        Ok(())
    })?;
    Ok(out)
}
