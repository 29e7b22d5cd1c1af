//! Scenario files (TOML): types, loading and validation with file, key, line and column.
//!
//! A scenario (`scenarios/paper-2013.toml` is the paper's, with a comment on every key) gives
//! `name`, `seed`, `runs`, `scans`, `period_s` (the scan period and the grid of the motion and
//! the navigation), an optional `[fusion_centre]`, `[target]` and/or `[[targets]]`,
//! `[estimator]` (the prior), `[[estimators]]` and two or more `[[ships]]`, each with its
//! `[ships.radar]`: biases, noise and, optionally, its timing ([`RadarSpec::timing`]):
//!
//! * `period_s`: its scan period, s (default: the scenario's `period_s`), finite, > 0 and
//!   giving at most 10⁷ scans over the span;
//! * `first_scan_s`: true time of its first scan, s (default 0), in `[0, scans × period_s)`;
//! * `detection_probability`: each plot reported with this probability (default 1), in (0, 1];
//! * `clock_offset_s`: its clock minus true time, s (default 0; its plots carry its clock),
//!   finite and `|clock_offset_s| < scans × period_s`.
//!
//! Radars with other timing than the defaults are simulated by [`crate::record`]; the Monte Carlo
//! study ([`crate::Study`]) needs them synchronous and refuses them naming the key
//! ([`Scenario::check_synchronous`], [`Scenario::load_for_study`]).

use registration_estimators::{BiasModel, Component, Linearisation, PriorSigmas};
use registration_frames::{FrameError, Geodetic};
use registration_sensor::{AttitudeBiases, MeasurementNoise, OffsetBiases, Radar, SensorError};
use serde::{Deserialize, Serialize};

/// A geodetic position in degrees and metres, as written in scenario files.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GeodeticDeg {
    /// Latitude, degrees, \[−90, 90\].
    pub lat_deg: f64,
    /// Longitude, degrees.
    pub lon_deg: f64,
    /// Ellipsoidal height, metres.
    pub height_m: f64,
}

/// The unit of the angle noise standard deviations.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AngleUnit {
    /// Degrees.
    Deg,
    /// Arc-minutes (1/60 degree).
    Arcmin,
}

impl AngleUnit {
    /// The unit's name as written in scenario files and reports.
    pub fn name(self) -> &'static str {
        match self {
            AngleUnit::Deg => "deg",
            AngleUnit::Arcmin => "arcmin",
        }
    }
    /// Degrees per unit.
    pub fn degrees(self) -> f64 {
        match self {
            AngleUnit::Deg => 1.0,
            AngleUnit::Arcmin => 1.0 / 60.0,
        }
    }
}

/// A radar's biases and noise as written in scenario files.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RadarSpec {
    /// Range offset `Δr`, metres.
    pub range_offset_m: f64,
    /// Range gain `k_r`.
    pub range_gain: f64,
    /// Azimuth offset `Δθ`, degrees.
    pub azimuth_offset_deg: f64,
    /// Elevation offset `Δε`, degrees.
    pub elevation_offset_deg: f64,
    /// Platform yaw bias `Δφ`, degrees.
    pub yaw_deg: f64,
    /// Platform pitch bias `Δη`, degrees.
    pub pitch_deg: f64,
    /// Platform roll bias `Δψ`, degrees.
    pub roll_deg: f64,
    /// Range noise σ, metres.
    pub sigma_range_m: f64,
    /// Azimuth noise σ, in `angle_noise_unit`.
    pub sigma_azimuth: f64,
    /// Elevation noise σ, in `angle_noise_unit`.
    pub sigma_elevation: f64,
    /// Unit of `sigma_azimuth` and `sigma_elevation`.
    pub angle_noise_unit: AngleUnit,
    /// This radar's scan period, seconds (default: the scenario's `period_s`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub period_s: Option<f64>,
    /// True time of this radar's first scan, seconds, in `[0, scans × period_s)` (default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub first_scan_s: Option<f64>,
    /// Probability that a plot of a target is reported, in (0, 1] (default 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub detection_probability: Option<f64>,
    /// This radar's clock minus true time, seconds (default 0): its plots carry true time plus
    /// this offset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clock_offset_s: Option<f64>,
}

/// A radar's timing with the defaults applied ([`RadarSpec::timing`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RadarTiming {
    /// Scan period, seconds.
    pub period_s: f64,
    /// True time of the first scan, seconds.
    pub first_scan_s: f64,
    /// Probability that a plot is reported.
    pub detection_probability: f64,
    /// The radar's clock minus true time, seconds.
    pub clock_offset_s: f64,
}

impl RadarTiming {
    /// The timing of a radar that scans with the scenario (period `period_s` from 0 s), reports
    /// every plot and keeps true time.
    pub fn synchronous(period_s: f64) -> Self {
        Self {
            period_s,
            first_scan_s: 0.0,
            detection_probability: 1.0,
            clock_offset_s: 0.0,
        }
    }
}

impl RadarSpec {
    /// The seven biases with their scenario keys: offsets (m, 1, degrees) then attitude (degrees).
    pub fn bias_fields(&self) -> [(&'static str, f64); 7] {
        [
            ("range_offset_m", self.range_offset_m),
            ("range_gain", self.range_gain),
            ("azimuth_offset_deg", self.azimuth_offset_deg),
            ("elevation_offset_deg", self.elevation_offset_deg),
            ("yaw_deg", self.yaw_deg),
            ("pitch_deg", self.pitch_deg),
            ("roll_deg", self.roll_deg),
        ]
    }

    /// The radar's timing, with the defaults for keys not given (`scenario_period_s` for
    /// `period_s`, 0 s, 1, 0 s).
    pub fn timing(&self, scenario_period_s: f64) -> RadarTiming {
        let d = RadarTiming::synchronous(scenario_period_s);
        RadarTiming {
            period_s: self.period_s.unwrap_or(d.period_s),
            first_scan_s: self.first_scan_s.unwrap_or(d.first_scan_s),
            detection_probability: self
                .detection_probability
                .unwrap_or(d.detection_probability),
            clock_offset_s: self.clock_offset_s.unwrap_or(d.clock_offset_s),
        }
    }

    /// The sensor model; fails on values that [`Scenario::validate`] refuses.
    pub fn radar(&self) -> Result<Radar, SensorError> {
        let u = self.angle_noise_unit.degrees();
        Ok(Radar {
            offset: OffsetBiases::from_degrees(
                self.range_offset_m,
                self.range_gain,
                self.azimuth_offset_deg,
                self.elevation_offset_deg,
            )?,
            attitude: AttitudeBiases::from_degrees(self.yaw_deg, self.pitch_deg, self.roll_deg)?,
            noise: MeasurementNoise::from_degrees(
                self.sigma_range_m,
                self.sigma_azimuth * u,
                self.sigma_elevation * u,
            )?,
        })
    }
}

/// A ship: geodetic start, constant-velocity motion in its own initial ENU frame, and its radar.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShipSpec {
    /// A name for reports.
    pub name: String,
    /// Initial geodetic position (origin of the ship's motion frame).
    pub start: GeodeticDeg,
    /// Initial position in that frame, metres (East, North, Up).
    pub position_m: [f64; 3],
    /// Velocity, m/s.
    pub velocity_mps: [f64; 3],
    /// Process noise σ per axis, m/s² (piecewise-constant white acceleration).
    pub process_noise_mps2: [f64; 3],
    /// The radar on this ship.
    pub radar: RadarSpec,
}

/// The target: constant velocity in the fusion-centre ENU frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetSpec {
    /// Initial position, metres (East, North, Up of the fusion centre).
    pub position_m: [f64; 3],
    /// Velocity, m/s.
    pub velocity_mps: [f64; 3],
    /// Process noise σ per axis, m/s².
    pub process_noise_mps2: [f64; 3],
}

/// The estimators' prior (zero mean).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EstimatorSpec {
    /// Prior σ of range offsets, metres.
    pub prior_range_m: f64,
    /// Prior σ of range gains.
    pub prior_range_gain: f64,
    /// Prior σ of every angle, degrees.
    pub prior_angle_deg: f64,
}

impl Default for EstimatorSpec {
    fn default() -> Self {
        let p = PriorSigmas::default();
        Self {
            prior_range_m: p.range_m,
            prior_range_gain: p.range_gain,
            prior_angle_deg: p.angle_rad.to_degrees(),
        }
    }
}

impl EstimatorSpec {
    /// The prior in internal units.
    pub fn prior(&self) -> PriorSigmas {
        PriorSigmas {
            range_m: self.prior_range_m,
            range_gain: self.prior_range_gain,
            angle_rad: self.prior_angle_deg.to_radians(),
        }
    }
}

/// A complete scenario (section 3 of the paper is `scenarios/paper-2013.toml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name, used for output folders.
    pub name: String,
    /// One line of description.
    #[serde(default)]
    pub description: String,
    /// Seed of the Monte Carlo study.
    pub seed: u64,
    /// Number of Monte Carlo runs.
    pub runs: usize,
    /// Number of scans per run.
    pub scans: usize,
    /// Sampling period, seconds.
    pub period_s: f64,
    /// Origin of the target's frame; the first ship's start when absent.
    #[serde(default)]
    pub fusion_centre: Option<GeodeticDeg>,
    /// The target of a one-target scenario (`[target]`); use `targets` for several.
    #[serde(default)]
    pub target: Option<TargetSpec>,
    /// The targets (`[[targets]]`), each a track of its own; after `target` if both are given.
    #[serde(default)]
    pub targets: Vec<TargetSpec>,
    /// The estimators' prior.
    #[serde(default)]
    pub estimator: EstimatorSpec,
    /// The estimators compared (`[[estimators]]`); AAM and OBEM linearised at the measurements
    /// (the paper's) when absent.
    #[serde(default)]
    pub estimators: Vec<EstimatorEntry>,
    /// The ships, two or more, each with its radar.
    pub ships: Vec<ShipSpec>,
}

/// One estimator of a study: a bias model and a method.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EstimatorEntry {
    /// Name in metrics and reports (default: the model's name); unique within a scenario.
    #[serde(default)]
    pub name: Option<String>,
    /// `aam`, `obem`, `merged` (of every ship's radar), or a list of component keys
    /// (`["range_offset_1_m", "roll_2_deg"]`).
    pub model: ModelName,
    /// The method: `kalman` (the recursive Kalman filter), the only one for now.
    #[serde(default = "kalman")]
    pub method: String,
    /// Where the filter is linearised: `measured` (the paper's, default), `fused` or
    /// `iterated` (relinearised at the running estimate, one pass).
    #[serde(default = "measured")]
    pub linearisation: String,
}

fn kalman() -> String {
    "kalman".into()
}
fn measured() -> String {
    "measured".into()
}

/// A model given by name or as a list of component keys.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum ModelName {
    /// `aam`, `obem` or `merged`.
    Named(String),
    /// Component keys.
    Keys(Vec<String>),
}

impl EstimatorEntry {
    /// An entry for a named model with the paper's linearisation.
    pub fn named(model: &str) -> Self {
        Self {
            name: None,
            model: ModelName::Named(model.into()),
            method: kalman(),
            linearisation: measured(),
        }
    }
    /// The display name.
    pub fn label(&self) -> String {
        match (&self.name, &self.model) {
            (Some(n), _) => n.clone(),
            (None, ModelName::Named(m)) => m.clone(),
            (None, ModelName::Keys(_)) => "custom".into(),
        }
    }
    /// The bias model for `radars` radars.
    pub fn bias_model(&self, radars: usize) -> Result<BiasModel, String> {
        let m = match &self.model {
            ModelName::Named(n) => BiasModel::by_name_for(n, radars).ok_or_else(|| {
                format!("unknown model `{n}`: use aam, obem, merged or a list of component keys")
            })?,
            ModelName::Keys(keys) => {
                let mut comps = Vec::new();
                for k in keys {
                    comps.push(Component::from_key(k).ok_or_else(|| {
                        format!(
                            "`{k}` is not a component key (e.g. range_offset_1_m, azimuth_minus_yaw_2_deg, roll_3_deg)"
                        )
                    })?);
                }
                BiasModel::custom(self.label(), comps).map_err(|e| e.to_string())?
            }
        };
        m.check_radars(radars).map_err(|e| e.to_string())?;
        Ok(m)
    }
    /// The linearisation.
    pub fn linearisation(&self) -> Result<Linearisation, String> {
        Linearisation::parse(&self.linearisation)
    }
}

/// Where in a scenario file something is wrong: the workspace's one located error, its key the
/// dotted path (`ships[0].radar.sigma_range_m`).
pub use registration_recording::InputError;

mod locate;
mod validate;

/// A problem located in the scenario's text.
fn located(text: &str, file: &str, p: locate::Problem) -> InputError {
    InputError::in_toml(
        file,
        span_of(text, &p.path).map(|o| registration_recording::line_col(text, o)),
        &path_string(&p.path),
        // Problems quote names from the file (models, methods): cut them.
        registration_recording::shortened(&p.message),
    )
}

/// The scenarios shipped with the crate (the repository's `scenarios/`), by name: what
/// [`Scenario::load`] reads for a path that names no file but one of these.
pub const BUILT_IN: [(&str, &str); 6] = [
    ("paper-2013", include_str!("../scenarios/paper-2013.toml")),
    (
        "paper-2013-arcmin",
        include_str!("../scenarios/paper-2013-arcmin.toml"),
    ),
    ("three-ships", include_str!("../scenarios/three-ships.toml")),
    (
        "async-two-ships",
        include_str!("../scenarios/async-two-ships.toml"),
    ),
    (
        "async-three-targets",
        include_str!("../scenarios/async-three-targets.toml"),
    ),
    ("async-clock", include_str!("../scenarios/async-clock.toml")),
];

/// A scenario file's text and its name in errors; a path that names no file but a built-in
/// scenario ([`BUILT_IN`]) gives that scenario, named `built-in scenario NAME`.
fn read(path: &std::path::Path) -> Result<(String, String), InputError> {
    let file = path.display().to_string();
    if !path.exists()
        && let Some((name, text)) = BUILT_IN.iter().find(|(n, _)| path.as_os_str() == *n)
    {
        return Ok((text.to_string(), format!("built-in scenario {name}")));
    }
    let text = registration_recording::read_text_file(path).map_err(|e| {
        let mut message = e.message;
        if !path.exists() {
            let names: Vec<&str> = BUILT_IN.iter().map(|(n, _)| *n).collect();
            message.push_str(&format!(
                "; give a scenario file, or the name of a built-in scenario: {}",
                names.join(", ")
            ));
        }
        InputError::in_toml(file.clone(), e.line_col, "", message)
    })?;
    Ok((text, file))
}

use locate::{path_string, span_of};
pub use locate::{toml_error_parts, toml_key_at};

impl Scenario {
    /// Parses and validates a scenario from TOML text; `file` names it in errors.
    pub fn from_toml_str(text: &str, file: &str) -> Result<Self, InputError> {
        if text.trim().is_empty() {
            return Err(InputError::file(
                file,
                "the file is empty; a scenario needs name, seed, runs, scans, period_s, target (or targets) and ships",
            ));
        }
        let scenario: Scenario = toml::from_str(text).map_err(|e| {
            let (at, key, message) = toml_error_parts(text, &e);
            InputError::in_toml(file, at, &key.unwrap_or_default(), message)
        })?;
        if let Some(p) = scenario.problems().into_iter().next() {
            return Err(located(text, file, p));
        }
        Ok(scenario)
    }

    /// Parses and validates a scenario for the Monte Carlo study, which also needs synchronous
    /// radars ([`Scenario::check_synchronous`]); the error names file, line and key.
    pub fn from_toml_str_for_study(text: &str, file: &str) -> Result<Self, InputError> {
        let scenario = Self::from_toml_str(text, file)?;
        match scenario.study_problems().into_iter().next() {
            Some(p) => Err(located(text, file, p)),
            None => Ok(scenario),
        }
    }

    /// Reads, parses and validates a scenario file, or a built-in scenario by name
    /// ([`BUILT_IN`]: `paper-2013`, ...) when no file has that path.
    pub fn load(path: &std::path::Path) -> Result<Self, InputError> {
        let (text, file) = read(path)?;
        Self::from_toml_str(&text, &file)
    }

    /// Reads a scenario file for the Monte Carlo study ([`Scenario::from_toml_str_for_study`]).
    pub fn load_for_study(path: &std::path::Path) -> Result<Self, InputError> {
        let (text, file) = read(path)?;
        Self::from_toml_str_for_study(&text, &file)
    }

    /// Whether the Monte Carlo study can run this scenario: every radar scans with the scenario
    /// (its `period_s`, from 0 s), reports every plot and keeps true time. The error names the
    /// first radar key that differs (file `<memory>`); [`Study::new`](crate::Study::new) calls
    /// it. `radar-registration simulate` writes recordings of any timing ([`crate::record`]).
    pub fn check_synchronous(&self) -> Result<(), InputError> {
        first_problem(self.study_problems())
    }

    /// The recording's span, seconds: `scans × period_s` (every plot's true time is in
    /// `[0, span)`).
    pub fn span_s(&self) -> f64 {
        self.scans as f64 * self.period_s
    }

    /// Every radar's timing with the defaults applied, in ship order.
    pub fn timings(&self) -> Vec<RadarTiming> {
        self.ships
            .iter()
            .map(|s| s.radar.timing(self.period_s))
            .collect()
    }

    /// Validates a scenario built in code; the error names the key (file `<memory>`).
    pub fn validate(&self) -> Result<(), InputError> {
        first_problem(self.problems())
    }

    /// Every target: `target`, then `targets`.
    pub fn all_targets(&self) -> Vec<TargetSpec> {
        self.target.iter().chain(&self.targets).copied().collect()
    }

    /// The estimators of the study (AAM and OBEM when none are listed).
    pub fn all_estimators(&self) -> Vec<EstimatorEntry> {
        if self.estimators.is_empty() {
            vec![EstimatorEntry::named("aam"), EstimatorEntry::named("obem")]
        } else {
            self.estimators.clone()
        }
    }

    /// The fusion centre (the target frame's origin); fails on values that
    /// [`Scenario::validate`] refuses.
    pub fn fusion_centre(&self) -> Result<Geodetic, FrameError> {
        let g = match (self.fusion_centre, self.ships.first()) {
            (Some(g), _) => g,
            (None, Some(s)) => s.start,
            (None, None) => GeodeticDeg {
                lat_deg: f64::NAN,
                lon_deg: 0.0,
                height_m: 0.0,
            },
        };
        Geodetic::from_degrees(g.lat_deg, g.lon_deg, g.height_m)
    }
}

/// The first of `problems` as the error of a scenario built in code (file `<memory>`).
fn first_problem(problems: Vec<locate::Problem>) -> Result<(), InputError> {
    match problems.into_iter().next() {
        None => Ok(()),
        Some(p) => Err(InputError::in_toml(
            "<memory>",
            None,
            &path_string(&p.path),
            p.message,
        )),
    }
}
