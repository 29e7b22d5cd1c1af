//! Each radar's plots rectified with the estimate: `rectified_radarN.csv`.

use crate::error::Error;
use crate::recording::{self, Survey};
use crate::text::push_fixed;
use registration_estimators::Correction;
use registration_frames::{EnuFrame, Polar};
use registration_recording::csvio::format_iso8601;
use registration_sensor::MeasurementNoise;
use std::io::Write as _;
use std::path::Path;

/// The header of the rectified plot files.
pub const RECTIFIED_HEADER: &str = "time_s,track,range_m,azimuth_deg,elevation_deg,\
east_m,north_m,up_m,cov_ee_m2,cov_en_m2,cov_eu_m2,cov_nn_m2,cov_nu_m2,cov_uu_m2,\
lat_deg,lon_deg,height_m,x_m,y_m,z_m,centre_east_m,centre_north_m,centre_up_m\n";

/// Columns of [`RECTIFIED_HEADER`] after `time_s` and `track`.
pub const RECTIFIED_VALUES: usize = 21;

/// Decimals written of each of the [`RECTIFIED_VALUES`] columns: millimetres, 1e-7° (about
/// 1 cm at 100 km), 1e-9° of latitude and longitude.
const RECTIFIED_DECIMALS: [usize; RECTIFIED_VALUES] = [
    3, 7, 7, 3, 3, 3, 3, 3, 3, 3, 3, 3, 9, 9, 3, 3, 3, 3, 3, 3, 3,
];

/// One plot rectified with the estimate: its time, track and line (row) and the values of the
/// columns of [`RECTIFIED_HEADER`] after `time_s` and `track`, in that order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RectifiedPlot {
    /// Time, seconds.
    pub time_s: f64,
    /// Track id.
    pub track: u32,
    /// Line of the plot in its file (row + 1 for plots in memory).
    pub line: u64,
    /// Range, azimuth, elevation (m, °), ENU (m), its covariance (m², upper triangle by rows),
    /// latitude, longitude (°), height, ECEF and the fusion centre's ENU (m).
    pub values: [f64; RECTIFIED_VALUES],
}

/// Calls `visit` with every plot of radar `radar`, rectified by `correction` (with the radar's
/// `noise` and the bias estimate's uncertainty propagated) and given in the radar's frame,
/// geodetic, ECEF and the fusion `centre`'s ENU; returns the number of plots.
pub fn for_each_rectified(
    survey: &Survey,
    radar: usize,
    correction: &Correction,
    noise: &MeasurementNoise,
    centre: &EnuFrame,
    mut visit: impl FnMut(&RectifiedPlot) -> Result<(), Error>,
) -> Result<u64, Error> {
    let mut next = recording::located_plots(survey, radar)?;
    let mut rows = 0u64;
    while let Some(loc) = next().map_err(Error::Input)? {
        let (enu, cov) = correction.rectify(radar, &loc.plot.measurement, noise);
        let point = loc.frame.point(enu);
        let ecef = point.to_ecef().vector();
        let geo = point.to_geodetic().map_err(|e| {
            Error::Failure(format!(
                "{}:{}: the rectified plot has no geodetic position: {e}",
                survey.plots_name(radar),
                loc.plot.line
            ))
        })?;
        let in_centre = centre.point_from_ecef(&point.to_ecef()).xyz();
        let polar = Polar::from_cartesian(&enu);
        let mut az = polar.azimuth_deg();
        if az >= 360.0 - 5e-8 {
            az = 0.0; // would print as 360.0000000
        }
        visit(&RectifiedPlot {
            time_s: loc.plot.time_s,
            track: loc.plot.track,
            line: loc.plot.line,
            values: [
                polar.range_m(),
                az,
                polar.elevation_deg(),
                enu.x,
                enu.y,
                enu.z,
                cov[(0, 0)],
                cov[(0, 1)],
                cov[(0, 2)],
                cov[(1, 1)],
                cov[(1, 2)],
                cov[(2, 2)],
                geo.lat_deg(),
                geo.lon_deg(),
                geo.height_m(),
                ecef.x,
                ecef.y,
                ecef.z,
                in_centre.x,
                in_centre.y,
                in_centre.z,
            ],
        })?;
        rows += 1;
    }
    Ok(rows)
}

/// The last column of the rectified files when every plot file's times are UTC (Unix seconds
/// or ISO 8601): `time_s` as ISO 8601 UTC, to the microsecond.
pub const RECTIFIED_UTC_COLUMN: &str = "time_utc";

/// Writes radar `radar`'s rectified plots ([`for_each_rectified`]) to `path` as CSV
/// ([`RECTIFIED_HEADER`], and [`RECTIFIED_UTC_COLUMN`] when the survey's times are UTC).
pub fn rectify_file(
    survey: &Survey,
    radar: usize,
    correction: &Correction,
    noise: &MeasurementNoise,
    centre: &EnuFrame,
    path: &Path,
    bar: &dyn crate::reporter::Progress,
) -> Result<u64, Error> {
    let file = std::fs::File::create(path).map_err(|e| Error::write(path, e))?;
    let mut w = std::io::BufWriter::with_capacity(1 << 17, file);
    let io = |e: std::io::Error| Error::write(path, e);
    let utc = survey.utc_times;
    if utc {
        let header = RECTIFIED_HEADER.trim_end();
        writeln!(w, "{header},{RECTIFIED_UTC_COLUMN}").map_err(io)?;
    } else {
        w.write_all(RECTIFIED_HEADER.as_bytes()).map_err(io)?;
    }
    let mut line: Vec<u8> = Vec::with_capacity(384);
    let mut rows = 0u64;
    for_each_rectified(survey, radar, correction, noise, centre, |p| {
        line.clear();
        let _ = write!(line, "{},{}", p.time_s, p.track);
        for (x, d) in p.values.iter().zip(RECTIFIED_DECIMALS) {
            line.push(b',');
            push_fixed(&mut line, *x, d);
        }
        if utc {
            let iso = format_iso8601(p.time_s).ok_or_else(|| {
                Error::Failure(format!(
                    "{}:{}: time {} s has no UTC date",
                    survey.plots_name(radar),
                    p.line,
                    p.time_s
                ))
            })?;
            line.push(b',');
            line.extend_from_slice(iso.as_bytes());
        }
        line.push(b'\n');
        w.write_all(&line).map_err(io)?;
        rows += 1;
        if rows.is_multiple_of(8192) {
            bar.inc(8192);
        }
        Ok(())
    })?;
    w.flush().map_err(io)?;
    Ok(rows)
}
