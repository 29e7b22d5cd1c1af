//! Two-ship registration scenarios and a deterministic, parallel Monte Carlo engine
//! (Wang et al. 2013, section 3).
//!
//! # The simulation
//!
//! * Each ship moves with a constant-velocity model in the ENU frame of its own start position,
//!   with piecewise-constant white acceleration noise: per scan `a ~ N(0, σ²)` per axis,
//!   `p += vT + aT²/2`, `v += aT`. Its ENU position is converted to ECEF and geodetic each scan;
//!   the radar is levelled to the local ENU frame there (`T_i` of eq 19), and the estimators know
//!   that position exactly.
//! * The target moves the same way in the fusion-centre ENU frame.
//! * Scan `k = 0, 1, …, scans − 1` is at `t = kT`; scan 0 sees the initial states.
//! * Measurements come from the exact sensor model (`registration-sensor`), noise from a PCG-64
//!   generator with state = the scenario seed and stream = the run index, so that a run is the same
//!   whether it is run alone or in a batch, on any number of threads. Draw order per scan: ship
//!   1 noise, ship 2 noise, target noise (3 normals each), then radar 1 and radar 2 measurement
//!   noise.
//! * Both filters (AAM, 14 states; OBEM, 8 states) are updated with every pair. A plot whose
//!   biased elevation would pass the zenith cannot be reported: that pair is dropped (the filters
//!   hold) and the scan is not counted for that run ([`Accumulator::count`]).
//!
//! # Metrics (MODEL.md, "What the figures show")
//!
//! Per scan, RMSE over runs of the filter estimate after that scan: gross range bias
//! `(Δr̂ + k̂·r_k) − (Δr + k_r·r_t,k)` (`r_k` measured, `r_t,k` true range), elevation bias,
//! azimuth minus yaw, AAM pitch and roll; radar 1's measurements rectified with raw (no
//! correction), OBEM, AAM, and AAM without pitch and roll, against the true target position in
//! radar 1's ENU frame, per axis; and the average NEES of each filter. See [`Metric`].
//!
//! Runs are processed in fixed blocks of [`BLOCK_RUNS`] runs, blocks in parallel, and block sums
//! added in block order: the floating-point sums do not depend on the thread count, and memory is
//! bounded by a batch of blocks, not by the number of runs.

mod scenario;

pub use scenario::{
    AngleUnit, EstimatorSpec, GeodeticDeg, RadarSpec, Scenario, ScenarioError, ShipSpec, TargetSpec,
};

use nalgebra::Vector3;
use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64;
use rayon::prelude::*;
use registration_estimators::{
    BiasModel, Component, ComponentKind, FilterError, PairBlocks, RadarObservation,
    RegistrationFilter, TrueBiases,
};
use registration_frames::{EnuFrame, FrameError, Geodetic};
use registration_sensor::{Measurement, Radar, SensorError, rectify_merged};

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

macro_rules! metrics {
    ($($v:ident => $name:literal, $doc:literal;)*) => {
        /// The per-scan quantities accumulated over runs. Angles in radians inside; the names
        /// give the display unit.
        #[derive(Debug, Clone, Copy, PartialEq, Eq)]
        #[allow(missing_docs)]
        pub enum Metric { $(#[doc = $doc] $v),* }
        impl Metric {
            /// Every metric, in storage order.
            pub const ALL: &'static [Metric] = &[$(Metric::$v),*];
            /// A column name with unit.
            pub fn name(self) -> &'static str {
                match self { $(Metric::$v => $name),* }
            }
        }
    };
}

metrics! {
    GrossRangeAam1 => "aam_radar1_gross_range_m", "AAM gross range bias error, radar 1";
    GrossRangeAam2 => "aam_radar2_gross_range_m", "AAM gross range bias error, radar 2";
    GrossRangeObem1 => "obem_radar1_gross_range_m", "OBEM gross range bias error, radar 1";
    GrossRangeObem2 => "obem_radar2_gross_range_m", "OBEM gross range bias error, radar 2";
    ElevationAam1 => "aam_radar1_elevation_deg", "AAM elevation bias error, radar 1";
    ElevationAam2 => "aam_radar2_elevation_deg", "AAM elevation bias error, radar 2";
    ElevationObem1 => "obem_radar1_elevation_deg", "OBEM elevation bias error, radar 1";
    ElevationObem2 => "obem_radar2_elevation_deg", "OBEM elevation bias error, radar 2";
    AzYawAam1 => "aam_radar1_azimuth_minus_yaw_deg", "AAM azimuth-minus-yaw error, radar 1";
    AzYawAam2 => "aam_radar2_azimuth_minus_yaw_deg", "AAM azimuth-minus-yaw error, radar 2";
    AzYawObem1 => "obem_radar1_azimuth_minus_yaw_deg", "OBEM azimuth-minus-yaw error, radar 1";
    AzYawObem2 => "obem_radar2_azimuth_minus_yaw_deg", "OBEM azimuth-minus-yaw error, radar 2";
    PitchAam1 => "aam_platform1_pitch_deg", "AAM pitch error, platform 1";
    PitchAam2 => "aam_platform2_pitch_deg", "AAM pitch error, platform 2";
    RollAam1 => "aam_platform1_roll_deg", "AAM roll error, platform 1";
    RollAam2 => "aam_platform2_roll_deg", "AAM roll error, platform 2";
    RawX => "raw_x_m", "Radar 1 raw measurement error, East";
    RawY => "raw_y_m", "Radar 1 raw measurement error, North";
    RawZ => "raw_z_m", "Radar 1 raw measurement error, Up";
    ObemX => "obem_x_m", "Radar 1 rectified with OBEM, East";
    ObemY => "obem_y_m", "Radar 1 rectified with OBEM, North";
    ObemZ => "obem_z_m", "Radar 1 rectified with OBEM, Up";
    AamX => "aam_x_m", "Radar 1 rectified with AAM, East";
    AamY => "aam_y_m", "Radar 1 rectified with AAM, North";
    AamZ => "aam_z_m", "Radar 1 rectified with AAM, Up";
    AamNoPrX => "aam_without_pitch_roll_x_m", "Radar 1 rectified with AAM without pitch and roll, East";
    AamNoPrY => "aam_without_pitch_roll_y_m", "Radar 1 rectified with AAM without pitch and roll, North";
    AamNoPrZ => "aam_without_pitch_roll_z_m", "Radar 1 rectified with AAM without pitch and roll, Up";
    NeesAam => "aam_nees", "AAM normalised estimation error squared (averaged, not RMSE)";
    NeesObem => "obem_nees", "OBEM normalised estimation error squared (averaged, not RMSE)";
}

/// Number of metrics.
pub const METRICS: usize = 30;
const _: () = assert!(Metric::ALL.len() == METRICS);

impl Metric {
    /// Whether this metric is an angle (stored in radians, displayed in degrees).
    pub fn is_angle(self) -> bool {
        self.name().ends_with("_deg")
    }
    /// Whether the summary is a mean (NEES) rather than an RMSE.
    pub fn is_mean(self) -> bool {
        matches!(self, Metric::NeesAam | Metric::NeesObem)
    }
}

/// Per-scan sums over runs: squared errors (mean for NEES), with the number of runs that had a
/// pair of plots at each scan.
#[derive(Debug, Clone, PartialEq)]
pub struct Accumulator {
    sums: Vec<[f64; METRICS]>,
    counts: Vec<usize>,
    runs: usize,
}

impl Accumulator {
    fn new(scans: usize) -> Self {
        Self {
            sums: vec![[0.0; METRICS]; scans],
            counts: vec![0; scans],
            runs: 0,
        }
    }
    fn add(&mut self, other: &Accumulator) {
        for (a, b) in self.sums.iter_mut().zip(&other.sums) {
            for (x, y) in a.iter_mut().zip(b) {
                *x += y;
            }
        }
        for (a, b) in self.counts.iter_mut().zip(&other.counts) {
            *a += b;
        }
        self.runs += other.runs;
    }
    fn push(&mut self, scan: usize, metrics: &[f64; METRICS]) {
        for (x, y) in self.sums[scan].iter_mut().zip(metrics) {
            *x += y;
        }
        self.counts[scan] += 1;
    }
    /// Number of runs that contributed to `scan` (fewer than [`Accumulator::runs`] when a radar
    /// could not report the target at that scan in some runs, see [`Study`]).
    pub fn count(&self, scan: usize) -> usize {
        self.counts[scan]
    }
    /// Pairs that could not be formed over all runs and scans.
    pub fn dropped_pairs(&self) -> usize {
        self.counts.iter().map(|c| self.runs - c).sum()
    }
    /// Number of runs accumulated.
    pub fn runs(&self) -> usize {
        self.runs
    }
    /// Number of scans.
    pub fn scans(&self) -> usize {
        self.sums.len()
    }
    /// The raw sums at a scan.
    pub fn sums(&self, scan: usize) -> &[f64; METRICS] {
        &self.sums[scan]
    }
    /// The RMSE (or mean, for NEES) of `metric` at `scan`, in display units (m, degrees).
    pub fn value(&self, metric: Metric, scan: usize) -> f64 {
        let mean = self.sums[scan][metric as usize] / self.counts[scan] as f64;
        let v = if metric.is_mean() { mean } else { mean.sqrt() };
        if metric.is_angle() { v.to_degrees() } else { v }
    }
    /// The curve of `metric` over scans, display units.
    pub fn curve(&self, metric: Metric) -> Vec<f64> {
        (0..self.scans()).map(|k| self.value(metric, k)).collect()
    }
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

/// The prepared, validated study.
#[derive(Debug, Clone)]
pub struct Study {
    scenario: Scenario,
    radars: [Radar; 2],
    truth: [TrueBiases; 2],
    ship_frames: [EnuFrame; 2],
    centre: EnuFrame,
}

/// One scan of one run, for replay and inspection.
#[derive(Debug, Clone, PartialEq)]
pub struct ScanRecord {
    /// Scan index.
    pub scan: usize,
    /// Squared errors (and NEES) of this scan, internal units.
    pub metrics: [f64; METRICS],
    /// The two radars' measurements.
    pub measurements: [Measurement; 2],
    /// The ships' geodetic positions.
    pub ships: [Geodetic; 2],
    /// The target's true position in each radar's ENU frame, metres.
    pub target_enu_m: [Vector3<f64>; 2],
    /// The AAM estimate (m, 1, rad), in `BiasModel::aam()` order.
    pub aam: [f64; 14],
    /// The OBEM estimate (m, 1, rad), in `BiasModel::obem()` order.
    pub obem: [f64; 8],
}

fn c(kind: ComponentKind, radar: usize) -> Component {
    Component::new(kind, radar)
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
        let mut radars = [Radar::default(); 2];
        let mut ship_frames =
            [EnuFrame::at(Geodetic::from_degrees(0.0, 0.0, 0.0).expect("constant")); 2];
        for i in 0..2 {
            radars[i] = scenario.ships[i]
                .radar
                .radar()
                .map_err(|e| bad(e.to_string()))?;
            let s = scenario.ships[i].start;
            ship_frames[i] = EnuFrame::at(
                Geodetic::from_degrees(s.lat_deg, s.lon_deg, s.height_m)
                    .map_err(|e| bad(e.to_string()))?,
            );
        }
        let truth = radars.map(|r| TrueBiases {
            offset: r.offset,
            attitude: r.attitude,
        });
        let centre = EnuFrame::at(scenario.fusion_centre().map_err(|e| bad(e.to_string()))?);
        Ok(Self {
            scenario,
            radars,
            truth,
            ship_frames,
            centre,
        })
    }

    /// The scenario.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }
    /// Both radars' sensor models (biases and noise).
    pub fn radars(&self) -> &[Radar; 2] {
        &self.radars
    }
    /// The true biases of both radars.
    pub fn truth(&self) -> &[TrueBiases; 2] {
        &self.truth
    }

    /// Runs the whole Monte Carlo study in parallel on rayon's current pool; `progress` is called
    /// with the number of runs completed so far.
    pub fn run(&self, progress: &(dyn Fn(usize) + Sync)) -> Result<Accumulator, SimError> {
        self.run_range(0..self.scenario.runs, progress)
    }

    /// Runs `runs` (a range of run indices) and accumulates them.
    pub fn run_range(
        &self,
        runs: std::ops::Range<usize>,
        progress: &(dyn Fn(usize) + Sync),
    ) -> Result<Accumulator, SimError> {
        let scans = self.scenario.scans;
        let mut total = Accumulator::new(scans);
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
                    let mut acc = Accumulator::new(scans);
                    for run in block.clone() {
                        self.simulate(run, |k, m| acc.push(k, &m.metrics))?;
                        acc.runs += 1;
                        progress(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1);
                    }
                    Ok(acc)
                })
                .collect();
            for s in sums {
                total.add(&s?);
            }
        }
        Ok(total)
    }

    /// Replays one run alone, scan by scan (scans without a pair of plots are absent).
    pub fn replay(&self, run: usize) -> Result<Vec<ScanRecord>, SimError> {
        let mut out = Vec::with_capacity(self.scenario.scans);
        self.simulate(run, |_, r| out.push(r.clone()))?;
        Ok(out)
    }

    /// One run: truth, measurements, both filters, metrics; `sink(scan, record)` per scan.
    fn simulate(
        &self,
        run: usize,
        mut sink: impl FnMut(usize, &ScanRecord),
    ) -> Result<(), SimError> {
        let sc = &self.scenario;
        let mut rng = Pcg64::new(sc.seed as u128, run as u128);
        let prior = sc.estimator.prior();
        let ferr = |scan, source| SimError::Filter { run, scan, source };
        let mut aam =
            RegistrationFilter::<14>::new(&BiasModel::aam(), &prior).map_err(|e| ferr(0, e))?;
        let mut obem =
            RegistrationFilter::<8>::new(&BiasModel::obem(), &prior).map_err(|e| ferr(0, e))?;
        let v3 = Vector3::from;
        let mut ships = [0, 1].map(|i| Mover {
            p: v3(sc.ships[i].position_m),
            v: v3(sc.ships[i].velocity_mps),
            sigma: v3(sc.ships[i].process_noise_mps2),
        });
        let mut target = Mover {
            p: v3(sc.target.position_m),
            v: v3(sc.target.velocity_mps),
            sigma: v3(sc.target.process_noise_mps2),
        };
        let aam_truth: [f64; 14] =
            std::array::from_fn(|i| BiasModel::aam().components()[i].true_value(&self.truth));
        let obem_truth: [f64; 8] =
            std::array::from_fn(|i| BiasModel::obem().components()[i].true_value(&self.truth));
        for scan in 0..sc.scans {
            if scan > 0 {
                for s in ships.iter_mut() {
                    s.step(sc.period_s, &mut rng);
                }
                target.step(sc.period_s, &mut rng);
            }
            let mut geo = [Geodetic::from_degrees(0.0, 0.0, 0.0).expect("constant"); 2];
            for i in 0..2 {
                geo[i] = self.ship_frames[i]
                    .point(ships[i].p)
                    .to_geodetic()
                    .map_err(|source| SimError::Frame { run, scan, source })?;
            }
            let sites = geo.map(EnuFrame::at);
            let target_ecef = self.centre.point(target.p).to_ecef();
            let truth_enu = [0, 1].map(|i| sites[i].point_from_ecef(&target_ecef).xyz());
            // Both radars always draw their noise, so that the random stream does not depend on
            // whether a plot could be formed.
            let drawn = [0, 1].map(|i| self.radars[i].measure(&truth_enu[i], &mut rng));
            let mut meas = Vec::with_capacity(2);
            for d in drawn {
                match d {
                    Ok(m) => meas.push(m),
                    // Beyond the zenith (the biased elevation passes 90°) no radar reports the
                    // plot: the pair is dropped, the filters hold, the scan is not counted.
                    Err(SensorError::ElevationOutOfRange { .. }) => {}
                    Err(source) => return Err(SimError::Sensor { run, scan, source }),
                }
            }
            let Ok(meas): Result<[Measurement; 2], _> = meas.try_into() else {
                continue;
            };
            let obs = [0, 1].map(|i| RadarObservation {
                measurement: meas[i],
                site: &sites[i],
                noise: self.radars[i].noise,
            });
            let blocks = PairBlocks::new(&obs[0], &obs[1]);
            aam.update(&blocks).map_err(|e| ferr(scan, e))?;
            obem.update(&blocks).map_err(|e| ferr(scan, e))?;

            let mut m = [0.0; METRICS];
            let sq = |x: f64| x * x;
            let a = |k, r| aam.get(c(k, r)).expect("AAM component");
            let o = |k, r| obem.get(c(k, r)).expect("OBEM component");
            use ComponentKind as K;
            for r in 0..2 {
                let t = &self.truth[r];
                let rt = truth_enu[r].norm();
                let rk = meas[r].range_m();
                let gross_true = t.offset.range_m() + t.offset.range_gain() * rt;
                let az_yaw_true = t.offset.azimuth_rad() - t.attitude.yaw_rad();
                m[Metric::GrossRangeAam1 as usize + r] =
                    sq(a(K::RangeOffset, r) + a(K::RangeGain, r) * rk - gross_true);
                m[Metric::GrossRangeObem1 as usize + r] =
                    sq(o(K::RangeOffset, r) + o(K::RangeGain, r) * rk - gross_true);
                m[Metric::ElevationAam1 as usize + r] =
                    sq(a(K::Elevation, r) - t.offset.elevation_rad());
                m[Metric::ElevationObem1 as usize + r] =
                    sq(o(K::Elevation, r) - t.offset.elevation_rad());
                m[Metric::AzYawAam1 as usize + r] =
                    sq(a(K::Azimuth, r) - a(K::Yaw, r) - az_yaw_true);
                m[Metric::AzYawObem1 as usize + r] = sq(o(K::AzimuthMinusYaw, r) - az_yaw_true);
                m[Metric::PitchAam1 as usize + r] = sq(a(K::Pitch, r) - t.attitude.pitch_rad());
                m[Metric::RollAam1 as usize + r] = sq(a(K::Roll, r) - t.attitude.roll_rad());
            }
            // Radar 1 rectified (Fig 10): yaw folded into azimuth, pitch and roll optional.
            let m1 = &meas[0];
            let raw = m1.cartesian();
            let obem_x = rectify_merged(
                m1,
                o(K::RangeOffset, 0),
                o(K::RangeGain, 0),
                o(K::AzimuthMinusYaw, 0),
                o(K::Elevation, 0),
                None,
            );
            // AAM's rectification (yaw folded into azimuth), with or without its pitch and roll.
            let aam_rectified = |pitch_roll| {
                rectify_merged(
                    m1,
                    a(K::RangeOffset, 0),
                    a(K::RangeGain, 0),
                    a(K::Azimuth, 0) - a(K::Yaw, 0),
                    a(K::Elevation, 0),
                    pitch_roll,
                )
            };
            let aam_x = aam_rectified(Some((a(K::Pitch, 0), a(K::Roll, 0))));
            let aam_np = aam_rectified(None);
            for (base, x) in [
                (Metric::RawX, raw),
                (Metric::ObemX, obem_x),
                (Metric::AamX, aam_x),
                (Metric::AamNoPrX, aam_np),
            ] {
                let e = x - truth_enu[0];
                for axis in 0..3 {
                    m[base as usize + axis] = sq(e[axis]);
                }
            }
            m[Metric::NeesAam as usize] = aam.filter().nees(&aam_truth.into());
            m[Metric::NeesObem as usize] = obem.filter().nees(&obem_truth.into());
            let record = ScanRecord {
                scan,
                metrics: m,
                measurements: meas,
                ships: geo,
                target_enu_m: truth_enu,
                aam: std::array::from_fn(|i| aam.value(i)),
                obem: std::array::from_fn(|i| obem.value(i)),
            };
            sink(scan, &record);
        }
        Ok(())
    }
}
