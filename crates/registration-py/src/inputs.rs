//! Arrays and keyword options as a recording and a configuration.
//!
//! Each plot array is checked row by row with the rules every reader uses
//! (`registration_recording::rows`); the options become the same configuration keys as
//! `estimate.toml`'s and are validated by the same code ([`Config::from_toml_str`]),
//! so a bad option gets the message a bad key gets.

use numpy::PyReadonlyArray2;
use numpy::ndarray::ArrayView2;
use registration_app::config::Config;
use registration_frames::Geodetic;
use registration_recording::csvio::{NAV_COLUMNS, PLOT_COLUMNS};
use registration_recording::rows::{self, PlotRules, RowPlace, TimeOrder};
use registration_recording::{InputError, NavFix, Plot, RadarRecording, Site};
use registration_sensor::MeasurementNoise;
use std::path::Path;

/// The name configuration errors of array inputs carry (instead of a file).
pub const OPTIONS: &str = "options";

/// One radar's arrays, as Python gave them.
pub struct RadarArrays<'py> {
    /// `(n, 4)` or `(n, 5)`: time_s, range_m, azimuth_deg, elevation_deg[, track].
    pub plots: PyReadonlyArray2<'py, f64>,
    /// `(m, 4)`: time_s, lat_deg, lon_deg, height_m; or `None` with a site.
    pub navigation: Option<PyReadonlyArray2<'py, f64>>,
    /// A fixed site: lat_deg, lon_deg, height_m.
    pub site: Option<[f64; 3]>,
    /// range_m, azimuth_deg, elevation_deg.
    pub sigmas: [f64; 3],
    /// A name for messages.
    pub name: Option<String>,
}

/// A bad argument: its message (raised as `ValueError`).
#[derive(Debug)]
pub struct BadArgument(pub String);

impl From<InputError> for BadArgument {
    fn from(e: InputError) -> Self {
        BadArgument(describe(&e))
    }
}

/// An input error as a Python user reads it: arrays by row (0-based), options by keyword.
pub fn describe(e: &InputError) -> String {
    let is_array = e.file.starts_with("plots[") || e.file.starts_with("navigation[");
    let subject = match &e.subject {
        Some(registration_recording::Subject::Column(c)) => format!(", column `{c}`"),
        Some(registration_recording::Subject::Key(k)) => format!(" `{k}`"),
        None => String::new(),
    };
    if is_array {
        let row = e.line.map(|l| format!(", row {l}")).unwrap_or_default();
        let message = e.message.replace(" of line ", " of row ");
        format!("{}{row}{subject}: {message}", e.file)
    } else if e.file == OPTIONS {
        format!("option{subject}: {}", e.message)
    } else {
        e.to_string()
    }
}

/// A message that names an array's place as `plots[0]:12` (the form of a file's line), named
/// by row instead: `plots[0], row 12`.
pub fn rows_named(text: &str) -> String {
    let mut out = String::with_capacity(text.len() + 8);
    let mut rest = text;
    while let Some((i, len)) = ["plots[", "navigation["]
        .iter()
        .filter_map(|p| rest.find(p).map(|i| (i, p.len())))
        .min()
    {
        let after = &rest[i + len..];
        let k = after.bytes().take_while(u8::is_ascii_digit).count();
        let tail = &after[k..];
        let n = tail
            .strip_prefix("]:")
            .map_or(0, |t| t.bytes().take_while(u8::is_ascii_digit).count());
        if k > 0 && n > 0 {
            out.push_str(&rest[..i + len + k + 1]);
            out.push_str(", row ");
            out.push_str(&tail[2..2 + n]);
            rest = &tail[2 + n..];
        } else {
            out.push_str(&rest[..i + len]);
            rest = after;
        }
    }
    out.push_str(rest);
    out
}

fn columns(a: &ArrayView2<'_, f64>, name: &str, allowed: &[usize]) -> Result<(), BadArgument> {
    let (rows, cols) = a.dim();
    if !allowed.contains(&cols) {
        let want: Vec<String> = allowed.iter().map(|c| c.to_string()).collect();
        return Err(BadArgument(format!(
            "{name} must have {} columns, got an array of shape ({rows}, {cols})",
            want.join(" or ")
        )));
    }
    if rows == 0 {
        return Err(BadArgument(format!("{name} is empty (shape (0, {cols}))")));
    }
    Ok(())
}

/// The first four values of a row, each finite, and the row in time order (`strict`: times
/// increase strictly).
fn checked_row(
    place: &RowPlace<'_>,
    order: &mut TimeOrder,
    line: u64,
    row: numpy::ndarray::ArrayView1<'_, f64>,
    strict: bool,
) -> Result<[f64; 4], InputError> {
    let mut v = [0.0; 4];
    for (c, x) in v.iter_mut().enumerate() {
        *x = rows::finite(place, line, c, row[c])?;
    }
    order.check(place.file, place.headers[0], line, v[0], strict)?;
    Ok(v)
}

/// Radar `k`'s plots from an `(n, 4)` or `(n, 5)` array, every row checked.
pub fn plots_of(a: &ArrayView2<'_, f64>, k: usize) -> Result<Vec<Plot>, BadArgument> {
    let name = format!("plots[{k}]");
    columns(a, &name, &[4, 5])?;
    let has_track = a.ncols() == 5;
    let place = RowPlace {
        file: &name,
        headers: PLOT_COLUMNS,
        track: has_track.then_some(registration_recording::TRACK_COLUMN),
    };
    let mut rules = PlotRules::default();
    let mut order = TimeOrder::default();
    let mut out = Vec::with_capacity(a.nrows());
    for (i, row) in a.rows().into_iter().enumerate() {
        let line = i as u64;
        let v = checked_row(&place, &mut order, line, row, !has_track)?;
        let track = has_track.then(|| row[4]);
        if let Some(t) = track
            && !t.is_finite()
        {
            return Err(BadArgument(format!(
                "{name}, row {i}, column `track`: `{t}` is not a finite number"
            )));
        }
        out.push(rules.plot(&place, line, v[0], v[1], v[2], v[3], track)?);
    }
    Ok(out)
}

/// Radar `k`'s navigation from an `(m, 4)` array, every row checked.
pub fn navigation_of(a: &ArrayView2<'_, f64>, k: usize) -> Result<Vec<NavFix>, BadArgument> {
    let name = format!("navigation[{k}]");
    columns(a, &name, &[4])?;
    let place = RowPlace {
        file: &name,
        headers: NAV_COLUMNS,
        track: None,
    };
    let mut order = TimeOrder::default();
    let mut out = Vec::with_capacity(a.nrows());
    for (i, row) in a.rows().into_iter().enumerate() {
        let line = i as u64;
        let v = checked_row(&place, &mut order, line, row, true)?;
        out.push(rows::nav_fix(&place, line, v[0], v[1], v[2], v[3])?);
    }
    Ok(out)
}

fn toml_float(x: f64) -> toml::Value {
    toml::Value::Float(x)
}

/// The configuration and recording of arrays and options (`options` holds configuration keys
/// such as `model`, `estimator`, `pairing_tolerance_s`, already as TOML values).
pub fn recording(
    radars: &[RadarArrays<'_>],
    options: toml::Table,
) -> Result<(Config, Vec<RadarRecording>), BadArgument> {
    if radars.len() < 2 {
        return Err(BadArgument(format!(
            "registration needs two or more radars: plots has {} array(s)",
            radars.len()
        )));
    }
    let mut table = options;
    let mut entries = Vec::with_capacity(radars.len());
    let mut recorded = Vec::with_capacity(radars.len());
    for (k, r) in radars.iter().enumerate() {
        let name = r.name.clone().unwrap_or_else(|| format!("radar {}", k + 1));
        for (c, (what, x)) in ["range_m", "azimuth_deg", "elevation_deg"]
            .iter()
            .zip(r.sigmas)
            .enumerate()
        {
            if !(x.is_finite() && x > 0.0) {
                return Err(BadArgument(format!(
                    "sigmas[{k}][{c}] ({what}) must be finite and > 0, got {x}"
                )));
            }
        }
        let noise = MeasurementNoise::from_degrees(r.sigmas[0], r.sigmas[1], r.sigmas[2])
            .map_err(|e| BadArgument(format!("sigmas[{k}]: {e}")))?;
        let mut entry = toml::Table::new();
        entry.insert("name".into(), toml::Value::String(name));
        entry.insert("plots".into(), toml::Value::String(format!("plots[{k}]")));
        for (key, x) in ["sigma_range_m", "sigma_azimuth_deg", "sigma_elevation_deg"]
            .iter()
            .zip(r.sigmas)
        {
            entry.insert((*key).into(), toml_float(x));
        }
        let site = match (&r.navigation, r.site) {
            (Some(nav), None) => {
                entry.insert(
                    "navigation".into(),
                    toml::Value::String(format!("navigation[{k}]")),
                );
                Site::Navigation(navigation_of(&nav.as_array(), k)?)
            }
            (None, Some([lat, lon, h])) => {
                let g = Geodetic::from_degrees(lat, lon, h)
                    .map_err(|e| BadArgument(format!("sites[{k}]: invalid site: {e}")))?;
                rows::check_height(h).map_err(|m| BadArgument(format!("sites[{k}]: {m}")))?;
                let mut s = toml::Table::new();
                for (key, x) in ["lat_deg", "lon_deg", "height_m"].iter().zip([lat, lon, h]) {
                    s.insert((*key).into(), toml_float(x));
                }
                entry.insert("site".into(), toml::Value::Table(s));
                Site::Fixed(g)
            }
            (Some(_), Some(_)) => {
                return Err(BadArgument(format!(
                    "radar {}: give either navigation[{k}] or sites[{k}], not both",
                    k + 1
                )));
            }
            (None, None) => {
                return Err(BadArgument(format!(
                    "radar {}: give its ship's navigation (navigation[{k}], an (m, 4) array) \
                     or a fixed site (sites[{k}] = (lat_deg, lon_deg, height_m))",
                    k + 1
                )));
            }
        };
        recorded.push(RadarRecording {
            name: format!("plots[{k}]"),
            plots: plots_of(&r.plots.as_array(), k)?,
            site,
            noise,
        });
        entries.push(toml::Value::Table(entry));
    }
    for reserved in ["radars", "radar1", "radar2"] {
        if table.contains_key(reserved) {
            return Err(BadArgument(format!(
                "option `{reserved}` is not allowed: give the radars as plots, navigation or \
                 sites, and sigmas"
            )));
        }
    }
    table.insert("radars".into(), toml::Value::Array(entries));
    let text = toml::to_string(&table)
        .map_err(|e| BadArgument(format!("the options cannot be written as TOML: {e}")))?;
    let cfg = Config::from_toml_str(&text, OPTIONS, Path::new("")).map_err(|mut e| {
        // Lines of the generated text mean nothing to the caller.
        (e.line, e.col) = (None, None);
        BadArgument::from(e)
    })?;
    Ok((cfg, recorded))
}
