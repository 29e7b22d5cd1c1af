//! The rules every plot and navigation row obeys, whatever it was read from (a CSV file, an NMEA
//! log, arrays in memory): one definition, used by every reader.
//!
//! A plot: a finite time, a range in (0, [`MAX_RANGE_M`]], any finite azimuth (wrapped into
//! \[0°, 360°)), an elevation within \[−90°, 90°\], and a track id that is an integer from 0 to
//! `u32::MAX`. Without track ids, times increase strictly from row to row; with them, rows are
//! in non-decreasing time and each track's times increase strictly. A navigation fix: a finite
//! time increasing strictly, a latitude within \[−90°, 90°\], any finite longitude, an
//! ellipsoidal height within [`HEIGHT_LIMITS_M`].

use crate::error::InputError;
use crate::located::Plot;
use crate::nav::NavFix;
use registration_sensor::Measurement;
use std::collections::HashMap;

/// Largest plot range accepted, metres (40,000 km: the heights the frames are validated to).
pub const MAX_RANGE_M: f64 = 40_000_000.0;
/// Navigation heights accepted, metres: the interval the frames' conversions are validated on
/// against PROJ (`registration-frames/tests/data`), −11 km to 40,000 km.
pub const HEIGHT_LIMITS_M: (f64, f64) = (-11_000.0, 40_000_000.0);

/// The optional track-id column of a plot file.
pub const TRACK_COLUMN: &str = "track";

/// Where a row is, for its errors: the file (or array) and the names of its columns.
#[derive(Debug, Clone, Copy)]
pub struct RowPlace<'a> {
    /// The file or array, as the user names it.
    pub file: &'a str,
    /// The column names of time and the three values (plots: time, range, azimuth,
    /// elevation; navigation: time, latitude, longitude, height).
    pub headers: [&'a str; 4],
    /// The track column's name, if there is one.
    pub track: Option<&'a str>,
}

impl RowPlace<'_> {
    fn error(&self, line: u64, column: usize, message: String) -> InputError {
        InputError::at(self.file, line, message).column(self.headers[column])
    }
}

/// A value that must be a finite number (`column` indexes [`RowPlace::headers`]).
pub fn finite(place: &RowPlace<'_>, line: u64, column: usize, v: f64) -> Result<f64, InputError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(place.error(line, column, format!("`{v}` is not a finite number")))
    }
}

/// The order of the rows of one file: times increasing strictly, or (with track ids) not
/// decreasing.
#[derive(Debug, Clone, Default)]
pub struct TimeOrder {
    last: Option<(f64, u64)>,
}

impl TimeOrder {
    /// Checks the time `t` of the row at `line` of `file` (its time column `header`) against
    /// the row before it; `strict` when the file has no track ids.
    pub fn check(
        &mut self,
        file: &str,
        header: &str,
        line: u64,
        t: f64,
        strict: bool,
    ) -> Result<(), InputError> {
        if let Some((t0, l0)) = self.last {
            let message = if strict && t <= t0 {
                format!("time {t} s is not after {t0} s of line {l0}; times must increase strictly")
            } else if t < t0 {
                format!("time {t} s is before {t0} s of line {l0}; rows must be in time order")
            } else {
                String::new()
            };
            if !message.is_empty() {
                return Err(InputError::at(file, line, message).column(header));
            }
        }
        self.last = Some((t, line));
        Ok(())
    }
}

/// The plot rules: each row's values, and the times of each track.
#[derive(Debug, Clone, Default)]
pub struct PlotRules {
    tracks: HashMap<u32, (f64, u64)>,
}

impl PlotRules {
    /// The plot of the row at `line` with time `t` (already in time order), range `r_m`,
    /// azimuth and elevation in degrees and an optional track id, or why the row is refused.
    #[allow(clippy::too_many_arguments)]
    pub fn plot(
        &mut self,
        place: &RowPlace<'_>,
        line: u64,
        t: f64,
        r_m: f64,
        azimuth_deg: f64,
        elevation_deg: f64,
        track: Option<f64>,
    ) -> Result<Plot, InputError> {
        if !(r_m > 0.0 && r_m <= MAX_RANGE_M) {
            return Err(place.error(
                line,
                1,
                format!("range must be > 0 m and <= {MAX_RANGE_M} m (40,000 km), got {r_m} m"),
            ));
        }
        if elevation_deg.abs() > 90.0 {
            return Err(place.error(
                line,
                3,
                format!("elevation must be within [-90, 90] degrees, got {elevation_deg}"),
            ));
        }
        let measurement = Measurement::from_degrees(r_m, azimuth_deg, elevation_deg)
            .map_err(|e| InputError::at(place.file, line, format!("invalid measurement: {e}")))?;
        let track = match track {
            None => 0,
            Some(v) => {
                let header = place.track.unwrap_or(crate::TRACK_COLUMN);
                if !(v >= 0.0 && v <= u32::MAX as f64 && v.fract() == 0.0) {
                    return Err(InputError::at(
                        place.file,
                        line,
                        format!("track must be an integer from 0 to {}, got {v}", u32::MAX),
                    )
                    .column(header));
                }
                let track = v as u32;
                if let Some((t0, l0)) = self.tracks.insert(track, (t, line))
                    && t <= t0
                {
                    return Err(place.error(
                        line,
                        0,
                        format!(
                            "time {t} s of track {track} is not after {t0} s of line {l0}; times \
                             must increase strictly within a track"
                        ),
                    ));
                }
                track
            }
        };
        Ok(Plot {
            time_s: t,
            measurement,
            line,
            track,
        })
    }
}

/// The navigation fix of the row at `line` (time already in order), or why it is refused.
pub fn nav_fix(
    place: &RowPlace<'_>,
    line: u64,
    t: f64,
    lat_deg: f64,
    lon_deg: f64,
    height_m: f64,
) -> Result<NavFix, InputError> {
    if lat_deg.abs() > 90.0 {
        return Err(place.error(
            line,
            1,
            format!("latitude must be within [-90, 90] degrees, got {lat_deg}"),
        ));
    }
    check_height(height_m).map_err(|m| place.error(line, 3, m))?;
    Ok(NavFix {
        time_s: t,
        lat_deg,
        lon_deg,
        height_m,
        line,
    })
}

/// Whether an ellipsoidal height is within [`HEIGHT_LIMITS_M`] (the message says what is
/// allowed).
pub fn check_height(h: f64) -> Result<(), String> {
    let (low, high) = HEIGHT_LIMITS_M;
    if (low..=high).contains(&h) {
        Ok(())
    } else {
        Err(format!(
            "height must be within [{low}, {high}] m (−11 km to 40,000 km), got {h} m"
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PLACE: RowPlace<'static> = RowPlace {
        file: "plots[0]",
        headers: ["time_s", "range_m", "azimuth_deg", "elevation_deg"],
        track: Some("track"),
    };

    #[test]
    fn bad_values_name_their_column() {
        let mut rules = PlotRules::default();
        let e = rules
            .plot(&PLACE, 3, 0.0, -1.0, 0.0, 0.0, None)
            .unwrap_err();
        assert_eq!(e.line, Some(3));
        assert!(
            e.to_string()
                .contains("column `range_m`: range must be > 0"),
            "{e}"
        );
        let e = rules
            .plot(&PLACE, 4, 0.0, 1.0, 0.0, 91.0, None)
            .unwrap_err();
        assert!(e.to_string().contains("column `elevation_deg`"), "{e}");
        let e = rules
            .plot(&PLACE, 5, 0.0, 1.0, 0.0, 0.0, Some(1.5))
            .unwrap_err();
        assert!(
            e.to_string()
                .contains("column `track`: track must be an integer"),
            "{e}"
        );
        let e = finite(&PLACE, 6, 2, f64::NAN).unwrap_err();
        assert!(
            e.to_string()
                .contains("column `azimuth_deg`: `NaN` is not a finite"),
            "{e}"
        );
    }

    #[test]
    fn tracks_and_order() {
        let mut rules = PlotRules::default();
        let p = rules
            .plot(&PLACE, 1, 1.0, 1e3, 370.0, 1.0, Some(2.0))
            .unwrap();
        assert_eq!(p.track, 2);
        assert!((p.measurement.azimuth_rad() - 10f64.to_radians()).abs() < 1e-12);
        assert!(rules.plot(&PLACE, 2, 1.0, 1e3, 0.0, 1.0, Some(3.0)).is_ok());
        let e = rules
            .plot(&PLACE, 3, 1.0, 1e3, 0.0, 1.0, Some(2.0))
            .unwrap_err();
        assert!(e.to_string().contains("within a track"), "{e}");
        let mut order = TimeOrder::default();
        order.check("p", "time_s", 1, 1.0, false).unwrap();
        order.check("p", "time_s", 2, 1.0, false).unwrap();
        assert!(order.check("p", "time_s", 3, 1.0, true).is_err());
        let e = order.check("p", "time_s", 3, 0.5, false).unwrap_err();
        assert!(e.to_string().contains("time order"), "{e}");
    }

    #[test]
    fn navigation_limits() {
        let place = RowPlace {
            file: "navigation[1]",
            headers: ["time_s", "lat_deg", "lon_deg", "height_m"],
            track: None,
        };
        assert!(nav_fix(&place, 1, 0.0, 91.0, 0.0, 0.0).is_err());
        let e = nav_fix(&place, 1, 0.0, 10.0, 0.0, -2e4).unwrap_err();
        assert!(
            e.to_string()
                .contains("column `height_m`: height must be within"),
            "{e}"
        );
        assert_eq!(nav_fix(&place, 7, 0.0, 10.0, 400.0, 5.0).unwrap().line, 7);
    }
}
