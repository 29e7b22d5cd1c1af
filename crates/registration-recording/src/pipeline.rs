//! The estimate pipeline: a recording in memory as an [`EpochSource`], the multi-pass estimate
//! with its history, and the rectification of plots with the estimate.

use crate::error::{InputError, RecordingError};
use crate::fit::{FitCounter, NisFit};
use crate::located::{Event, FnSource, Located, Plot, for_each_epoch, locate};
use crate::nav::{NavFix, NavTrack, SiteTrack};
use nalgebra::Vector3;
use registration_estimators::{BatchEstimator, Epoch, EpochSource, Solution, TrueBiases};
use registration_frames::{EnuFrame, Geodetic};
use registration_sensor::{MeasurementNoise, rectify};

/// Where a radar of a recording in memory is.
#[derive(Debug, Clone, PartialEq)]
pub enum Site {
    /// On a fixed site.
    Fixed(Geodetic),
    /// On a ship: its navigation fixes, in increasing time, covering every plot time.
    Navigation(Vec<NavFix>),
}

impl Site {
    /// The site as a track to interpolate (`name` names it in errors).
    pub fn track(&self, name: &str) -> Result<SiteTrack, InputError> {
        Ok(match self {
            Site::Fixed(g) => SiteTrack::Fixed(EnuFrame::at(*g)),
            Site::Navigation(f) => SiteTrack::Moving(Box::new(NavTrack::from_fixes(
                &format!("{name} navigation"),
                f.clone(),
            )?)),
        })
    }
}

/// One radar's part of a recording in memory.
#[derive(Debug, Clone, PartialEq)]
pub struct RadarRecording {
    /// A name for messages, e.g. `radar 1`.
    pub name: String,
    /// Its plots, in non-decreasing time (strictly increasing per track).
    pub plots: Vec<Plot>,
    /// Where it is.
    pub site: Site,
    /// Its measurement noise σ.
    pub noise: MeasurementNoise,
}

/// A recording of N radars in memory: an [`EpochSource`] that groups the plots by time and track
/// each time it is replayed.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// The radars, in radar order (radar 1 first).
    pub radars: Vec<RadarRecording>,
    /// Plots of one track closer in time than this form an epoch, seconds.
    pub tolerance_s: f64,
}

impl Recording {
    /// Calls `visit` with every epoch and unpaired plot, in time order.
    pub fn for_each(
        &self,
        visit: impl FnMut(Event<'_>) -> Result<(), RecordingError>,
    ) -> Result<(), RecordingError> {
        let mut sources = Vec::new();
        for r in &self.radars {
            if let Some(p) = r.plots.iter().find(|p| !p.time_s.is_finite()) {
                return Err(InputError::file(
                    &r.name,
                    format!("plot times must be finite numbers, got {}", p.time_s),
                )
                .into());
            }
            for w in r.plots.windows(2) {
                if w[1].time_s < w[0].time_s {
                    return Err(InputError::file(
                        &r.name,
                        format!(
                            "plot times must not decrease: {} s after {} s",
                            w[1].time_s, w[0].time_s
                        ),
                    )
                    .into());
                }
            }
            let mut plots = r.plots.clone().into_iter();
            sources.push(FnSource(locate(
                &r.name,
                move || Ok(plots.next()),
                r.site.track(&r.name)?,
            )));
        }
        let noise: Vec<MeasurementNoise> = self.radars.iter().map(|r| r.noise).collect();
        for_each_epoch(sources, &noise, self.tolerance_s, visit)
    }
}

impl EpochSource for Recording {
    type Error = RecordingError;
    fn replay(
        &mut self,
        visit: &mut dyn FnMut(&Epoch<'_>) -> Result<(), RecordingError>,
    ) -> Result<(), RecordingError> {
        self.for_each(|e| match e {
            Event::Epoch { epoch, .. } => visit(epoch),
            Event::Unpaired(..) => Ok(()),
        })
    }
}

/// The estimates over the last pass, decimated (display units).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct History {
    /// The epoch time of each kept update, seconds.
    pub time_s: Vec<f64>,
    /// Per component, the estimate after each kept update.
    pub values: Vec<Vec<f64>>,
    /// Per component, its 1σ.
    pub sigmas: Vec<Vec<f64>>,
    /// The NIS of every epoch of the last pass, in order (not decimated): the innovation's for
    /// a recursive estimator, the epoch's residual at the solution for a batch one.
    pub nis: Vec<f64>,
}

/// Runs `batch` (of a model of `n` components) over `source` and keeps the last pass's
/// estimates every `stride` epochs (and after the last, `epochs` being the number of epochs of a
/// pass), and the last pass's fit ([`NisFit`]). A batch estimator that reports only its solution
/// (maximum likelihood) has a flat history.
pub fn estimate_with_history<S: EpochSource, B: BatchEstimator>(
    batch: &B,
    n: usize,
    source: &mut S,
    epochs: u64,
    stride: u64,
) -> Result<(Solution, History, NisFit), S::Error> {
    let mut history = History {
        time_s: Vec::new(),
        values: vec![Vec::new(); n],
        sigmas: vec![Vec::new(); n],
        nis: Vec::new(),
    };
    let stride = stride.max(1);
    let mut k = 0u64;
    let mut fit = FitCounter::new(epochs);
    let solution = batch.estimate(source, &mut |step| {
        if step.pass != step.passes {
            return;
        }
        fit.add(step.update.nis, step.update.rows);
        history.nis.push(step.update.nis);
        if k.is_multiple_of(stride) || k + 1 == epochs {
            history.time_s.push(step.epoch.time_s);
            for (i, e) in step.estimator.estimates().iter().enumerate() {
                history.values[i].push(e.value);
                history.sigmas[i].push(e.sigma);
            }
        }
        k += 1;
    })?;
    Ok((solution, history, fit.fit()))
}

/// A plot rectified with a radar's correcting biases: its position in the radar's ENU frame and
/// in ECEF, metres.
pub fn rectified(loc: &Located, fix: &TrueBiases) -> (Vector3<f64>, Vector3<f64>) {
    let enu = rectify(&loc.plot.measurement, &fix.offset, &fix.attitude);
    (enu, loc.frame.point(enu).to_ecef().vector())
}

#[cfg(test)]
mod tests {
    use super::*;
    use registration_sensor::Measurement;

    fn radar(name: &str, times: &[f64]) -> RadarRecording {
        RadarRecording {
            name: name.into(),
            plots: times
                .iter()
                .map(|&t| Plot {
                    time_s: t,
                    measurement: Measurement::from_degrees(50e3, 30.0, 3.0).unwrap(),
                    line: 0,
                    track: 0,
                })
                .collect(),
            site: Site::Fixed(Geodetic::from_degrees(40.0, 116.0, 0.0).unwrap()),
            noise: MeasurementNoise::from_degrees(50.0, 0.5, 0.5).unwrap(),
        }
    }

    #[test]
    fn bad_times_in_memory_are_refused_with_the_radar_named() {
        for times in [[0.0, f64::NAN], [5.0, 1.0]] {
            let rec = Recording {
                radars: vec![radar("radar 1", &times), radar("radar 2", &[0.0, 5.0])],
                tolerance_s: 0.5,
            };
            let e = rec.for_each(|_| Ok(())).unwrap_err().to_string();
            assert!(e.starts_with("radar 1: plot times must"), "{e}");
        }
    }

    #[test]
    fn navigation_must_cover_the_plots() {
        let fix = |t: f64| NavFix {
            time_s: t,
            lat_deg: 40.0,
            lon_deg: 116.0,
            height_m: 0.0,
            line: 0,
        };
        let mut r1 = radar("radar 1", &[0.0, 5.0, 10.0]);
        r1.site = Site::Navigation(vec![fix(0.0), fix(6.0)]);
        let rec = Recording {
            radars: vec![r1, radar("radar 2", &[0.0, 5.0, 10.0])],
            tolerance_s: 0.5,
        };
        let e = rec.for_each(|_| Ok(())).unwrap_err().to_string();
        assert!(e.contains("after the navigation"), "{e}");
    }
}
