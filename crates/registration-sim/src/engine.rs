//! The simulation of runs: truth, plots, the estimators and the metrics of every scan.
//!
//! Runs are simulated [`LANES`] at a time in lockstep, scan by scan. Each run keeps its own
//! random stream, truth and plots (the per-run work: ship and target motion, the radars'
//! measurements), while the ships' geodetic positions and ENU frames, the metrics'
//! corrections and rectifications and the filters of the paper's models (8, 12 or 14
//! components, linearised at the measurements, two radars) run four runs at a time in SIMD
//! registers: each epoch is linearised once for every lane ([`PairLanes`]) and one Kalman
//! update of a [`BiasFilterLanes`] serves the runs of all lanes, with lane for lane the numbers
//! of the run's own [`BiasFilter`]. Any other estimator runs as a [`BiasFilter`] per run. A
//! run's numbers do not depend on which runs share its lanes, nor on the thread count.

use crate::{ScanRecord, SimError, Study};
use nalgebra::{Matrix3, Vector3};
use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64;
use registration_estimators::lanes::{F64x4, LANES, M64x4, Real};
use registration_estimators::{
    BiasFilter, BiasFilterLanes, Epoch, Estimator, FilterError, Linearisation, Observation,
    PHYSICAL_PER_RADAR, PairLanes, RecursiveEstimator, TrueBiases, physical_valid_lanes,
};
use registration_frames::{Ecef, EnuFrame, polar_to_cartesian_lanes};
use registration_sensor::{
    AttitudeBiases, Measurement, SensorError, mat3_vec, paper_rotation_lanes, rectify_offsets,
    rectify_offsets_lanes,
};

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
        let mut fixes = Vec::with_capacity(n);
        for scan in 0..sc.scans {
            self.motion_and_sites(&mut lanes, scan);
            for lane in lanes.iter_mut().filter(|l| l.error.is_none()) {
                if let Err(e) = self.targets_and_plots(lane, scan, &rotations) {
                    lane.error = Some(e);
                }
            }
            if estimate {
                self.update_filters(&mut lanes, &mut filters, &mut pairs, scan);
                self.lanes_metrics(&mut lanes, mode, &mut fixes, scan);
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

    /// One scan's targets (in every radar's frame) and plots of one run, into its record (after
    /// [`Study::motion_and_sites`]).
    fn targets_and_plots(
        &self,
        lane: &mut Lane,
        scan: usize,
        rotations: &[Matrix3<f64>],
    ) -> Result<(), SimError> {
        let run = lane.run;
        let rec = &mut lane.record;
        let targets = lane.targets.len();
        rec.target_enu_m.resize_with(targets, Vec::new);
        rec.measurements.resize_with(targets, Vec::new);
        for (t, target) in lane.targets.iter().enumerate() {
            let ecef = self.centre.point(target.p).to_ecef();
            let enu = &mut rec.target_enu_m[t];
            enu.clear();
            enu.extend(lane.sites.iter().map(|s| s.point_from_ecef(&ecef).xyz()));
            // Every radar always draws its noise, so that the random stream does not depend on
            // whether a plot could be formed.
            let row = &mut rec.measurements[t];
            row.clear();
            for ((radar, x), rot) in self.radars.iter().zip(enu.iter()).zip(rotations) {
                match radar.measure_rotated(rot, x, &mut lane.rng) {
                    Ok(m) => row.push(Some(m)),
                    // Beyond the zenith (the biased elevation passes 90°) no radar reports the
                    // plot.
                    Err(SensorError::ElevationOutOfRange { .. }) => row.push(None),
                    Err(source) => return Err(SimError::Sensor { run, scan, source }),
                }
            }
        }
        Ok(())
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

    /// The estimates (replay) and metrics of every running lane's scan, into their records
    /// (a lane whose corrections fail stops with the error).
    fn lanes_metrics(
        &self,
        lanes: &mut [Lane],
        mode: Mode,
        fixes: &mut Vec<[F64x4; PHYSICAL_PER_RADAR]>,
        scan: usize,
    ) {
        let mut active = [false; LANES];
        let mut outs: [Vec<f64>; LANES] = Default::default();
        for (l, lane) in lanes.iter_mut().enumerate() {
            if lane.error.is_some() {
                continue;
            }
            let rec = &mut lane.record;
            if mode == Mode::Replay {
                rec.estimates.clone_from(&lane.states);
            }
            if rec.complete() {
                rec.metrics.resize(self.metrics.len(), 0.0);
                outs[l] = std::mem::take(&mut rec.metrics);
                active[l] = true;
            } else {
                rec.metrics.clear();
            }
        }
        let taken = active;
        if active.contains(&true) {
            self.scan_metrics(lanes, &mut active, &mut outs, fixes, scan);
        }
        for (l, lane) in lanes.iter_mut().enumerate() {
            if taken[l] {
                lane.record.metrics = std::mem::take(&mut outs[l]);
            }
        }
    }

    /// Estimator `i`'s linear corrections of every `active` lane, four at a time from the lanes'
    /// states, into `fixes` (per radar, [`registration_estimators::Corrections::values_lanes`]);
    /// a lane whose corrections are refused stops with `apply_into`'s error.
    fn corrections_lanes(
        &self,
        lanes: &mut [Lane],
        active: &mut [bool; LANES],
        i: usize,
        scan: usize,
        fixes: &mut Vec<[F64x4; PHYSICAL_PER_RADAR]>,
    ) {
        let e = &self.estimators[i];
        let states = e.model.len();
        // (On the stack for the paper's models; `SmallVec`'s `collect` costs more.)
        let (mut stack, mut heap) = ([F64x4::default(); 16], Vec::new());
        let x = if states <= stack.len() {
            &mut stack[..states]
        } else {
            heap.resize(states, F64x4::default());
            &mut heap[..]
        };
        for (l, lane) in lanes.iter().enumerate() {
            if active[l] {
                for (v, s) in x.iter_mut().zip(&lane.states[i]) {
                    v.0[l] = *s;
                }
            }
        }
        e.corrections.values_lanes(x, fixes);
        let valid = fixes
            .iter()
            .fold(M64x4::from_bools([true; LANES]), |ok, v| {
                F64x4::and(ok, physical_valid_lanes(v))
            });
        for (l, lane) in lanes.iter_mut().enumerate() {
            if !active[l] || valid.lane(l) {
                continue;
            }
            // The error as the per-run path gives it.
            let source = match e.corrections.apply_into(&lane.states[i], &mut lane.fixes) {
                Err(source) => source,
                Ok(()) => FilterError::InvalidObservation(
                    "the corrections in lanes and per run disagree".into(),
                ),
            };
            lane.error = Some(SimError::Filter {
                run: lane.run,
                scan,
                source,
            });
            active[l] = false;
        }
    }

    /// The metrics of one complete scan of each `active` lane into its `outs`, in
    /// [`crate::MetricSet`] order, from every estimator's state and NEES. Each lane's numbers
    /// are those of the run alone: the rectifications run four lanes at a time over [`Real`]
    /// ([`rectify_offsets_lanes`], [`paper_rotation_lanes`], [`mat3_vec`]: lane for lane the
    /// bits of `rectify_offsets`, `platform_to_enu` and nalgebra's products).
    fn scan_metrics(
        &self,
        lanes: &mut [Lane],
        active: &mut [bool; LANES],
        outs: &mut [Vec<f64>; LANES],
        fixes: &mut Vec<[F64x4; PHYSICAL_PER_RADAR]>,
        scan: usize,
    ) {
        let n = self.radars.len();
        let first = active.iter().position(|a| *a).expect("an active lane");
        let targets = lanes[first].record.measurements.len();
        let count = targets as f64;
        let sq = |x: f64| x * x;
        let mut k = 0;
        for (i, e) in self.estimators.iter().enumerate() {
            // Linear corrections are formed four runs at a time from the states (unless the study
            // runs every run on its own, which the tests compare with this).
            let in_lanes = self.lanes && e.corrections.is_linear();
            // Per run: the bias quantities, the gross range biases, the corrections.
            for (l, lane) in lanes.iter_mut().enumerate() {
                if !active[l] {
                    continue;
                }
                let (x, rec) = (lane.states[i].as_slice(), &lane.record);
                // (Slices, so that the stores need no reloads of the vectors.)
                let (quantities, gross) = outs[l][k..].split_at_mut(e.quantities.len());
                for (o, (_, read, truth)) in quantities.iter_mut().zip(&e.quantities) {
                    *o = sq(read.value(x) - truth);
                }
                let mut q = 0;
                for (r, g) in e.gross.iter().enumerate() {
                    if let Some((dr, kr)) = g {
                        let t = &self.truth[r];
                        let mut s = 0.0;
                        for (ti, enu) in rec.target_enu_m.iter().enumerate() {
                            let gross_true =
                                t.offset.range_m() + t.offset.range_gain() * enu[r].norm();
                            s += sq(x[*dr] + x[*kr] * plot(rec, ti, r).range_m() - gross_true);
                        }
                        gross[q] = s / count;
                        q += 1;
                    }
                }
                if !in_lanes && let Err(source) = e.corrections.apply_into(x, &mut lane.fixes) {
                    lane.error = Some(SimError::Filter {
                        run: lane.run,
                        scan,
                        source,
                    });
                    active[l] = false;
                }
            }
            if in_lanes {
                self.corrections_lanes(lanes, active, i, scan, fixes);
            }
            k += e.quantities.len() + e.gross.iter().flatten().count();
            // Rectified with the estimate, and (where it has them) without its pitch and roll
            // (metrics in that order: variant, radar, axis).
            let variants = if e.pitch_roll { 2 } else { 1 };
            for r in 0..n {
                let s = if in_lanes {
                    let fix = fixes_of_values(&fixes[r], active);
                    pulp::Arch::new().dispatch(Rectify {
                        lanes,
                        active,
                        r,
                        fix,
                    })
                } else if (0..lanes.len())
                    .any(|l| active[l] && lanes[l].fixes[r].attitude.merged_azimuth_rad().is_some())
                {
                    rectified_errors_merged(lanes, active, r)
                } else {
                    let fix = fixes_of_lanes(lanes, active, r);
                    pulp::Arch::new().dispatch(Rectify {
                        lanes,
                        active,
                        r,
                        fix,
                    })
                };
                for (l, out) in outs.iter_mut().enumerate() {
                    if !active[l] {
                        continue;
                    }
                    for (v, sv) in s.iter().enumerate().take(variants) {
                        for axis in 0..3 {
                            out[k + (v * n + r) * 3 + axis] = sv[axis].0[l] / count;
                        }
                    }
                }
            }
            k += variants * n * 3;
            for (l, out) in outs.iter_mut().enumerate() {
                if active[l] {
                    out[k] = lanes[l].nees[i];
                }
            }
            k += 1;
        }
        // The plots as measured, four lanes at a time.
        for r in 0..n {
            let mut s = [F64x4::splat(0.0); 3];
            for ti in 0..targets {
                let (m, enu) = gather_plot(lanes, active, ti, r);
                let x = polar_to_cartesian_lanes(m[0], m[1], m[2]);
                for axis in 0..3 {
                    let d = x[axis] - enu[axis];
                    s[axis] += d * d;
                }
            }
            for (l, out) in outs.iter_mut().enumerate() {
                if active[l] {
                    for axis in 0..3 {
                        out[k + axis] = s[axis].0[l] / count;
                    }
                }
            }
            k += 3;
        }
        debug_assert_eq!(k, self.metrics.len());
    }
}

/// Plot `r` of target `t` of a complete scan.
fn plot(record: &ScanRecord, t: usize, r: usize) -> Measurement {
    record.measurements[t][r].expect("complete scan")
}

/// Radar `r`'s plot of target `t` (`[r, θ, ε]`) and the target's true ENU position, per lane; an
/// inactive lane gets a harmless placeholder (range 1 m at the origin), its results unused.
#[inline(always)]
fn gather_plot(
    lanes: &[Lane],
    active: &[bool; LANES],
    t: usize,
    r: usize,
) -> ([F64x4; 3], [F64x4; 3]) {
    let mut m = [F64x4::splat(0.0); 3];
    let mut enu = [F64x4::splat(0.0); 3];
    m[0] = F64x4::splat(1.0);
    for (l, lane) in lanes.iter().enumerate() {
        if !active[l] {
            continue;
        }
        let p = plot(&lane.record, t, r);
        let x = lane.record.target_enu_m[t][r];
        for (d, v) in [p.range_m(), p.azimuth_rad(), p.elevation_rad()]
            .into_iter()
            .enumerate()
        {
            m[d].0[l] = v;
        }
        for d in 0..3 {
            enu[d].0[l] = x[d];
        }
    }
    (m, enu)
}

/// [`rectified_errors`] as a [`pulp::WithSimd`] operation, compiled for each instruction set
/// (everything it calls inlined).
struct Rectify<'a> {
    lanes: &'a [Lane],
    active: &'a [bool; LANES],
    r: usize,
    fix: FixLanes,
}

impl pulp::WithSimd for Rectify<'_> {
    type Output = [[F64x4; 3]; 2];
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) -> Self::Output {
        rectified_errors(self.lanes, self.active, self.r, &self.fix)
    }
}

/// One radar's corrections (in the paper's chart) of every lane: the offsets, the attitude, and
/// the lanes whose attitude is not zero (zero for lanes not active).
struct FixLanes {
    offset: [F64x4; 4],
    attitude: [F64x4; 3],
    rotate: M64x4,
}

/// [`FixLanes`] of radar `r` from the lanes' `fixes`.
fn fixes_of_lanes(lanes: &[Lane], active: &[bool; LANES], r: usize) -> FixLanes {
    let fix = |l: usize| match lanes.get(l) {
        Some(lane) if active[l] => lane.fixes[r],
        _ => TrueBiases::default(),
    };
    let offsets: [[f64; 4]; LANES] = std::array::from_fn(|l| fix(l).offset.to_array());
    let attitudes: [[f64; 3]; LANES] = std::array::from_fn(|l| fix(l).attitude.to_array());
    FixLanes {
        offset: std::array::from_fn(|d| F64x4(offsets.map(|o| o[d]))),
        attitude: std::array::from_fn(|d| F64x4(attitudes.map(|a| a[d]))),
        rotate: M64x4::from_bools(std::array::from_fn(|l| {
            fix(l).attitude != AttitudeBiases::default()
        })),
    }
}

/// [`FixLanes`] from physical values in lanes
/// ([`registration_estimators::Corrections::values_lanes`]): the numbers of [`fixes_of_lanes`]
/// for the biases `apply_into` would give.
fn fixes_of_values(v: &[F64x4; PHYSICAL_PER_RADAR], active: &[bool; LANES]) -> FixLanes {
    let on = M64x4::from_bools(*active);
    let zero = F64x4::splat(0.0);
    let keep = |x: F64x4| F64x4::select(on, x, zero);
    let attitude = [keep(v[4]), keep(v[5]), keep(v[6])];
    // `AttitudeBiases`' equality with the default: every angle == 0 (either sign).
    let zero_angle = |a: F64x4| a.abs().le(zero);
    let still = F64x4::and(
        zero_angle(attitude[0]),
        F64x4::and(zero_angle(attitude[1]), zero_angle(attitude[2])),
    );
    FixLanes {
        offset: [keep(v[0]), keep(v[1]), keep(v[2]), keep(v[3])],
        attitude,
        rotate: F64x4::and(on, F64x4::not(still)),
    }
}

/// Per lane the sums over targets of the squared errors of radar `r`'s plots rectified with
/// the lane's corrections (`fixes[r]`, in the paper's chart), `[with, without pitch and roll]`;
/// a zero attitude is the identity (exactly: its rotation's entries are 1 and ±0), so it is not
/// applied, and without pitch and roll the paper chart leaves the offsets alone.
#[inline(always)]
fn rectified_errors(
    lanes: &[Lane],
    active: &[bool; LANES],
    r: usize,
    fix: &FixLanes,
) -> [[F64x4; 3]; 2] {
    let (offset, angle, rotate) = (fix.offset, fix.attitude, fix.rotate);
    // (Models without attitude, OBEM's, have no rotation to build.)
    let t = (rotate != M64x4::from_bools([false; LANES]))
        .then(|| paper_rotation_lanes(angle[0], angle[1], angle[2]));
    let mut s = [[F64x4::splat(0.0); 3]; 2];
    let targets = lanes
        .iter()
        .zip(active)
        .find(|(_, a)| **a)
        .map_or(0, |(lane, _)| lane.record.measurements.len());
    for ti in 0..targets {
        let (m, enu) = gather_plot(lanes, active, ti, r);
        let xp = rectify_offsets_lanes(m, offset);
        let tx = t.as_ref().map_or(xp, |t| mat3_vec(t, xp));
        for axis in 0..3 {
            let with = F64x4::select(rotate, tx[axis], xp[axis]) - enu[axis];
            let without = xp[axis] - enu[axis];
            s[0][axis] += with * with;
            s[1][axis] += without * without;
        }
    }
    s
}

/// [`rectified_errors`] for corrections in the merged chart, one lane at a time: its rotation
/// is an exponential map, and without pitch and roll the plot still turns by the merged azimuth
/// about the vertical.
fn rectified_errors_merged(lanes: &[Lane], active: &[bool; LANES], r: usize) -> [[F64x4; 3]; 2] {
    let mut s = [[F64x4::splat(0.0); 3]; 2];
    for (l, lane) in lanes.iter().enumerate() {
        if !active[l] {
            continue;
        }
        let fix = &lane.fixes[r];
        let rotation =
            (fix.attitude != AttitudeBiases::default()).then(|| fix.attitude.platform_to_enu());
        let azimuth_only = fix
            .attitude
            .merged_azimuth_rad()
            .and_then(|c| AttitudeBiases::merged(c, 0.0, 0.0).ok())
            .map(|a| a.platform_to_enu());
        let mut sums = [Vector3::zeros(); 2];
        for (ti, enu) in lane.record.target_enu_m.iter().enumerate() {
            let xp = rectify_offsets(&plot(&lane.record, ti, r), &fix.offset);
            let with = rotation.as_ref().map_or(xp, |t| t * xp);
            let without = azimuth_only.as_ref().map_or(xp, |t| t * xp);
            sums[0] += (with - enu[r]).map(|d| d * d);
            sums[1] += (without - enu[r]).map(|d| d * d);
        }
        for (v, sv) in sums.iter().enumerate() {
            for axis in 0..3 {
                s[v][axis].0[l] = sv[axis];
            }
        }
    }
    s
}
