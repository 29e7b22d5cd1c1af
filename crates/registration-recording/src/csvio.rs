//! Streaming CSV tables with a header row: radar plots and navigation fixes (the `csv` feature).
//!
//! Columns are found by their header names, in any order; extra columns are ignored (and listed by
//! [`TableReader::extra_columns`], so that the caller can say so). Every value must be a finite
//! number; the first column (`time_s`) must increase strictly from row to row. Lines starting with
//! `#` are comments, blank lines are skipped, and spaces around values are allowed (trimmed in
//! place). One [`csv::ByteRecord`] is reused for every row: reading allocates nothing per row.
//!
//! Inputs may be files, pipes or standard input (`-`), gzip-compressed or not ([`open_source`]);
//! an [`Input`] is read from its source once and then again from a copy. A line longer than
//! [`MAX_LINE_BYTES`] is refused at its line before the rest is read.

mod format;
mod guard;
mod input;
mod nmea;
mod table;

pub use format::{ColumnChoice, Quantity, TableFormat, Unit, parse_iso8601, utc_day};
pub use guard::MAX_LINE_BYTES;
pub use input::{Bytes, Input, STDIN, decoded, open_source};
pub use nmea::{NmeaReader, looks_like_nmea};
pub use table::{TableReader, parse_number};

use crate::error::InputError;
use crate::located::Plot;
use crate::nav::NavFix;
use registration_sensor::Measurement;
use std::collections::HashMap;
use std::io::Read;
use std::path::Path;

/// The columns of a radar plot file.
pub const PLOT_COLUMNS: [&str; 4] = ["time_s", "range_m", "azimuth_deg", "elevation_deg"];
/// The columns of a navigation file.
pub const NAV_COLUMNS: [&str; 4] = ["time_s", "lat_deg", "lon_deg", "height_m"];

/// Largest plot range accepted, metres (40,000 km: the heights the frames are validated to).
pub const MAX_RANGE_M: f64 = 40_000_000.0;
/// Navigation heights accepted, metres: the interval the frames' conversions are validated on
/// against PROJ (`registration-frames/tests/data`), −11 km to 40,000 km.
pub const HEIGHT_LIMITS_M: (f64, f64) = (-11_000.0, 40_000_000.0);

/// The optional track-id column of a plot file.
pub const TRACK_COLUMN: &str = "track";

/// The quantities of a plot file, in [`PLOT_COLUMNS`] order.
pub const PLOT_QUANTITIES: [Quantity; 4] = [
    Quantity::Time,
    Quantity::Range,
    Quantity::Azimuth,
    Quantity::Elevation,
];
/// The quantities of a navigation file, in [`NAV_COLUMNS`] order.
pub const NAV_QUANTITIES: [Quantity; 4] = [
    Quantity::Time,
    Quantity::Latitude,
    Quantity::Longitude,
    Quantity::Height,
];

/// A radar plot file: `time_s,range_m,azimuth_deg,elevation_deg`, optionally `track` (an
/// integer id of the target; rows then in non-decreasing time, strictly increasing per track),
/// or the same quantities as a [`TableFormat`] says.
#[derive(Debug)]
pub struct PlotReader(TableReader<4>, HashMap<u32, (f64, u64)>);

impl PlotReader {
    /// Opens a plot file.
    pub fn open(path: &Path, file: &str) -> Result<Self, InputError> {
        TableReader::open(
            path,
            file,
            PLOT_QUANTITIES,
            Some(Quantity::Track),
            &TableFormat::default(),
        )
        .map(|t| Self(t, HashMap::new()))
    }
    /// A plot table read from `bytes` (named `file` in errors).
    pub fn from_reader(bytes: Bytes, file: &str) -> Result<Self, InputError> {
        Self::from_reader_as(bytes, file, &TableFormat::default())
    }
    /// A plot table read from `bytes` as `format` says.
    pub fn from_reader_as(
        bytes: Bytes,
        file: &str,
        format: &TableFormat,
    ) -> Result<Self, InputError> {
        TableReader::from_reader(bytes, file, PLOT_QUANTITIES, Some(Quantity::Track), format)
            .map(|t| Self(t, HashMap::new()))
    }
    /// The underlying table.
    pub fn table(&self) -> &TableReader<4> {
        &self.0
    }
    /// The next plot. Refuses negative ranges and elevations outside \[−90°, 90°\]; any finite
    /// azimuth is accepted and wrapped into \[0°, 360°).
    pub fn next_plot(&mut self) -> Result<Option<Plot>, InputError> {
        let Some((line, [t, r, az, el])) = self.0.next_row()? else {
            return Ok(None);
        };
        if !(r > 0.0 && r <= MAX_RANGE_M) {
            return Err(InputError::at(
                self.0.file(),
                line,
                format!("range must be > 0 m and <= {MAX_RANGE_M} m (40,000 km), got {r} m"),
            )
            .column(self.0.header(1)));
        }
        if el.abs() > 90.0 {
            return Err(InputError::at(
                self.0.file(),
                line,
                format!("elevation must be within [-90, 90] degrees, got {el}"),
            )
            .column(self.0.header(3)));
        }
        let measurement = Measurement::from_degrees(r, az, el).map_err(|e| {
            InputError::at(self.0.file(), line, format!("invalid measurement: {e}"))
        })?;
        let track_header = self.0.optional_header().unwrap_or(TRACK_COLUMN).to_string();
        let track = match self.0.optional_value() {
            None => 0,
            Some(v) => {
                if !(v >= 0.0 && v <= u32::MAX as f64 && v.fract() == 0.0) {
                    return Err(InputError::at(
                        self.0.file(),
                        line,
                        format!("track must be an integer from 0 to {}, got {v}", u32::MAX),
                    )
                    .column(&track_header));
                }
                let track = v as u32;
                if let Some((t0, l0)) = self.1.insert(track, (t, line))
                    && t <= t0
                {
                    return Err(InputError::at(
                        self.0.file(),
                        line,
                        format!(
                            "time {t} s of track {track} is not after {t0} s of line {l0}; times \
                             must increase strictly within a track"
                        ),
                    )
                    .column(self.0.header(0)));
                }
                track
            }
        };
        Ok(Some(Plot {
            time_s: t,
            measurement,
            line,
            track,
        }))
    }
}

/// A navigation file: `time_s,lat_deg,lon_deg,height_m` (or the same quantities as a
/// [`TableFormat`] says), or an NMEA 0183 log (found by its content: see [`NmeaReader`]).
#[derive(Debug)]
pub struct NavReader(NavInner);

#[derive(Debug)]
enum NavInner {
    Table(Box<TableReader<4>>),
    Nmea(Box<NmeaReader>),
}

/// How many bytes are looked at to tell an NMEA log from a table.
const SNIFF_BYTES: usize = 256;

/// The first bytes of `bytes` (up to `n`), and the whole input again.
fn sniff(mut bytes: Bytes, n: usize) -> std::io::Result<(Vec<u8>, Bytes)> {
    let mut head = Vec::with_capacity(n);
    (&mut bytes).take(n as u64).read_to_end(&mut head)?;
    let again: Bytes = Box::new(std::io::Cursor::new(head.clone()).chain(bytes));
    Ok((head, again))
}

impl NavReader {
    /// Opens a navigation file.
    pub fn open(path: &Path, file: &str) -> Result<Self, InputError> {
        let (bytes, _) = open_source(path)
            .map_err(|e| InputError::file(file, format!("cannot open the file: {e}")))?;
        Self::from_reader(bytes, file)
    }
    /// A navigation table read from `bytes` (named `file` in errors).
    pub fn from_reader(bytes: Bytes, file: &str) -> Result<Self, InputError> {
        Self::from_reader_as(bytes, file, &TableFormat::default())
    }
    /// A navigation table read from `bytes` as `format` says, or an NMEA log (the format then
    /// does not apply; a column map given for one is refused).
    pub fn from_reader_as(
        bytes: Bytes,
        file: &str,
        format: &TableFormat,
    ) -> Result<Self, InputError> {
        let (head, bytes) = sniff(bytes, SNIFF_BYTES)
            .map_err(|e| InputError::file(file, format!("cannot read the file: {e}")))?;
        if looks_like_nmea(&head) {
            if *format != TableFormat::default() {
                return Err(InputError::file(
                    file,
                    "an NMEA 0183 log has no columns: its navigation_columns, navigation_units \
                     or navigation_filter do not apply",
                ));
            }
            return Ok(Self(NavInner::Nmea(Box::new(NmeaReader::new(bytes, file)))));
        }
        TableReader::from_reader(bytes, file, NAV_QUANTITIES, None, format)
            .map(|t| Self(NavInner::Table(Box::new(t))))
    }
    /// Whether the file is an NMEA log.
    pub fn is_nmea(&self) -> bool {
        matches!(self.0, NavInner::Nmea(_))
    }
    /// Header columns that are not used (none for NMEA).
    pub fn extra_columns(&self) -> &[String] {
        match &self.0 {
            NavInner::Table(t) => t.extra_columns(),
            NavInner::Nmea(_) => &[],
        }
    }
    /// Bytes consumed so far.
    pub fn bytes_read(&self) -> u64 {
        match &self.0 {
            NavInner::Table(t) => t.bytes_read(),
            NavInner::Nmea(n) => n.bytes_read(),
        }
    }
    /// The next fix. Refuses latitudes outside \[−90°, 90°\].
    pub fn next_fix(&mut self) -> Result<Option<NavFix>, InputError> {
        let (low, high) = HEIGHT_LIMITS_M;
        let height = |h: f64| {
            format!("height must be within [{low}, {high}] m (−11 km to 40,000 km), got {h} m")
        };
        let table = match &mut self.0 {
            NavInner::Table(t) => t,
            NavInner::Nmea(n) => {
                return match n.next_fix()? {
                    Some(f) if !(low..=high).contains(&f.height_m) => Err(InputError::at(
                        n.file(),
                        f.line,
                        format!(
                            "{} (GGA altitude plus geoid separation)",
                            height(f.height_m)
                        ),
                    )),
                    f => Ok(f),
                };
            }
        };
        let Some((line, [t, lat, lon, h])) = table.next_row()? else {
            return Ok(None);
        };
        if lat.abs() > 90.0 {
            return Err(InputError::at(
                table.file(),
                line,
                format!("latitude must be within [-90, 90] degrees, got {lat}"),
            )
            .column(table.header(1)));
        }
        if !(low..=high).contains(&h) {
            return Err(InputError::at(table.file(), line, height(h)).column(table.header(3)));
        }
        Ok(Some(NavFix {
            time_s: t,
            lat_deg: lat,
            lon_deg: lon,
            height_m: h,
            line,
        }))
    }
}

#[cfg(test)]
mod tests;
