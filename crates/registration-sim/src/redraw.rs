//! A run's geometry with its plots' noise drawn again: the efficiency of an estimator on one
//! geometry, apart from the luck of one draw.
//!
//! A study's runs differ in their truth (the ships' and targets' random walks) as well as in their
//! plots' noise, and the bound of a component can differ by tens of times from run to run (the
//! range offset and gain of a radar whose target stays within a narrow band of ranges). A study's
//! RMSE over √(mean CRLB) is then decided by the few runs with the largest bounds and, in them, by
//! one noise draw each. Drawing the noise of each run's plots again, with the truth kept, gives the
//! mean squared error of each geometry: `Σ_g MSE_g / Σ_g CRLB_g` is the ratio the study estimates,
//! without that lottery.

use crate::{SimError, Study};
use rand_pcg::Pcg64;
use registration_estimators::{Epoch, RadarObservation, Sighting};
use registration_frames::Ecef;

/// Stream tag of the redrawn plots' random numbers (the study's own plots use stream `run`, the
/// asynchronous detections `2⁶⁴ + run`).
const REDRAW_STREAM: u128 = 2 << 120;

impl Study {
    /// [`Study::with_epochs`] with the run's truth kept (ships, targets, radar frames, biases) and
    /// the noise of every plot drawn again: draw `draw` of run `run`, the same for the same
    /// scenario, run and draw (random numbers from the scenario's seed and a stream of its own
    /// per run and draw). Each plot is measured afresh by its radar's sensor model
    /// ([`registration_sensor::Radar::measure_ecef`]) at the target's true position; a plot the
    /// new noise takes outside the sensor model (past the zenith, a negative range) is left out,
    /// and so is an epoch left with fewer than two plots, with its target (a plot the run's own
    /// noise left out is not tried again).
    ///
    /// # Errors
    ///
    /// As [`Study::recording`].
    pub fn with_redrawn_epochs<R>(
        &self,
        run: usize,
        draw: u64,
        f: impl FnOnce(&[Epoch<'_>], &[Ecef]) -> R,
    ) -> Result<R, SimError> {
        let mut rng = Pcg64::new(
            self.scenario().seed as u128,
            REDRAW_STREAM | (u128::from(draw) << 64) | run as u128,
        );
        self.with_epochs(run, |epochs, targets| {
            // Per kept epoch: its track and time, its redrawn plots, its target.
            let mut kept: Vec<(u32, f64, Vec<Sighting<'_>>)> = Vec::with_capacity(epochs.len());
            let mut kept_targets = Vec::with_capacity(epochs.len());
            for (epoch, target) in epochs.iter().zip(targets) {
                let redrawn: Vec<Sighting<'_>> = epoch
                    .sightings
                    .iter()
                    .filter_map(|s| {
                        let site = s.observation.site;
                        let measurement = self.radars()[s.radar]
                            .measure_ecef(site, target, &mut rng)
                            .ok()?;
                        Some(Sighting {
                            radar: s.radar,
                            observation: RadarObservation {
                                measurement,
                                site,
                                noise: s.observation.noise,
                            },
                        })
                    })
                    .collect();
                if redrawn.len() >= 2 {
                    kept.push((epoch.track, epoch.time_s, redrawn));
                    kept_targets.push(*target);
                }
            }
            let epochs: Vec<Epoch<'_>> = kept
                .iter()
                .map(|(track, time_s, sightings)| Epoch {
                    track: *track,
                    time_s: *time_s,
                    sightings,
                })
                .collect();
            f(&epochs, &kept_targets)
        })
    }
}
