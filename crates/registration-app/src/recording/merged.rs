//! Every radar's plots merged into one stream in time order, each with its radar's velocity:
//! what `timing = "own"` reads.

use super::{PROGRESS_EVERY, Survey, located_plots, total_bytes};
use crate::config::Config;
use crate::error::{Error, InputError};
use crate::reporter::{PROGRESS_MIN_BYTES, Reporter, Unit};
use nalgebra::Vector3;
use registration_recording::{Located, Source, stream};

/// One radar's located plots with the one before and the one after the current (for its
/// velocity).
struct Ahead<S> {
    source: S,
    before: Option<Located>,
    current: Option<Located>,
    after: Option<Located>,
}

impl<S: Source<Item = Located, Error = InputError>> Ahead<S> {
    fn new(mut source: S) -> Result<Self, InputError> {
        let current = source.pull()?;
        let after = source.pull()?;
        Ok(Self {
            source,
            before: None,
            current,
            after,
        })
    }

    /// The radar's velocity in its ENU frame at the current plot (m/s), from the frames of its
    /// neighbouring plots (one-sided at the ends; zero for a single plot or equal times).
    fn velocity(&self, now: &Located) -> Vector3<f64> {
        let a = self.before.as_ref().unwrap_or(now);
        let b = self.after.as_ref().unwrap_or(now);
        let dt = b.plot.time_s - a.plot.time_s;
        if dt > 0.0 {
            let d = b.frame.origin_ecef().vector() - a.frame.origin_ecef().vector();
            now.frame.enu_to_ecef_rotation().transpose() * (d / dt)
        } else {
            Vector3::zeros()
        }
    }

    fn advance(&mut self) -> Result<(), InputError> {
        self.before = self.current.take();
        self.current = self.after.take();
        self.after = self.source.pull()?;
        Ok(())
    }
}

/// Calls `f(radar, plot, velocity)` for every located plot of every radar in time order (radar
/// order at one time, file order within a radar), `velocity` the radar's in its ENU frame at the
/// plot (m/s, from the frames of its neighbouring plots); each radar's file is read on its own
/// thread, with a progress bar of every plot labelled `what`.
pub fn for_each_plot(
    cfg: &Config,
    survey: &Survey,
    ui: &dyn Reporter,
    what: &str,
    mut f: impl FnMut(usize, &Located, Vector3<f64>) -> Result<(), Error>,
) -> Result<(), Error> {
    let mut producers = Vec::with_capacity(cfg.radars.len());
    for i in 0..cfg.radars.len() {
        producers.push(located_plots(survey, i)?);
    }
    let total: u64 = survey.plots.iter().sum();
    let bar = ui.progress(
        total,
        what,
        Unit::Plots,
        total_bytes(cfg) >= PROGRESS_MIN_BYTES,
    );
    let result = std::thread::scope(|s| -> Result<(), Error> {
        let mut radars = producers
            .into_iter()
            .map(|p| Ahead::new(stream::spawn(s, p)))
            .collect::<Result<Vec<_>, _>>()?;
        let mut k = 0u64;
        loop {
            let mut next: Option<(usize, f64)> = None;
            for (r, a) in radars.iter().enumerate() {
                if let Some(p) = &a.current
                    && next.is_none_or(|(_, t)| p.plot.time_s < t)
                {
                    next = Some((r, p.plot.time_s));
                }
            }
            let Some((r, _)) = next else {
                return Ok(());
            };
            let a = &mut radars[r];
            let now = a.current.expect("the radar has a plot");
            f(r, &now, a.velocity(&now))?;
            a.advance()?;
            k += 1;
            if k.is_multiple_of(PROGRESS_EVERY) {
                bar.set_position(k);
            }
        }
    });
    bar.finish();
    result
}
