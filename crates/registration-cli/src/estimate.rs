//! `estimate`: the biases of two radars from a recording.
//!
//! 1. The configuration and the whole recording are validated ([`recording::survey`]).
//! 2. The plots are paired by time and streamed through a Kalman filter on the configured bias
//!    model (`registration-estimators`), each radar's ENU frame taken at its own plot time.
//! 3. Into a temporary folder: `biases.toml`, each radar's rectified plots (a third streaming pass,
//!    both radars at once), and the estimate history figure; then the folder is renamed into place.

use crate::config::{EstimateConfig, RadarInput};
use crate::error::Error;
use crate::figure;
use crate::output;
use crate::recording::{self, Located, Survey};
use crate::text::{push_fixed, toml_float};
use crate::ui::Ui;
use registration_estimators::{
    AnyRegistrationFilter, BiasModel, Component, ComponentKind, Estimate, Linearisation, TrueBiases,
};
use registration_frames::Polar;
use registration_sensor::{AttitudeBiases, OffsetBiases, rectify};
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;

/// Plots (both radars) from which the rectification shows a progress bar.
const PROGRESS_MIN_PLOTS: u64 = 100_000;

/// Most points kept of the estimate history (for the figure).
pub const MAX_HISTORY: u64 = 2000;

/// The files `estimate` writes.
pub const OUTPUT_FILES: [&str; 5] = [
    "biases.toml",
    "rectified_radar1.csv",
    "rectified_radar2.csv",
    "estimates.svg",
    "estimates.png",
];

/// The estimates over time, decimated to at most [`MAX_HISTORY`] points (display units).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct History {
    /// Radar 1's plot time of each kept pair, seconds.
    pub time_s: Vec<f64>,
    /// Per component, the estimate after each kept pair.
    pub values: Vec<Vec<f64>>,
    /// Per component, its 1σ.
    pub sigmas: Vec<Vec<f64>>,
}

impl History {
    fn new(n: usize) -> Self {
        Self {
            time_s: Vec::new(),
            values: vec![Vec::new(); n],
            sigmas: vec![Vec::new(); n],
        }
    }
    fn push(&mut self, t: f64, estimates: &[Estimate]) {
        self.time_s.push(t);
        for (i, e) in estimates.iter().enumerate() {
            self.values[i].push(e.value);
            self.sigmas[i].push(e.sigma);
        }
    }
}

/// What `estimate` found.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// The validation pass's counts.
    pub survey: Survey,
    /// The model estimated.
    pub model: BiasModel,
    /// Each component's final estimate and 1σ (display units).
    pub estimates: Vec<Estimate>,
    /// The final covariance (internal units m, 1, rad), in component order.
    pub covariance: Vec<Vec<f64>>,
    /// Mean normalised innovation squared per pair (about 3 when consistent).
    pub mean_nis: f64,
    /// The estimate history (decimated).
    pub history: History,
}

/// The corrections of one radar built from estimates: components not estimated are zero, a
/// merged azimuth-minus-yaw is used as the azimuth offset with yaw zero.
pub fn corrections(
    components: &[Component],
    values: &[f64],
) -> Result<[(OffsetBiases, AttitudeBiases); 2], Error> {
    let mut off = [[0.0f64; 4]; 2];
    let mut att = [[0.0f64; 3]; 2];
    for (c, v) in components.iter().zip(values) {
        let r = c.radar;
        match c.kind {
            ComponentKind::RangeOffset => off[r][0] += v,
            ComponentKind::RangeGain => off[r][1] += v,
            ComponentKind::Azimuth | ComponentKind::AzimuthMinusYaw => off[r][2] += v,
            ComponentKind::Elevation => off[r][3] += v,
            ComponentKind::Yaw => att[r][0] += v,
            ComponentKind::Pitch => att[r][1] += v,
            ComponentKind::Roll => att[r][2] += v,
        }
    }
    let one = |r: usize| -> Result<(OffsetBiases, AttitudeBiases), Error> {
        let o = OffsetBiases::new(off[r][0], off[r][1], off[r][2], off[r][3]).map_err(|e| {
            Error::Failure(format!(
                "radar {}: the estimates cannot rectify: {e}",
                r + 1
            ))
        })?;
        let a = AttitudeBiases::new(att[r][0], att[r][1], att[r][2]).map_err(|e| {
            Error::Failure(format!(
                "radar {}: the estimates cannot rectify: {e}",
                r + 1
            ))
        })?;
        Ok((o, a))
    };
    Ok([one(0)?, one(1)?])
}

/// Runs `estimate --config CONFIG --out OUT`.
pub fn run(config: &Path, out: &Path, ui: &Ui) -> Result<Outcome, Error> {
    let cfg = EstimateConfig::load(config)?;
    output::check_target(out, &OUTPUT_FILES)?;
    let survey = recording::survey(&cfg, ui)?;
    let outcome = estimate(&cfg, &survey, ui)?;
    let fixes = corrections(
        cfg.model.components(),
        &outcome
            .estimates
            .iter()
            .map(|e| e.component.unit().internal(e.value))
            .collect::<Vec<_>>(),
    )?;
    output::write_atomically(out, &OUTPUT_FILES, |dir| {
        let biases = dir.join("biases.toml");
        std::fs::write(&biases, biases_toml(&cfg, &outcome))
            .map_err(|e| Error::write(&biases, e))?;
        let plots = outcome.survey.plots[0] + outcome.survey.plots[1];
        let bar = ui.bar(plots, "rectifying", "plots", plots >= PROGRESS_MIN_PLOTS);
        let bar = &bar;
        let written = std::thread::scope(|s| -> Result<(), Error> {
            let jobs = [0usize, 1].map(|i| {
                let (radar, fix) = (&cfg.radars[i], &fixes[i]);
                let path = dir.join(OUTPUT_FILES[1 + i]);
                s.spawn(move || rectify_file(radar, fix, &path, bar))
            });
            let title = format!(
                "radar-registration: {} estimates with ±1σ ({} pairs)",
                cfg.model.name(),
                outcome.survey.pairs
            );
            let h = &outcome.history;
            let fig = figure::draw_estimates(
                &dir.join("estimates.svg"),
                &dir.join("estimates.png"),
                &title,
                cfg.model.components(),
                &h.time_s,
                &h.values,
                &h.sigmas,
            );
            for j in jobs {
                j.join().expect("rectification thread panicked")?;
            }
            fig
        });
        bar.finish_and_clear();
        written
    })?;
    Ok(outcome)
}

/// Pass 2: the filter over every pair. With `linearisation = "iterated"` the pairs are read twice:
/// once relinearising as the estimate goes, then again linearised at that pass's final estimate
/// (a Gauss-Newton step), which avoids the poor early linearisations of a single pass.
pub fn estimate(cfg: &EstimateConfig, survey: &Survey, ui: &Ui) -> Result<Outcome, Error> {
    if cfg.linearisation == Linearisation::Iterated {
        let (_, first) = run_pass(
            cfg,
            survey,
            ui,
            Linearisation::Iterated,
            "estimating, pass 1 of 2",
        )?;
        let (outcome, _) = run_pass(
            cfg,
            survey,
            ui,
            Linearisation::At(first),
            "estimating, pass 2 of 2",
        )?;
        return Ok(outcome);
    }
    Ok(run_pass(cfg, survey, ui, cfg.linearisation, "estimating")?.0)
}

fn run_pass(
    cfg: &EstimateConfig,
    survey: &Survey,
    ui: &Ui,
    lin: Linearisation,
    label: &str,
) -> Result<(Outcome, [TrueBiases; 2]), Error> {
    let mut filter = AnyRegistrationFilter::new(&cfg.model, &cfg.prior)
        .map_err(|e| Error::Failure(format!("cannot set up the filter: {e}")))?;
    let stride = survey.pairs.div_ceil(MAX_HISTORY).max(1);
    let mut history = History::new(cfg.model.len());
    let noise = [cfg.radars[0].noise, cfg.radars[1].noise];
    let files = [&cfg.radars[0].plots_file, &cfg.radars[1].plots_file];
    let mut nis_sum = 0.0;
    recording::for_each_pair(cfg, survey, ui, label, |k, a: &Located, b: &Located| {
        let (o1, o2) = (a.observation(noise[0]), b.observation(noise[1]));
        let info = filter.update_observations(&o1, &o2, lin).map_err(|e| {
            Error::Failure(format!(
                "the filter failed at the pair {}:{} / {}:{}: {e}",
                files[0], a.plot.line, files[1], b.plot.line
            ))
        })?;
        nis_sum += info.nis;
        if k.is_multiple_of(stride) || k + 1 == survey.pairs {
            history.push(a.plot.time_s, &filter.estimates());
        }
        Ok(())
    })?;
    let outcome = Outcome {
        survey: survey.clone(),
        model: cfg.model.clone(),
        estimates: filter.estimates(),
        covariance: filter.covariance_matrix(),
        mean_nis: nis_sum / filter.updates().max(1) as f64,
        history,
    };
    Ok((outcome, filter.current_biases()))
}

fn unit_name(c: &Component) -> &'static str {
    match c.unit() {
        registration_estimators::Unit::Metres => "m",
        registration_estimators::Unit::Dimensionless => "1",
        registration_estimators::Unit::Degrees => "deg",
    }
}

/// The text of `biases.toml`.
pub fn biases_toml(cfg: &EstimateConfig, o: &Outcome) -> String {
    let mut s = String::new();
    let comps = o.model.components();
    let _ = writeln!(
        s,
        "# radar-registration estimate: the biases of radar 1 and radar 2 (measured = true + bias)."
    );
    let _ = writeln!(s, "# Configuration: {}", cfg.file);
    let _ = writeln!(s, "model = \"{}\"", o.model.name());
    let _ = writeln!(s, "pairs_used = {}", o.survey.pairs);
    let _ = writeln!(
        s,
        "mean_nis = {}  # mean normalised innovation squared per pair: about 3 when the noise σ and the model fit the data",
        toml_float(o.mean_nis)
    );
    let _ = writeln!(s, "\n[plots]  # plots read per radar");
    let _ = writeln!(
        s,
        "radar1 = {}\nradar2 = {}",
        o.survey.plots[0], o.survey.plots[1]
    );
    let _ = writeln!(
        s,
        "\n[unpaired]  # plots without a partner within pairing_tolerance_s = {}",
        toml_float(cfg.pairing_tolerance_s)
    );
    let _ = writeln!(
        s,
        "radar1 = {}\nradar2 = {}",
        o.survey.unpaired[0], o.survey.unpaired[1]
    );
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
    let absent: Vec<String> = all_physical()
        .into_iter()
        .filter(|c| !comps.iter().any(|k| covers(k, c)))
        .map(|c| c.key())
        .collect();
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
        .map(|c| {
            let u = unit_name(c);
            format!("\"{}\"", if u == "deg" { "rad" } else { u })
        })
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

/// The physical biases of both radars (what a rectification needs).
fn all_physical() -> Vec<Component> {
    use ComponentKind as K;
    (0..2)
        .flat_map(|r| {
            [
                K::RangeOffset,
                K::RangeGain,
                K::Azimuth,
                K::Elevation,
                K::Yaw,
                K::Pitch,
                K::Roll,
            ]
            .map(move |k| Component::new(k, r))
        })
        .collect()
}

/// Whether estimating `k` accounts for the physical bias `c` (a merged azimuth-minus-yaw accounts
/// for both azimuth and yaw).
fn covers(k: &Component, c: &Component) -> bool {
    k == c
        || (k.kind == ComponentKind::AzimuthMinusYaw
            && k.radar == c.radar
            && matches!(c.kind, ComponentKind::Azimuth | ComponentKind::Yaw))
}

/// The header of the rectified plot files.
pub const RECTIFIED_HEADER: &str =
    "time_s,range_m,azimuth_deg,elevation_deg,east_m,north_m,up_m,x_m,y_m,z_m\n";

/// Pass 3 for one radar: every plot rectified with `fix`, in the radar's local ENU frame and in
/// ECEF, streamed from the input to `path`.
pub fn rectify_file(
    radar: &RadarInput,
    fix: &(OffsetBiases, AttitudeBiases),
    path: &Path,
    bar: &indicatif::ProgressBar,
) -> Result<u64, Error> {
    let mut next = recording::located_plots(radar)?;
    let file = std::fs::File::create(path).map_err(|e| Error::write(path, e))?;
    let mut w = std::io::BufWriter::with_capacity(1 << 17, file);
    let io = |e: std::io::Error| Error::write(path, e);
    w.write_all(RECTIFIED_HEADER.as_bytes()).map_err(io)?;
    let mut line: Vec<u8> = Vec::with_capacity(256);
    let mut rows = 0u64;
    while let Some(loc) = next().map_err(Error::Input)? {
        let enu = rectify(&loc.plot.measurement, &fix.0, &fix.1);
        let polar = Polar::from_cartesian(&enu);
        let ecef = loc.frame.point(enu).to_ecef().vector();
        let mut az = polar.azimuth_deg();
        if az >= 360.0 - 5e-8 {
            az = 0.0; // would print as 360.0000000
        }
        line.clear();
        let _ = write!(line, "{}", loc.plot.time_s);
        for (x, d) in [
            (polar.range_m(), 3),
            (az, 7),
            (polar.elevation_deg(), 7),
            (enu.x, 3),
            (enu.y, 3),
            (enu.z, 3),
            (ecef.x, 3),
            (ecef.y, 3),
            (ecef.z, 3),
        ] {
            line.push(b',');
            push_fixed(&mut line, x, d);
        }
        line.push(b'\n');
        w.write_all(&line).map_err(io)?;
        rows += 1;
        if rows.is_multiple_of(8192) {
            bar.inc(8192);
        }
    }
    w.flush().map_err(io)?;
    Ok(rows)
}

/// A short human summary of the estimates (for stdout).
pub fn summary(o: &Outcome) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "model {}: {} pairs (unpaired plots: radar 1 {}, radar 2 {}), mean NIS {:.2}",
        o.model.name(),
        o.survey.pairs,
        o.survey.unpaired[0],
        o.survey.unpaired[1],
        o.mean_nis
    );
    for e in &o.estimates {
        let _ = writeln!(
            s,
            "  {:<10} {:<26} {:>24} {}",
            e.component.symbol(),
            e.component.key(),
            crate::text::plus_minus(e.value, e.sigma),
            unit_name(&e.component)
        );
    }
    s
}
