//! The simulation of runs: truth, plots, the estimators and the metrics of every scan.
//!
//! Runs are simulated [`LANES`] at a time in lockstep, scan by scan. Each run keeps its own
//! random stream, truth and plots (the per-run work: ship and target motion, the targets in each
//! radar's frame, the plots' random errors), while the ships' geodetic positions and ENU frames,
//! the plots' forward model, the metrics and the filters of the paper's models (8, 12 or 14
//! components, linearised at the measurements, two radars) run four runs at a time in SIMD
//! registers: each epoch is linearised once for every lane ([`PairLanes`]) and one Kalman
//! update of a [`BiasFilterLanes`] serves the runs of all lanes, with lane for lane the numbers
//! of the run's own [`BiasFilter`]. Any other estimator runs as a [`BiasFilter`] per run. A
//! run's numbers do not depend on which runs share its lanes, nor on the thread count.

use crate::{ScanRecord, SimError, Study};
use nalgebra::{Matrix3, Vector3};
use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64;
use registration_estimators::lanes::{BiasFilterLanes, LANES, PairLanes};
use registration_estimators::{
    BiasFilter, Epoch, Estimator, FilterError, Linearisation, Observation, RecursiveEstimator,
    TrueBiases,
};
use registration_frames::{Ecef, EnuFrame};
use registration_sensor::SensorError;

mod lane_metrics;

/// Constant-velocity state with piecewise-constant white acceleration noise.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Mover {
    pub(crate) p: Vector3<f64>,
    pub(crate) v: Vector3<f64>,
    sigma: Vector3<f64>,
}

impl Mover {
    /// At a position and velocity with acceleration noise σ per axis.
    pub(crate) fn new(p: [f64; 3], v: [f64; 3], sigma: [f64; 3]) -> Self {
        Self {
            p: Vector3::from(p),
            v: Vector3::from(v),
            sigma: Vector3::from(sigma),
        }
    }

    /// Moves by `t` seconds with an acceleration drawn from `rng` (three normals).
    pub(crate) fn step<R: rand::Rng>(&mut self, t: f64, rng: &mut R) {
        let a = self.acceleration(rng);
        self.advance(t, a);
    }

    /// The acceleration of the next step: three normals times σ.
    pub(crate) fn acceleration<R: rand::Rng>(&self, rng: &mut R) -> Vector3<f64> {
        Vector3::from_fn(|i, _| {
            let n: f64 = StandardNormal.sample(rng);
            n * self.sigma[i]
        })
    }

    /// Moves by `t` seconds with acceleration `a`.
    pub(crate) fn advance(&mut self, t: f64, a: Vector3<f64>) {
        self.p = self.position_after(t, a);
        self.v += a * t;
    }

    /// The position `t` seconds on with acceleration `a` (the state is not changed).
    pub(crate) fn position_after(&self, t: f64, a: Vector3<f64>) -> Vector3<f64> {
        self.p + (self.v * t + a * (0.5 * t * t))
    }
}

/// What a simulated run is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Mode {
    /// Truth and plots only.
    Recording,
    /// Also the estimators, their estimates and the metrics, per scan.
    Replay,
    /// The estimators and the metrics only (the study).
    Accumulate,
}

/// One run of a block of lanes.
struct Lane {
    run: usize,
    rng: Pcg64,
    ships: Vec<Mover>,
    targets: Vec<Mover>,
    /// This scan's truth, plots (and estimates, metrics); its buffers are reused scan to scan.
    record: ScanRecord,
    /// The radars' ENU frames at this scan.
    sites: Vec<EnuFrame>,
    /// Per estimator, its state after this scan.
    states: Vec<Vec<f64>>,
    /// Per estimator, its NEES after this scan.
    nees: Vec<f64>,
    /// Working space of the metrics: an estimate's corrections, per radar.
    fixes: Vec<TrueBiases>,
    /// This scan's random errors of every plot, per target then radar.
    errors: Vec<[f64; 3]>,
    /// This scan's epoch linearised at the measurements (its storage reused scan to scan).
    observation: Observation,
    /// The run's first error; the lane then stops.
    error: Option<SimError>,
}

/// The filters of one estimator over the lanes.
enum Filters {
    /// In SIMD lanes.
    Lanes(BiasFilterLanes),
    /// One per lane.
    Each(Vec<BiasFilter>),
}

impl Study {
    /// Simulates `runs` (any number; [`LANES`] at a time), calling `sink` with the index into
    /// `runs` and the record of every scan, scan by scan (the runs of a group of lanes
    /// interleaved, in run order within a scan). Returns the error of the first run (in `runs`
    /// order) that failed.
    pub(crate) fn simulate(
        &self,
        runs: &[usize],
        mode: Mode,
        mut sink: impl FnMut(usize, &ScanRecord),
    ) -> Result<(), SimError> {
        for (g, group) in runs.chunks(LANES).enumerate() {
            self.simulate_lanes(group, mode, |l, r| sink(g * LANES + l, r))?;
        }
        Ok(())
    }

    fn new_filters(&self, lanes: usize) -> Result<Vec<Filters>, FilterError> {
        let prior = self.scenario.estimator.prior();
        let n = self.radars.len();
        let mut filters = Vec::new();
        for e in &self.estimators {
            let simd = if self.lanes && n == 2 && e.linearisation == Linearisation::Measured {
                BiasFilterLanes::new(&e.model, &prior, n)?
            } else {
                None
            };
            filters.push(match simd {
                Some(f) => Filters::Lanes(f),
                None => Filters::Each(
                    (0..lanes)
                        .map(|_| BiasFilter::new(&e.model, &prior, e.linearisation.clone(), n))
                        .collect::<Result<_, _>>()?,
                ),
            });
        }
        Ok(filters)
    }

    /// Up to [`LANES`] runs in lockstep.
    fn simulate_lanes(
        &self,
        runs: &[usize],
        mode: Mode,
        mut sink: impl FnMut(usize, &ScanRecord),
    ) -> Result<(), SimError> {
        debug_assert!(runs.len() <= LANES);
        let estimate = mode != Mode::Recording;
        let sc = &self.scenario;
        let n = self.radars.len();
        let mut lanes: Vec<Lane> = runs
            .iter()
            .map(|&run| Lane {
                run,
                rng: Pcg64::new(sc.seed as u128, run as u128),
                ships: sc
                    .ships
                    .iter()
                    .map(|s| Mover::new(s.position_m, s.velocity_mps, s.process_noise_mps2))
                    .collect(),
                targets: sc
                    .all_targets()
                    .iter()
                    .map(|t| Mover::new(t.position_m, t.velocity_mps, t.process_noise_mps2))
                    .collect(),
                record: ScanRecord {
                    scan: 0,
                    metrics: Vec::new(),
                    measurements: Vec::new(),
                    ships: Vec::new(),
                    target_enu_m: Vec::new(),
                    estimates: Vec::new(),
                },
                sites: Vec::with_capacity(n),
                states: vec![Vec::new(); self.estimators.len()],
                nees: vec![0.0; self.estimators.len()],
                fixes: Vec::with_capacity(n),
                errors: Vec::new(),
                observation: Observation {
                    track: 0,
                    time_s: 0.0,
                    blocks: Vec::with_capacity(n),
                },
                error: None,
            })
            .collect();
        let mut filters = if estimate {
            self.new_filters(runs.len())
                .map_err(|source| SimError::Filter {
                    run: runs[0],
                    scan: 0,
                    source,
                })?
        } else {
            Vec::new()
        };
        // The true platform rotations, once (every plot of a radar uses its own).
        let rotations: Vec<Matrix3<f64>> = self
            .radars
            .iter()
            .map(|r| r.attitude.platform_to_enu())
            .collect();
        let mut pairs = PairLanes::new();
        let mut scratch = lane_metrics::Scratch::default();
        for scan in 0..sc.scans {
            self.motion_and_sites(&mut lanes, scan);
            self.targets_and_plots(&mut lanes, scan, &rotations);
            if estimate {
                self.update_filters(&mut lanes, &mut filters, &mut pairs, scan);
                self.lanes_metrics(&mut lanes, &filters, mode, &mut scratch, scan);
            }
            for (l, lane) in lanes.iter().enumerate() {
                if lane.error.is_none() {
                    sink(l, &lane.record);
                }
            }
        }
        match lanes.into_iter().find_map(|l| l.error) {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// One scan's motion of every running lane, and its ships' geodetic positions (in SIMD
    /// lanes: [`Ecef::to_geodetic_lanes`]) and ENU frames, into their records.
    fn motion_and_sites(&self, lanes: &mut [Lane], scan: usize) {
        let sc = &self.scenario;
        for lane in lanes.iter_mut().filter(|l| l.error.is_none()) {
            if scan > 0 {
                for s in lane.ships.iter_mut() {
                    s.step(sc.period_s, &mut lane.rng);
                }
                for t in lane.targets.iter_mut() {
                    t.step(sc.period_s, &mut lane.rng);
                }
            }
            lane.record.scan = scan;
            lane.record.ships.clear();
            lane.sites.clear();
        }
        for (s, frame) in self.ship_frames.iter().enumerate() {
            // A lane without a running run computes the frame's origin (and drops it).
            let points: [Ecef; LANES] = std::array::from_fn(|l| match lanes.get(l) {
                Some(lane) if lane.error.is_none() => frame.point(lane.ships[s].p).to_ecef(),
                _ => frame.origin_ecef(),
            });
            let positions = Ecef::to_geodetic_lanes(&points);
            // (A refused point's frame is the scenario frame's origin's, and dropped.)
            let sites = EnuFrame::at_lanes(&std::array::from_fn(|l| match &positions[l] {
                Ok(g) => *g,
                Err(_) => frame.origin(),
            }));
            for ((lane, g), site) in lanes.iter_mut().zip(positions).zip(sites) {
                if lane.error.is_some() {
                    continue;
                }
                match g {
                    Ok(g) => {
                        lane.record.ships.push(g);
                        lane.sites.push(site);
                    }
                    Err(source) => {
                        lane.error = Some(SimError::Frame {
                            run: lane.run,
                            scan,
                            source,
                        })
                    }
                }
            }
        }
    }

    /// One scan's targets (in every radar's frame) and plots of every running lane, into their
    /// records (after [`Study::motion_and_sites`]): each run's targets and random errors from
    /// its own stream, the plots four runs at a time ([`Radar::measure_rotated_lanes`]).
    fn targets_and_plots(&self, lanes: &mut [Lane], scan: usize, rotations: &[Matrix3<f64>]) {
        let n = self.radars.len();
        let targets = self.scenario.all_targets().len();
        for lane in lanes.iter_mut().filter(|l| l.error.is_none()) {
            let rec = &mut lane.record;
            rec.target_enu_m.resize_with(targets, Vec::new);
            rec.measurements.resize_with(targets, Vec::new);
            lane.errors.clear();
            for (t, target) in lane.targets.iter().enumerate() {
                let ecef = self.centre.point(target.p).to_ecef();
                let enu = &mut rec.target_enu_m[t];
                enu.clear();
                enu.extend(lane.sites.iter().map(|s| s.point_from_ecef(&ecef).xyz()));
                // Every radar always draws its noise, so that the random stream does not
                // depend on whether a plot could be formed.
                for radar in &self.radars {
                    lane.errors.push(radar.draw_errors(&mut lane.rng));
                }
                rec.measurements[t].clear();
            }
        }
        let running: [bool; LANES] =
            std::array::from_fn(|l| lanes.get(l).is_some_and(|lane| lane.error.is_none()));
        for t in 0..targets {
            for (r, (radar, rot)) in self.radars.iter().zip(rotations).enumerate() {
                // A lane without a running run measures a harmless placeholder (dropped; off the
                // axes, so that the lanes keep the fast `atan2`).
                let at: [Vector3<f64>; LANES] = std::array::from_fn(|l| match running[l] {
                    true => lanes[l].record.target_enu_m[t][r],
                    false => Vector3::new(1.0, 1.0, 1.0),
                });
                let errors = std::array::from_fn(|l| match running[l] {
                    true => lanes[l].errors[t * n + r],
                    false => [0.0; 3],
                });
                let plots = radar.measure_rotated_lanes(rot, &at, &errors);
                for ((lane, plot), run) in lanes.iter_mut().zip(plots).zip(running) {
                    if !run || lane.error.is_some() {
                        continue;
                    }
                    match plot {
                        Ok(m) => lane.record.measurements[t].push(Some(m)),
                        // Beyond the zenith (the biased elevation passes 90°) no radar reports
                        // the plot.
                        Err(SensorError::ElevationOutOfRange { .. }) => {
                            lane.record.measurements[t].push(None)
                        }
                        Err(source) => {
                            lane.error = Some(SimError::Sensor {
                                run: lane.run,
                                scan,
                                source,
                            })
                        }
                    }
                }
            }
        }
    }

    /// Every target's epoch of every lane into every estimator: the lane filters' epochs
    /// linearised four runs at a time ([`PairLanes`]), the others' per run.
    fn update_filters(
        &self,
        lanes: &mut [Lane],
        filters: &mut [Filters],
        pairs: &mut PairLanes,
        scan: usize,
    ) {
        let sc = &self.scenario;
        let targets = sc.all_targets().len();
        let laned = filters.iter().any(|f| matches!(f, Filters::Lanes(_)));
        for track in 0..targets {
            pairs.clear();
            for (l, lane) in lanes.iter_mut().enumerate() {
                if lane.error.is_some() {
                    continue;
                }
                let sightings = lane.record.sightings(track, &lane.sites, &self.radars);
                if sightings.len() < 2 {
                    continue;
                }
                let epoch = Epoch {
                    track: track as u32,
                    time_s: scan as f64 * sc.period_s,
                    sightings: &sightings,
                };
                let run = lane.run;
                let ferr = |source| SimError::Filter { run, scan, source };
                // Linearised at the measurements, an epoch is the same for every model: once
                // per lane, on first need (into the lane's own `Observation`, whose storage the
                // scans reuse).
                let mut measured = false;
                let mut failed = None;
                for f in filters.iter_mut() {
                    let Filters::Each(each) = f else { continue };
                    let f = &mut each[l];
                    let done = if *f.linearisation() == Linearisation::Measured {
                        let o = &mut lane.observation;
                        (if measured {
                            Ok(())
                        } else {
                            o.linearise_into(&epoch, &Linearisation::Measured, &[])
                        })
                        .and_then(|()| {
                            measured = true;
                            f.update_observation(o).map(|_| ())
                        })
                    } else {
                        f.update(&epoch).map(|_| ())
                    };
                    if let Err(e) = done {
                        failed = Some(ferr(e));
                        break;
                    }
                }
                if failed.is_none() && laned {
                    failed = pairs.set(l, &sightings).err().map(ferr);
                }
                if let Some(e) = failed {
                    // (A stopped lane's epoch is not used: see the lanes below.)
                    lane.error = Some(e);
                }
            }
            let Some(pair) = pairs.linearise() else {
                continue;
            };
            for f in filters.iter_mut() {
                let Filters::Lanes(f) = f else { continue };
                let done = f.update_pair(pair);
                for (l, done) in done.into_iter().enumerate() {
                    if let Err(source) = done {
                        let lane = &mut lanes[l];
                        if lane.error.is_none() {
                            lane.error = Some(SimError::Filter {
                                run: lane.run,
                                scan,
                                source,
                            });
                        }
                    }
                }
            }
        }
        // The estimates after this scan, and NEES, per lane.
        for (i, (f, e)) in filters.iter().zip(&self.estimators).enumerate() {
            match f {
                Filters::Lanes(f) => {
                    let nees = f.nees(&e.truth);
                    for (l, lane) in lanes.iter_mut().enumerate() {
                        f.state_into(l, &mut lane.states[i]);
                        lane.nees[i] = nees[l];
                    }
                }
                Filters::Each(each) => {
                    for (lane, f) in lanes.iter_mut().zip(each) {
                        lane.states[i].clear();
                        lane.states[i].extend_from_slice(f.state());
                        lane.nees[i] = f.filter().nees(&e.truth);
                    }
                }
            }
        }
    }
}
