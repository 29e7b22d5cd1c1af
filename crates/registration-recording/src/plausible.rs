//! Plausibility of a recording's values: the unit mistakes a reader cannot refuse (every value
//! is possible alone) but whose whole files give them away.
//!
//! * Ranges: a median below [`MIN_PLAUSIBLE_MEDIAN_RANGE_M`] suggests kilometres (or nautical
//!   miles) under a metre header; a range beyond the radio horizon of the radar's height for
//!   targets up to [`MAX_TARGET_HEIGHT_M`] (4/3-Earth refraction) suggests feet or metres under a
//!   larger unit's header.
//! * Angles: every azimuth within 2π and every elevation within π/2 "degrees" suggests radians.
//! * Speeds: a target faster than [`MAX_TARGET_SPEED_MPS`] between two plots of its track, or a
//!   ship faster than [`MAX_SHIP_SPEED_MPS`] between navigation fixes, suggests times in other
//!   units (milliseconds), or two targets (ships) under one id (file). With the radar's noise
//!   known ([`PlotStats::with_noise`]) a target's jump is first reduced by what the noise of the
//!   two plots explains ([`NOISE_ALLOWANCE_SIGMAS`] σ of their difference), so that plots close
//!   in time (a fast scan rate) are not taken for a fast target.
//!
//! Each finding is a sentence that says what it suspects, for a `warning:` line.

use crate::located::Plot;
use crate::nav::NavFix;
use registration_frames::Geodetic;

/// Median plot range below which the ranges look like kilometres under a metre header, metres.
pub const MIN_PLAUSIBLE_MEDIAN_RANGE_M: f64 = 1000.0;
/// The highest target the horizon check allows for, metres.
pub const MAX_TARGET_HEIGHT_M: f64 = 30_000.0;
/// The fastest a ship's navigation may move between fixes, m/s (about 200 knots).
pub const MAX_SHIP_SPEED_MPS: f64 = 100.0;
/// The fastest a target may move between two plots of its track, m/s (Mach 6, in the radar's
/// frame: the radar's own motion is far slower).
pub const MAX_TARGET_SPEED_MPS: f64 = 2000.0;
/// A target's jump between two plots is reduced by this many σ of the difference of their
/// positions' noise before its speed is judged.
pub const NOISE_ALLOWANCE_SIGMAS: f64 = 5.0;
/// Earth radius for the radio horizon, metres (times 4/3 for standard refraction).
const EARTH_RADIUS_M: f64 = 6_371_000.0;

/// The radio horizon distance between a radar at `radar_height_m` and a target at
/// `target_height_m`, metres (4/3-Earth model).
pub fn radio_horizon_m(radar_height_m: f64, target_height_m: f64) -> f64 {
    let k = 4.0 / 3.0 * EARTH_RADIUS_M;
    (2.0 * k * radar_height_m.max(0.0)).sqrt() + (2.0 * k * target_height_m.max(0.0)).sqrt()
}

/// Whether `n` plots whose largest azimuth and largest absolute elevation, read as degrees,
/// are `max_azimuth` and `max_abs_elevation` look like radians: every azimuth within 2π and
/// every elevation within π/2, over at least 10 plots.
pub fn angles_look_like_radians(max_azimuth: f64, max_abs_elevation: f64, n: usize) -> bool {
    max_azimuth <= 2.0 * std::f64::consts::PI
        && max_abs_elevation <= std::f64::consts::FRAC_PI_2
        && n >= 10
}

/// Whether a median plot range of `median_m` metres looks like kilometres (or nautical miles)
/// under a metre header: below [`MIN_PLAUSIBLE_MEDIAN_RANGE_M`].
pub fn median_range_looks_small(median_m: f64) -> bool {
    median_m < MIN_PLAUSIBLE_MEDIAN_RANGE_M
}

/// What one radar's plots looked like.
#[derive(Debug, Clone, Default)]
pub struct PlotStats {
    ranges: Vec<f32>,
    max_range: Option<(f64, u64)>,
    max_azimuth_deg: f64,
    max_abs_elevation_deg: f64,
    /// Per track: the last plot's time and position in the radar's frame.
    last: std::collections::HashMap<u32, (f64, nalgebra::Vector3<f64>)>,
    /// Per track: its first plot's time and position (a long baseline, which the noise
    /// hardly blurs).
    first: std::collections::HashMap<u32, (f64, nalgebra::Vector3<f64>)>,
    fastest: Option<(f64, u64)>,
    /// The radar's noise, if known: jumps are judged beyond what it explains.
    noise: Option<registration_sensor::MeasurementNoise>,
}

/// Ranges kept for the median (a sample: every plot up to this many, then every other...).
const RANGE_SAMPLE: usize = 100_000;

impl PlotStats {
    /// Statistics of a radar whose noise is `noise`: a target's jump between two plots is
    /// judged beyond [`NOISE_ALLOWANCE_SIGMAS`] σ of their noise (see the module docs).
    pub fn with_noise(noise: registration_sensor::MeasurementNoise) -> Self {
        Self {
            noise: Some(noise),
            ..Self::default()
        }
    }

    /// The 1σ of a plot's position noise at range `r_m` and elevation `e_rad`, metres (range,
    /// cross-range and vertical noise together); 0 without a noise.
    fn position_sigma_m(&self, r_m: f64, e_rad: f64) -> f64 {
        self.noise.map_or(0.0, |n| {
            let across = r_m * n.azimuth_rad() * e_rad.cos();
            let up = r_m * n.elevation_rad();
            (n.range_m().powi(2) + across * across + up * up).sqrt()
        })
    }

    /// Adds a plot.
    pub fn add(&mut self, p: &Plot) {
        let r = p.measurement.range_m();
        if self.ranges.len() < RANGE_SAMPLE {
            self.ranges.push(r as f32);
        }
        if self.max_range.is_none_or(|(m, _)| r > m) {
            self.max_range = Some((r, p.line));
        }
        self.max_azimuth_deg = self.max_azimuth_deg.max(p.measurement.azimuth_deg());
        self.max_abs_elevation_deg = self
            .max_abs_elevation_deg
            .max(p.measurement.elevation_deg().abs());
        let x = p.measurement.polar().to_cartesian();
        // Both plots' noise, at this plot's range (the two are close for a real target).
        let sigma =
            std::f64::consts::SQRT_2 * self.position_sigma_m(r, p.measurement.elevation_rad());
        let first = *self.first.entry(p.track).or_insert((p.time_s, x));
        let last = self.last.insert(p.track, (p.time_s, x));
        // From the plot before (a jump) and from the track's first (a drift, e.g. times in
        // milliseconds read as seconds, which noise hides from one step to the next).
        for (t, y) in last.into_iter().chain([first]) {
            let dt = p.time_s - t;
            if dt > 0.0 {
                let jump = ((x - y).norm() - NOISE_ALLOWANCE_SIGMAS * sigma).max(0.0);
                let v = jump / dt;
                if self.fastest.is_none_or(|(m, _)| v > m) {
                    self.fastest = Some((v, p.line));
                }
            }
        }
    }

    /// The findings for the plots of `file`, taken by a radar at `radar_height_m`.
    pub fn findings(&self, file: &str, radar_height_m: f64) -> Vec<String> {
        let mut out = Vec::new();
        if self.ranges.is_empty() {
            return out;
        }
        let mut r = self.ranges.clone();
        let mid = r.len() / 2;
        let (_, median, _) = r.select_nth_unstable_by(mid, f32::total_cmp);
        let median = f64::from(*median);
        if median_range_looks_small(median) {
            out.push(format!(
                "{file}: the median range is {median} m: radar targets are rarely that close; are \
                 the ranges in kilometres or nautical miles (then name the column range_km or \
                 range_nmi, or set units = {{ range = \"km\" }})?"
            ));
        }
        let horizon = radio_horizon_m(radar_height_m, MAX_TARGET_HEIGHT_M);
        if let Some((max, line)) = self.max_range
            && max > horizon
        {
            out.push(format!(
                "{file}:{line}: a range of {:.0} km is beyond the radio horizon ({:.0} km for a \
                 radar at {radar_height_m:.0} m and targets up to {:.0} km); are the ranges in \
                 other units (feet, or metres under a km or nmi header)?",
                max / 1e3,
                horizon / 1e3,
                MAX_TARGET_HEIGHT_M / 1e3
            ));
        }
        if let Some((v, line)) = self.fastest
            && v > MAX_TARGET_SPEED_MPS
        {
            out.push(format!(
                "{file}:{line}: the target would move at {v:.0} m/s from an earlier plot{}, \
                 faster than any aircraft ({MAX_TARGET_SPEED_MPS} m/s); are the times in other \
                 units (milliseconds), or two targets under one track id?",
                if self.noise.is_some() {
                    format!(" (beyond {NOISE_ALLOWANCE_SIGMAS} σ of the plots' noise)")
                } else {
                    String::new()
                }
            ));
        }
        if angles_look_like_radians(
            self.max_azimuth_deg,
            self.max_abs_elevation_deg,
            self.ranges.len(),
        ) {
            out.push(format!(
                "{file}: every azimuth is within {:.2}° and every elevation within {:.2}°: are \
                 the angles in radians (then name the columns azimuth_rad, elevation_rad, or set \
                 units = {{ angles = \"rad\" }})?",
                self.max_azimuth_deg, self.max_abs_elevation_deg
            ));
        }
        out
    }
}

/// What a navigation file looked like.
#[derive(Debug, Clone, Default)]
pub struct NavStats {
    last: Option<(NavFix, registration_frames::Ecef)>,
    fastest: Option<(f64, u64)>,
}

impl NavStats {
    /// Adds a fix (in time order).
    pub fn add(&mut self, f: &NavFix) {
        let Ok(g) = Geodetic::from_degrees(f.lat_deg, f.lon_deg, f.height_m) else {
            return;
        };
        let p = g.to_ecef();
        if let Some((prev, q)) = &self.last {
            let dt = f.time_s - prev.time_s;
            if dt > 0.0 {
                let v = (p.vector() - q.vector()).norm() / dt;
                if self.fastest.is_none_or(|(m, _)| v > m) {
                    self.fastest = Some((v, f.line));
                }
            }
        }
        self.last = Some((*f, p));
    }

    /// The findings for navigation file `file`.
    pub fn findings(&self, file: &str) -> Vec<String> {
        match self.fastest {
            Some((v, line)) if v > MAX_SHIP_SPEED_MPS => vec![format!(
                "{file}:{line}: the ship would move at {v:.0} m/s from the fix before, faster \
                 than any ship ({MAX_SHIP_SPEED_MPS} m/s); are the times in other units \
                 (milliseconds), or two ships' fixes in one file?"
            )],
            _ => Vec::new(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use registration_sensor::Measurement;

    fn plot(r: f64, az: f64, el: f64, line: u64) -> Plot {
        Plot {
            time_s: line as f64,
            measurement: Measurement::from_degrees(r, az, el).unwrap(),
            line,
            track: 0,
        }
    }

    #[test]
    fn horizon_of_a_ship_radar() {
        // The rule of thumb d ≈ 4.12 km · (√h₁ + √h₂), heights in metres (4/3 Earth).
        let h = radio_horizon_m(20.0, 30_000.0);
        let thumb = 4_120.0 * (20f64.sqrt() + 30_000f64.sqrt());
        assert!((h / thumb - 1.0).abs() < 0.005, "{h} vs {thumb}");
    }

    #[test]
    fn fast_plots_of_a_noisy_radar_are_not_a_fast_target() {
        // 200 m/s plots 1 ms apart at 80 km with 0.5° angle noise: jumps of about 1 km (noise)
        // in 1 ms look like 10⁶ m/s without the noise, like nothing with it.
        let noise = registration_sensor::MeasurementNoise::from_degrees(50.0, 0.5, 0.5).unwrap();
        let (mut bare, mut aware) = (PlotStats::default(), PlotStats::with_noise(noise));
        for k in 0..50 {
            let wobble = if k % 2 == 0 { 0.5 } else { -0.5 };
            let mut p = plot(80e3 + 0.2 * k as f64, 30.0 + wobble, 2.0, k);
            p.time_s = 1e-3 * k as f64;
            bare.add(&p);
            aware.add(&p);
        }
        let f = bare.findings("p.csv", 20.0);
        assert!(
            f.len() == 1 && f[0].contains("faster than any aircraft"),
            "{f:?}"
        );
        assert!(aware.findings("p.csv", 20.0).is_empty());
        // Times in milliseconds read as seconds are still caught with the noise known: 200 m/s
        // at a 5 s period read as 5 ms.
        let mut ms = PlotStats::with_noise(noise);
        for k in 0..50 {
            let mut p = plot(80e3 + 1000.0 * k as f64, 30.0, 2.0, k);
            p.time_s = 5e-3 * k as f64;
            ms.add(&p);
        }
        let f = ms.findings("p.csv", 20.0);
        assert!(
            f.len() == 1 && f[0].contains("beyond 5 σ of the plots' noise"),
            "{f:?}"
        );
    }

    #[test]
    fn kilometres_and_radians_are_suspected() {
        let mut km = PlotStats::default();
        let mut ok = PlotStats::default();
        let mut rad = PlotStats::default();
        let mut far = PlotStats::default();
        let mut ms = PlotStats::default();
        let mut fast_ok = PlotStats::default();
        for k in 0..50 {
            // 200 m/s, then the same plots with their times in milliseconds read as seconds.
            let mut p = plot(80e3 + 1000.0 * k as f64, 30.0, 2.0, k);
            p.time_s = 5.0 * k as f64;
            fast_ok.add(&p);
            p.time_s /= 1000.0;
            ms.add(&p);
            let r = 80.0 + k as f64;
            km.add(&plot(r, 30.0 + 0.1 * k as f64, 2.0, k));
            ok.add(&plot(r * 1e3, 30.0 + 0.1 * k as f64, 2.0, k));
            rad.add(&plot(r * 1e3, 0.5 + 0.01 * k as f64, 0.03, k));
            far.add(&plot(if k == 7 { 3.0e6 } else { r * 1e3 }, 30.0, 2.0, k));
        }
        assert!(ok.findings("p.csv", 20.0).is_empty());
        assert!(fast_ok.findings("p.csv", 20.0).is_empty());
        let f = ms.findings("p.csv", 20.0);
        assert!(
            f.len() == 1 && f[0].contains("faster than any aircraft"),
            "{f:?}"
        );
        let f = km.findings("p.csv", 20.0);
        assert!(f.len() == 1 && f[0].contains("in kilometres"), "{f:?}");
        let f = rad.findings("p.csv", 20.0);
        assert!(f.len() == 1 && f[0].contains("in radians"), "{f:?}");
        // One plot 3000 km out: beyond the horizon, and a jump no target makes.
        let f = far.findings("p.csv", 20.0);
        assert!(
            f.len() == 2
                && f[0].starts_with("p.csv:7: a range of 3000 km is beyond")
                && f[1].starts_with("p.csv:7: the target would move at"),
            "{f:?}"
        );
    }

    #[test]
    fn a_navigation_too_fast_is_suspected() {
        let fix = |t: f64, lat: f64, line: u64| NavFix {
            time_s: t,
            lat_deg: lat,
            lon_deg: 116.0,
            height_m: 0.0,
            line,
        };
        let mut ship = NavStats::default();
        let mut ms = NavStats::default();
        for k in 0..20 {
            // 10 m/s North; the same fixes with times in milliseconds read as seconds / 1000.
            let lat = 40.0 + 10.0 * k as f64 / 111_000.0;
            ship.add(&fix(k as f64, lat, k + 2));
            ms.add(&fix(k as f64 / 1000.0, lat, k + 2));
        }
        assert!(ship.findings("n.csv").is_empty());
        let f = ms.findings("n.csv");
        assert!(f.len() == 1 && f[0].contains("milliseconds"), "{f:?}");
    }
}
