//! The merged plot stream of [`for_each_plot`], read from the files once and replayed from a
//! binary copy: the joint smoother passes over the plots several times, and parsing the CSV
//! files and interpolating the navigation again each time cost more than the estimation.
//!
//! The copy is an anonymous temporary file (removed by the system when it is closed, whatever
//! happens), 96 bytes per plot, written sequentially while the first pass streams the files and
//! read sequentially by every later pass: memory holds its buffers only. A record is what the
//! estimator sees of a plot — its radar, track, line, time, measurement, the geodetic origin of
//! the radar's frame and the radar's velocity — so a replayed plot is the same, bit for bit, as
//! the one read from the files (the frame is rebuilt from its origin by the same function).

use super::{PROGRESS_EVERY, Survey, for_each_plot, total_bytes};
use crate::config::Config;
use crate::error::Error;
use crate::reporter::{PROGRESS_MIN_BYTES, Reporter, Unit};
use nalgebra::Vector3;
use registration_frames::{EnuFrame, Geodetic};
use registration_recording::{Located, Plot};
use registration_sensor::Measurement;
use std::fs::File;
use std::io::{BufReader, BufWriter, Read, Seek, SeekFrom, Write};
use std::sync::Arc;

/// Bytes per plot: radar and track (`u32` each), line (`u64`), then ten `f64`: time, range,
/// azimuth, elevation, the frame's latitude, longitude and height, the velocity (E, N, U).
const RECORD_BYTES: usize = 16 + 10 * 8;

/// Buffer size of the copy's reader and writer.
const BUFFER_BYTES: usize = 1 << 16;

/// The merged plots, from the files the first time, from their copy afterwards (clones share
/// the copy).
#[derive(Debug, Clone, Default)]
pub struct CachedPlots {
    /// The complete copy, once a pass over the files has finished.
    copy: Option<Arc<File>>,
}

impl PartialEq for CachedPlots {
    fn eq(&self, other: &Self) -> bool {
        match (&self.copy, &other.copy) {
            (Some(a), Some(b)) => Arc::ptr_eq(a, b),
            (None, None) => true,
            _ => false,
        }
    }
}

fn failure(what: &str, e: std::io::Error) -> Error {
    Error::Failure(format!("{what} the plots' temporary copy: {e}"))
}

fn encode(radar: usize, l: &Located, velocity: &Vector3<f64>) -> [u8; RECORD_BYTES] {
    let mut out = [0u8; RECORD_BYTES];
    let radar = u32::try_from(radar).expect("radars are few");
    out[0..4].copy_from_slice(&radar.to_le_bytes());
    out[4..8].copy_from_slice(&l.plot.track.to_le_bytes());
    out[8..16].copy_from_slice(&l.plot.line.to_le_bytes());
    let m = &l.plot.measurement;
    let o = l.frame.origin();
    let values = [
        l.plot.time_s,
        m.range_m(),
        m.azimuth_rad(),
        m.elevation_rad(),
        o.lat_rad(),
        o.lon_rad(),
        o.height_m(),
        velocity[0],
        velocity[1],
        velocity[2],
    ];
    for (k, v) in values.iter().enumerate() {
        out[16 + 8 * k..24 + 8 * k].copy_from_slice(&v.to_le_bytes());
    }
    out
}

fn decode(b: &[u8; RECORD_BYTES]) -> Result<(usize, Located, Vector3<f64>), Error> {
    let u32_at = |k: usize| u32::from_le_bytes(b[k..k + 4].try_into().expect("4 bytes"));
    let f = |k: usize| {
        let at = 16 + 8 * k;
        f64::from_le_bytes(b[at..at + 8].try_into().expect("8 bytes"))
    };
    let line = u64::from_le_bytes(b[8..16].try_into().expect("8 bytes"));
    // The values were valid when written: a refusal here is a corrupted temporary file.
    let corrupt = |e: &dyn std::fmt::Display| {
        Error::Failure(format!("the plots' temporary copy is corrupted: {e}"))
    };
    let measurement = Measurement::new(f(1), f(2), f(3)).map_err(|e| corrupt(&e))?;
    let origin = Geodetic::from_radians(f(4), f(5), f(6)).map_err(|e| corrupt(&e))?;
    let located = Located {
        plot: Plot {
            time_s: f(0),
            measurement,
            line,
            track: u32_at(4),
        },
        frame: EnuFrame::at(origin),
    };
    Ok((u32_at(0) as usize, located, Vector3::new(f(7), f(8), f(9))))
}

impl CachedPlots {
    /// No copy yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// [`for_each_plot`]: from the files on the first call (writing the copy), from the copy on
    /// the later ones, in the same order with the same values.
    pub fn for_each_plot(
        &mut self,
        cfg: &Config,
        survey: &Survey,
        ui: &dyn Reporter,
        what: &str,
        mut f: impl FnMut(usize, &Located, Vector3<f64>) -> Result<(), Error>,
    ) -> Result<(), Error> {
        if self.copy.is_some() {
            return self.replay(cfg, survey, ui, what, f);
        }
        let file = tempfile::tempfile().map_err(|e| failure("creating", e))?;
        let mut out = BufWriter::with_capacity(
            BUFFER_BYTES,
            file.try_clone().map_err(|e| failure("opening", e))?,
        );
        for_each_plot(cfg, survey, ui, what, |radar, l, velocity| {
            out.write_all(&encode(radar, l, &velocity))
                .map_err(|e| failure("writing", e))?;
            f(radar, l, velocity)
        })?;
        out.flush().map_err(|e| failure("writing", e))?;
        self.copy = Some(Arc::new(file));
        Ok(())
    }

    /// [`for_each_plot`] from the copy (from the files when there is none yet, without
    /// writing one).
    pub fn replay(
        &self,
        cfg: &Config,
        survey: &Survey,
        ui: &dyn Reporter,
        what: &str,
        mut f: impl FnMut(usize, &Located, Vector3<f64>) -> Result<(), Error>,
    ) -> Result<(), Error> {
        let Some(copy) = &self.copy else {
            return for_each_plot(cfg, survey, ui, what, f);
        };
        let mut handle = copy.try_clone().map_err(|e| failure("opening", e))?;
        handle
            .seek(SeekFrom::Start(0))
            .map_err(|e| failure("reading", e))?;
        let mut input = BufReader::with_capacity(BUFFER_BYTES, handle);
        let total: u64 = survey.plots.iter().sum();
        let bar = ui.progress(
            total,
            what,
            Unit::Plots,
            total_bytes(cfg) >= PROGRESS_MIN_BYTES,
        );
        let mut record = [0u8; RECORD_BYTES];
        for k in 1..=total {
            input
                .read_exact(&mut record)
                .map_err(|e| failure("reading", e))?;
            let (radar, located, velocity) = decode(&record)?;
            f(radar, &located, velocity)?;
            if k.is_multiple_of(PROGRESS_EVERY) {
                bar.set_position(k);
            }
        }
        bar.finish();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_record_reads_back_bit_for_bit() {
        let origin = Geodetic::from_degrees(-33.9, 151.2, 12.5).unwrap();
        let l = Located {
            plot: Plot {
                time_s: 1_234.567_890_123,
                measurement: Measurement::from_degrees(81_234.5, 359.999_999, -0.25).unwrap(),
                line: 1 << 40,
                track: u32::MAX,
            },
            frame: EnuFrame::at(origin),
        };
        let v = Vector3::new(-3.25, 1e-300, 17.0);
        let (radar, back, w) = decode(&encode(7, &l, &v)).unwrap();
        assert_eq!(radar, 7);
        assert_eq!(back, l, "the plot and its frame");
        assert_eq!(w, v);
    }

    #[test]
    fn a_corrupted_record_is_an_error() {
        let origin = Geodetic::from_degrees(10.0, 20.0, 0.0).unwrap();
        let l = Located {
            plot: Plot {
                time_s: 1.0,
                measurement: Measurement::from_degrees(1000.0, 10.0, 1.0).unwrap(),
                line: 2,
                track: 0,
            },
            frame: EnuFrame::at(origin),
        };
        let mut b = encode(0, &l, &Vector3::zeros());
        // A latitude of 4 rad.
        b[16 + 32..16 + 40].copy_from_slice(&4.0f64.to_le_bytes());
        let e = decode(&b).expect_err("refused").to_string();
        assert!(e.contains("corrupted"), "{e}");
    }
}
