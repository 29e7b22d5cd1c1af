//! Where each radar is at a plot's time: a ship's navigation interpolated, or a fixed site.
//!
//! Navigation is interpolated linearly between the two fixes around the plot time: latitude,
//! height, and longitude along the shorter way round (a ship crossing the ±180° meridian goes from
//! 179.9° to −179.9° through 180°, not back through 0°). The fixes are read as a stream, two at a
//! time; plot times must not decrease. A plot time before the first fix or after the last is an
//! error: the tool does not extrapolate.

use crate::error::InputError;
use registration_frames::{EnuFrame, Geodetic};

/// One navigation fix of a ship.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NavFix {
    /// Time, seconds.
    pub time_s: f64,
    /// Latitude, degrees in \[−90, 90\].
    pub lat_deg: f64,
    /// Longitude, degrees (any finite value; normalised when used).
    pub lon_deg: f64,
    /// Ellipsoidal height, metres.
    pub height_m: f64,
    /// Line in the navigation file.
    pub line: u64,
}

/// `lon_b − lon_a` wrapped into \[−180°, 180°).
pub fn longitude_step_deg(lon_a: f64, lon_b: f64) -> f64 {
    (lon_b - lon_a + 180.0).rem_euclid(360.0) - 180.0
}

/// Latitude, longitude (degrees) and height (m) at `t` between fixes `a` and `b`
/// (`a.time_s ≤ t ≤ b.time_s`); the ends return the fixes exactly.
pub fn interpolate(a: &NavFix, b: &NavFix, t: f64) -> (f64, f64, f64) {
    if t <= a.time_s {
        return (a.lat_deg, a.lon_deg, a.height_m);
    }
    if t >= b.time_s {
        return (b.lat_deg, b.lon_deg, b.height_m);
    }
    let f = (t - a.time_s) / (b.time_s - a.time_s);
    (
        a.lat_deg + f * (b.lat_deg - a.lat_deg),
        a.lon_deg + f * longitude_step_deg(a.lon_deg, b.lon_deg),
        a.height_m + f * (b.height_m - a.height_m),
    )
}

fn geodetic(file: &str, line: u64, (lat, lon, h): (f64, f64, f64)) -> Result<Geodetic, InputError> {
    Geodetic::from_degrees(lat, lon, h)
        .map_err(|e| InputError::at(file, line, format!("invalid position: {e}")))
}

/// A stream of navigation fixes in increasing time.
pub type FixStream = Box<dyn FnMut() -> Result<Option<NavFix>, InputError> + Send>;

/// A ship's navigation, read as a stream and interpolated at non-decreasing times.
pub struct NavTrack {
    file: String,
    fixes: FixStream,
    prev: NavFix,
    next: Option<NavFix>,
}

impl std::fmt::Debug for NavTrack {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NavTrack")
            .field("file", &self.file)
            .field("prev", &self.prev)
            .field("next", &self.next)
            .finish_non_exhaustive()
    }
}

impl NavTrack {
    /// A track from a stream of fixes (named `file` in errors); it must have at least one.
    pub fn new(file: &str, mut fixes: FixStream) -> Result<Self, InputError> {
        let prev = fixes()?.ok_or_else(|| InputError::file(file, "no navigation fixes"))?;
        let next = fixes()?;
        Ok(Self {
            file: file.to_string(),
            fixes,
            prev,
            next,
        })
    }

    /// A track from fixes in memory (increasing time), named `name` in errors.
    pub fn from_fixes(name: &str, fixes: Vec<NavFix>) -> Result<Self, InputError> {
        for w in fixes.windows(2) {
            if w[1].time_s.partial_cmp(&w[0].time_s) != Some(std::cmp::Ordering::Greater) {
                return Err(InputError::at(
                    name,
                    w[1].line,
                    format!(
                        "time {} s is not after {} s; navigation times must increase strictly",
                        w[1].time_s, w[0].time_s
                    ),
                ));
            }
        }
        let mut it = fixes.into_iter();
        Self::new(name, Box::new(move || Ok(it.next())))
    }

    /// Opens a navigation file (named `file` in errors) and reads its first two fixes.
    #[cfg(feature = "csv")]
    pub fn open(path: &std::path::Path, file: &str) -> Result<Self, InputError> {
        let mut reader = crate::csvio::NavReader::open(path, file)?;
        Self::new(file, Box::new(move || reader.next_fix()))
    }

    fn file(&self) -> &str {
        &self.file
    }

    /// The ship's position at `t`, for the plot at `plot_file:plot_line` (named in errors).
    pub fn at(&mut self, t: f64, plot_file: &str, plot_line: u64) -> Result<Geodetic, InputError> {
        if t < self.prev.time_s {
            return Err(InputError::at(
                plot_file,
                plot_line,
                format!(
                    "time {t} s is before the navigation in {} (line {}: {} s); navigation must \
                     cover every plot time",
                    self.file(),
                    self.prev.line,
                    self.prev.time_s
                ),
            )
            .column("time_s"));
        }
        while let Some(n) = self.next
            && n.time_s < t
        {
            self.prev = n;
            self.next = (self.fixes)()?;
        }
        match self.next {
            None if t > self.prev.time_s => Err(InputError::at(
                plot_file,
                plot_line,
                format!(
                    "time {t} s is after the navigation in {} (last fix line {}: {} s); \
                     navigation must cover every plot time",
                    self.file(),
                    self.prev.line,
                    self.prev.time_s
                ),
            )
            .column("time_s")),
            None => geodetic(
                self.file(),
                self.prev.line,
                interpolate(&self.prev, &self.prev, t),
            ),
            Some(n) => geodetic(self.file(), n.line, interpolate(&self.prev, &n, t)),
        }
    }
}

/// Where a radar is: moving with a ship's navigation, or on a fixed site.
#[derive(Debug)]
pub enum SiteTrack {
    /// A ship-borne radar.
    Moving(Box<NavTrack>),
    /// A radar on a fixed site.
    Fixed(EnuFrame),
}

impl SiteTrack {
    /// The radar's local ENU frame at `t` (see [`NavTrack::at`]).
    pub fn frame_at(
        &mut self,
        t: f64,
        plot_file: &str,
        plot_line: u64,
    ) -> Result<EnuFrame, InputError> {
        match self {
            SiteTrack::Moving(nav) => Ok(EnuFrame::at(nav.at(t, plot_file, plot_line)?)),
            SiteTrack::Fixed(f) => Ok(*f),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    fn fix(t: f64, lat: f64, lon: f64, h: f64) -> NavFix {
        NavFix {
            time_s: t,
            lat_deg: lat,
            lon_deg: lon,
            height_m: h,
            line: 0,
        }
    }

    #[test]
    fn interpolates_linearly_and_exactly_at_fixes() {
        let a = fix(10.0, 40.0, 116.0, 10.0);
        let b = fix(20.0, 41.0, 117.0, 30.0);
        assert_eq!(interpolate(&a, &b, 10.0), (40.0, 116.0, 10.0));
        assert_eq!(interpolate(&a, &b, 20.0), (41.0, 117.0, 30.0));
        let (lat, lon, h) = interpolate(&a, &b, 12.5);
        assert!((lat - 40.25).abs() < 1e-12 && (lon - 116.25).abs() < 1e-12);
        assert!((h - 15.0).abs() < 1e-12);
    }

    #[test]
    fn longitude_crosses_the_antimeridian_the_short_way() {
        let a = fix(0.0, 0.0, 179.9, 0.0);
        let b = fix(1.0, 0.0, -179.9, 0.0);
        let (_, lon, _) = interpolate(&a, &b, 0.5);
        let g = Geodetic::from_degrees(0.0, lon, 0.0).unwrap();
        assert!((g.lon_deg() - 180.0).abs() < 1e-9, "{}", g.lon_deg());
        let (_, lon, _) = interpolate(&a, &b, 0.75);
        let g = Geodetic::from_degrees(0.0, lon, 0.0).unwrap();
        assert!((g.lon_deg() + 179.95).abs() < 1e-9, "{}", g.lon_deg());
        // And westwards.
        let (c, d) = (fix(0.0, 0.0, -179.9, 0.0), fix(1.0, 0.0, 179.9, 0.0));
        let (_, lon, _) = interpolate(&c, &d, 0.25);
        let g = Geodetic::from_degrees(0.0, lon, 0.0).unwrap();
        assert!((g.lon_deg() + 179.95).abs() < 1e-9, "{}", g.lon_deg());
        assert!((longitude_step_deg(-179.9, 179.9) + 0.2).abs() < 1e-9);
    }

    #[test]
    fn track_streams_and_refuses_times_outside() {
        let mut f = tempfile::NamedTempFile::new().unwrap();
        writeln!(
            f,
            "time_s,lat_deg,lon_deg,height_m\n0,40,116,0\n10,40,117,0\n20,40,118,0"
        )
        .unwrap();
        let mut nav = NavTrack::open(f.path(), "n.csv").unwrap();
        let e = nav.at(-1.0, "p.csv", 2).unwrap_err();
        assert!(e.to_string().starts_with("p.csv:2: column `time_s`"), "{e}");
        assert!((nav.at(0.0, "p", 1).unwrap().lon_deg() - 116.0).abs() < 1e-12);
        assert!((nav.at(15.0, "p", 1).unwrap().lon_deg() - 117.5).abs() < 1e-12);
        assert!((nav.at(20.0, "p", 1).unwrap().lon_deg() - 118.0).abs() < 1e-12);
        let e = nav.at(20.5, "p.csv", 9).unwrap_err();
        assert!(e.message.contains("after the navigation"), "{e}");
    }
}
