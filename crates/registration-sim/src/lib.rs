//! Multi-ship registration scenarios and a deterministic, parallel Monte Carlo engine
//! (Wang et al. 2013, section 3, generalised to any number of ships, targets and estimators).
//!
//! # The simulation
//!
//! * Each ship moves with a constant-velocity model in the ENU frame of its own start position,
//!   with piecewise-constant white acceleration noise: per scan `a ~ N(0, σ²)` per axis,
//!   `p += vT + aT²/2`, `v += aT`. Its ENU position is converted to ECEF and geodetic each scan;
//!   the radar is levelled to the local ENU frame there (`T_i` of eq 19), and the estimators know
//!   that position exactly.
//! * Each target (`[target]` and `[[targets]]`, track id = its index) moves the same way in the
//!   fusion-centre ENU frame.
//! * Scan `k = 0, 1, …, scans − 1` is at `t = kT`; scan 0 sees the initial states.
//! * Measurements come from the exact sensor model (`registration-sensor`), noise from a PCG-64
//!   generator with state = the scenario seed and stream = the run index, so that a run is the same
//!   whether it is run alone or in a batch, on any number of threads. Draw order per scan: every
//!   ship's noise, every target's noise (3 normals each), then per target every radar's
//!   measurement noise (for the paper: ship 1, ship 2, target, radar 1, radar 2).
//! * The study's radars are synchronous: a scenario whose radars have their own scan times,
//!   miss detections or keep their own clocks (the `[ships.radar]` timing keys) is refused by
//!   [`Study::new`] and simulated by [`record`] (module `timing`: each radar's own times, the
//!   trajectories between the scans, missed detections from a second random stream), which
//!   with the defaults gives [`Study::recording`]'s plots bit for bit.
//! * Every estimator of the scenario (`[[estimators]]`; AAM and OBEM linearised at the
//!   measurements when none are listed) is updated with every target's epoch. A plot whose
//!   biased elevation would pass the zenith cannot be reported: the epoch uses the other radars
//!   (none if fewer than two remain) and the scan is not counted for that run
//!   ([`Accumulator::count`]).
//!
//! # Metrics (docs/model.md, "What each curve of the figures is")
//!
//! Per scan, RMSE over runs of each estimator's estimate after that scan, keyed by (estimator,
//! quantity) ([`Metric`], [`MetricSet`]): every component, `Δθ−Δφ` where azimuth and yaw are
//! estimated apart, the gross range bias `(Δr̂ + k̂·r_k) − (Δr + k_r·r_t,k)` (`r_k` measured,
//! `r_t,k` true range), every radar's plots rectified with the estimate (and without its pitch
//! and roll) against the true target position in that radar's ENU frame, per axis, the raw
//! plots' errors; and the average NEES. Quantities of several targets are averaged over targets
//! within a run.
//!
//! Runs are processed in fixed blocks of [`BLOCK_RUNS`] runs, blocks in parallel, each block
//! summed in run order and the block sums added exactly ([`ExactSum`]) in block order: the sums
//! do not depend on the thread count nor on how the runs are split into shards at block
//! boundaries ([`shard`]), and memory is bounded by a batch of blocks, not by the number of runs.
//! Within a block the runs are simulated four at a time in lockstep, and the paper's Kalman
//! filters update the four in SIMD lanes with each run's own numbers bit for bit (the `engine`
//! module; [`Study::with_lanes`]).

mod scenario;

pub use scenario::{
    AngleUnit, BUILT_IN, EstimatorSpec, GeodeticDeg, InputError, RadarSpec, RadarTiming, Scenario,
    ShipSpec, TargetSpec,
};

mod engine;
mod metrics;
mod timing;

pub use timing::{Fix, Plot, Recording, record};

pub mod asynchronous;
pub mod bounds;
pub mod compare;

mod exact;
mod redraw;
pub mod shard;
pub mod sweep;

pub use exact::ExactSum;
pub use shard::{Partial, ShardSpec};

pub use metrics::{Accumulator, Interval, Metric, MetricSet, Quantity, Z_95};
pub use scenario::{EstimatorEntry, ModelName, toml_error_parts, toml_key_at};

use engine::Mode;
use metrics::{bias_quantities, has_pitch_roll};
use nalgebra::Vector3;
use rayon::prelude::*;
use registration_estimators::{
    BiasModel, Component, ComponentKind, FilterError, Linearisation, RadarObservation, Sighting,
    TrueBiases,
};
use registration_frames::{EnuFrame, FrameError, Geodetic};
use registration_sensor::{Measurement, Radar, SensorError};
use smallvec::SmallVec;
use std::sync::Arc;
use std::sync::atomic::Ordering;

/// Runs per block: the unit of work and of summation order.
pub const BLOCK_RUNS: usize = 16;
/// Blocks per parallel batch (bounds memory).
const BATCH_BLOCKS: usize = 64;

/// The plots of one target in one scan as the estimators' sightings ([`ScanRecord::sightings`]);
/// up to four radars without a heap allocation.
pub type Sightings<'a> = SmallVec<[Sighting<'a>; 4]>;

/// Errors of a simulation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// The scenario is invalid.
    #[error("{0}")]
    Scenario(#[from] InputError),
    /// A geodetic conversion failed.
    #[error("run {run}, scan {scan}: {source}")]
    Frame {
        /// Run index.
        run: usize,
        /// Scan index.
        scan: usize,
        /// The cause.
        source: FrameError,
    },
    /// A measurement could not be formed (e.g. elevation beyond 90°).
    #[error("run {run}, scan {scan}: {source}")]
    Sensor {
        /// Run index.
        run: usize,
        /// Scan index.
        scan: usize,
        /// The cause.
        source: SensorError,
    },
    /// A filter failed.
    #[error("run {run}, scan {scan}: {source}")]
    Filter {
        /// Run index.
        run: usize,
        /// Scan index.
        scan: usize,
        /// The cause.
        source: FilterError,
    },
}

/// An error the validation should have prevented, reported rather than a panic.
fn unexpected(message: String) -> SimError {
    SimError::Scenario(InputError::file("<memory>", message))
}

/// The sensor models and frames of a validated scenario.
struct Sensors {
    /// Every radar's model, in ship order.
    radars: Vec<Radar>,
    /// Every ship's motion frame (the ENU frame of its start).
    ship_frames: Vec<EnuFrame>,
    /// The targets' frame (the fusion centre's ENU frame).
    centre: EnuFrame,
}

impl Sensors {
    /// Of a scenario that [`Scenario::validate`] accepted (these conversions then cannot fail).
    fn of(scenario: &Scenario) -> Result<Self, SimError> {
        let bad = |e: &dyn std::fmt::Display| unexpected(e.to_string());
        let mut radars = Vec::new();
        let mut ship_frames = Vec::new();
        for ship in &scenario.ships {
            radars.push(ship.radar.radar().map_err(|e| bad(&e))?);
            let s = ship.start;
            ship_frames.push(EnuFrame::at(
                Geodetic::from_degrees(s.lat_deg, s.lon_deg, s.height_m).map_err(|e| bad(&e))?,
            ));
        }
        let centre = EnuFrame::at(scenario.fusion_centre().map_err(|e| bad(&e))?);
        Ok(Self {
            radars,
            ship_frames,
            centre,
        })
    }
}

/// One estimator of a prepared study.
#[derive(Debug, Clone)]
pub struct StudyEstimator {
    /// Its name in metrics and reports.
    pub name: String,
    /// Its bias model.
    pub model: BiasModel,
    /// Its linearisation.
    pub linearisation: Linearisation,
    /// The bias quantities reported for it (see [`Quantity::Bias`]), each with the state
    /// indices it is read from (`Δθ−Δφ` derived from `Δθ` and `Δφ`) and its true value.
    quantities: Vec<(Component, Read, f64)>,
    /// Per radar, the indices of its range offset and gain, if estimated.
    gross: Vec<Option<(usize, usize)>>,
    /// The true state (m, 1, rad), for NEES.
    truth: Vec<f64>,
    pitch_roll: bool,
    /// The model's corrections, prepared for its states of every scan.
    corrections: registration_estimators::Corrections,
    /// Where its metrics are stored (in [`MetricSet`] order).
    slots: Slots,
}

/// Where an estimator's metrics are in a [`MetricSet`], looked up once (the scan's metrics are
/// written there, so that their order is defined by [`MetricSet::new`] alone).
#[derive(Debug, Clone, Default)]
struct Slots {
    /// Of each bias quantity, in the order of `StudyEstimator::quantities`.
    bias: Vec<usize>,
    /// Of each radar's gross range bias, where its offset and gain are estimated.
    gross: Vec<Option<usize>>,
    /// Of the rectified errors: per variant (with the estimate, then without its pitch and
    /// roll, where it has them), radar and axis.
    rectified: Vec<Vec<[usize; 3]>>,
    /// Of its NEES.
    nees: usize,
}

impl Slots {
    /// The slots of `e` in `metrics` for `radars` radars.
    fn of(e: &StudyEstimator, metrics: &MetricSet, radars: usize) -> Option<Self> {
        let at = |q| metrics.slot(Some(&e.name), q);
        let variants = if e.pitch_roll { 2 } else { 1 };
        Some(Self {
            bias: e
                .quantities
                .iter()
                .map(|(c, _, _)| at(Quantity::Bias(*c)))
                .collect::<Option<_>>()?,
            gross: (0..radars)
                .map(|radar| match e.gross[radar] {
                    Some(_) => at(Quantity::GrossRange { radar }).map(Some),
                    None => Some(None),
                })
                .collect::<Option<_>>()?,
            rectified: (0..variants)
                .map(|v| {
                    (0..radars)
                        .map(|radar| {
                            let slot = |axis| {
                                at(Quantity::Rectified {
                                    radar,
                                    axis,
                                    without_pitch_roll: v == 1,
                                })
                            };
                            Some([slot(0)?, slot(1)?, slot(2)?])
                        })
                        .collect::<Option<_>>()
                })
                .collect::<Option<_>>()?,
            nees: at(Quantity::Nees)?,
        })
    }
}

/// How a reported quantity is read from a state.
#[derive(Debug, Clone, Copy)]
enum Read {
    /// One component.
    At(usize),
    /// The difference of two (`Δθ − Δφ` from `Δθ` and `Δφ`).
    Difference(usize, usize),
}

impl Read {
    /// The quantity from a state (one run's, or [`LANES`](registration_estimators::lanes::LANES)
    /// runs' in lanes).
    #[inline(always)]
    fn value<T: registration_estimators::lanes::Real>(self, x: &[T]) -> T {
        match self {
            Read::At(i) => x[i],
            Read::Difference(i, j) => x[i] - x[j],
        }
    }
}

/// The prepared, validated study.
#[derive(Debug, Clone)]
pub struct Study {
    scenario: Scenario,
    radars: Vec<Radar>,
    truth: Vec<TrueBiases>,
    ship_frames: Vec<EnuFrame>,
    centre: EnuFrame,
    estimators: Vec<StudyEstimator>,
    metrics: Arc<MetricSet>,
    /// Where the raw plots' metrics are, per radar and axis.
    raw_slots: Vec<[usize; 3]>,
    /// Whether the paper's filters run several runs in SIMD lanes ([`Study::with_lanes`]).
    lanes: bool,
}

/// One scan of one run: the simulated truth and plots (and, from [`Study::replay`], the
/// estimates and metrics).
#[derive(Debug, Clone, PartialEq)]
pub struct ScanRecord {
    /// Scan index (the scan's time is `scan × period_s`).
    pub scan: usize,
    /// Squared errors (and NEES) of this scan in [`MetricSet`] order, internal units (empty
    /// from [`Study::recording`] or when a plot is missing).
    pub metrics: Vec<f64>,
    /// Per target, per radar: the plot, `None` when the radar could not report it.
    pub measurements: Vec<Vec<Option<Measurement>>>,
    /// The ships' geodetic positions.
    pub ships: Vec<Geodetic>,
    /// Per target, its true position in each radar's ENU frame, metres.
    pub target_enu_m: Vec<Vec<Vector3<f64>>>,
    /// Per estimator, its estimate (m, 1, rad) in its model's order (empty from
    /// [`Study::recording`]).
    pub estimates: Vec<Vec<f64>>,
}

impl ScanRecord {
    /// The radars' ENU frames at this scan (levelled at each ship's position).
    pub fn sites(&self) -> Vec<EnuFrame> {
        self.ships.iter().map(|g| EnuFrame::at(*g)).collect()
    }

    /// The plots of target `track` by the radars that reported it, as the estimators' sightings
    /// (`sites` from [`ScanRecord::sites`], `radars` for their noise σ).
    pub fn sightings<'a>(
        &self,
        track: usize,
        sites: &'a [EnuFrame],
        radars: &[Radar],
    ) -> Sightings<'a> {
        // (Pushed one by one: `SmallVec`'s `collect` of a filtered iterator costs more.)
        let mut out = Sightings::new();
        for (i, m) in self.measurements[track].iter().enumerate() {
            if let Some(measurement) = *m {
                out.push(Sighting {
                    radar: i,
                    observation: RadarObservation {
                        measurement,
                        site: &sites[i],
                        noise: radars[i].noise,
                    },
                });
            }
        }
        out
    }

    /// Whether every radar reported every target.
    pub fn complete(&self) -> bool {
        self.measurements.iter().flatten().all(Option::is_some)
    }
}

impl Study {
    /// Validates the scenario and prepares the study; a scenario whose radars do not scan
    /// together, miss plots or keep their own clocks is refused naming the key
    /// ([`Scenario::check_synchronous`]; [`record`] simulates those).
    pub fn new(scenario: Scenario) -> Result<Self, SimError> {
        scenario.validate()?;
        // The engine pairs the radars' plots scan by scan: asynchronous radars are `record`'s.
        scenario.check_synchronous()?;
        let Sensors {
            radars,
            ship_frames,
            centre,
        } = Sensors::of(&scenario)?;
        let bad = unexpected;
        let truth: Vec<TrueBiases> = radars.iter().map(TrueBiases::of).collect();
        let n = radars.len();
        let mut estimators = Vec::new();
        for e in scenario.all_estimators() {
            let model = e.bias_model(n).map_err(bad)?;
            let at = |kind, r| model.position(Component::new(kind, r));
            let true_state = model.true_state(&truth);
            let quantities = bias_quantities(&model)
                .into_iter()
                .map(|c| match model.position(c) {
                    Some(i) => (c, Read::At(i), true_state[i]),
                    None => (
                        c,
                        Read::Difference(
                            at(ComponentKind::Azimuth, c.radar).expect("derived from Δθ"),
                            at(ComponentKind::Yaw, c.radar).expect("and Δφ"),
                        ),
                        c.true_value(&truth),
                    ),
                })
                .collect();
            let gross = (0..n)
                .map(|r| at(ComponentKind::RangeOffset, r).zip(at(ComponentKind::RangeGain, r)))
                .collect();
            estimators.push(StudyEstimator {
                name: e.label(),
                quantities,
                gross,
                truth: true_state,
                pitch_roll: has_pitch_roll(&model),
                corrections: registration_estimators::Corrections::new(model.components(), n),
                model,
                linearisation: e.linearisation().map_err(bad)?,
                slots: Slots::default(),
            });
        }
        let named: Vec<(String, BiasModel)> = estimators
            .iter()
            .map(|e| (e.name.clone(), e.model.clone()))
            .collect();
        let metrics = Arc::new(MetricSet::new(&named, n));
        for e in &mut estimators {
            e.slots = Slots::of(e, &metrics, n)
                .ok_or_else(|| bad(format!("{}: a metric missing from the set", e.name)))?;
        }
        let raw_slots = (0..n)
            .map(|radar| {
                let slot = |axis| metrics.slot(None, Quantity::Raw { radar, axis });
                Some([slot(0)?, slot(1)?, slot(2)?])
            })
            .collect::<Option<Vec<_>>>()
            .ok_or_else(|| bad("a raw metric missing from the set".into()))?;
        Ok(Self {
            scenario,
            radars,
            truth,
            ship_frames,
            centre,
            estimators,
            metrics,
            raw_slots,
            lanes: true,
        })
    }

    /// Whether the filters of the paper's models (8, 12 or 14 components, linearised at the
    /// measurements, two radars) update several runs at a time in SIMD lanes, and linear
    /// corrections are formed so (the default), or every run has its own filter and corrections.
    /// The numbers are the same bit for bit; off is slower, for tests and profiles.
    pub fn with_lanes(mut self, lanes: bool) -> Self {
        self.lanes = lanes;
        self
    }

    /// The scenario.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }
    /// Every radar's sensor model (biases and noise), in ship order.
    pub fn radars(&self) -> &[Radar] {
        &self.radars
    }
    /// The true biases of every radar.
    pub fn truth(&self) -> &[TrueBiases] {
        &self.truth
    }
    /// The estimators compared.
    pub fn estimators(&self) -> &[StudyEstimator] {
        &self.estimators
    }
    /// The metrics accumulated.
    pub fn metrics(&self) -> &MetricSet {
        &self.metrics
    }

    /// Runs the whole Monte Carlo study in parallel on rayon's current pool; `progress` is called
    /// with the number of runs completed so far.
    pub fn run(&self, progress: &(dyn Fn(usize) + Sync)) -> Result<Accumulator, SimError> {
        self.run_range(0..self.scenario.runs, progress)
    }

    /// Runs `runs` (a range of run indices) and accumulates them: [`Study::run_partial`]'s
    /// exact sums rounded to `f64`.
    pub fn run_range(
        &self,
        runs: std::ops::Range<usize>,
        progress: &(dyn Fn(usize) + Sync),
    ) -> Result<Accumulator, SimError> {
        Ok(self.run_partial(runs, progress)?.accumulator())
    }

    /// Runs `runs` and keeps their per-scan sums exactly: blocks of [`BLOCK_RUNS`] runs from
    /// `runs.start`, each summed in `f64` in run order, the blocks' sums added exactly (in
    /// any order and grouping: each thread adds its own blocks), so that ranges cut at block
    /// boundaries merge into the same bits
    /// ([`Partial::merge`], [`shard`]).
    pub fn run_partial(
        &self,
        runs: std::ops::Range<usize>,
        progress: &(dyn Fn(usize) + Sync),
    ) -> Result<Partial, SimError> {
        let scans = self.scenario.scans;
        let mut total = Partial::new(self.metrics.clone(), scans);
        let blocks: Vec<std::ops::Range<usize>> = runs
            .clone()
            .step_by(BLOCK_RUNS)
            .map(|s| s..(s + BLOCK_RUNS).min(runs.end))
            .collect();
        let done_runs = std::sync::atomic::AtomicUsize::new(0);
        let new = || Partial::new(self.metrics.clone(), scans);
        // Each worker adds its blocks into its own exact sums and the workers' sums are merged:
        // exact sums do not depend on the grouping, so neither do the bits. Of the blocks that
        // fail, the first in run order decides the error.
        type Folded = (Partial, Option<(usize, SimError)>);
        let first = |a: Option<(usize, SimError)>, b: Option<(usize, SimError)>| match (a, b) {
            (Some(a), Some(b)) => Some(if b.0 < a.0 { b } else { a }),
            (a, b) => a.or(b),
        };
        for batch in blocks.chunks(BATCH_BLOCKS) {
            let (partial, failed): Folded = batch
                .par_iter()
                .enumerate()
                // A few folds (sets of exact sums) per thread, not one per block.
                .with_min_len(
                    batch
                        .len()
                        .div_ceil(2 * rayon::current_num_threads())
                        .max(1),
                )
                .fold(
                    || (new(), None),
                    |(mut partial, failed): Folded, (b, block)| {
                        if failed.is_some() {
                            return (partial, failed);
                        }
                        let mut acc = Accumulator::new(self.metrics.clone(), scans);
                        let block: Vec<usize> = block.clone().collect();
                        let done = self.simulate(&block, Mode::Accumulate, |_, r| {
                            if !r.metrics.is_empty() {
                                acc.push(r.scan, &r.metrics)
                            }
                        });
                        if let Err(e) = done {
                            return (partial, Some((b, e)));
                        }
                        for _ in &block {
                            acc.count_run();
                            progress(done_runs.fetch_add(1, Ordering::Relaxed) + 1);
                        }
                        partial.add_block(&acc);
                        (partial, None)
                    },
                )
                .reduce_with(|(mut a, fa), (b, fb)| {
                    a.merge(&b).expect("partials of one study");
                    (a, first(fa, fb))
                })
                .expect("a batch has blocks");
            if let Some((_, e)) = failed {
                return Err(e);
            }
            if total.runs() == 0 {
                total = partial;
            } else {
                total.merge(&partial).expect("partials of one study");
            }
        }
        Ok(total)
    }

    /// Replays one run alone, scan by scan, with the estimators (scans where some radar could not
    /// report some target are absent).
    pub fn replay(&self, run: usize) -> Result<Vec<ScanRecord>, SimError> {
        let mut out = Vec::with_capacity(self.scenario.scans);
        self.simulate(&[run], Mode::Replay, |_, r| {
            if r.complete() {
                out.push(r.clone())
            }
        })?;
        Ok(out)
    }

    /// Calls `f` with the epochs of run `run` as the batch estimators take them: per scan, every
    /// target that at least two radars report (track = target index, time = scan × period);
    /// and, epoch by epoch, the target's true position (what the bounds are computed at).
    ///
    /// # Errors
    ///
    /// As [`Study::recording`].
    pub fn with_epochs<R>(
        &self,
        run: usize,
        f: impl FnOnce(&[registration_estimators::Epoch<'_>], &[registration_frames::Ecef]) -> R,
    ) -> Result<R, SimError> {
        let records = self.recording(run)?;
        let sites: Vec<Vec<EnuFrame>> = records.iter().map(|r| r.sites()).collect();
        let sightings: Vec<Vec<Sightings<'_>>> = records
            .iter()
            .zip(&sites)
            .map(|(r, s)| {
                (0..r.measurements.len())
                    .map(|t| r.sightings(t, s, self.radars()))
                    .collect()
            })
            .collect();
        let (mut epochs, mut targets) = (Vec::new(), Vec::new());
        for ((r, per_track), site) in records.iter().zip(&sightings).zip(&sites) {
            for (t, s) in per_track.iter().enumerate() {
                if s.len() >= 2 {
                    epochs.push(registration_estimators::Epoch {
                        track: t as u32,
                        time_s: r.scan as f64 * self.scenario.period_s,
                        sightings: s,
                    });
                    targets.push(site[0].point(r.target_enu_m[t][0]).to_ecef());
                }
            }
        }
        Ok(f(&epochs, &targets))
    }

    /// The recording of one run: truth and plots of every scan, no estimator run (writing a
    /// recording needs none). Every scan is there, with the plots a radar could not report
    /// `None`.
    pub fn recording(&self, run: usize) -> Result<Vec<ScanRecord>, SimError> {
        let mut out = Vec::with_capacity(self.scenario.scans);
        self.simulate(&[run], Mode::Recording, |_, r| out.push(r.clone()))?;
        Ok(out)
    }
}
