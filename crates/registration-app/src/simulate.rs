//! `simulate`: one run of a scenario written as a recording (the formats `estimate` reads), with
//! a ready configuration and the true biases.

use crate::error::{Error, InputError};
use crate::output;
use crate::reporter::Reporter;
use crate::text::toml_float;
use registration_estimators::{Component, ComponentKind, KindSpec, clock_offset_key};
use registration_sim::{Scenario, SimError};
use std::fmt::Write as _;
use std::path::Path;

/// The files `simulate` writes for `radars` radars: `radarN_plots.csv` and `shipN_nav.csv`
/// per radar, `estimate.toml`, `truth.toml`.
pub fn output_files(radars: usize) -> Vec<String> {
    let mut v: Vec<String> = (1..=radars)
        .map(|i| format!("radar{i}_plots.csv"))
        .collect();
    v.extend((1..=radars).map(|i| format!("ship{i}_nav.csv")));
    v.extend(["estimate.toml".to_string(), "truth.toml".to_string()]);
    v
}

/// What `simulate` did.
#[derive(Debug, Clone, PartialEq)]
pub struct Simulated {
    /// The scenario (with the seed used).
    pub scenario: Scenario,
    /// Number of scans written (navigation rows per ship).
    pub scans: usize,
    /// Plots written per radar (missed detections and plots beyond the zenith left out).
    pub plots: Vec<usize>,
}

fn sim_error(file: &str, e: SimError) -> Error {
    match e {
        SimError::Scenario(s) => s.into(),
        SimError::Filter { .. } => Error::Failure(format!("{file}: {e}")),
        other => {
            InputError::file(file, format!("the scenario cannot be simulated: {other}")).into()
        }
    }
}

/// Runs `simulate --scenario FILE --out DIR [--seed S]`; `model` is written into `estimate.toml`.
pub fn run(
    scenario: &Path,
    out: &Path,
    seed: Option<u64>,
    model: &str,
    ui: &dyn Reporter,
) -> Result<Simulated, Error> {
    let file = scenario.display().to_string();
    let mut sc = Scenario::load(scenario)?;
    if let Some(s) = seed {
        sc.seed = s;
    }
    let n = sc.ships.len();
    let files = output_files(n);
    let names: Vec<&str> = files.iter().map(String::as_str).collect();
    let staged = output::stage(out, &names, ui)?;
    let rows = recording_rows(&sc, &file)?;
    staged.write(|dir| {
        for i in 0..n {
            let (pp, np) = (dir.join(&files[i]), dir.join(&files[n + i]));
            let track_header = if rows.tracks > 1 { ",track" } else { "" };
            let mut plots = format!("time_s,range_m,azimuth_deg,elevation_deg{track_header}\n");
            for [t, r, az, el, track] in &rows.plots[i] {
                let _ = write!(plots, "{t},{r},{az},{el}");
                if rows.tracks > 1 {
                    let _ = write!(plots, ",{}", *track as u32);
                }
                plots.push('\n');
            }
            std::fs::write(&pp, plots).map_err(|e| Error::write(&pp, e))?;
            let mut nav = String::from("time_s,lat_deg,lon_deg,height_m\n");
            for [t, lat, lon, h] in &rows.navigation[i] {
                let _ = writeln!(nav, "{t},{lat},{lon},{h}");
            }
            std::fs::write(&np, nav).map_err(|e| Error::write(&np, e))?;
        }
        let cfg = dir.join("estimate.toml");
        std::fs::write(&cfg, estimate_toml(&sc, model)).map_err(|e| Error::write(&cfg, e))?;
        let truth = dir.join("truth.toml");
        std::fs::write(&truth, truth_toml(&sc)).map_err(|e| Error::write(&truth, e))?;
        Ok(())
    })?;
    Ok(Simulated {
        scans: rows.navigation[0].len(),
        plots: rows.plots.iter().map(Vec::len).collect(),
        scenario: sc,
    })
}

/// One simulated run (run 0) of a scenario as rows, what `simulate` writes.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordingRows {
    /// Per radar, its plots: `time_s` (the radar's clock), `range_m, azimuth_deg,
    /// elevation_deg, track`, in time order; plots missed or beyond the zenith left out.
    pub plots: Vec<Vec<[f64; 5]>>,
    /// Per radar, its ship's navigation, one fix per scan of the scenario's grid in true time
    /// (as far as the plot times need): `time_s, lat_deg, lon_deg, height_m` (ellipsoidal).
    pub navigation: Vec<Vec<[f64; 4]>>,
    /// Number of targets (tracks).
    pub tracks: usize,
}

/// Simulates run 0 of `sc` (`file` names the scenario in errors) as rows, with every radar's
/// timing ([`registration_sim::record`]): plots at the radar's own times in its own clock,
/// missed detections left out, navigation in true time covering every plot time.
pub fn recording_rows(sc: &Scenario, file: &str) -> Result<RecordingRows, Error> {
    let rec = registration_sim::record(sc, 0).map_err(|e| sim_error(file, e))?;
    Ok(RecordingRows {
        plots: rec
            .plots
            .iter()
            .map(|plots| {
                plots
                    .iter()
                    .map(|p| {
                        let m = &p.measurement;
                        [
                            p.time_s,
                            m.range_m(),
                            m.azimuth_deg(),
                            m.elevation_deg(),
                            p.track as f64,
                        ]
                    })
                    .collect()
            })
            .collect(),
        navigation: rec
            .navigation
            .iter()
            .map(|fixes| {
                fixes
                    .iter()
                    .map(|f| {
                        let g = &f.position;
                        [f.time_s, g.lat_deg(), g.lon_deg(), g.height_m()]
                    })
                    .collect()
            })
            .collect(),
        tracks: sc.all_targets().len(),
    })
}

/// Whether every radar's plots carry the same times (same period, and the same first scan in
/// its own clock): then pairing by nearest time pairs simultaneous plots.
fn synchronous_clocks(sc: &Scenario) -> bool {
    let t = sc.timings();
    let first = |r: &registration_sim::RadarTiming| r.first_scan_s + r.clock_offset_s;
    t.iter()
        .all(|r| r.period_s == t[0].period_s && first(r) == first(&t[0]))
}

fn one_line(s: &str) -> String {
    s.replace(['\n', '\r'], " ")
}

fn toml_string(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

/// The `estimate.toml` written next to a simulated recording.
pub fn estimate_toml(sc: &Scenario, model: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# radar-registration estimate configuration, written by `radar-registration simulate`"
    );
    let _ = writeln!(
        s,
        "# for scenario {} (seed {}, run 0). Run:\n#   radar-registration estimate --config estimate.toml --out DIR",
        one_line(&sc.name),
        sc.seed
    );
    let _ = writeln!(
        s,
        "model = {}  # \"obem\", \"aam\", \"merged\", or a list of component keys",
        toml_string(model)
    );
    let _ = writeln!(
        s,
        "estimator = \"{}\"  # \"map\", \"ml\", \"ukf\", \"srukf\" or \"kalman\" (with linearisation)",
        registration_estimators::Method::default().name()
    );
    let timings = sc.timings();
    if synchronous_clocks(sc) {
        let _ = writeln!(
            s,
            "pairing_tolerance_s = {}  # the radars are synchronous: a quarter of the period",
            toml_float(timings[0].period_s / 4.0)
        );
    } else {
        // Every plot of a slower radar has a plot of the fastest within half its period (but
        // near the ends of the recording).
        let shortest = timings
            .iter()
            .map(|t| t.period_s)
            .fold(f64::INFINITY, f64::min);
        // The targets' acceleration, drawn per step of the motion grid: white noise of
        // spectral density σ_a² T per axis.
        let mut q = [0.0f64; 3];
        for t in sc.all_targets() {
            for (a, s) in t.process_noise_mps2.iter().enumerate() {
                q[a] = q[a].max(s * s * sc.period_s);
            }
        }
        let qs: Vec<String> = q.iter().map(|v| toml_float(*v)).collect();
        let _ = writeln!(
            s,
            "# The radars scan at their own times: every plot is used at its own time (the joint\n\
             # smoother, MAP over the biases and every track's trajectory). Nearest-time pairing\n\
             # (timing = \"paired\", pairing_tolerance_s = {}: half the shortest radar period) is an\n\
             # approximation whose error is in no covariance.\n\
             timing = \"own\"\n\
             target_process_noise = [{}]  # m²/s³ per axis: the scenario's target acceleration σ² × {} s",
            toml_float(shortest / 2.0),
            qs.join(", "),
            toml_float(sc.period_s)
        );
        let c0 = timings[0].clock_offset_s;
        if timings.iter().skip(1).any(|t| t.clock_offset_s != c0) {
            let _ = writeln!(
                s,
                "clock_offsets = true  # estimate radars 2..'s clock offsets (radar 1's clock the reference)"
            );
        }
    }
    let e = &sc.estimator;
    let _ = writeln!(s, "prior_range_m = {}", toml_float(e.prior_range_m));
    let _ = writeln!(s, "prior_range_gain = {}", toml_float(e.prior_range_gain));
    let _ = writeln!(s, "prior_angle_deg = {}", toml_float(e.prior_angle_deg));
    let list = sc.ships.len() > 2;
    for (i, ship) in sc.ships.iter().enumerate() {
        let r = &ship.radar;
        let u = r.angle_noise_unit.degrees();
        if list {
            let _ = writeln!(s, "\n[[radars]]  # radar {}", i + 1);
            let _ = writeln!(s, "name = {}", toml_string(&one_line(&ship.name)));
        } else {
            let _ = writeln!(s, "\n[radar{}]  # {}", i + 1, one_line(&ship.name));
        }
        let _ = writeln!(s, "plots = \"radar{}_plots.csv\"", i + 1);
        let _ = writeln!(s, "navigation = \"ship{}_nav.csv\"", i + 1);
        let _ = writeln!(s, "sigma_range_m = {}", toml_float(r.sigma_range_m));
        let _ = writeln!(s, "sigma_azimuth_deg = {}", toml_float(r.sigma_azimuth * u));
        let _ = writeln!(
            s,
            "sigma_elevation_deg = {}",
            toml_float(r.sigma_elevation * u)
        );
        let offset = timings[i].clock_offset_s;
        if offset != 0.0 {
            let _ = writeln!(
                s,
                "# This radar's clock is {} s off true time (truth.toml); to correct it:\n\
                 # clock_offset_s = {}",
                toml_float(offset),
                toml_float(offset)
            );
        }
    }
    s
}

/// Radar `i`'s true biases keyed as `biases.toml`'s `[estimates]` (same key, unit and sign): every
/// component kind of the table, each a combination of the scenario's values in their display
/// units (`Δθ − Δφ` to first order), and for radars 2.. the clock offset relative to radar 1's.
fn truth_biases(s: &mut String, i: usize, sc: &Scenario, clocks_s: &[f64]) {
    let fields = sc.ships[i].radar.bias_fields();
    let _ = writeln!(s, "\n[radar{}]  # {}", i + 1, one_line(&sc.ships[i].name));
    for spec in KindSpec::all() {
        let value: f64 = spec
            .truth
            .iter()
            .map(|(p, c)| c * fields[*p as usize].1)
            .sum();
        let c = Component::new(spec.kind, i);
        let _ = writeln!(s, "{} = {}  # {}", c.key(), toml_float(value), c.symbol());
    }
    if i > 0 {
        let _ = writeln!(
            s,
            "{} = {}  # its clock minus radar 1's (what clock_offsets = true estimates)",
            clock_offset_key(i),
            toml_float(clocks_s[i] - clocks_s[0])
        );
    }
}

/// The `truth.toml` of a simulated recording: each radar's true biases under the keys of
/// `biases.toml` (`[radarN]`), the merged model's exact equivalent (`[merged.radarN]`) and
/// each radar's timing (`[timing.radarN]`).
pub fn truth_toml(sc: &Scenario) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# The true biases of the simulated recording (measured = true + bias), under the keys,\n\
         # units and signs of biases.toml's [estimates]."
    );
    let _ = writeln!(s, "scenario = {}", toml_string(&sc.name));
    if i64::try_from(sc.seed).is_ok() {
        let _ = writeln!(s, "seed = {}", sc.seed);
    } else {
        let _ = writeln!(s, "seed = \"{}\"  # beyond TOML's integer range", sc.seed);
    }
    let _ = writeln!(s, "run = 0");
    let _ = writeln!(s, "scans = {}", sc.scans);
    let _ = writeln!(s, "period_s = {}", toml_float(sc.period_s));
    let timings = sc.timings();
    let clocks_s: Vec<f64> = timings.iter().map(|t| t.clock_offset_s).collect();
    for i in 0..sc.ships.len() {
        truth_biases(&mut s, i, sc, &clocks_s);
    }
    for (i, ship) in sc.ships.iter().enumerate() {
        // Validated scenarios always give a sensor model; an invalid one has no exact equivalent.
        let Ok(radar) = ship.radar.radar() else {
            continue;
        };
        let m = registration_sensor::merged_equivalent(radar.offset.azimuth_rad(), &radar.attitude);
        let _ = writeln!(
            s,
            "\n# Radar {}: the merged model's exact equivalent (the rotation vector of the platform's\n\
             # rotation), what a model with azimuth_minus_yaw, pitch and roll together estimates\n\
             # (first order: the values in [radar{}]).\n\
             [merged.radar{}]",
            i + 1,
            i + 1,
            i + 1
        );
        for (kind, v) in [
            (ComponentKind::AzimuthMinusYaw, m.azimuth_minus_yaw_rad),
            (ComponentKind::Pitch, m.pitch_rad),
            (ComponentKind::Roll, m.roll_rad),
        ] {
            let _ = writeln!(
                s,
                "{} = {}",
                Component::new(kind, i).key(),
                toml_float(v.to_degrees())
            );
        }
    }
    for (i, t) in timings.iter().enumerate() {
        let _ = writeln!(
            s,
            "\n# Radar {}: scans at true times first_scan_s + k period_s, each plot reported with\n\
             # detection_probability, in the radar's clock (true time + clock_offset_s).\n\
             [timing.radar{}]",
            i + 1,
            i + 1
        );
        for (k, v) in [
            ("period_s", t.period_s),
            ("first_scan_s", t.first_scan_s),
            ("detection_probability", t.detection_probability),
            ("clock_offset_s", t.clock_offset_s),
        ] {
            let _ = writeln!(s, "{k} = {}", toml_float(v));
        }
    }
    s
}
