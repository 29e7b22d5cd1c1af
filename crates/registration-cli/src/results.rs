//! What `estimate` writes and prints: `biases.toml`, `rejected.csv`, the summary.

use crate::config::EstimateConfig;
use crate::estimate::{Outcome, RejectedPair};
use crate::text::toml_float;
use registration_recording::{FIT_BAND_PROBABILITY, NisTest};
use std::fmt::Write as _;

/// The text of `biases.toml`.
pub fn biases_toml(cfg: &EstimateConfig, o: &Outcome) -> String {
    let mut s = String::new();
    let comps = o.model.components();
    let _ = writeln!(
        s,
        "# radar-registration estimate: the biases of every radar (measured = true + bias)."
    );
    let _ = writeln!(s, "# Configuration: {}", cfg.file);
    let _ = writeln!(s, "model = \"{}\"", o.model.name());
    let _ = write!(s, "estimator = \"{}\"", o.method.name());
    if o.method != cfg.method {
        let _ = write!(
            s,
            "  # \"{}\" was configured but failed: see the warning it printed",
            cfg.method.name()
        );
    }
    s.push('\n');
    if let Some(l) = o.method.linearisation() {
        let name = match l {
            registration_estimators::Linearisation::Measured => "measured",
            registration_estimators::Linearisation::Iterated => "iterated",
            _ => "fused",
        };
        let _ = writeln!(s, "linearisation = \"{name}\"");
    }
    let _ = writeln!(
        s,
        "pairs_used = {}  # pairs of the recording less those the outlier gate rejected",
        o.survey.pairs as usize - o.rejected.len()
    );
    let _ = writeln!(
        s,
        "gate = {}  # outlier gate: the probability that a good pair is rejected (0: no gate)",
        toml_float(o.gate.probability())
    );
    let _ = writeln!(
        s,
        "rejected_pairs = {}  # pairs whose plots do not fit the estimate (listed in rejected.csv)",
        o.rejected.len()
    );
    let _ = writeln!(
        s,
        "mean_nis = {}  # mean normalised innovation squared per pair: about 3 (two radars) when the noise σ and the model fit the data",
        toml_float(o.mean_nis)
    );
    let _ = writeln!(
        s,
        "mean_nis_per_measurement = {}  # the same per scalar measurement: about 1 for any number of radars",
        toml_float(o.mean_nis_per_row)
    );
    let _ = writeln!(s, "tracks = {}", o.survey.tracks);
    let _ = writeln!(
        s,
        "fit = \"{}\"  # the innovations against their chi-square bands, see [nis]",
        if o.fit.good() { "good" } else { "poor" }
    );
    let _ = writeln!(
        s,
        "\n[nis]  # mean NIS per measurement and its {}% chi-square band (two-sided), last pass",
        100.0 * FIT_BAND_PROBABILITY
    );
    let test = |s: &mut String, name: &str, t: &NisTest| {
        let _ = writeln!(
            s,
            "{name} = {{ epochs = {}, mean_nis_per_measurement = {}, band = [{}, {}] }}",
            t.epochs,
            toml_float(t.mean_per_row()),
            toml_float(t.band.0),
            toml_float(t.band.1)
        );
    };
    test(&mut s, "all", &o.fit.all);
    test(&mut s, "last_fifth", &o.fit.last_fifth);
    let _ = writeln!(s, "\n[plots]  # plots read per radar");
    for (i, p) in o.survey.plots.iter().enumerate() {
        let _ = writeln!(s, "radar{} = {p}", i + 1);
    }
    let _ = writeln!(
        s,
        "\n[unpaired]  # plots without a partner within pairing_tolerance_s = {}",
        toml_float(cfg.pairing_tolerance_s)
    );
    for (i, u) in o.survey.unpaired.iter().enumerate() {
        let _ = writeln!(s, "radar{} = {u}", i + 1);
    }
    let _ = writeln!(
        s,
        "\n[estimates]  # value and 1σ of each estimated component, in the unit of its key (m, 1 or deg)"
    );
    let width = o
        .estimates
        .iter()
        .map(|e| e.component.key().len())
        .max()
        .unwrap_or(0);
    for e in &o.estimates {
        let _ = writeln!(
            s,
            "{:<width$} = {{ value = {}, sigma = {} }}  # {}",
            e.component.key(),
            toml_float(e.value),
            toml_float(e.sigma),
            e.component.symbol()
        );
    }
    let absent = o.model.not_estimated(o.survey.plots.len());
    if !absent.is_empty() {
        let _ = writeln!(
            s,
            "# Not estimated (zero in the rectified plots): {}",
            absent.join(", ")
        );
    }
    let _ = writeln!(
        s,
        "\n[covariance]  # final state covariance in internal units (m, 1, rad), rows and columns in `order`"
    );
    let keys: Vec<String> = comps.iter().map(|c| format!("\"{}\"", c.key())).collect();
    let units: Vec<String> = comps
        .iter()
        .map(|c| format!("\"{}\"", c.unit().internal_name()))
        .collect();
    let _ = writeln!(s, "order = [{}]", keys.join(", "));
    let _ = writeln!(s, "units = [{}]", units.join(", "));
    let _ = writeln!(s, "matrix = [");
    for row in &o.covariance {
        let cells: Vec<String> = row.iter().map(|x| toml_float(*x)).collect();
        let _ = writeln!(s, "  [{}],", cells.join(", "));
    }
    let _ = writeln!(s, "]");
    s
}

/// The text of `rejected.csv`: one row per plot of each rejected pair.
pub fn rejected_csv(cfg: &EstimateConfig, rejected: &[RejectedPair]) -> String {
    let mut s = String::from("pair,time_s,track,radar,file,line,misfit,dof,threshold,scale\n");
    for (k, p) in rejected.iter().enumerate() {
        let r = &p.rejection;
        for (radar, line) in &p.plots {
            let _ = writeln!(
                s,
                "{},{},{},{},{},{line},{},{},{},{}",
                k + 1,
                toml_float(p.time_s),
                p.track,
                radar + 1,
                csv_field(&cfg.radars[*radar].plots_file),
                toml_float(r.misfit.chi2),
                r.misfit.dof,
                toml_float(r.threshold),
                toml_float(r.scale)
            );
        }
    }
    s
}

/// A CSV field, quoted when it holds a separator, a quote or a line break.
fn csv_field(v: &str) -> String {
    if v.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", v.replace('"', "\"\""))
    } else {
        v.to_string()
    }
}

/// A short human summary of the estimates (for stdout).
pub fn summary(o: &Outcome) -> String {
    let mut s = String::new();
    let unpaired: Vec<String> = o
        .survey
        .unpaired
        .iter()
        .enumerate()
        .map(|(i, u)| format!("radar {} {u}", i + 1))
        .collect();
    let _ = writeln!(
        s,
        "model {}: {} pairs (unpaired plots: {}; rejected by the outlier gate: {}), mean NIS {:.2}",
        o.model.name(),
        o.survey.pairs,
        unpaired.join(", "),
        o.rejected.len(),
        o.mean_nis
    );
    for e in &o.estimates {
        let _ = writeln!(
            s,
            "  {:<10} {:<26} {:>24} {}",
            e.component.symbol(),
            e.component.key(),
            crate::text::plus_minus(e.value, e.sigma),
            e.component.unit().name()
        );
    }
    s
}
