//! The configuration of `estimate` and `observability` (TOML).
//!
//! ```toml
//! model = "obem"                 # "obem", "aam", "merged", or a list of component keys
//! pairing_tolerance_s = 0.5      # plots of the two radars closer in time than this are a pair
//! prior_range_m = 500.0          # prior 1σ (zero mean); these three are optional (defaults shown)
//! prior_range_gain = 0.02
//! prior_angle_deg = 3.0
//! estimator = "map"              # optional: "map" (default), "ml", "ukf", "srukf" or "kalman"
//! linearisation = "fused"        # "kalman" only: "fused" (default), "iterated" or "measured" (the paper's)
//! gate = 1e-4                    # outlier gate probability (default 1e-4; 0 turns the gate off)
//! timing = "paired"              # the default with pairing_tolerance_s; "own" (the default
//! # without it): every plot at its own time ([`Timing`]), with
//! # target_process_noise = [1.0, 1.0, 0.1], clock_offsets = false, prior_clock_offset_s = 5.0
//!
//! [radar1]
//! plots = "radar1_plots.csv"     # paths relative to this file
//! navigation = "ship1_nav.csv"   # or: site = { lat_deg = 40.0, lon_deg = 116.0, height_m = 10.0 }
//! sigma_range_m = 50.0
//! sigma_azimuth_deg = 0.5
//! sigma_elevation_deg = 0.5
//!
//! # optional, for files as a logger wrote them (see registration_recording::csvio::format):
//! columns = { time = "timestamp", range = "rng", track = "track_id" }  # headers of the quantities
//! units = { time = "iso8601", range = "km", angles = "deg" }           # "s", "unix_s", "iso8601";
//!                                                                      # "m", "km", "nmi"; "deg", "rad"
//! filter = { quality = "OK" }    # keep only the rows whose column holds this value
//! clock_offset_s = 1.7           # a known clock offset: the radar's clock minus true time,
//!                                # subtracted from every plot time
//! navigation_columns = { lat = "latitude" }  # the same for the navigation file (time, lat,
//! navigation_units = { height = "ft" }       # lon, height; "m" or "ft")
//!
//! [radar2]
//! # ... the same keys
//! ```
//!
//! Any number of radars (two or more) as `[[radars]]` entries instead of `[radar1]`/`[radar2]`,
//! each with the same keys and an optional `name`; radar N is the N-th entry, and component keys
//! name it (`range_offset_3_m`). Plot files may have a `track` column (an integer id per
//! target): plots of different tracks are never paired.
//!
//! Unknown keys are refused. Errors name the file, line, column and key.

use crate::error::{InputError, line_col};
use registration_estimators::{
    BiasModel, Component, Linearisation, MAX_GATE_PROBABILITY, Method, OutlierGate, PriorSigmas,
};
use registration_frames::Geodetic;
use registration_recording::csvio::{Quantity, TableFormat};
use registration_recording::quoted;
use registration_sensor::MeasurementNoise;
use serde::Deserialize;
use std::path::{Path, PathBuf};
use toml::Spanned;

/// The model `simulate` and `init` write when none is asked for.
pub const DEFAULT_MODEL: &str = "obem";
/// Default prior 1σ of range offsets, metres.
pub const DEFAULT_PRIOR_RANGE_M: f64 = 500.0;
/// Default prior 1σ of range gains.
pub const DEFAULT_PRIOR_RANGE_GAIN: f64 = 0.02;
/// Default prior 1σ of every angle, degrees.
pub const DEFAULT_PRIOR_ANGLE_DEG: f64 = 3.0;

/// The model as written: a layout name or a list of component keys.
#[derive(Debug, Clone)]
enum ModelSpec {
    Name(String),
    Components(Vec<Spanned<String>>),
}

impl<'de> Deserialize<'de> for ModelSpec {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = ModelSpec;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str(
                    "a model name (\"obem\", \"aam\", \"merged\") or a list of component keys \
                     such as [\"range_offset_1_m\", \"elevation_2_deg\"]",
                )
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<ModelSpec, E> {
                Ok(ModelSpec::Name(v.to_string()))
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut seq: A,
            ) -> Result<ModelSpec, A::Error> {
                let mut keys = Vec::new();
                while let Some(k) = seq.next_element::<Spanned<String>>()? {
                    keys.push(k);
                }
                Ok(ModelSpec::Components(keys))
            }
        }
        d.deserialize_any(V)
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSite {
    lat_deg: f64,
    lon_deg: f64,
    height_m: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRadar {
    name: Option<String>,
    plots: Spanned<String>,
    navigation: Option<Spanned<String>>,
    site: Option<Spanned<RawSite>>,
    sigma_range_m: Spanned<f64>,
    sigma_azimuth_deg: Spanned<f64>,
    sigma_elevation_deg: Spanned<f64>,
    columns: Option<Spanned<TextMap>>,
    units: Option<Spanned<TextMap>>,
    filter: Option<Spanned<TextMap>>,
    clock_offset_s: Option<Spanned<f64>>,
    /// The old name of `clock_offset_s`, with the opposite sign: refused with the new key's value.
    time_offset_s: Option<Spanned<f64>>,
    navigation_columns: Option<Spanned<TextMap>>,
    navigation_units: Option<Spanned<TextMap>>,
    navigation_filter: Option<Spanned<TextMap>>,
}

/// A TOML table of text values, by key.
type TextMap = std::collections::BTreeMap<String, Spanned<String>>;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawConfig {
    model: Spanned<ModelSpec>,
    pairing_tolerance_s: Option<Spanned<f64>>,
    timing: Option<Spanned<String>>,
    target_process_noise: Option<Spanned<Vec<f64>>>,
    clock_offsets: Option<Spanned<bool>>,
    prior_clock_offset_s: Option<Spanned<f64>>,
    prior_range_m: Option<Spanned<f64>>,
    prior_range_gain: Option<Spanned<f64>>,
    prior_angle_deg: Option<Spanned<f64>>,
    estimator: Option<Spanned<String>>,
    linearisation: Option<Spanned<String>>,
    gate: Option<Spanned<f64>>,
    radar1: Option<RawRadar>,
    radar2: Option<RawRadar>,
    radars: Option<Spanned<Vec<RawRadar>>>,
}

/// Where a radar is.
#[derive(Debug, Clone, PartialEq)]
pub enum SiteInput {
    /// On a ship: its navigation file.
    Navigation {
        /// The path to open.
        path: PathBuf,
        /// The name used in messages.
        file: String,
    },
    /// On a fixed site.
    Fixed(Geodetic),
}

/// One radar's inputs.
#[derive(Debug, Clone, PartialEq)]
pub struct RadarInput {
    /// Its name in messages (`radar 1` unless named).
    pub name: String,
    /// The plot file's path.
    pub plots: PathBuf,
    /// Its name in messages.
    pub plots_file: String,
    /// Where the radar is.
    pub site: SiteInput,
    /// The measurement noise σ.
    pub noise: MeasurementNoise,
    /// How the plot file's columns are written (`columns`, `units`, `filter`,
    /// `clock_offset_s`).
    pub plot_format: TableFormat,
    /// How the navigation file's columns are written (`navigation_columns`, ...).
    pub nav_format: TableFormat,
}

pub use timing::{DEFAULT_PRIOR_CLOCK_OFFSET_S, OwnTiming, Timing};

/// A validated configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct Config {
    /// The configuration file's name in messages.
    pub file: String,
    /// The bias model to estimate.
    pub model: BiasModel,
    /// Pairing tolerance, seconds (with [`Timing::Own`], 0 unless given: the survey's pair
    /// count only).
    pub pairing_tolerance_s: f64,
    /// Paired plots or every plot at its own time.
    pub timing: Timing,
    /// Prior 1σ (zero mean).
    pub prior: PriorSigmas,
    /// The radars, radar 1 first (two or more).
    pub radars: Vec<RadarInput>,
    /// The estimator: MAP on the exact model by default; the Kalman filter with its
    /// linearisation (at the fused, rectified plots by default, or at the measurements as in
    /// the paper).
    pub method: Method,
    /// The outlier gate (see [`registration_estimators::estimate_gated`]).
    pub gate: OutlierGate,
    tolerance_at: Option<(u64, u64)>,
}

fn at(
    file: &str,
    text: &str,
    span: std::ops::Range<usize>,
    key: &str,
    message: String,
) -> InputError {
    let (l, c) = line_col(text, span.start);
    let mut e = InputError::at(file, l, message).key(key);
    e.col = Some(c);
    e
}

impl Config {
    /// Reads and validates a configuration file.
    pub fn from_file(path: &Path) -> Result<Self, InputError> {
        let file = path.display().to_string();
        let text = registration_recording::read_text_file(path).map_err(|e| {
            let mut err = InputError::file(&file, e.message);
            (err.line, err.col) = (e.line_col.map(|p| p.0), e.line_col.map(|p| p.1));
            err
        })?;
        let dir = path.parent().unwrap_or(Path::new(""));
        Self::from_toml_str(&text, &file, dir)
    }

    /// Parses and validates configuration text; `file` names it in errors, relative paths are
    /// resolved against `dir`.
    pub fn from_toml_str(text: &str, file: &str, dir: &Path) -> Result<Self, InputError> {
        if text.trim().is_empty() {
            return Err(InputError::at(
                file,
                1,
                "the file is empty; a configuration needs model, pairing_tolerance_s, [radar1] \
                 and [radar2] or [[radars]] (see `radar-registration estimate --help`)",
            ));
        }
        let raw: RawConfig = toml::from_str(text).map_err(|e| {
            let (at, key, message) = registration_sim::toml_error_parts(text, &e);
            let mut err = InputError::file(file, message);
            (err.line, err.col) = (at.map(|p| p.0), at.map(|p| p.1));
            if let Some(key) = key {
                err = err.key(&key);
            }
            err
        })?;
        let bad = |span: std::ops::Range<usize>, key: &str, message: String| {
            at(file, text, span, key, message)
        };

        let raw_radars: Vec<(String, &RawRadar)> = match (&raw.radar1, &raw.radar2, &raw.radars) {
            (Some(a), Some(b), None) => vec![("radar1".into(), a), ("radar2".into(), b)],
            (None, None, Some(list)) if list.get_ref().len() >= 2 => list
                .get_ref()
                .iter()
                .enumerate()
                .map(|(i, r)| (format!("radars[{i}]"), r))
                .collect(),
            (None, None, Some(list)) => {
                return Err(bad(
                    list.span(),
                    "radars",
                    format!(
                        "registration needs two or more radars; {} [[radars]] entry given",
                        list.get_ref().len()
                    ),
                ));
            }
            (_, _, Some(list)) => {
                return Err(bad(
                    list.span(),
                    "radars",
                    "give the radars either as [radar1] and [radar2] or as [[radars]] entries, not both"
                        .into(),
                ));
            }
            _ => {
                return Err(InputError::file(
                    file,
                    "the radars are missing: give [radar1] and [radar2], or two or more [[radars]] \
                     entries (see `radar-registration estimate --help`)",
                ));
            }
        };
        let n_radars = raw_radars.len();
        let model = match raw.model.get_ref() {
            ModelSpec::Name(name) => BiasModel::by_name_for(name, n_radars).ok_or_else(|| {
                bad(
                    raw.model.span(),
                    "model",
                    format!(
                        "unknown model `{}`: use \"obem\", \"aam\", \"merged\", or a list of \
                         component keys such as [\"range_offset_1_m\", \"azimuth_minus_yaw_1_deg\"]",
                        quoted(name)
                    ),
                )
            })?,
            ModelSpec::Components(keys) => {
                let mut components = Vec::with_capacity(keys.len());
                for k in keys {
                    let c = Component::from_key(k.get_ref()).ok_or_else(|| {
                        bad(
                            k.span(),
                            "model",
                            format!(
                                "unknown component `{}`; components are range_offset_N_m, \
                                 range_gain_N, azimuth_N_deg, elevation_N_deg, \
                                 azimuth_minus_yaw_N_deg, yaw_N_deg, pitch_N_deg, roll_N_deg \
                                 with N the radar's number from 1 (the unit suffix may be left out)",
                                quoted(k.get_ref())
                            ),
                        )
                    })?;
                    components.push(c);
                }
                BiasModel::custom("custom", components)
                    .map_err(|e| bad(raw.model.span(), "model", e.to_string()))?
            }
        };
        if let Some(c) = model.components().iter().find(|c| c.radar >= n_radars) {
            return Err(bad(
                raw.model.span(),
                "model",
                format!(
                    "`{}` names radar {}, but the configuration has {n_radars} radars",
                    c.key(),
                    c.radar + 1
                ),
            ));
        }

        let (timing, tol) = timing::parse(&raw, file, &bad)?;
        let prior_value =
            |v: &Option<Spanned<f64>>, key: &str, default: f64| prior_value(v, key, default, &bad);
        let prior = PriorSigmas {
            range_m: prior_value(&raw.prior_range_m, "prior_range_m", DEFAULT_PRIOR_RANGE_M)?,
            range_gain: prior_value(
                &raw.prior_range_gain,
                "prior_range_gain",
                DEFAULT_PRIOR_RANGE_GAIN,
            )?,
            angle_rad: prior_value(
                &raw.prior_angle_deg,
                "prior_angle_deg",
                DEFAULT_PRIOR_ANGLE_DEG,
            )?
            .to_radians(),
        };

        let mut radars = Vec::with_capacity(n_radars);
        for (i, (name, r)) in raw_radars.iter().enumerate() {
            radars.push(radar_input(r, name, i + 1, file, text, dir)?);
        }
        let linearisation = match &raw.linearisation {
            None => None,
            Some(l) => Some(Linearisation::parse(l.get_ref()).map_err(|m| {
                bad(
                    l.span(),
                    "linearisation",
                    registration_recording::shortened(&m),
                )
            })?),
        };
        let method = match &raw.estimator {
            None if linearisation.is_some() => Method::Kalman(linearisation.unwrap_or_default()),
            None => Method::default(),
            Some(e) => Method::parse(e.get_ref(), linearisation)
                .map_err(|m| bad(e.span(), "estimator", m))?,
        };
        let gate = match &raw.gate {
            None => OutlierGate::default(),
            Some(g) => OutlierGate::new(*g.get_ref()).ok_or_else(|| {
                bad(
                    g.span(),
                    "gate",
                    format!(
                        "the outlier gate is the probability that a good pair is rejected: 0 \
                         (no gate) or a number in (0, {MAX_GATE_PROBABILITY}], got {}",
                        g.get_ref()
                    ),
                )
            })?,
        };
        Ok(Self {
            file: file.to_string(),
            model,
            pairing_tolerance_s: tol.map_or(0.0, |t| *t.get_ref()),
            timing,
            prior,
            radars,
            method,
            gate,
            tolerance_at: tol.map(|t| line_col(text, t.span().start)),
        })
    }

    /// An error about the pairing tolerance (e.g. no pairs within it), at its line.
    pub fn tolerance_error(&self, message: String) -> InputError {
        match self.tolerance_at {
            Some((line, col)) => {
                let mut e = InputError::at(&self.file, line, message).key("pairing_tolerance_s");
                e.col = Some(col);
                e
            }
            None => InputError::file(&self.file, message).key("pairing_tolerance_s"),
        }
    }
}

/// One radar's table (`name` in messages, radar `number` from 1) of the configuration `text`
/// (`file` in messages), validated; its paths resolved against `dir`.
fn radar_input(
    r: &RawRadar,
    name: &str,
    number: usize,
    file: &str,
    text: &str,
    dir: &Path,
) -> Result<RadarInput, InputError> {
    let bad = |span: std::ops::Range<usize>, key: &str, message: String| {
        at(file, text, span, key, message)
    };
    let resolve = |s: &Spanned<String>, key: &str| {
        if s.get_ref().trim().is_empty() {
            return Err(bad(
                s.span(),
                &format!("{name}.{key}"),
                "empty file name".into(),
            ));
        }
        if s.get_ref() == registration_recording::csvio::STDIN {
            return Ok((PathBuf::from(s.get_ref()), "<stdin>".to_string()));
        }
        let p = dir.join(s.get_ref());
        Ok((p.clone(), p.display().to_string()))
    };
    let (plots, plots_file) = resolve(&r.plots, "plots")?;
    let site = match (&r.navigation, &r.site) {
        (Some(n), None) => {
            let (path, file) = resolve(n, "navigation")?;
            SiteInput::Navigation { path, file }
        }
        (None, Some(s)) => {
            let g = s.get_ref();
            let geo = Geodetic::from_degrees(g.lat_deg, g.lon_deg, g.height_m).map_err(|e| {
                bad(
                    s.span(),
                    &format!("{name}.site"),
                    format!("invalid site: {e}"),
                )
            })?;
            SiteInput::Fixed(geo)
        }
        (Some(n), Some(_)) => {
            return Err(bad(
                n.span(),
                &format!("{name}.navigation"),
                "give either `navigation` (a ship's navigation file) or `site` (a fixed \
                     site), not both"
                    .into(),
            ));
        }
        (None, None) => {
            return Err(bad(
                r.plots.span(),
                name,
                format!(
                    "[{name}] needs `navigation = \"FILE.csv\"` (a ship) or \
                         `site = {{ lat_deg = .., lon_deg = .., height_m = .. }}` (a fixed site)"
                ),
            ));
        }
    };
    let mut sig = [0.0; 3];
    for (k, (key, v)) in [
        ("sigma_range_m", &r.sigma_range_m),
        ("sigma_azimuth_deg", &r.sigma_azimuth_deg),
        ("sigma_elevation_deg", &r.sigma_elevation_deg),
    ]
    .into_iter()
    .enumerate()
    {
        let x = *v.get_ref();
        if !(x.is_finite() && x > 0.0) {
            return Err(bad(
                v.span(),
                &format!("{name}.{key}"),
                format!("a noise σ must be finite and > 0, got {x}"),
            ));
        }
        sig[k] = x;
    }
    let noise = MeasurementNoise::from_degrees(sig[0], sig[1], sig[2])
        .map_err(|e| bad(r.sigma_range_m.span(), name, e.to_string()))?;
    let table = |columns: &Option<Spanned<TextMap>>,
                 units: &Option<Spanned<TextMap>>,
                 filter: &Option<Spanned<TextMap>>,
                 prefix: &str,
                 quantities: &[Quantity]| {
        let maps = format::Maps {
            columns,
            units,
            filter,
        };
        format::table_format(
            &|span, key, m| bad(span, key, m),
            name,
            prefix,
            maps,
            quantities,
        )
    };
    let mut plot_format = table(
        &r.columns,
        &r.units,
        &r.filter,
        "",
        &registration_recording::csvio::PLOT_QUANTITIES
            .into_iter()
            .chain([Quantity::Track])
            .collect::<Vec<_>>(),
    )?;
    if let Some(t) = &r.time_offset_s {
        return Err(bad(
            t.span(),
            &format!("{name}.time_offset_s"),
            format!(
                "time_offset_s (a correction added to the plot times) is now \
                     clock_offset_s, the radar's clock minus true time, with the opposite \
                     sign (the sign of every bias): write clock_offset_s = {}",
                crate::text::toml_float(-t.get_ref())
            ),
        ));
    }
    if let Some(t) = &r.clock_offset_s {
        if !t.get_ref().is_finite() {
            return Err(bad(
                t.span(),
                &format!("{name}.clock_offset_s"),
                format!(
                    "a clock offset must be a finite number of seconds, got {}",
                    t.get_ref()
                ),
            ));
        }
        plot_format.clock_offset_s = *t.get_ref();
    }
    let nav_format = table(
        &r.navigation_columns,
        &r.navigation_units,
        &r.navigation_filter,
        "navigation_",
        &registration_recording::csvio::NAV_QUANTITIES,
    )?;
    Ok(RadarInput {
        name: r.name.clone().unwrap_or_else(|| format!("radar {number}")),
        plots,
        plots_file,
        site,
        noise,
        plot_format,
        nav_format,
    })
}

/// A prior 1σ from `v` (finite and > 0), `default` when absent.
fn prior_value(
    v: &Option<Spanned<f64>>,
    key: &str,
    default: f64,
    bad: &Bad<'_>,
) -> Result<f64, InputError> {
    match v {
        None => Ok(default),
        Some(s) if s.get_ref().is_finite() && *s.get_ref() > 0.0 => Ok(*s.get_ref()),
        Some(s) => Err(bad(
            s.span(),
            key,
            format!("a prior 1σ must be finite and > 0, got {}", s.get_ref()),
        )),
    }
}

/// An error at a span of the configuration's text, naming the key.
type Bad<'a> = dyn Fn(std::ops::Range<usize>, &str, String) -> InputError + 'a;

mod format;
mod timing;

#[cfg(test)]
mod tests;
