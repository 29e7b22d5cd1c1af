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
pub mod infer;
mod input;
mod nmea;
mod table;

pub use format::{
    ColumnChoice, Quantity, TableFormat, Unit, format_iso8601, parse_iso8601, utc_day,
};
pub use guard::MAX_LINE_BYTES;
pub use input::{Bytes, Input, STDIN, decoded, open_source};
pub use nmea::{NmeaReader, looks_like_nmea};
pub use table::{TableReader, parse_number};

use crate::error::InputError;
use crate::located::Plot;
use crate::nav::NavFix;
use crate::rows::{PlotRules, RowPlace};
use std::io::Read;
use std::path::Path;

/// The columns of a radar plot file.
pub const PLOT_COLUMNS: [&str; 4] = ["time_s", "range_m", "azimuth_deg", "elevation_deg"];
/// The columns of a navigation file.
pub const NAV_COLUMNS: [&str; 4] = ["time_s", "lat_deg", "lon_deg", "height_m"];

pub use crate::rows::{HEIGHT_LIMITS_M, MAX_RANGE_M, TRACK_COLUMN};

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
pub struct PlotReader(TableReader<4>, PlotRules);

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
        .map(|t| Self(t, PlotRules::default()))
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
            .map(|t| Self(t, PlotRules::default()))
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
        let place = RowPlace {
            file: self.0.file(),
            headers: [0, 1, 2, 3].map(|k| self.0.header(k)),
            track: self.0.optional_header(),
        };
        self.1
            .plot(&place, line, t, r, az, el, self.0.optional_value())
            .map(Some)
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
        let table = match &mut self.0 {
            NavInner::Table(t) => t,
            NavInner::Nmea(n) => {
                return match n.next_fix()? {
                    Some(f) => match crate::rows::check_height(f.height_m) {
                        Ok(()) => Ok(Some(f)),
                        Err(m) => Err(InputError::at(
                            n.file(),
                            f.line,
                            format!("{m} (GGA altitude plus geoid separation)"),
                        )),
                    },
                    None => Ok(None),
                };
            }
        };
        let Some((line, [t, lat, lon, h])) = table.next_row()? else {
            return Ok(None);
        };
        let place = RowPlace {
            file: table.file(),
            headers: [0, 1, 2, 3].map(|k| table.header(k)),
            track: None,
        };
        crate::rows::nav_fix(&place, line, t, lat, lon, h).map(Some)
    }
}

#[cfg(test)]
mod tests;
