//! Scenario files (TOML): types, loading and validation with file, key, line and column.

use registration_estimators::PriorSigmas;
use registration_frames::{FrameError, Geodetic};
use registration_sensor::{AttitudeBiases, MeasurementNoise, OffsetBiases, Radar, SensorError};
use serde::{Deserialize, Serialize};
use std::fmt;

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
    /// The target.
    pub target: TargetSpec,
    /// Estimator settings.
    #[serde(default)]
    pub estimator: EstimatorSpec,
    /// The ships (the estimators take two today).
    pub ships: Vec<ShipSpec>,
}

/// Where in a scenario file something is wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioError {
    /// The file name as given.
    pub file: String,
    /// Dotted key path, e.g. `ships[0].radar.sigma_range_m` (empty for whole-file problems).
    pub key: String,
    /// 1-based line and column, when known.
    pub line_col: Option<(usize, usize)>,
    /// What is wrong and what is allowed.
    pub message: String,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some((l, c)) = self.line_col {
            write!(f, ":{l}:{c}")?;
        }
        if !self.key.is_empty() {
            write!(f, ": key `{}`", self.key)?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for ScenarioError {}

/// One step of a key path.
#[derive(Debug, Clone, PartialEq)]
enum Step {
    Key(&'static str),
    Index(usize),
}

struct Problem {
    path: Vec<Step>,
    message: String,
}

fn path_string(path: &[Step]) -> String {
    let mut s = String::new();
    for p in path {
        match p {
            Step::Key(k) => {
                if !s.is_empty() {
                    s.push('.');
                }
                s.push_str(k);
            }
            Step::Index(i) => s.push_str(&format!("[{i}]")),
        }
    }
    s
}

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

/// Span of a key path in the document, by walking the spanned parse tree.
fn span_of(text: &str, path: &[Step]) -> Option<usize> {
    use toml::de::{DeTable, DeValue};
    let doc = DeTable::parse(text).ok()?;
    let mut table = doc.get_ref();
    let mut start = None;
    let mut value: Option<&toml::Spanned<DeValue<'_>>> = None;
    for step in path {
        match step {
            Step::Key(k) => {
                let t = match value {
                    None => table,
                    Some(v) => match v.get_ref() {
                        DeValue::Table(t) => t,
                        _ => return start,
                    },
                };
                let (key, v) = t.iter().find(|(key, _)| key.get_ref().as_ref() == *k)?;
                start = Some(key.span().start);
                value = Some(v);
                table = t;
            }
            Step::Index(i) => {
                let v = value?;
                match v.get_ref() {
                    DeValue::Array(a) => {
                        let item = a.get(*i)?;
                        start = Some(item.span().start);
                        value = Some(item);
                    }
                    _ => return start,
                }
            }
        }
    }
    start
}

impl Scenario {
    /// Parses and validates a scenario from TOML text; `file` names it in errors.
    pub fn from_toml_str(text: &str, file: &str) -> Result<Self, ScenarioError> {
        if text.trim().is_empty() {
            return Err(ScenarioError {
                file: file.into(),
                key: String::new(),
                line_col: None,
                message: "the file is empty; a scenario needs name, seed, runs, scans, period_s, target and ships".into(),
            });
        }
        let scenario: Scenario = toml::from_str(text).map_err(|e| ScenarioError {
            file: file.into(),
            key: String::new(),
            line_col: e.span().map(|s| line_col(text, s.start)),
            message: e.message().trim().to_string(),
        })?;
        if let Some(p) = scenario.problems().into_iter().next() {
            return Err(ScenarioError {
                file: file.into(),
                key: path_string(&p.path),
                line_col: span_of(text, &p.path).map(|o| line_col(text, o)),
                message: p.message,
            });
        }
        Ok(scenario)
    }

    /// Reads, parses and validates a scenario file.
    pub fn load(path: &std::path::Path) -> Result<Self, ScenarioError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ScenarioError {
            file: file.clone(),
            key: String::new(),
            line_col: None,
            message: format!("cannot read: {e}"),
        })?;
        Self::from_toml_str(&text, &file)
    }

    /// Validates a scenario built in code; the error names the key (file `<memory>`).
    pub fn validate(&self) -> Result<(), ScenarioError> {
        match self.problems().into_iter().next() {
            None => Ok(()),
            Some(p) => Err(ScenarioError {
                file: "<memory>".into(),
                key: path_string(&p.path),
                line_col: None,
                message: p.message,
            }),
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

    fn problems(&self) -> Vec<Problem> {
        use Step::{Index, Key};
        let mut out = Vec::new();
        let mut bad = |path: Vec<Step>, message: String| out.push(Problem { path, message });
        fn finite_or(bad: &mut impl FnMut(Vec<Step>, String), path: Vec<Step>, v: f64) -> bool {
            if v.is_finite() {
                true
            } else {
                bad(path, format!("must be a finite number, got {v}"));
                false
            }
        }
        if self.runs == 0 {
            bad(vec![Key("runs")], "must be at least 1".into());
        }
        if self.scans == 0 {
            bad(vec![Key("scans")], "must be at least 1".into());
        }
        if finite_or(&mut bad, vec![Key("period_s")], self.period_s) && self.period_s <= 0.0 {
            bad(
                vec![Key("period_s")],
                format!("must be > 0 s, got {}", self.period_s),
            );
        }
        let geo = |bad: &mut dyn FnMut(Vec<Step>, String), base: Vec<Step>, g: &GeodeticDeg| {
            for (k, v) in [
                ("lat_deg", g.lat_deg),
                ("lon_deg", g.lon_deg),
                ("height_m", g.height_m),
            ] {
                let mut p = base.clone();
                p.push(Key(k));
                if !v.is_finite() {
                    bad(p, format!("must be a finite number, got {v}"));
                } else if k == "lat_deg" && !(-90.0..=90.0).contains(&v) {
                    bad(
                        p,
                        format!("latitude must be within [-90, 90] degrees, got {v}"),
                    );
                }
            }
        };
        if let Some(g) = &self.fusion_centre {
            geo(&mut bad, vec![Key("fusion_centre")], g);
        }
        let vec3 = |bad: &mut dyn FnMut(Vec<Step>, String),
                    base: Vec<Step>,
                    key: &'static str,
                    v: &[f64; 3],
                    nonneg: bool| {
            for x in v {
                let mut p = base.clone();
                p.push(Key(key));
                if !x.is_finite() {
                    bad(p, format!("must be finite numbers, got {x}"));
                } else if nonneg && *x < 0.0 {
                    bad(p, format!("standard deviations must be >= 0, got {x}"));
                }
            }
        };
        let t = &self.target;
        vec3(
            &mut bad,
            vec![Key("target")],
            "position_m",
            &t.position_m,
            false,
        );
        vec3(
            &mut bad,
            vec![Key("target")],
            "velocity_mps",
            &t.velocity_mps,
            false,
        );
        vec3(
            &mut bad,
            vec![Key("target")],
            "process_noise_mps2",
            &t.process_noise_mps2,
            true,
        );
        let e = &self.estimator;
        for (k, v) in [
            ("prior_range_m", e.prior_range_m),
            ("prior_range_gain", e.prior_range_gain),
            ("prior_angle_deg", e.prior_angle_deg),
        ] {
            if !(v.is_finite() && v > 0.0) {
                bad(
                    vec![Key("estimator"), Key(k)],
                    format!("prior standard deviations must be finite and > 0, got {v}"),
                );
            }
        }
        if self.ships.len() != 2 {
            bad(
                vec![Key("ships")],
                format!(
                    "the estimators register exactly two radars; {} ships given",
                    self.ships.len()
                ),
            );
        }
        for (i, s) in self.ships.iter().enumerate() {
            let base = vec![Key("ships"), Index(i)];
            let with = |k: &'static str| {
                let mut p = base.clone();
                p.push(Key(k));
                p
            };
            geo(&mut bad, with("start"), &s.start);
            vec3(&mut bad, base.clone(), "position_m", &s.position_m, false);
            vec3(
                &mut bad,
                base.clone(),
                "velocity_mps",
                &s.velocity_mps,
                false,
            );
            vec3(
                &mut bad,
                base.clone(),
                "process_noise_mps2",
                &s.process_noise_mps2,
                true,
            );
            let r = &s.radar;
            let rp = |k: &'static str| {
                let mut p = with("radar");
                p.push(Key(k));
                p
            };
            for (k, v) in r.bias_fields() {
                finite_or(&mut bad, rp(k), v);
            }
            if r.range_gain.is_finite() && r.range_gain <= -1.0 {
                bad(
                    rp("range_gain"),
                    format!("must be > -1, got {}", r.range_gain),
                );
            }
            for (k, v) in [
                ("sigma_range_m", r.sigma_range_m),
                ("sigma_azimuth", r.sigma_azimuth),
                ("sigma_elevation", r.sigma_elevation),
            ] {
                if finite_or(&mut bad, rp(k), v) && v < 0.0 {
                    bad(rp(k), format!("standard deviations must be >= 0, got {v}"));
                }
            }
        }
        out
    }
}
