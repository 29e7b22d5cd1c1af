//! Where the joint estimators' plots come from: a [`PlotSource`] replays them (from memory or
//! from files, as often as the estimator needs), and [`TrackSizes`] says how many plots each
//! track has, so that a track's states leave the filters after its last plot and memory does
//! not grow with the recording.

use super::TimedPlot;
use crate::{FilterError, RadarObservation};
use nalgebra::Vector3;
use registration_frames::EnuFrame;
use registration_sensor::{Measurement, MeasurementNoise};
use std::collections::HashMap;

/// Plots the joint estimators can read again: every call of [`PlotSource::replay`] shows every
/// plot, in time order (per track non-decreasing; across radars the same order each time).
pub trait PlotSource {
    /// What reading can fail with (an estimator's error converts into it).
    type Error: From<FilterError>;
    /// Calls `visit` with every plot, in order.
    fn replay(
        &mut self,
        visit: &mut dyn FnMut(&TimedPlot<'_>) -> Result<(), Self::Error>,
    ) -> Result<(), Self::Error>;
}

impl PlotSource for &[TimedPlot<'_>] {
    type Error = FilterError;
    fn replay(
        &mut self,
        visit: &mut dyn FnMut(&TimedPlot<'_>) -> Result<(), FilterError>,
    ) -> Result<(), FilterError> {
        self.iter().try_for_each(visit)
    }
}

/// The number of plots of every track of a recording.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct TrackSizes(HashMap<u32, u64>);

impl TrackSizes {
    /// The sizes of the tracks of `plots`.
    pub fn of(plots: &[TimedPlot<'_>]) -> Self {
        let mut s = Self::default();
        plots.iter().for_each(|p| s.add(p.track));
        s
    }

    /// Counts one more plot of track `id`.
    pub fn add(&mut self, id: u32) {
        *self.0.entry(id).or_default() += 1;
    }

    /// Track `id`'s number of plots (`None` for a track not counted).
    pub fn get(&self, id: u32) -> Option<u64> {
        self.0.get(&id).copied()
    }

    /// Number of tracks.
    pub fn len(&self) -> usize {
        self.0.len()
    }

    /// Whether no track was counted.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// A countdown of the plots left per track, for one pass.
    pub(super) fn countdown(&self) -> Countdown {
        Countdown(self.0.clone())
    }
}

/// The plots left per track in a pass.
#[derive(Debug, Clone)]
pub(super) struct Countdown(HashMap<u32, u64>);

impl Countdown {
    /// Counts a plot of track `id`; whether it was the track's last (never for a track not
    /// counted: it ends with the pass).
    pub(super) fn last(&mut self, id: u32) -> bool {
        match self.0.get_mut(&id) {
            Some(n) if *n > 1 => {
                *n -= 1;
                false
            }
            Some(_) => {
                self.0.remove(&id);
                true
            }
            None => false,
        }
    }
}

/// A plot held by its owner (the smoother keeps plots until their smoothed target is known).
#[derive(Debug, Clone, Copy)]
pub(super) struct HeldPlot {
    radar: usize,
    time_s: f64,
    track: u32,
    measurement: Measurement,
    noise: MeasurementNoise,
    site: EnuFrame,
    site_velocity_mps: Vector3<f64>,
}

impl HeldPlot {
    pub(super) fn of(p: &TimedPlot<'_>) -> Self {
        Self {
            radar: p.radar,
            time_s: p.time_s,
            track: p.track,
            measurement: p.observation.measurement,
            noise: p.observation.noise,
            site: *p.observation.site,
            site_velocity_mps: p.site_velocity_mps,
        }
    }

    pub(super) fn track(&self) -> u32 {
        self.track
    }

    pub(super) fn timed(&self) -> TimedPlot<'_> {
        TimedPlot {
            radar: self.radar,
            time_s: self.time_s,
            track: self.track,
            observation: RadarObservation {
                measurement: self.measurement,
                site: &self.site,
                noise: self.noise,
            },
            site_velocity_mps: self.site_velocity_mps,
        }
    }
}
