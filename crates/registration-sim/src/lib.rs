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
//! * Every estimator of the scenario (`[[estimators]]`; AAM and OBEM linearised at the
//!   measurements when none are listed) is updated with every target's epoch. A plot whose
//!   biased elevation would pass the zenith cannot be reported: the epoch uses the other radars
//!   (none if fewer than two remain) and the scan is not counted for that run
//!   ([`Accumulator::count`]).
//!
//! # Metrics (MODEL.md, "What the figures show")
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

mod scenario;

pub use scenario::{
    AngleUnit, EstimatorSpec, GeodeticDeg, RadarSpec, Scenario, ScenarioError, ShipSpec, TargetSpec,
};

mod metrics;

pub mod compare;

mod exact;
pub mod shard;
pub mod sweep;

pub use exact::ExactSum;
pub use shard::{Partial, ShardSpec};

pub use metrics::{Accumulator, Metric, MetricSet, Quantity};
pub use scenario::{EstimatorEntry, ModelName, toml_error_parts, toml_key_at};

use metrics::{bias_quantities, has_pitch_roll};
use nalgebra::Vector3;
use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64;
use rayon::prelude::*;
use registration_estimators::{
    BiasFilter, BiasModel, Component, ComponentKind, Epoch, Estimator, FilterError, Linearisation,
    Observation, RadarObservation, RecursiveEstimator, Sighting, TrueBiases,
};
use registration_frames::{EnuFrame, FrameError, Geodetic};
use registration_sensor::{Measurement, Radar, SensorError, rectify};
use std::sync::Arc;

/// Runs per block: the unit of work and of summation order.
pub const BLOCK_RUNS: usize = 4;
/// Blocks per parallel batch (bounds memory).
const BATCH_BLOCKS: usize = 64;

/// Errors of a simulation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// The scenario is invalid.
    #[error("{0}")]
    Scenario(#[from] ScenarioError),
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

/// Constant-velocity state with piecewise-constant white acceleration noise.
#[derive(Debug, Clone, Copy)]
struct Mover {
    p: Vector3<f64>,
    v: Vector3<f64>,
    sigma: Vector3<f64>,
}

impl Mover {
    fn step<R: rand::Rng>(&mut self, t: f64, rng: &mut R) {
        let a = Vector3::from_fn(|i, _| {
            let n: f64 = StandardNormal.sample(rng);
            n * self.sigma[i]
        });
        self.p += self.v * t + a * (0.5 * t * t);
        self.v += a * t;
    }
}

/// What one simulated run is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    /// Truth and plots only.
    Recording,
    /// Also the estimators, their estimates and the metrics, per scan.
    Replay,
    /// The estimators and the metrics only (the study).
    Accumulate,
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
    fn value(self, x: &[f64]) -> f64 {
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
    ) -> Vec<Sighting<'a>> {
        self.measurements[track]
            .iter()
            .enumerate()
            .filter_map(|(i, m)| {
                m.map(|measurement| Sighting {
                    radar: i,
                    observation: RadarObservation {
                        measurement,
                        site: &sites[i],
                        noise: radars[i].noise,
                    },
                })
            })
            .collect()
    }

    /// Whether every radar reported every target.
    pub fn complete(&self) -> bool {
        self.measurements.iter().flatten().all(Option::is_some)
    }
}

impl Study {
    /// Validates the scenario and prepares the study.
    pub fn new(scenario: Scenario) -> Result<Self, SimError> {
        scenario.validate()?;
        // Validated above: these conversions cannot fail, but report rather than panic.
        let bad = |message: String| {
            SimError::Scenario(ScenarioError {
                file: "<memory>".into(),
                key: String::new(),
                line_col: None,
                message,
            })
        };
        let mut radars = Vec::new();
        let mut ship_frames = Vec::new();
        for ship in &scenario.ships {
            radars.push(ship.radar.radar().map_err(|e| bad(e.to_string()))?);
            let s = ship.start;
            ship_frames.push(EnuFrame::at(
                Geodetic::from_degrees(s.lat_deg, s.lon_deg, s.height_m)
                    .map_err(|e| bad(e.to_string()))?,
            ));
        }
        let truth: Vec<TrueBiases> = radars
            .iter()
            .map(|r| TrueBiases {
                offset: r.offset,
                attitude: r.attitude,
            })
            .collect();
        let centre = EnuFrame::at(scenario.fusion_centre().map_err(|e| bad(e.to_string()))?);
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
                model,
                linearisation: e.linearisation().map_err(bad)?,
            });
        }
        let named: Vec<(String, BiasModel)> = estimators
            .iter()
            .map(|e| (e.name.clone(), e.model.clone()))
            .collect();
        let metrics = Arc::new(MetricSet::new(&named, n));
        Ok(Self {
            scenario,
            radars,
            truth,
            ship_frames,
            centre,
            estimators,
            metrics,
        })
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
    /// block order), so that ranges cut at block boundaries merge into the same bits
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
        let done = std::sync::atomic::AtomicUsize::new(0);
        for batch in blocks.chunks(BATCH_BLOCKS) {
            let sums: Vec<Result<Accumulator, SimError>> = batch
                .par_iter()
                .map(|block| {
                    let mut acc = Accumulator::new(self.metrics.clone(), scans);
                    for run in block.clone() {
                        self.simulate(run, Mode::Accumulate, |r| {
                            if !r.metrics.is_empty() {
                                acc.push(r.scan, &r.metrics)
                            }
                        })?;
                        acc.count_run();
                        progress(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1);
                    }
                    Ok(acc)
                })
                .collect();
            for s in sums {
                total.add_block(&s?);
            }
        }
        Ok(total)
    }

    /// Replays one run alone, scan by scan, with the estimators (scans where some radar could not
    /// report some target are absent).
    pub fn replay(&self, run: usize) -> Result<Vec<ScanRecord>, SimError> {
        let mut out = Vec::with_capacity(self.scenario.scans);
        self.simulate(run, Mode::Replay, |r| {
            if r.complete() {
                out.push(r.clone())
            }
        })?;
        Ok(out)
    }

    /// The recording of one run: truth and plots of every scan, no estimator run (writing a
    /// recording needs none). Every scan is there, with the plots a radar could not report
    /// `None`.
    pub fn recording(&self, run: usize) -> Result<Vec<ScanRecord>, SimError> {
        let mut out = Vec::with_capacity(self.scenario.scans);
        self.simulate(run, Mode::Recording, |r| out.push(r.clone()))?;
        Ok(out)
    }

    /// One run: truth, measurements, the estimators (if `estimate`), metrics; `sink` per scan.
    fn simulate(
        &self,
        run: usize,
        mode: Mode,
        mut sink: impl FnMut(&ScanRecord),
    ) -> Result<(), SimError> {
        let estimate = mode != Mode::Recording;
        let sc = &self.scenario;
        let n = self.radars.len();
        let mut rng = Pcg64::new(sc.seed as u128, run as u128);
        let prior = sc.estimator.prior();
        let ferr = |scan, source| SimError::Filter { run, scan, source };
        let mut filters = Vec::new();
        if estimate {
            for e in &self.estimators {
                filters.push(
                    BiasFilter::new(&e.model, &prior, e.linearisation.clone(), n)
                        .map_err(|e| ferr(0, e))?,
                );
            }
        }
        let v3 = Vector3::from;
        let mut ships: Vec<Mover> = sc
            .ships
            .iter()
            .map(|s| Mover {
                p: v3(s.position_m),
                v: v3(s.velocity_mps),
                sigma: v3(s.process_noise_mps2),
            })
            .collect();
        let mut targets: Vec<Mover> = sc
            .all_targets()
            .iter()
            .map(|t| Mover {
                p: v3(t.position_m),
                v: v3(t.velocity_mps),
                sigma: v3(t.process_noise_mps2),
            })
            .collect();
        let mut metrics = vec![0.0; if estimate { self.metrics.len() } else { 0 }];
        for scan in 0..sc.scans {
            if scan > 0 {
                for s in ships.iter_mut() {
                    s.step(sc.period_s, &mut rng);
                }
                for t in targets.iter_mut() {
                    t.step(sc.period_s, &mut rng);
                }
            }
            let mut geo = Vec::with_capacity(n);
            for (frame, ship) in self.ship_frames.iter().zip(&ships) {
                geo.push(
                    frame
                        .point(ship.p)
                        .to_geodetic()
                        .map_err(|source| SimError::Frame { run, scan, source })?,
                );
            }
            let sites: Vec<EnuFrame> = geo.iter().map(|g| EnuFrame::at(*g)).collect();
            let mut truth_enu = Vec::with_capacity(targets.len());
            let mut plots = Vec::with_capacity(targets.len());
            for target in &targets {
                let ecef = self.centre.point(target.p).to_ecef();
                let enu: Vec<Vector3<f64>> = sites
                    .iter()
                    .map(|s| s.point_from_ecef(&ecef).xyz())
                    .collect();
                // Every radar always draws its noise, so that the random stream does not depend
                // on whether a plot could be formed.
                let mut row = Vec::with_capacity(n);
                for (radar, x) in self.radars.iter().zip(&enu) {
                    match radar.measure(x, &mut rng) {
                        Ok(m) => row.push(Some(m)),
                        // Beyond the zenith (the biased elevation passes 90°) no radar reports
                        // the plot.
                        Err(SensorError::ElevationOutOfRange { .. }) => row.push(None),
                        Err(source) => return Err(SimError::Sensor { run, scan, source }),
                    }
                }
                truth_enu.push(enu);
                plots.push(row);
            }
            let mut record = ScanRecord {
                scan,
                metrics: Vec::new(),
                measurements: plots,
                ships: geo,
                target_enu_m: truth_enu,
                estimates: Vec::new(),
            };
            if estimate {
                for track in 0..record.measurements.len() {
                    let sightings = record.sightings(track, &sites, &self.radars);
                    if sightings.len() < 2 {
                        continue;
                    }
                    let epoch = Epoch {
                        track: track as u32,
                        time_s: scan as f64 * sc.period_s,
                        sightings: &sightings,
                    };
                    // Linearised at the measurements, an epoch is the same for every model: once.
                    let mut measured = None;
                    for f in filters.iter_mut() {
                        if *f.linearisation() == Linearisation::Measured {
                            if measured.is_none() {
                                measured = Some(
                                    Observation::linearise(&epoch, &Linearisation::Measured, &[])
                                        .map_err(|e| ferr(scan, e))?,
                                );
                            }
                            let obs = measured.as_ref().expect("just set");
                            f.update_observation(obs).map_err(|e| ferr(scan, e))?;
                        } else {
                            f.update(&epoch).map_err(|e| ferr(scan, e))?;
                        }
                    }
                }
                if mode == Mode::Replay {
                    record.estimates = filters.iter().map(|f| f.state().to_vec()).collect();
                }
                if record.complete() {
                    self.scan_metrics(&filters, &record, &mut metrics)
                        .map_err(|e| ferr(scan, e))?;
                    record.metrics = std::mem::take(&mut metrics);
                }
            }
            sink(&record);
            if !record.metrics.is_empty() {
                metrics = std::mem::take(&mut record.metrics);
            }
        }
        Ok(())
    }

    /// The metrics of one complete scan, in [`MetricSet`] order.
    fn scan_metrics(
        &self,
        filters: &[BiasFilter],
        record: &ScanRecord,
        out: &mut [f64],
    ) -> Result<(), FilterError> {
        let n = self.radars.len();
        let targets = record.measurements.len() as f64;
        let sq = |x: f64| x * x;
        let plot = |t: usize, r: usize| record.measurements[t][r].expect("complete scan");
        let mut k = 0;
        let mut put = |v: f64| {
            out[k] = v;
            k += 1;
        };
        for (e, f) in self.estimators.iter().zip(filters) {
            let x = f.state();
            for (_, read, truth) in &e.quantities {
                put(sq(read.value(x) - truth));
            }
            for (r, gross) in e.gross.iter().enumerate() {
                if let Some((dr, kr)) = gross {
                    let t = &self.truth[r];
                    let mut s = 0.0;
                    for (ti, enu) in record.target_enu_m.iter().enumerate() {
                        let gross_true = t.offset.range_m() + t.offset.range_gain() * enu[r].norm();
                        s += sq(x[*dr] + x[*kr] * plot(ti, r).range_m() - gross_true);
                    }
                    put(s / targets);
                }
            }
            let fixes = f.corrections(n)?;
            let variants: &[bool] = if e.pitch_roll {
                &[false, true]
            } else {
                &[false]
            };
            for &without in variants {
                for (r, fix) in fixes.iter().enumerate() {
                    let attitude = if without {
                        registration_sensor::AttitudeBiases::default()
                    } else {
                        fix.attitude
                    };
                    let mut s = Vector3::zeros();
                    for (ti, enu) in record.target_enu_m.iter().enumerate() {
                        let x = rectify(&plot(ti, r), &fix.offset, &attitude);
                        s += (x - enu[r]).map(sq);
                    }
                    for axis in 0..3 {
                        put(s[axis] / targets);
                    }
                }
            }
            put(f.filter().nees(&e.truth));
        }
        for r in 0..n {
            let mut s = Vector3::zeros();
            for (ti, enu) in record.target_enu_m.iter().enumerate() {
                s += (plot(ti, r).cartesian() - enu[r]).map(sq);
            }
            for axis in 0..3 {
                put(s[axis] / targets);
            }
        }
        debug_assert_eq!(k, self.metrics.len());
        Ok(())
    }
}
