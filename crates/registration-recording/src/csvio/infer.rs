//! What a logger's file holds, inferred from its header and first rows: which column is which
//! quantity, in which unit or time format, which columns look like a track id or a quality flag,
//! and whether a navigation file is an NMEA 0183 log (for `radar-registration init`).
//!
//! * A header of [`Quantity::headers`] (`range_km`, `time_utc`) is read without a map. Other
//!   headers are matched case-insensitively against [`aliases`] with an optional unit after `_`,
//!   a space or in brackets (`Range (km)`, `az_rad`, `timestamp_utc`), the unit one of
//!   [`Quantity::units`] or spelled out (`degrees`, `metres`).
//! * Without a unit in the header, the values decide: time as ISO 8601 when every value parses
//!   as one, Unix seconds when the numbers lie in [`UNIX_SECONDS`], else seconds of the
//!   recording's own epoch; range in km when its median would be implausibly close in metres
//!   ([`crate::plausible::median_range_looks_small`]); angles in radians when the plausibility
//!   rule says so ([`crate::plausible::angles_look_like_radians`]); latitude, longitude in
//!   degrees, heights in metres.
//! * A column named like a flag ([`FLAG_NAMES`]) or holding a few distinct words is reported
//!   with the values seen; which value marks the good rows is not guessed.
//! * Only the first [`SAMPLE_ROWS`] data rows are looked at.
//!
//! Every choice carries its reason, for the configuration's comments.

mod names;
mod values;

pub use names::{FLAG_NAMES, aliases};

use super::format::{Quantity, Unit, parse_iso8601};
use super::input::Bytes;
use super::nmea::{NmeaReader, looks_like_nmea};
use super::table::parse_number;
use super::{NAV_QUANTITIES, PLOT_QUANTITIES, SNIFF_BYTES, sniff};
use crate::error::{InputError, quoted};
use names::{HeaderMatch, header_match, normalise};
use std::collections::HashMap;
use std::io::{BufRead, Read};
use values::{Values, accepted_names, median, read_sample, unit_from_values};

/// Data rows (or NMEA lines) looked at per file.
pub const SAMPLE_ROWS: usize = 2000;
/// Numbers of a time column in this interval are read as Unix seconds (1973 to 2286).
pub const UNIX_SECONDS: (f64, f64) = (1e8, 1e10);
/// Most distinct values of a column reported as a flag.
pub const MAX_FLAG_VALUES: usize = 8;
/// Which kind of table a file is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TableKind {
    /// A radar's plots.
    Plots,
    /// A ship's navigation.
    Navigation,
}

impl TableKind {
    /// Its quantities, the required ones first (plots: also the optional track).
    pub fn quantities(self) -> &'static [Quantity] {
        const PLOTS: [Quantity; 5] = [
            PLOT_QUANTITIES[0],
            PLOT_QUANTITIES[1],
            PLOT_QUANTITIES[2],
            PLOT_QUANTITIES[3],
            Quantity::Track,
        ];
        match self {
            TableKind::Plots => &PLOTS,
            TableKind::Navigation => &NAV_QUANTITIES,
        }
    }

    fn noun(self) -> &'static str {
        match self {
            TableKind::Plots => "plot file",
            TableKind::Navigation => "navigation file",
        }
    }
}

/// One quantity's column as inferred.
#[derive(Debug, Clone, PartialEq)]
pub struct InferredColumn {
    /// The quantity.
    pub quantity: Quantity,
    /// The header that holds it.
    pub header: String,
    /// Its unit's name in [`Quantity::units`] (`"km"`, `"iso8601"`).
    pub unit_name: &'static str,
    /// Its unit.
    pub unit: Unit,
    /// Whether the reader needs it named (`columns = { <key> = "<header>" }`): the header is
    /// not one of [`Quantity::headers`], or another of them is also in the file.
    pub needs_map: bool,
    /// Whether the reader needs its unit said (`units = { <key> = "<unit>" }`): the header's
    /// name does not say it to the reader.
    pub needs_unit: bool,
    /// Why: what in the header or the values made the choice.
    pub reason: String,
}

/// A column that looks like a quality flag, with the values seen in the sample and their
/// counts, most frequent first.
#[derive(Debug, Clone, PartialEq)]
pub struct FlagColumn {
    /// Its header.
    pub header: String,
    /// The values seen and how many rows held each (at most [`MAX_FLAG_VALUES`]).
    pub values: Vec<(String, usize)>,
    /// Why it looks like a flag.
    pub reason: String,
}

/// What a CSV table holds, as inferred from its header and first rows.
#[derive(Debug, Clone, PartialEq)]
pub struct InferredTable {
    /// The file's name in messages.
    pub file: String,
    /// Plots or navigation.
    pub kind: TableKind,
    /// The columns found, in [`TableKind::quantities`] order (the track only if found).
    pub columns: Vec<InferredColumn>,
    /// Columns that look like quality flags.
    pub flags: Vec<FlagColumn>,
    /// Columns not used.
    pub ignored: Vec<String>,
    /// Data rows looked at.
    pub rows: usize,
    /// Whether those were all the file's rows.
    pub complete: bool,
    /// What looks doubtful (for `warning:` lines).
    pub warnings: Vec<String>,
    /// The first row's time in the inferred unit (seconds; Unix seconds for ISO).
    pub first_time_s: Option<f64>,
    /// The median interval between consecutive rows (of a track, for plots), seconds.
    pub median_interval_s: Option<f64>,
    /// The distinct times of the rows looked at, in file order, seconds (Unix seconds for
    /// ISO).
    pub times_s: Vec<f64>,
}

impl InferredTable {
    /// The column of `q`, if found.
    pub fn column(&self, q: Quantity) -> Option<&InferredColumn> {
        self.columns.iter().find(|c| c.quantity == q)
    }

    /// Whether its times are Unix seconds (Unix numbers or ISO 8601), which NMEA logs use.
    pub fn unix_time(&self) -> bool {
        self.column(Quantity::Time)
            .is_some_and(|c| c.unit_name != "s")
    }

    /// The format the reader needs for it (the maps `init` writes; no filter, no offset).
    pub fn format(&self) -> super::TableFormat {
        let columns = self
            .columns
            .iter()
            .filter(|c| c.needs_map || c.needs_unit)
            .map(|c| {
                (
                    c.quantity,
                    super::ColumnChoice {
                        header: c.needs_map.then(|| c.header.clone()),
                        unit: c.needs_unit.then_some(c.unit),
                    },
                )
            })
            .collect();
        super::TableFormat {
            columns,
            ..Default::default()
        }
    }
}

/// What an NMEA 0183 navigation log holds.
#[derive(Debug, Clone, PartialEq)]
pub struct NmeaSummary {
    /// The file's name in messages.
    pub file: String,
    /// Sentence types seen (`GGA`, `RMC`, ...) and their counts, most frequent first.
    pub sentences: Vec<(String, usize)>,
    /// GGA fixes read.
    pub fixes: usize,
    /// GGA fixes dropped (quality 0, repeats).
    pub dropped: u64,
    /// Lines looked at.
    pub lines: usize,
    /// Whether those were all the file's lines.
    pub complete: bool,
    /// The first fix's time, Unix seconds.
    pub first_time_s: Option<f64>,
    /// The median interval between fixes, seconds.
    pub median_interval_s: Option<f64>,
}

/// What a navigation file holds.
#[derive(Debug, Clone, PartialEq)]
pub enum InferredNavigation {
    /// An NMEA 0183 log.
    Nmea(NmeaSummary),
    /// A CSV table.
    Table(InferredTable),
}

impl InferredNavigation {
    /// The first fix's time, seconds.
    pub fn first_time_s(&self) -> Option<f64> {
        match self {
            InferredNavigation::Nmea(n) => n.first_time_s,
            InferredNavigation::Table(t) => t.first_time_s,
        }
    }

    /// Whether its times are Unix seconds.
    pub fn unix_time(&self) -> bool {
        match self {
            InferredNavigation::Nmea(_) => true,
            InferredNavigation::Table(t) => t.unix_time(),
        }
    }
}

/// Infers the columns of a plot file (`file` names it in messages).
pub fn infer_plots(bytes: Bytes, file: &str) -> Result<InferredTable, InputError> {
    infer_table(bytes, file, TableKind::Plots)
}

/// Infers what a navigation file is: an NMEA 0183 log (its first character `$` or `!`, its
/// sentences with checksums) or a CSV table, and its columns.
pub fn infer_navigation(bytes: Bytes, file: &str) -> Result<InferredNavigation, InputError> {
    let (head, bytes) = sniff(bytes, SNIFF_BYTES)
        .map_err(|e| InputError::file(file, format!("cannot read the file: {e}")))?;
    if looks_like_nmea(&head) {
        return infer_nmea(bytes, file).map(InferredNavigation::Nmea);
    }
    infer_table(bytes, file, TableKind::Navigation).map(InferredNavigation::Table)
}

/// Reads the first [`SAMPLE_ROWS`] lines of an NMEA log: the sentence types, then its fixes
/// through [`NmeaReader`] (checksums checked).
fn infer_nmea(bytes: Bytes, file: &str) -> Result<NmeaSummary, InputError> {
    let mut reader = std::io::BufReader::new(bytes.take(SAMPLE_ROWS as u64 * 1024));
    let mut text = Vec::new();
    let mut counts: HashMap<String, usize> = HashMap::new();
    let mut lines = 0;
    let mut complete = true;
    let mut line = Vec::new();
    loop {
        if lines == SAMPLE_ROWS {
            complete = reader.fill_buf().is_ok_and(|b| b.is_empty());
            break;
        }
        line.clear();
        let n = reader
            .read_until(b'\n', &mut line)
            .map_err(|e| InputError::file(file, format!("cannot read the file: {e}")))?;
        if n == 0 {
            break;
        }
        if !line.ends_with(b"\n") && reader.get_ref().limit() == 0 {
            // A line cut by the sample's byte limit.
            complete = false;
            break;
        }
        lines += 1;
        let s = String::from_utf8_lossy(&line);
        let s = s.trim();
        if s.starts_with('$') || s.starts_with('!') {
            if !s
                .rsplit_once('*')
                .is_some_and(|(_, sum)| sum.len() == 2 && u8::from_str_radix(sum, 16).is_ok())
            {
                return Err(InputError::at(
                    file,
                    lines as u64,
                    format!(
                        "`{}` starts like an NMEA 0183 sentence but has no checksum (`*hh` at \
                         its end); the tool reads NMEA logs with checksums",
                        quoted(s)
                    ),
                ));
            }
            let kind: String = s.chars().skip(3).take(3).collect();
            *counts.entry(kind).or_default() += 1;
        }
        text.extend_from_slice(&line);
    }
    let mut nmea = NmeaReader::new(Box::new(std::io::Cursor::new(text)), file);
    let mut times = Vec::new();
    while let Some(f) = nmea.next_fix()? {
        times.push(f.time_s);
    }
    let intervals = times.windows(2).map(|w| w[1] - w[0]).collect();
    let mut sentences: Vec<(String, usize)> = counts.into_iter().collect();
    sentences.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    Ok(NmeaSummary {
        file: file.to_string(),
        sentences,
        fixes: times.len(),
        dropped: nmea.dropped(),
        lines,
        complete,
        first_time_s: times.first().copied(),
        median_interval_s: median(intervals),
    })
}

fn infer_table(bytes: Bytes, file: &str, kind: TableKind) -> Result<InferredTable, InputError> {
    let sample = read_sample(bytes, file, kind)?;
    let at_header = |m: String| InputError::at(file, sample.header_line, m);
    let found = &sample.found;
    if found.len() == 1 {
        for (sep, name) in [(';', "semicolons"), ('\t', "tabs"), ('|', "bars")] {
            if found[0].contains(sep) {
                return Err(at_header(format!(
                    "the header `{}` is separated by {name}: the reader reads comma-separated \
                     files only; convert the file (with a decimal comma, the decimals first)",
                    sample.shown
                )));
            }
        }
    }
    if found.iter().all(|f| f.parse::<f64>().is_ok()) {
        return Err(at_header(format!(
            "the first row `{}` looks like data: the {} needs a header row naming its columns",
            sample.shown,
            kind.noun()
        )));
    }
    if sample.rows.is_empty() {
        return Err(InputError::at(
            file,
            sample.header_line + 1,
            "no data rows after the header: nothing to infer the units from".to_string(),
        ));
    }
    let mut taken = vec![false; found.len()];
    let mut columns: Vec<InferredColumn> = Vec::new();
    let mut warnings = Vec::new();
    for &q in kind.quantities() {
        let mut hits: Vec<(usize, HeaderMatch)> = (0..found.len())
            .filter(|&i| !taken[i])
            .filter_map(|i| header_match(q, &found[i]).map(|m| (i, m)))
            .collect();
        hits.sort_by_key(|(i, m)| (m.rank, *i));
        let chosen = match hits.first() {
            Some(&(i, m)) => Some((i, m)),
            // A time column is also found by its values.
            None if q == Quantity::Time => (0..found.len())
                .filter(|&i| !taken[i])
                .find(|&i| {
                    let v = Values::of(&sample, i);
                    v.isos().len() == v.fields.len()
                })
                .map(|i| {
                    (
                        i,
                        HeaderMatch {
                            canonical: false,
                            unit: None,
                            rank: usize::MAX,
                        },
                    )
                }),
            None => None,
        };
        let Some((i, m)) = chosen else {
            if q == Quantity::Track {
                continue;
            }
            let list: Vec<String> = found.iter().map(|f| format!("`{}`", quoted(f))).collect();
            return Err(at_header(format!(
                "no column gives the {} among the columns found ({}); accepted names: {}",
                q.key(),
                list.join(", "),
                accepted_names(q)
            )));
        };
        let header = &found[i];
        if hits.len() > 1 {
            let others: Vec<String> = hits[1..]
                .iter()
                .map(|(k, _)| format!("`{}`", found[*k]))
                .collect();
            warnings.push(format!(
                "{file}: {} also look like the {}; `{}` is used",
                others.join(", "),
                q.key(),
                header
            ));
        }
        let other_canonical =
            (0..found.len()).any(|k| k != i && q.unit_of_header(&found[k]).is_some());
        let values = Values::of(&sample, i);
        let (unit, reason) = match m.unit {
            Some(u) if m.canonical => (u, "the header's unit suffix".to_string()),
            Some(u) => (u, "the unit in the header's name".to_string()),
            None => unit_from_values(q, header, &values, &sample, found, file)?,
        };
        if q == Quantity::Track {
            let ints = values
                .numbers()
                .iter()
                .all(|v| *v >= 0.0 && v.fract() == 0.0 && *v <= f64::from(u32::MAX));
            if !(values.all_numbers() && ints) {
                warnings.push(format!(
                    "{file}: column `{header}` looks like a track id but does not hold integers \
                     from 0: not used as the track (the tool needs integer ids)"
                ));
                continue;
            }
        }
        let bad = values.bad_count(unit.1);
        if let Some((line, why)) = values.first_bad(unit.1) {
            if 2 * bad > values.fields.len() {
                return Err(InputError::at(
                    file,
                    line,
                    format!(
                        "column `{}`, taken as the {} in {} ({reason}), does not read so: {why}",
                        quoted(header),
                        q.key(),
                        unit.0
                    ),
                )
                .column(header));
            }
            warnings.push(format!(
                "{file}:{line}: column `{header}` ({} in {}): {why} ({bad} of the first {} rows; \
                 rows a filter should skip?)",
                q.key(),
                unit.0,
                values.fields.len()
            ));
        }
        if q == Quantity::Height && matches!(normalise(header).as_str(), s if s.starts_with("alt"))
        {
            warnings.push(format!(
                "{file}: column `{header}` is read as the ellipsoidal height (WGS-84); an \
                 altitude is often above mean sea level: add the geoid separation if so"
            ));
        }
        taken[i] = true;
        let needs_map = !m.canonical || other_canonical;
        columns.push(InferredColumn {
            quantity: q,
            header: header.clone(),
            unit_name: unit.0,
            unit: unit.1,
            needs_map,
            needs_unit: !m.canonical,
            reason,
        });
    }
    // Flags and ignored columns.
    let mut flags = Vec::new();
    let mut ignored = Vec::new();
    for (i, h) in found.iter().enumerate() {
        if taken[i] {
            continue;
        }
        let v = Values::of(&sample, i);
        let mut counts: HashMap<&str, usize> = HashMap::new();
        for (_, f) in &v.fields {
            *counts.entry(f).or_default() += 1;
        }
        let named_flag = FLAG_NAMES.contains(&normalise(h).as_str());
        let words = !v.all_numbers() && counts.len() <= MAX_FLAG_VALUES;
        if (named_flag && counts.len() <= MAX_FLAG_VALUES) || words {
            let mut values: Vec<(String, usize)> = counts
                .into_iter()
                .map(|(k, n)| (k.to_string(), n))
                .collect();
            values.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
            let reason = if named_flag {
                format!("its name `{h}` is a flag's")
            } else {
                format!("it holds {} distinct words", values.len())
            };
            flags.push(FlagColumn {
                header: h.clone(),
                values,
                reason,
            });
        } else {
            ignored.push(h.clone());
        }
    }
    let time = &columns[0];
    let ti = found.iter().position(|h| *h == time.header).expect("found");
    let track = columns
        .iter()
        .find(|c| c.quantity == Quantity::Track)
        .and_then(|c| found.iter().position(|h| *h == c.header));
    let mut last: HashMap<String, f64> = HashMap::new();
    let mut intervals = Vec::new();
    let mut first_time_s = None;
    let mut times_s: Vec<f64> = Vec::new();
    for (_, row) in &sample.rows {
        let Some(t) = row.get(ti).and_then(|f| match time.unit {
            Unit::Scaled(k) => parse_number(f.as_bytes()).ok().map(|x| x * k),
            Unit::UnixSeconds => parse_number(f.as_bytes()).ok(),
            Unit::Iso8601 => parse_iso8601(f).ok(),
        }) else {
            continue;
        };
        first_time_s.get_or_insert(t);
        if times_s.last() != Some(&t) {
            times_s.push(t);
        }
        let id = track.and_then(|k| row.get(k)).cloned().unwrap_or_default();
        if let Some(prev) = last.insert(id, t)
            && t > prev
        {
            intervals.push(t - prev);
        }
    }
    Ok(InferredTable {
        file: file.to_string(),
        kind,
        columns,
        flags,
        ignored,
        rows: sample.rows.len(),
        complete: sample.complete,
        warnings,
        first_time_s,
        median_interval_s: median(intervals),
        times_s,
    })
}

/// How far the times `b` are from the nearest of the times `a`: the median over the times of
/// `b` within `a`'s span (`a` sorted), seconds; `None` when none is. Radars that scan together
/// give about 0 however many detections they miss; radars at their own times give a good share
/// of their periods.
pub fn median_time_mismatch_s(a: &[f64], b: &[f64]) -> Option<f64> {
    let (&first, &last) = (a.first()?, a.last()?);
    let d = b
        .iter()
        .filter(|t| (first..=last).contains(*t))
        .map(|t| {
            let i = a.partition_point(|x| x < t);
            let after = a.get(i).map_or(f64::INFINITY, |x| x - t);
            let before = i.checked_sub(1).map_or(f64::INFINITY, |k| t - a[k]);
            after.min(before)
        })
        .collect();
    median(d)
}

/// The pairing tolerance for radars whose plots come every `intervals_s` (per track, median):
/// a quarter of the shortest, so that a plot pairs with its own scan's only.
pub fn pairing_tolerance_s(intervals_s: &[f64]) -> Option<f64> {
    intervals_s
        .iter()
        .copied()
        .filter(|v| v.is_finite() && *v > 0.0)
        .min_by(f64::total_cmp)
        .map(|v| v / 4.0)
}

/// Most a plot file's first time may be from its navigation's before they look like different
/// epochs, seconds (a day).
pub const MAX_EPOCH_GAP_S: f64 = 86_400.0;

/// A warning when a plot file's times and its navigation's cannot be on the same clock: one in
/// Unix seconds and the other not, or first times more than [`MAX_EPOCH_GAP_S`] apart.
pub fn epoch_mismatch(plots: &InferredTable, nav: &InferredNavigation) -> Option<String> {
    let (p, n) = (plots.first_time_s?, nav.first_time_s()?);
    let nav_file = match nav {
        InferredNavigation::Nmea(s) => &s.file,
        InferredNavigation::Table(t) => &t.file,
    };
    if plots.unix_time() != nav.unix_time() || (p - n).abs() > MAX_EPOCH_GAP_S {
        let unix = |u: bool| {
            if u {
                "Unix seconds"
            } else {
                "seconds of its own epoch"
            }
        };
        Some(format!(
            "{}: the plots start at {p} s ({}), the navigation {nav_file} at {n} s ({}): the two \
             must be on one clock (NMEA times are Unix seconds: the plots then need Unix or ISO \
             8601 times)",
            plots.file,
            unix(plots.unix_time()),
            unix(nav.unix_time())
        ))
    } else {
        None
    }
}

#[cfg(test)]
mod tests;
