//! What `estimate` writes and prints: `biases.toml`, `rejected.csv`, the summary.

use crate::config::{Config, SiteInput};
use crate::estimate::{Outcome, RejectedPair};
use crate::text::toml_float;
use registration_estimators::{GaussNewton, Method};
use registration_recording::{FIT_BAND_PROBABILITY, NisTest};
use std::fmt::Write as _;

/// The clock offsets an estimate with every plot at its own time found (none otherwise).
fn clock_offsets(o: &Outcome) -> &[crate::own_time::ClockOffset] {
    o.own_time
        .as_ref()
        .and_then(|t| t.clock_offsets.as_ref())
        .map_or(&[], |c| &c.estimates)
}

/// The text of `biases.toml`.
pub fn biases_toml(cfg: &Config, o: &Outcome) -> String {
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
        let _ = writeln!(s, "linearisation = \"{}\"", l.name());
    }
    let per = if let Some(own) = &o.own_time {
        let used = own.plots_used;
        let _ = writeln!(
            s,
            "timing = \"own\"  # every plot at its own time (the joint smoother), no pairs"
        );
        let _ = writeln!(
            s,
            "plots_used = {used}  # plots that updated the estimate: every plot but each track's first"
        );
        "plot: about 3"
    } else {
        let _ = writeln!(
            s,
            "pairs_used = {}  # pairs of the recording less those the outlier gate rejected",
            o.survey.pairs as usize - o.rejected.len()
        );
        "pair: about 3 (two radars)"
    };
    if o.own_time.is_none() {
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
    }
    let _ = writeln!(
        s,
        "mean_nis = {}  # mean normalised innovation squared per {per} when the noise σ and the model fit the data",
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
    if o.own_time.is_none() {
        let _ = writeln!(
            s,
            "\n[unpaired]  # plots without a partner within pairing_tolerance_s = {}",
            toml_float(cfg.pairing_tolerance_s)
        );
        for (i, u) in o.survey.unpaired.iter().enumerate() {
            let _ = writeln!(s, "radar{} = {u}", i + 1);
        }
    }
    settings(&mut s, cfg, o);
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
    for c in clock_offsets(o) {
        let _ = writeln!(
            s,
            "{:<width$} = {{ value = {}, sigma = {}, sigma_if_biases_known = {} }}  # radar {}'s clock minus radar 1's (not in [covariance])",
            c.key(),
            toml_float(c.value_s),
            toml_float(c.sigma_s),
            toml_float(c.sigma_alone_s),
            c.radar + 1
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

/// The `[settings]` of `biases.toml`: everything the estimate used, to rerun it.
fn settings(s: &mut String, cfg: &Config, o: &Outcome) {
    let _ = writeln!(
        s,
        "\n[settings]  # what the estimate used\nversion = \"radar-registration {}\"",
        env!("CARGO_PKG_VERSION")
    );
    let _ = writeln!(s, "estimator = \"{}\"", o.method.name());
    if matches!(o.method, Method::Map | Method::Ml) {
        let gn = if o.own_time.is_some() {
            registration_estimators::JointSmoother::default_options()
        } else {
            GaussNewton::default()
        };
        let _ = writeln!(
            s,
            "gauss_newton = {{ max_iterations = {}, step_tolerance_sigma = {} }}",
            gn.max_iterations,
            toml_float(gn.step_tolerance)
        );
    }
    let _ = writeln!(
        s,
        "prior = {{ used = {}, range_m = {}, range_gain = {}, angle_deg = {} }}",
        o.method != Method::Ml,
        toml_float(cfg.prior.range_m),
        toml_float(cfg.prior.range_gain),
        toml_float(degrees(cfg.prior.angle_rad))
    );
    if let Some(own) = &o.own_time {
        let q: Vec<String> = own.process_noise.iter().map(|v| toml_float(*v)).collect();
        let _ = writeln!(
            s,
            "timing = \"own\"\ntarget_process_noise = [{}]  # m²/s³ per axis (east, north, up)\nsmoother_iterations = {}",
            q.join(", "),
            own.iterations
        );
        match &own.clock_offsets {
            Some(c) => {
                let _ = writeln!(
                    s,
                    "clock_offsets = {{ estimated = true, prior_s = {} }}",
                    toml_float(c.prior_s)
                );
            }
            None => {
                let _ = writeln!(s, "clock_offsets = {{ estimated = false }}");
            }
        }
    } else {
        let _ = writeln!(
            s,
            "pairing_tolerance_s = {}\ngate = {}",
            toml_float(cfg.pairing_tolerance_s),
            toml_float(o.gate.probability())
        );
    }
    if let Ok(c) = crate::estimate::fusion_centre(cfg, &o.survey) {
        let g = c.origin();
        let _ = writeln!(
            s,
            "fusion_centre = {{ lat_deg = {}, lon_deg = {}, height_m = {} }}  # radar 1 at its first fix: the ENU frame of the rectified files' centre_* columns",
            toml_float(g.lat_deg()),
            toml_float(g.lon_deg()),
            toml_float(g.height_m())
        );
    }
    for (i, r) in cfg.radars.iter().enumerate() {
        let nav = match &r.site {
            SiteInput::Navigation { file, .. } => format!("navigation = {}", toml_string(file)),
            SiteInput::Fixed(g) => format!(
                "site = {{ lat_deg = {}, lon_deg = {}, height_m = {} }}",
                toml_float(g.lat_deg()),
                toml_float(g.lon_deg()),
                toml_float(g.height_m())
            ),
        };
        let _ = writeln!(
            s,
            "radar{} = {{ name = {}, plots = {}, {nav}, sigma_range_m = {}, sigma_azimuth_deg = {}, sigma_elevation_deg = {}, clock_offset_s = {} }}",
            i + 1,
            toml_string(&r.name),
            toml_string(&r.plots_file),
            toml_float(r.noise.range_m()),
            toml_float(degrees(r.noise.azimuth_rad())),
            toml_float(degrees(r.noise.elevation_rad())),
            toml_float(r.plot_format.clock_offset_s)
        );
    }
}

/// Radians as the degrees they were given in (the round trip's last bits dropped).
fn degrees(rad: f64) -> f64 {
    let d = rad.to_degrees();
    let scale = 10f64.powi(12 - d.abs().log10().ceil() as i32);
    if d == 0.0 || !scale.is_finite() {
        d
    } else {
        (d * scale).round() / scale
    }
}

/// A TOML basic string.
fn toml_string(v: &str) -> String {
    toml::Value::String(v.to_string()).to_string()
}

/// The text of `history.csv`: the estimates and 1σ after the kept updates of the last pass
/// (display units; the same points as the figure).
pub fn history_csv(o: &Outcome) -> String {
    let mut s = String::from("time_s");
    for c in o.model.components() {
        let _ = write!(s, ",{},{}_sigma", c.key(), c.key());
    }
    s.push('\n');
    let h = &o.history;
    for (k, t) in h.time_s.iter().enumerate() {
        s.push_str(&toml_float(*t));
        for (v, sd) in h.values.iter().zip(&h.sigmas) {
            let _ = write!(s, ",{},{}", toml_float(v[k]), toml_float(sd[k]));
        }
        s.push('\n');
    }
    s
}

/// The text of `biases.json`: the estimates, and the covariance both in the units of the keys
/// (m, 1, deg) and in internal units (m, 1, rad).
pub fn biases_json(cfg: &Config, o: &Outcome) -> String {
    let comps = o.model.components();
    let scale: Vec<f64> = comps.iter().map(|c| c.unit().display(1.0)).collect();
    let internal = &o.covariance;
    let display: Vec<Vec<f64>> = internal
        .iter()
        .enumerate()
        .map(|(i, row)| {
            row.iter()
                .enumerate()
                .map(|(j, v)| v * scale[i] * scale[j])
                .collect()
        })
        .collect();
    let estimates: serde_json::Map<String, serde_json::Value> = o
        .estimates
        .iter()
        .map(|e| {
            (
                e.component.key(),
                serde_json::json!({
                    "value": e.value,
                    "sigma": e.sigma,
                    "unit": e.component.unit().name(),
                    "symbol": e.component.symbol(),
                }),
            )
        })
        .collect();
    let order: Vec<String> = comps.iter().map(|c| c.key()).collect();
    let mut estimates = estimates;
    for c in clock_offsets(o) {
        estimates.insert(
            c.key(),
            serde_json::json!({"value": c.value_s, "sigma": c.sigma_s, "sigma_if_biases_known": c.sigma_alone_s, "unit": "s", "symbol": format!("δt{}", c.radar + 1)}),
        );
    }
    let mut v = serde_json::json!({
        "timing": if o.own_time.is_some() { "own" } else { "paired" },
        "version": format!("radar-registration {}", env!("CARGO_PKG_VERSION")),
        "configuration": cfg.file,
        "model": o.model.name(),
        "estimator": o.method.name(),
        "pairs_used": o.survey.pairs as usize - o.rejected.len(),
        "rejected_pairs": o.rejected.len(),
        "gate": o.gate.probability(),
        "mean_nis": o.mean_nis,
        "mean_nis_per_measurement": o.mean_nis_per_row,
        "fit": if o.fit.good() { "good" } else { "poor" },
        "estimates": estimates,
        "covariance": {
            "order": order,
            "units_of_keys": display,
            "internal": internal,
        },
    });
    if let Some(own) = &o.own_time {
        v["pairs_used"] = 0.into();
        v["plots_used"] = own.plots_used.into();
        v["target_process_noise_m2ps3"] = own.process_noise.to_vec().into();
        v["smoother_iterations"] = own.iterations.into();
        v["prior_clock_offset_s"] = own.clock_offsets.as_ref().map(|c| c.prior_s).into();
    }
    let mut text = serde_json::to_string_pretty(&v).expect("plain JSON values");
    text.push('\n');
    text
}

/// The text of `rejected.csv`: one row per plot of each rejected pair.
pub fn rejected_csv(cfg: &Config, rejected: &[RejectedPair]) -> String {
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
    if let Some(own) = &o.own_time {
        let plots: Vec<String> = o
            .survey
            .plots
            .iter()
            .enumerate()
            .map(|(i, p)| format!("radar {} {p}", i + 1))
            .collect();
        let _ = writeln!(
            s,
            "model {}: every plot at its own time ({}; {} tracks), joint smoother in {} iterations, mean NIS {:.2} per plot",
            o.model.name(),
            plots.join(", "),
            o.survey.tracks,
            own.iterations,
            o.mean_nis
        );
    } else {
        let _ = writeln!(
            s,
            "model {}: {} pairs (unpaired plots: {}; rejected by the outlier gate: {}), mean NIS {:.2}",
            o.model.name(),
            o.survey.pairs,
            unpaired.join(", "),
            o.rejected.len(),
            o.mean_nis
        );
    }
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
    for c in clock_offsets(o) {
        let _ = writeln!(
            s,
            "  {:<10} {:<26} {:>24} s",
            format!("δt{}", c.radar + 1),
            c.key(),
            crate::text::plus_minus(c.value_s, c.sigma_s),
        );
    }
    s
}
