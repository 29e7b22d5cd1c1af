//! `observability`: what the recording's geometry lets the configured model separate.
//!
//! The Fisher-information Gramian `Σ H_kᵀ R_k⁻¹ H_k` of the configured model over every pair
//! ([`registration_estimators::Gramian`], weighted, with the first pair count at which it is
//! positive definite), its rank, condition number, eigenvalues and named null directions; then the
//! weakest observable directions by name, and each component's expected 1σ after all pairs
//! (`(P₀⁻¹ + Σ HᵀR⁻¹H)⁻¹`, the first-order covariance the filter will reach), next to its prior 1σ.

use crate::config::{Config, OwnTiming, Timing};
use crate::error::Error;
use crate::recording::{self, Survey};
use crate::reporter::Reporter;
use nalgebra::{DMatrix, SymmetricEigen};
use registration_estimators::{
    Component, Gramian, Linearisation, ObservabilityReport, Observation, Unit,
};
use registration_recording::Event;
use std::fmt::Write as _;
use std::path::Path;

/// The rank is tracked (one eigen-decomposition per pair until full rank) over at most this many
/// pairs; generic geometry is full rank after three or four.
pub const TRACK_PAIRS: u64 = 1000;

/// Everything `observability` computed.
#[derive(Debug, Clone)]
pub struct Observability {
    /// The validation pass's counts.
    pub survey: Survey,
    /// The Gramian report over all pairs.
    pub report: ObservabilityReport,
    /// First pair count with a positive definite Gramian (within [`TRACK_PAIRS`]).
    pub first_full_rank_at: Option<usize>,
    /// The raw weighted Gramian (internal units), row-major.
    pub gramian: Vec<f64>,
    /// Expected 1σ per component after all pairs (display units).
    pub expected_sigma: Vec<f64>,
    /// Prior 1σ per component (display units).
    pub prior_sigma: Vec<f64>,
    /// The least determined observable combinations: posterior/prior 1σ ratio and combination
    /// (components in units of their prior 1σ).
    pub weakest: Vec<(f64, String)>,
    /// With `timing = "own"`: the plots used (no pairs; the information is the joint smoother's).
    pub own_time_plots: Option<usize>,
}

/// Runs `observability --config CONFIG`.
pub fn run(config: &Path, ui: &dyn Reporter) -> Result<(Config, Observability), Error> {
    let cfg = Config::from_file(config)?;
    let survey = recording::survey(&cfg, ui)?;
    let o = observe(&cfg, survey, ui)?;
    Ok((cfg, o))
}

/// The observability of `cfg`'s model over a surveyed recording.
pub fn observe(cfg: &Config, survey: Survey, ui: &dyn Reporter) -> Result<Observability, Error> {
    if let Timing::Own(own) = &cfg.timing {
        return observe_own(cfg, &survey, own);
    }
    let fail = |e: registration_estimators::FilterError| Error::Failure(format!("Gramian: {e}"));
    let mut all = Gramian::new(&cfg.model, true);
    let mut early = Gramian::new(&cfg.model, true).tracking_rank();
    recording::for_each_epoch(cfg, &survey, ui, "gramian", |k, event| {
        let Event::Epoch { epoch, .. } = event else {
            return Ok(());
        };
        let obs = Observation::linearise(epoch, &Linearisation::Measured, &[]).map_err(fail)?;
        all.add_observation(&obs).map_err(fail)?;
        if k < TRACK_PAIRS {
            early.add_observation(&obs).map_err(fail)?;
        }
        Ok(())
    })?;
    let report = all.report().map_err(fail)?;
    let first_full_rank_at = early.report().map_err(fail)?.first_full_rank_at;
    let comps = cfg.model.components().to_vec();
    let n = comps.len();
    let m = DMatrix::from_row_slice(n, n, all.matrix());
    let prior: Vec<f64> = comps.iter().map(|c| c.prior_sigma(&cfg.prior)).collect();
    let mut info = m.clone();
    for (i, p) in prior.iter().enumerate() {
        info[(i, i)] += 1.0 / (p * p);
    }
    let expected_sigma = match info.cholesky() {
        Some(ch) => {
            let cov = ch.inverse();
            (0..n)
                .map(|i| comps[i].unit().display(cov[(i, i)].max(0.0).sqrt()))
                .collect()
        }
        None => vec![f64::NAN; n],
    };
    Ok(assembled(
        cfg,
        survey,
        report,
        first_full_rank_at,
        all.matrix().to_vec(),
        expected_sigma,
        None,
    ))
}

/// The [`Observability`] of a Gramian (`gramian`, internal units, row-major) and its report:
/// with the prior's 1σ and the weakest directions.
fn assembled(
    cfg: &Config,
    survey: Survey,
    report: ObservabilityReport,
    first_full_rank_at: Option<usize>,
    gramian: Vec<f64>,
    expected_sigma: Vec<f64>,
    own_time_plots: Option<usize>,
) -> Observability {
    let comps = cfg.model.components();
    let n = comps.len();
    let prior: Vec<f64> = comps.iter().map(|c| c.prior_sigma(&cfg.prior)).collect();
    let m = DMatrix::from_row_slice(n, n, &gramian);
    let weakest = weakest_directions(&m, &prior, comps, report.rank, 3);
    Observability {
        survey,
        report,
        first_full_rank_at,
        gramian,
        expected_sigma,
        prior_sigma: comps
            .iter()
            .zip(&prior)
            .map(|(c, p)| c.unit().display(*p))
            .collect(),
        weakest,
        own_time_plots,
    }
}

/// With every plot at its own time there are no pairs to linearise alone: the plots'
/// information is that of the joint smoother's estimate, `P_b⁻¹ − P₀⁻¹` linearised at its
/// solution (the clock offsets marginalised when estimated), and the expected 1σ are the
/// estimate's.
fn observe_own(cfg: &Config, survey: &Survey, own: &OwnTiming) -> Result<Observability, Error> {
    let fail = |e: registration_estimators::FilterError| Error::Failure(format!("Gramian: {e}"));
    let o = crate::own_time::estimate(cfg, survey, &crate::reporter::Quiet, own)?;
    let t = o
        .own_time
        .as_ref()
        .expect("an estimate with timing = \"own\"");
    let report = Gramian::from_information(&cfg.model, &t.information)
        .and_then(|g| g.report())
        .map_err(fail)?;
    let expected_sigma = o.estimates.iter().map(|e| e.sigma).collect();
    let plots = o.survey.plots.iter().sum::<u64>() as usize;
    let information = t.information.clone();
    Ok(assembled(
        cfg,
        o.survey,
        report,
        None,
        information,
        expected_sigma,
        Some(plots),
    ))
}

/// The `count` least determined combinations among the observable ones. Each component is
/// measured in units of its prior 1σ, so that the Gramian `G = Σₚ M Σₚ` is unit-free; along an
/// eigenvector of `G` with eigenvalue `g` the data shrink the prior 1σ by `1/√(1 + g)`. Returned:
/// that ratio (1 = the data say nothing) and the combination, in prior-σ units.
fn weakest_directions(
    m: &DMatrix<f64>,
    prior: &[f64],
    comps: &[Component],
    rank: usize,
    count: usize,
) -> Vec<(f64, String)> {
    let n = comps.len();
    let g = DMatrix::from_fn(n, n, |i, j| m[(i, j)] * prior[i] * prior[j]);
    let eig = SymmetricEigen::new(g);
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
    order
        .into_iter()
        .skip(n - rank)
        .take(count.min(rank))
        .map(|j| {
            let v: Vec<f64> = (0..n).map(|i| eig.eigenvectors[(i, j)]).collect();
            let ratio = 1.0 / (1.0 + eig.eigenvalues[j].max(0.0)).sqrt();
            (ratio, combination(comps, &v, 0.1))
        })
        .collect()
}

/// `v` as `c₁·name₁ + c₂·name₂ …`, largest coefficient 1, those below `cut` left out.
fn combination(comps: &[Component], v: &[f64], cut: f64) -> String {
    let big = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let lead = v
        .iter()
        .copied()
        .find(|x| x.abs() >= cut * big)
        .unwrap_or(1.0);
    let sign = if lead < 0.0 { -1.0 } else { 1.0 };
    let mut s = String::new();
    for (c, x) in comps.iter().zip(v) {
        let x = sign * x / big;
        if x.abs() < cut {
            continue;
        }
        if s.is_empty() {
            if x < 0.0 {
                s.push('−');
            }
        } else {
            s.push_str(if x < 0.0 { " − " } else { " + " });
        }
        if (x.abs() - 1.0).abs() > 5e-3 {
            let _ = write!(s, "{:.2}·", x.abs());
        }
        let sym = c.symbol();
        if sym.contains('−') && (x.abs() - 1.0).abs() > 5e-3 {
            let _ = write!(s, "({sym})");
        } else {
            s.push_str(&sym);
        }
    }
    s
}

fn unit(c: &Component) -> &'static str {
    match c.unit() {
        Unit::Metres => " m",
        Unit::Dimensionless => "",
        Unit::Degrees => "°",
    }
}

/// The report as readable text.
pub fn text(cfg: &Config, o: &Observability) -> String {
    let r = &o.report;
    let n = r.components.len();
    let mut s = String::new();
    if let Some(plots) = o.own_time_plots {
        let _ = writeln!(
            s,
            "Observability of model `{}` ({n} components) over {plots} plots at their own times \
             of {}",
            r.model, cfg.file
        );
        let _ = writeln!(
            s,
            "timing = \"own\": the information the plots add to the prior, P⁻¹ − P₀⁻¹, of the \
             joint smoother's estimate (linearised at its solution, the targets' trajectories \
             eliminated), Jacobi-scaled to unit diagonal.\n"
        );
    } else {
        let _ = writeln!(
            s,
            "Observability of model `{}` ({n} components) over {} plot pairs of {}",
            r.model, r.measurements, cfg.file
        );
        let _ = writeln!(
            s,
            "Gramian Σ Hᵀ R⁻¹ H (Fisher information: each pair weighted by its noise), Jacobi-scaled to unit diagonal.\n"
        );
    }
    let full = match o.first_full_rank_at {
        Some(k) => format!("; positive definite from {k} pairs on"),
        None if r.is_full_rank() && o.own_time_plots.is_none() => {
            format!("; not yet positive definite after {TRACK_PAIRS} pairs")
        }
        None => String::new(),
    };
    let _ = writeln!(
        s,
        "rank: {} of {n} (eigenvalues below {:e} × the largest count as zero){full}",
        r.rank, r.tolerance
    );
    let _ = writeln!(s, "condition number: {:.3e}", r.condition_number);
    let eig: Vec<String> = r.eigenvalues.iter().map(|l| format!("{l:.3e}")).collect();
    let _ = writeln!(s, "eigenvalues (ascending): {}\n", eig.join("  "));
    if r.null_space.is_empty() {
        let _ = writeln!(
            s,
            "null directions: none — the data can separate every component of the model."
        );
    } else {
        let _ = writeln!(
            s,
            "null directions — combinations the data CANNOT separate (moving the biases along one changes no measurement):"
        );
        for d in &r.null_space {
            let _ = writeln!(s, "  {}", d.label);
        }
        let _ = writeln!(
            s,
            "  Only the combinations orthogonal to these are determined; a model that merges them (e.g. `obem`, `merged`) is observable."
        );
    }
    if !o.weakest.is_empty() {
        let _ = writeln!(
            s,
            "\nleast determined combinations (each component in units of its prior 1σ; the ratio is the\n\
             1σ along the combination after all pairs over its prior 1σ, 1 = the data say nothing):"
        );
        for (l, d) in &o.weakest {
            let _ = writeln!(s, "  {l:.3}: {d}");
        }
    }
    let _ = writeln!(
        s,
        "\nexpected 1σ after all pairs (prior and data, first order) — what `estimate` will report:"
    );
    let _ = writeln!(
        s,
        "  {:<10} {:<26} {:>14} {:>14}  determined by",
        "component", "key", "prior 1σ", "expected 1σ"
    );
    for (i, c) in r.components.iter().enumerate() {
        let (p, e) = (o.prior_sigma[i], o.expected_sigma[i]);
        let ratio = e / p;
        let by = if ratio < 0.1 {
            "the data"
        } else if ratio < 0.7 {
            "data and prior"
        } else {
            "mostly the prior"
        };
        let u = unit(c);
        let _ = writeln!(
            s,
            "  {:<10} {:<26} {:>13} {:>14}  {by}",
            c.symbol(),
            c.key(),
            format!("{}{u}", sig(p)),
            format!("{}{u}", sig(e)),
        );
    }
    s
}

fn sig(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let digits = (3 - 1 - x.abs().log10().floor() as i32).max(0) as usize;
    format!("{x:.digits$}")
}

#[cfg(test)]
mod tests {
    use super::*;
    use registration_estimators::ComponentKind as K;

    #[test]
    fn combinations_read_well() {
        let c = [
            Component::new(K::Pitch, 0),
            Component::new(K::Roll, 0),
            Component::new(K::Pitch, 1),
        ];
        assert_eq!(
            combination(&c, &[-1.0, 0.001, -0.5], 0.05),
            "Δη1 + 0.50·Δη2"
        );
        assert_eq!(combination(&c, &[0.5, -1.0, 0.0], 0.05), "0.50·Δη1 − Δψ1");
        let m = [
            Component::new(K::AzimuthMinusYaw, 0),
            Component::new(K::Roll, 1),
        ];
        assert_eq!(combination(&m, &[0.5, 1.0], 0.05), "0.50·(Δθ1−Δφ1) + Δψ2");
        assert_eq!(sig(12.345), "12.3");
        assert_eq!(sig(0.0001234), "0.000123");
        assert_eq!(sig(500.0), "500");
    }
}
