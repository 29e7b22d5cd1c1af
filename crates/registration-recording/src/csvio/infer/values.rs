//! A table's first rows, and the units their values suggest.

use super::super::format::{Quantity, Unit, parse_iso8601};
use super::super::input::Bytes;
use super::super::table::{csv_error, line_of, parse_number, read_header};
use super::names::{HeaderMatch, aliases, header_match};
use super::{SAMPLE_ROWS, TableKind, UNIX_SECONDS};
use crate::error::{InputError, quoted};
use crate::plausible::{angles_look_like_radians, median_range_looks_small};

/// The median of `v` (`None` when empty).
pub(super) fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    let mid = v.len() / 2;
    let (_, m, _) = v.select_nth_unstable_by(mid, f64::total_cmp);
    Some(*m)
}

/// The sampled rows of a table: each row's line and trimmed fields.
pub(super) struct Sample {
    pub found: Vec<String>,
    pub shown: String,
    pub header_line: u64,
    pub rows: Vec<(u64, Vec<String>)>,
    pub complete: bool,
}

pub(super) fn read_sample(bytes: Bytes, file: &str, kind: TableKind) -> Result<Sample, InputError> {
    let expected: Vec<&str> = kind.quantities()[..4]
        .iter()
        .map(|q| q.headers()[0].0)
        .collect();
    let (mut reader, header) = read_header(bytes, file, &expected.join(","))?;
    let mut rows = Vec::new();
    let mut record = csv::ByteRecord::new();
    let mut complete = false;
    while rows.len() < SAMPLE_ROWS {
        if !reader
            .read_byte_record(&mut record)
            .map_err(|e| csv_error(file, e))?
        {
            complete = true;
            break;
        }
        reader.get_ref().record_ends(reader.position());
        if record.len() == 1 && record[0].trim_ascii().is_empty() {
            continue;
        }
        let line = line_of(&reader, &record);
        let fields = record
            .iter()
            .map(|f| String::from_utf8_lossy(f.trim_ascii()).into_owned())
            .collect();
        rows.push((line, fields));
    }
    Ok(Sample {
        found: header.found,
        shown: header.shown,
        header_line: header.line,
        rows,
        complete,
    })
}

/// How the values of one column read.
pub(super) struct Values<'a> {
    /// Per row: its line and the field.
    pub fields: Vec<(u64, &'a str)>,
}

impl<'a> Values<'a> {
    pub(super) fn of(sample: &'a Sample, col: usize) -> Self {
        Self {
            fields: sample
                .rows
                .iter()
                .filter_map(|(l, r)| r.get(col).map(|f| (*l, f.as_str())))
                .collect(),
        }
    }
    pub(super) fn numbers(&self) -> Vec<f64> {
        self.fields
            .iter()
            .filter_map(|(_, f)| parse_number(f.as_bytes()).ok())
            .collect()
    }
    pub(super) fn all_numbers(&self) -> bool {
        !self.fields.is_empty() && self.numbers().len() == self.fields.len()
    }
    pub(super) fn isos(&self) -> Vec<f64> {
        self.fields
            .iter()
            .filter_map(|(_, f)| parse_iso8601(f).ok())
            .collect()
    }
    /// The first field that does not read as `unit`, with its line and the reason.
    pub(super) fn first_bad(&self, unit: Unit) -> Option<(u64, String)> {
        self.fields.iter().find_map(|(l, f)| {
            let r = match unit {
                Unit::Scaled(_) | Unit::UnixSeconds => parse_number(f.as_bytes()).map(|_| ()),
                Unit::Iso8601 => parse_iso8601(f).map(|_| ()),
            };
            r.err().map(|m| (*l, m))
        })
    }
    pub(super) fn bad_count(&self, unit: Unit) -> usize {
        self.fields
            .iter()
            .filter(|(_, f)| match unit {
                Unit::Scaled(_) | Unit::UnixSeconds => parse_number(f.as_bytes()).is_err(),
                Unit::Iso8601 => parse_iso8601(f).is_err(),
            })
            .count()
    }
    pub(super) fn max_abs(&self) -> f64 {
        self.numbers().iter().fold(0.0, |m, v| m.max(v.abs()))
    }
}

/// A unit of `q` by its name in [`Quantity::units`].
pub(super) fn named(q: Quantity, name: &str) -> (&'static str, Unit) {
    *q.units()
        .iter()
        .find(|(n, _)| *n == name)
        .expect("a unit of the table")
}

/// What `init` can say about a header that names no quantity.
pub(super) fn accepted_names(q: Quantity) -> String {
    let canonical: Vec<String> = q.headers().iter().map(|(h, _)| format!("`{h}`")).collect();
    let units: Vec<String> = q.units().iter().map(|(n, _)| format!("_{n}")).collect();
    let aliases: Vec<String> = aliases(q).iter().map(|a| format!("`{a}`")).collect();
    format!(
        "{} (read as they are), or {} with an optional unit ({}; or in brackets)",
        canonical.join(", "),
        aliases.join(", "),
        units.join(", ")
    )
}

/// The unit of `q`'s column `header` (whose name gives none) from its values.
pub(super) fn unit_from_values(
    q: Quantity,
    header: &str,
    values: &Values<'_>,
    sample: &Sample,
    found: &[String],
    file: &str,
) -> Result<((&'static str, Unit), String), InputError> {
    let no_unit = "no unit in the header";
    Ok(match q {
        Quantity::Time => {
            let isos = values.isos();
            let numbers = values.numbers();
            if !isos.is_empty() && 2 * isos.len() >= values.fields.len() {
                let example = values.fields.first().map_or("", |f| f.1);
                (
                    named(q, "iso8601"),
                    format!("{no_unit}; its values are ISO 8601 date-times (`{example}`)"),
                )
            } else if numbers.len() * 2 >= values.fields.len() && !numbers.is_empty() {
                let (lo, hi) = numbers
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                        (a.min(*v), b.max(*v))
                    });
                if lo >= UNIX_SECONDS.0 && hi < UNIX_SECONDS.1 {
                    (
                        named(q, "unix_s"),
                        format!(
                            "{no_unit}; its values ({lo} to {hi}) are Unix seconds (1973 to 2286)"
                        ),
                    )
                } else if lo >= UNIX_SECONDS.0 * 1e3 && hi < UNIX_SECONDS.1 * 1e3 {
                    let line = values.fields.first().map_or(1, |f| f.0);
                    return Err(InputError::at(
                        file,
                        line,
                        format!(
                            "column `{}` holds numbers from {lo} to {hi}: Unix milliseconds? The \
                             tool reads seconds (s, unix_s) or ISO 8601; convert the times",
                            quoted(header)
                        ),
                    )
                    .column(header));
                } else {
                    (
                        named(q, "s"),
                        format!(
                            "{no_unit}; its values ({lo} to {hi}) are seconds of the recording's \
                             own epoch (not Unix seconds: the navigation must use the same epoch)"
                        ),
                    )
                }
            } else {
                let (line, example) = values.fields.first().copied().unwrap_or((1, ""));
                let civil = example.parse::<jiff::civil::DateTime>().is_ok();
                let what = if civil {
                    "a date-time without a zone: write it with one (`Z` for UTC, or `+01:00`)"
                } else {
                    "neither a number of seconds nor an ISO 8601 date-time with a zone (e.g. \
                     2026-12-15T08:30:00.25Z)"
                };
                return Err(InputError::at(
                    file,
                    line,
                    format!(
                        "column `{}` looks like the time but `{}` is {what}",
                        quoted(header),
                        quoted(example)
                    ),
                )
                .column(header));
            }
        }
        Quantity::Range => {
            let m = median(values.numbers()).unwrap_or(0.0);
            if median_range_looks_small(m) {
                (
                    named(q, "km"),
                    format!(
                        "{no_unit}; its median {m} would be implausibly close in metres: km \
                         (nautical miles look alike: then units.range = \"nmi\")"
                    ),
                )
            } else {
                (
                    named(q, "m"),
                    format!("{no_unit}; its median {m} is a plausible range in metres"),
                )
            }
        }
        Quantity::Azimuth | Quantity::Elevation => {
            let other = if q == Quantity::Azimuth {
                Quantity::Elevation
            } else {
                Quantity::Azimuth
            };
            // The other angle's column: its unit if its header says one, else both by value.
            let other_col = found
                .iter()
                .enumerate()
                .filter(|(_, h)| h.as_str() != header)
                .filter_map(|(k, h)| header_match(other, h).map(|m| (k, m)))
                .min_by_key(|(k, m)| (m.rank, *k));
            if let Some((k, HeaderMatch { unit: Some(u), .. })) = other_col {
                (
                    named(q, u.0),
                    format!(
                        "{no_unit}; the other angle's header `{}` says {}",
                        found[k], u.0
                    ),
                )
            } else {
                let other_max = other_col.map(|(k, _)| Values::of(sample, k).max_abs());
                let (az, el) = match q {
                    Quantity::Azimuth => (values.max_abs(), other_max.unwrap_or(0.0)),
                    _ => (other_max.unwrap_or(0.0), values.max_abs()),
                };
                if angles_look_like_radians(az, el, values.fields.len()) {
                    (
                        named(q, "rad"),
                        format!(
                            "{no_unit}; every azimuth is within 2π ({az}) and every elevation \
                             within π/2 ({el}): radians"
                        ),
                    )
                } else {
                    (
                        named(q, "deg"),
                        format!(
                            "{no_unit}; the angles reach {az} (azimuth) and {el} (elevation): \
                             degrees"
                        ),
                    )
                }
            }
        }
        Quantity::Latitude | Quantity::Longitude => (
            named(q, "deg"),
            format!("{no_unit}: degrees, as latitudes and longitudes usually are"),
        ),
        Quantity::Height => (named(q, "m"), format!("{no_unit}: metres")),
        Quantity::Track => (named(q, "id"), "its name is a track id's".to_string()),
    })
}
