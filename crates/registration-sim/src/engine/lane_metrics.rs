//! The metrics of every lane's scan ([`Study::lanes_metrics`]): the bias quantities, the gross
//! range biases, the corrections, the rectified plots' errors four runs at a time, NEES and the
//! plots as measured.

use super::{Filters, Lane, Mode};
use crate::{ScanRecord, SimError, Study};
use nalgebra::Vector3;
use registration_estimators::lanes::physical_valid_lanes;
use registration_estimators::lanes::{F64x4, LANES, M64x4, Real};
use registration_estimators::{FilterError, PHYSICAL_PER_RADAR, TrueBiases};
use registration_frames::lanes::norm3;
use registration_frames::polar_to_cartesian_lanes;
use registration_sensor::{
    AttitudeBiases, Measurement, mat3_vec, paper_rotation_lanes, rectify_offsets,
    rectify_offsets_lanes,
};

impl Study {
    /// The estimates (replay) and metrics of every running lane's scan, into their records
    /// (a lane whose corrections fail stops with the error).
    pub(super) fn lanes_metrics(
        &self,
        lanes: &mut [Lane],
        filters: &[Filters],
        mode: Mode,
        scratch: &mut Scratch,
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
            pulp::Arch::new().dispatch(ScanMetrics {
                study: self,
                lanes,
                filters,
                active: &mut active,
                outs: &mut outs,
                scratch,
                scan,
            });
        }
        for (l, lane) in lanes.iter_mut().enumerate() {
            if taken[l] {
                lane.record.metrics = std::mem::take(&mut outs[l]);
            }
        }
    }

    /// Estimator `i`'s linear corrections of every `active` lane, four at a time from the lanes'
    /// states `x`, into `fixes` (per radar, [`registration_estimators::Corrections::values_lanes`]);
    /// a lane whose corrections are refused stops with `apply_into`'s error.
    #[inline(always)]
    fn corrections_lanes(
        &self,
        lanes: &mut [Lane],
        active: &mut [bool; LANES],
        (i, scan): (usize, usize),
        x: &[F64x4],
        fixes: &mut Vec<[F64x4; PHYSICAL_PER_RADAR]>,
    ) {
        let e = &self.estimators[i];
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
}

/// The working space of the metrics, reused scan to scan.
#[derive(Debug, Default)]
pub(super) struct Scratch {
    /// An estimator's corrections in lanes, per radar.
    fixes: Vec<[F64x4; PHYSICAL_PER_RADAR]>,
    /// Every plot in lanes, per target then radar: `([r, θ, ε], true ENU)`.
    plots: Vec<([F64x4; 3], [F64x4; 3])>,
    /// The metrics in lanes, in [`crate::MetricSet`] order.
    values: Vec<F64x4>,
    /// An estimator's states gathered into lanes (when it has no lane filter).
    states: Vec<F64x4>,
}

/// The metrics of one complete scan of each `active` lane of `lanes` into its `outs`, as a
/// [`pulp::WithSimd`] operation compiled for each instruction set (what it calls inlined).
struct ScanMetrics<'a> {
    study: &'a Study,
    lanes: &'a mut [Lane],
    /// The study's filters, per estimator.
    filters: &'a [Filters],
    active: &'a mut [bool; LANES],
    outs: &'a mut [Vec<f64>; LANES],
    scratch: &'a mut Scratch,
    scan: usize,
}

impl pulp::WithSimd for ScanMetrics<'_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) {
        self.run()
    }
}

impl ScanMetrics<'_> {
    /// The metrics of one complete scan of each `active` lane into its `outs`, in
    /// [`crate::MetricSet`] order, from every estimator's state and NEES. Each lane's numbers
    /// are those of the run alone: the metrics are computed four lanes at a time over [`Real`]
    /// ([`gross_term`], [`rectify_offsets_lanes`], [`paper_rotation_lanes`], [`mat3_vec`]:
    /// lane for lane the bits of the per-run functions).
    #[inline(always)]
    fn run(self) {
        let ScanMetrics {
            study,
            lanes,
            filters,
            active,
            outs,
            scratch,
            scan,
        } = self;
        let n = study.radars.len();
        let first = active.iter().position(|a| *a).expect("an active lane");
        let targets = lanes[first].record.measurements.len();
        let count = targets as f64;
        // Means over the targets (`x / 1` is `x`: with one target, no divisions).
        let mean = |s: F64x4| {
            if targets == 1 {
                s
            } else {
                s / F64x4::splat(count)
            }
        };
        let Scratch {
            fixes,
            plots,
            values,
            states,
        } = scratch;
        // Every plot once, per target then radar.
        plots.clear();
        for t in 0..targets {
            for r in 0..n {
                plots.push(gather_plot(lanes, active, t, r));
            }
        }
        values.clear();
        values.resize(study.metrics.len(), F64x4::splat(0.0));
        // Each value goes to its slot in the metric set (`Slots`, looked up once).
        for (i, e) in study.estimators.iter().enumerate() {
            // Linear corrections are formed four runs at a time from the states (unless the study
            // runs every run on its own, which the tests compare with this).
            let in_lanes = study.lanes && e.corrections.is_linear();
            if in_lanes {
                // The lane filter's own states, or each lane's gathered.
                let x = match &filters[i] {
                    Filters::Lanes(f) => f.states_lanes(),
                    Filters::Each(_) => {
                        states.clear();
                        states.resize(e.model.len(), F64x4::splat(0.0));
                        for (l, lane) in lanes.iter().enumerate() {
                            if active[l] {
                                for (v, s) in states.iter_mut().zip(&lane.states[i]) {
                                    v.0[l] = *s;
                                }
                            }
                        }
                        states.as_slice()
                    }
                };
                for (&slot, (_, read, truth)) in e.slots.bias.iter().zip(&e.quantities) {
                    let d = read.value(x) - F64x4::splat(*truth);
                    values[slot] = d * d;
                }
                for (r, (g, slot)) in e.gross.iter().zip(&e.slots.gross).enumerate() {
                    if let (Some((dr, kr)), Some(slot)) = (g, slot) {
                        let mut s = F64x4::splat(0.0);
                        for ti in 0..targets {
                            let (m, enu) = &plots[ti * n + r];
                            s += gross_term(&study.truth[r], x[*dr], x[*kr], m[0], *enu);
                        }
                        values[*slot] = mean(s);
                    }
                }
                study.corrections_lanes(lanes, active, (i, scan), x, fixes);
            } else {
                for (l, lane) in lanes.iter_mut().enumerate() {
                    if !active[l] {
                        continue;
                    }
                    let (x, rec) = (lane.states[i].as_slice(), &lane.record);
                    for (&slot, (_, read, truth)) in e.slots.bias.iter().zip(&e.quantities) {
                        let d = read.value(x) - truth;
                        values[slot].0[l] = d * d;
                    }
                    for (r, (g, slot)) in e.gross.iter().zip(&e.slots.gross).enumerate() {
                        if let (Some((dr, kr)), Some(slot)) = (g, slot) {
                            let mut s = 0.0;
                            for (ti, enu) in rec.target_enu_m.iter().enumerate() {
                                let p = plot(rec, ti, r).range_m();
                                let enu = [enu[r].x, enu[r].y, enu[r].z];
                                s += gross_term(&study.truth[r], x[*dr], x[*kr], p, enu);
                            }
                            values[*slot].0[l] = s / count;
                        }
                    }
                    if let Err(source) = e.corrections.apply_into(x, &mut lane.fixes) {
                        lane.error = Some(SimError::Filter {
                            run: lane.run,
                            scan,
                            source,
                        });
                        active[l] = false;
                    }
                }
            }
            // Rectified with the estimate, and (where it has them) without its pitch and roll.
            let variants = e.slots.rectified.len();
            for r in 0..n {
                let merged = || {
                    (0..lanes.len()).any(|l| {
                        active[l] && lanes[l].fixes[r].attitude.merged_azimuth_rad().is_some()
                    })
                };
                let fix = if in_lanes {
                    Some(fixes_of_values(&fixes[r], active))
                } else if merged() {
                    None
                } else {
                    Some(fixes_of_lanes(lanes, active, r))
                };
                let s = match fix {
                    Some(fix) => rectified_errors(&plots[r..], n, targets, &fix),
                    None => rectified_errors_merged(lanes, active, r),
                };
                for (v, sv) in s.iter().enumerate().take(variants) {
                    for axis in 0..3 {
                        values[e.slots.rectified[v][r][axis]] = mean(sv[axis]);
                    }
                }
            }
            for (l, lane) in lanes.iter().enumerate() {
                if active[l] {
                    values[e.slots.nees].0[l] = lane.nees[i];
                }
            }
        }
        // The plots as measured.
        for r in 0..n {
            let mut s = [F64x4::splat(0.0); 3];
            for ti in 0..targets {
                let (m, enu) = &plots[ti * n + r];
                let x = polar_to_cartesian_lanes(m[0], m[1], m[2]);
                for axis in 0..3 {
                    let d = x[axis] - enu[axis];
                    s[axis] += d * d;
                }
            }
            for axis in 0..3 {
                values[study.raw_slots[r][axis]] = mean(s[axis]);
            }
        }
        for (l, out) in outs.iter_mut().enumerate() {
            if active[l] {
                for (o, v) in out.iter_mut().zip(values.iter()) {
                    *o = v.0[l];
                }
            }
        }
    }
}

/// One target's squared error of a gross range bias `Δr + k_r·r` (from the estimate's offset
/// `dr`, gain `kr` and the plot's range) against the truth's at the target's true range
/// `|enu|`: per run or four runs at a time, the same operations.
#[inline(always)]
fn gross_term<T: Real>(truth: &TrueBiases, dr: T, kr: T, range_m: T, enu: [T; 3]) -> T {
    let gross_true =
        T::splat(truth.offset.range_m()) + T::splat(truth.offset.range_gain()) * norm3(enu);
    let d = dr + kr * range_m - gross_true;
    d * d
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

/// Per lane the sums over the `targets` of the squared errors of one radar's plots
/// (`plots[t·radars]`, [`Scratch::plots`] from the radar's own) rectified with the lanes'
/// corrections `fix` (in the paper's chart), `[with, without pitch and roll]`; a zero attitude
/// is the identity (exactly: its rotation's entries are 1 and ±0), so it is not applied, and
/// without pitch and roll the paper chart leaves the offsets alone.
#[inline(always)]
fn rectified_errors(
    plots: &[([F64x4; 3], [F64x4; 3])],
    radars: usize,
    targets: usize,
    fix: &FixLanes,
) -> [[F64x4; 3]; 2] {
    let (offset, angle, rotate) = (fix.offset, fix.attitude, fix.rotate);
    // (Models without attitude, OBEM's, have no rotation to build.)
    let t = (rotate != M64x4::from_bools([false; LANES]))
        .then(|| paper_rotation_lanes(angle[0], angle[1], angle[2]));
    let mut s = [[F64x4::splat(0.0); 3]; 2];
    for ti in 0..targets {
        let (m, enu) = &plots[ti * radars];
        let xp = rectify_offsets_lanes(*m, offset);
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
