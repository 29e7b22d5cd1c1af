//! How a logger wrote its columns: which header holds each quantity, in which unit or time
//! format, which rows to keep, and a known clock offset.
//!
//! Without a map, each quantity is found by its name with a unit suffix ([`Quantity::headers`]):
//! `range_m`, `range_km` or `range_nmi`; `azimuth_deg` or `azimuth_rad`; `time_s` (seconds of any
//! epoch), `time_unix_s` (seconds since 1970-01-01T00:00:00Z) or `time_utc` / `time_iso` (ISO 8601
//! with a zone, e.g. `2026-12-15T08:30:00.25Z` or `...+01:00`), and so on. A map names the header
//! (`columns = { range = "rng" }`) and the unit (`units = { range = "km" }`) where the name says
//! none. Values are converted on reading: metres, degrees (the tables' edge unit) and seconds.

use std::f64::consts::PI;

/// A unit a column can be written in, with its factor to the reader's unit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Unit {
    /// A number times `factor` (metres, degrees or seconds).
    Scaled(f64),
    /// ISO 8601 date-time with a zone (`Z` or `±hh:mm`), to seconds since the Unix epoch.
    Iso8601,
    /// Seconds since the Unix epoch (1970-01-01T00:00:00Z), read as they are: unlike
    /// `Scaled(1.0)` (seconds of an epoch nobody stated), these times say when in UTC.
    UnixSeconds,
}

impl Unit {
    /// Whether times in this unit are absolute, in UTC: Unix seconds or ISO 8601.
    pub fn is_utc_time(self) -> bool {
        matches!(self, Unit::UnixSeconds | Unit::Iso8601)
    }
}

/// A quantity of a plot or navigation table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// Time (seconds).
    Time,
    /// Range (metres).
    Range,
    /// Azimuth (degrees).
    Azimuth,
    /// Elevation (degrees).
    Elevation,
    /// Latitude (degrees).
    Latitude,
    /// Longitude (degrees).
    Longitude,
    /// Ellipsoidal height (metres).
    Height,
    /// A track id (an integer).
    Track,
}

const DEG_PER_RAD: f64 = 180.0 / PI;

impl Quantity {
    /// Its key in `columns` and `units` maps.
    pub fn key(self) -> &'static str {
        match self {
            Quantity::Time => "time",
            Quantity::Range => "range",
            Quantity::Azimuth => "azimuth",
            Quantity::Elevation => "elevation",
            Quantity::Latitude => "lat",
            Quantity::Longitude => "lon",
            Quantity::Height => "height",
            Quantity::Track => "track",
        }
    }

    /// The headers it is found under without a map, with their units; the first is the
    /// canonical one (the tables' own format).
    pub fn headers(self) -> &'static [(&'static str, Unit)] {
        use Unit::*;
        match self {
            Quantity::Time => &[
                ("time_s", Scaled(1.0)),
                ("time_unix_s", UnixSeconds),
                ("time_utc", Iso8601),
                ("time_iso", Iso8601),
            ],
            Quantity::Range => &[
                ("range_m", Scaled(1.0)),
                ("range_km", Scaled(1000.0)),
                ("range_nmi", Scaled(1852.0)),
            ],
            Quantity::Azimuth => &[
                ("azimuth_deg", Scaled(1.0)),
                ("azimuth_rad", Scaled(DEG_PER_RAD)),
            ],
            Quantity::Elevation => &[
                ("elevation_deg", Scaled(1.0)),
                ("elevation_rad", Scaled(DEG_PER_RAD)),
            ],
            Quantity::Latitude => &[("lat_deg", Scaled(1.0)), ("lat_rad", Scaled(DEG_PER_RAD))],
            Quantity::Longitude => &[("lon_deg", Scaled(1.0)), ("lon_rad", Scaled(DEG_PER_RAD))],
            Quantity::Height => &[("height_m", Scaled(1.0)), ("height_ft", Scaled(0.3048))],
            Quantity::Track => &[("track", Scaled(1.0)), ("track_id", Scaled(1.0))],
        }
    }

    /// The units a map may give it (`units = { <key> = "<name>" }`), with their conversion.
    pub fn units(self) -> &'static [(&'static str, Unit)] {
        use Unit::*;
        match self {
            Quantity::Time => &[
                ("s", Scaled(1.0)),
                ("unix_s", UnixSeconds),
                ("iso8601", Iso8601),
            ],
            Quantity::Range => &[
                ("m", Scaled(1.0)),
                ("km", Scaled(1000.0)),
                ("nmi", Scaled(1852.0)),
            ],
            Quantity::Azimuth | Quantity::Elevation | Quantity::Latitude | Quantity::Longitude => {
                &[("deg", Scaled(1.0)), ("rad", Scaled(DEG_PER_RAD))]
            }
            Quantity::Height => &[("m", Scaled(1.0)), ("ft", Scaled(0.3048))],
            Quantity::Track => &[("id", Scaled(1.0))],
        }
    }

    /// The unit named `name` for this quantity, or the list of allowed names.
    pub fn unit_named(self, name: &str) -> Result<Unit, String> {
        self.units()
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, u)| *u)
            .ok_or_else(|| {
                let allowed: Vec<String> = self
                    .units()
                    .iter()
                    .map(|(n, _)| format!("\"{n}\""))
                    .collect();
                format!(
                    "unknown unit `{name}` for {}: use {}",
                    self.key(),
                    allowed.join(", ")
                )
            })
    }

    /// The unit a header's suffix names, if it is one of [`Quantity::headers`].
    pub fn unit_of_header(self, header: &str) -> Option<Unit> {
        self.headers()
            .iter()
            .find(|(h, _)| *h == header)
            .map(|(_, u)| *u)
    }
}

/// Where one quantity is and in which unit (both `None`: found by [`Quantity::headers`]).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ColumnChoice {
    /// The header that holds it.
    pub header: Option<String>,
    /// Its unit (else the header's suffix says, else the canonical unit).
    pub unit: Option<Unit>,
}

/// The columns of a plot or navigation table as a logger wrote them.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TableFormat {
    /// Per quantity of the table, where it is (absent: found by name).
    pub columns: Vec<(Quantity, ColumnChoice)>,
    /// Rows are kept only when every one of these columns holds its value (compared as text,
    /// spaces around it trimmed); the others are skipped and counted.
    pub filter: Vec<(String, String)>,
    /// A known clock offset, seconds: the file's clock minus true time (the sign of every bias:
    /// recorded = true + offset), subtracted from every time.
    pub clock_offset_s: f64,
}

impl TableFormat {
    /// The choice made for `q` (the default when none).
    pub fn choice(&self, q: Quantity) -> ColumnChoice {
        self.columns
            .iter()
            .find(|(k, _)| *k == q)
            .map(|(_, c)| c.clone())
            .unwrap_or_default()
    }
}

/// Seconds since the Unix epoch of an ISO 8601 date-time with a zone.
pub fn parse_iso8601(text: &str) -> Result<f64, String> {
    let ts: jiff::Timestamp = text.parse().map_err(|e: jiff::Error| {
        format!(
            "`{}` is not an ISO 8601 date-time with a zone (e.g. 2026-12-15T08:30:00.25Z): {e}",
            crate::error::quoted(text)
        )
    })?;
    Ok(ts.as_second() as f64 + f64::from(ts.subsec_nanosecond()) * 1e-9)
}

/// `unix_s` (seconds since the Unix epoch) as ISO 8601 UTC to the microsecond, e.g.
/// `2026-12-15T08:30:00.250000Z`; `None` outside the years jiff can represent. What
/// [`parse_iso8601`] reads back to the microsecond.
pub fn format_iso8601(unix_s: f64) -> Option<String> {
    let micros = (unix_s * 1e6).round();
    if !micros.is_finite() || micros.abs() > i64::MAX as f64 {
        return None;
    }
    let ts = jiff::Timestamp::from_microsecond(micros as i64).ok()?;
    Some(ts.strftime("%Y-%m-%dT%H:%M:%S%.6fZ").to_string())
}

/// The UTC day of `unix_s` (seconds since the Unix epoch): the Unix seconds of its midnight and
/// its date as `YYYY-MM-DD`; `None` outside the years jiff can represent.
pub fn utc_day(unix_s: f64) -> Option<(f64, String)> {
    let day = (unix_s / 86_400.0).floor();
    let midnight = day * 86_400.0;
    let ts = jiff::Timestamp::from_second(midnight as i64).ok()?;
    Some((midnight, ts.strftime("%Y-%m-%d").to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn iso_times_round_trip_to_the_microsecond() {
        for t in [
            1_797_323_400.25,
            1_797_321_598.3,
            0.0,
            1_797_323_400.000_001,
        ] {
            let text = format_iso8601(t).unwrap();
            assert!(
                (parse_iso8601(&text).unwrap() - t).abs() < 1e-6,
                "{t}: {text}"
            );
        }
        assert_eq!(
            format_iso8601(1_797_323_400.25).unwrap(),
            "2026-12-15T08:30:00.250000Z"
        );
        assert_eq!(format_iso8601(f64::NAN), None);
        assert_eq!(format_iso8601(1e300), None);
    }

    #[test]
    fn utc_days() {
        assert_eq!(
            utc_day(1_797_323_400.25),
            Some((1_797_292_800.0, "2026-12-15".to_string()))
        );
        assert_eq!(utc_day(0.0), Some((0.0, "1970-01-01".to_string())));
        assert_eq!(utc_day(-1.0), Some((-86_400.0, "1969-12-31".to_string())));
        assert_eq!(utc_day(1e300), None);
    }

    #[test]
    fn iso_times_are_unix_seconds() {
        assert_eq!(parse_iso8601("1970-01-01T00:00:00Z").unwrap(), 0.0);
        assert_eq!(
            parse_iso8601("2026-12-15T08:30:00.25Z").unwrap(),
            1_797_323_400.25
        );
        // The same instant in another zone.
        assert_eq!(
            parse_iso8601("2026-12-15T09:30:00.25+01:00").unwrap(),
            1_797_323_400.25
        );
        for bad in ["2026-12-15T08:30:00", "15/12/2026 08:30", "1797323400"] {
            let e = parse_iso8601(bad).unwrap_err();
            assert!(e.contains("not an ISO 8601 date-time with a zone"), "{e}");
        }
    }

    #[test]
    fn units_by_name_and_suffix() {
        assert_eq!(Quantity::Range.unit_named("km"), Ok(Unit::Scaled(1000.0)));
        let e = Quantity::Range.unit_named("ft").unwrap_err();
        assert!(e.contains("\"m\", \"km\", \"nmi\""), "{e}");
        assert_eq!(
            Quantity::Azimuth.unit_of_header("azimuth_rad"),
            Some(Unit::Scaled(180.0 / PI))
        );
        assert_eq!(
            Quantity::Time.unit_of_header("time_utc"),
            Some(Unit::Iso8601)
        );
        assert_eq!(Quantity::Range.unit_of_header("rng"), None);
        assert_eq!(
            Quantity::Time.unit_of_header("time_unix_s"),
            Some(Unit::UnixSeconds)
        );
        assert_eq!(Quantity::Time.unit_named("unix_s"), Ok(Unit::UnixSeconds));
        assert!(Unit::UnixSeconds.is_utc_time() && Unit::Iso8601.is_utc_time());
        assert!(
            !Quantity::Time
                .unit_of_header("time_s")
                .unwrap()
                .is_utc_time()
        );
    }
}
