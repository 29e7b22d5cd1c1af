//! Plots, plots located at their radar's position, and streams of them grouped into epochs.

use crate::error::InputError;
use crate::group::{Grouped, Grouper, Source, Timed};
use crate::nav::SiteTrack;
use registration_estimators::{Epoch, RadarObservation, Sighting};
use registration_frames::EnuFrame;
use registration_sensor::{Measurement, MeasurementNoise};

/// One radar plot: its time, the measurement, its track and the line it came from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plot {
    /// Time, seconds.
    pub time_s: f64,
    /// Range, azimuth (wrapped into \[0°, 360°)) and elevation.
    pub measurement: Measurement,
    /// Line in the plot file (0 for plots not read from a file).
    pub line: u64,
    /// Track id of the target (0 when the recording has one target).
    pub track: u32,
}

impl Timed for Plot {
    fn time_s(&self) -> f64 {
        self.time_s
    }
    fn track(&self) -> u32 {
        self.track
    }
}

/// A plot with its radar's ENU frame at the plot time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Located {
    /// The plot.
    pub plot: Plot,
    /// The radar's local ENU frame at `plot.time_s`.
    pub frame: EnuFrame,
}

impl Located {
    /// The plot as the estimators' observation, with the radar's noise σ.
    pub fn observation(&self, noise: MeasurementNoise) -> RadarObservation<'_> {
        RadarObservation {
            measurement: self.plot.measurement,
            site: &self.frame,
            noise,
        }
    }
}

impl Timed for Located {
    fn time_s(&self) -> f64 {
        self.plot.time_s
    }
    fn track(&self) -> u32 {
        self.plot.track
    }
}

/// Plots from `next_plot` (a file reader or plots in memory) located one by one at their site:
/// each plot's frame at its time (`name` names the plots in errors).
pub fn locate<F>(
    name: &str,
    mut next_plot: F,
    mut site: SiteTrack,
) -> impl FnMut() -> Result<Option<Located>, InputError> + use<F>
where
    F: FnMut() -> Result<Option<Plot>, InputError>,
{
    let name = name.to_string();
    move || {
        let Some(plot) = next_plot()? else {
            return Ok(None);
        };
        let frame = site.frame_at(plot.time_s, &name, plot.line)?;
        Ok(Some(Located { plot, frame }))
    }
}

/// A producer function as a [`Source`].
pub struct FnSource<F>(pub F);

impl<F, T, E> Source for FnSource<F>
where
    F: FnMut() -> Result<Option<T>, E>,
    T: Timed + Copy + std::fmt::Debug,
{
    type Item = T;
    type Error = E;
    fn pull(&mut self) -> Result<Option<T>, E> {
        (self.0)()
    }
}

/// What [`for_each_epoch`] shows its visitor.
#[derive(Debug)]
pub enum Event<'a> {
    /// An epoch of two or more radars; `plots` are its located plots, in the order of
    /// `epoch.sightings`.
    Epoch {
        /// The epoch for the estimators.
        epoch: &'a Epoch<'a>,
        /// Its plots with their radar index.
        plots: &'a [(usize, Located)],
    },
    /// A plot without partner.
    Unpaired(usize, &'a Located),
}

/// Groups the located plots of N radars (`sources` in radar order, `noise` their σ) into epochs
/// by time and track ([`Grouper`]) and shows each epoch and each unpaired plot to `visit`, in
/// time order.
pub fn for_each_epoch<S, E>(
    sources: Vec<S>,
    noise: &[MeasurementNoise],
    tolerance_s: f64,
    mut visit: impl FnMut(Event<'_>) -> Result<(), E>,
) -> Result<(), E>
where
    S: Source<Item = Located>,
    E: From<S::Error>,
{
    let mut grouper = Grouper::new(sources, tolerance_s);
    while let Some(event) = grouper.next_event()? {
        match event {
            Grouped::Unpaired(r, x) => visit(Event::Unpaired(r, &x))?,
            Grouped::Epoch(plots) => {
                let sightings: Vec<Sighting<'_>> = plots
                    .iter()
                    .map(|(r, x)| Sighting {
                        radar: *r,
                        observation: x.observation(noise[*r]),
                    })
                    .collect();
                let epoch = Epoch {
                    track: plots[0].1.plot.track,
                    time_s: plots[0].1.plot.time_s,
                    sightings: &sightings,
                };
                visit(Event::Epoch {
                    epoch: &epoch,
                    plots: &plots,
                })?;
            }
        }
    }
    Ok(())
}
