//! Two targets (`[[targets]]`, one track each) carry more information about the biases than
//! either alone: every bias's final 1σ (from the estimator's covariance) is smaller with both.
//!
//! Compared on one two-target recording (each target alone = only its track's epochs), the
//! plots and trajectories are the same in the three estimates. Scenarios of one target each
//! differ from the two-target one in more than the second target: the random stream is drawn
//! per scan for every ship and target, so the paper's target takes another random walk (its
//! process noise moves it by kilometres) and the other plots get other noise. There OBEM's σ is
//! not always smaller with two targets (seen on runs 0..20: elevation 1 in 4 runs, range offset
//! 2 in 2), and always is when the targets fly their nominal tracks (no process noise).

mod common;

use common::{filter_on, paper};
use registration_estimators::{BiasModel, Estimator, Linearisation};
use registration_sim::{ScanRecord, Scenario, Study, TargetSpec};

/// A second target, south-east of ship 1, flying North-East at 3 km.
const SECOND: TargetSpec = TargetSpec {
    position_m: [40000.0, -20000.0, 3000.0],
    velocity_mps: [100.0, 120.0, 0.0],
    process_noise_mps2: [1.0, 1.0, 0.1],
};

/// The paper's scenario with these targets (the paper's is `first`).
fn with_targets(first: bool, second: bool) -> Scenario {
    let sc = paper();
    Scenario {
        target: if first { sc.target } else { None },
        targets: if second { vec![SECOND] } else { vec![] },
        ..sc
    }
}

/// Without the targets' process noise: each flies its nominal track.
fn nominal(mut sc: Scenario) -> Scenario {
    for t in sc.target.iter_mut().chain(sc.targets.iter_mut()) {
        t.process_noise_mps2 = [0.0; 3];
    }
    sc
}

/// The recording with only track `track`'s plots.
fn only_track(records: &[ScanRecord], track: usize) -> Vec<ScanRecord> {
    records
        .iter()
        .map(|r| {
            let mut r = r.clone();
            for (t, row) in r.measurements.iter_mut().enumerate() {
                if t != track {
                    row.fill(None);
                }
            }
            r
        })
        .collect()
}

/// Every component's final 1σ (display units) of `model` on `records`, with its key.
fn sigmas(
    study: &Study,
    records: &[ScanRecord],
    model: &BiasModel,
    lin: &Linearisation,
) -> Vec<(String, f64)> {
    let f = filter_on(study, records, model, lin.clone());
    f.estimates()
        .iter()
        .map(|e| (e.component.key(), e.sigma))
        .collect()
}

/// Asserts that every σ of `both` is below the smaller of `a` and `b`.
fn smaller(label: &str, a: &[(String, f64)], b: &[(String, f64)], both: &[(String, f64)]) {
    for ((x, y), z) in a.iter().zip(b).zip(both) {
        eprintln!(
            "{label} {:26} first target {:.5}, second {:.5}, both {:.5} ({:.2} of the smaller)",
            z.0,
            x.1,
            y.1,
            z.1,
            z.1 / x.1.min(y.1)
        );
        assert!(
            z.1 < x.1.min(y.1),
            "{label} {}: both {} vs {} and {}",
            z.0,
            z.1,
            x.1,
            y.1
        );
    }
}

#[test]
fn the_second_target_stays_in_view() {
    let study = Study::new(nominal(with_targets(true, true))).unwrap();
    for r in study.recording(0).unwrap() {
        assert_eq!(r.target_enu_m.len(), 2);
        assert!(r.complete());
        for x in &r.target_enu_m[1] {
            let e = x.z.atan2(x.xy().norm()).to_degrees();
            assert!(e > 0.0 && e < 80.0, "scan {}: {e}°", r.scan);
        }
    }
}

#[test]
fn two_targets_give_every_bias_a_smaller_sigma_than_either_alone_on_one_recording() {
    let study = Study::new(with_targets(true, true)).unwrap();
    for run in 0..4 {
        let records = study.recording(run).unwrap();
        assert!(records.iter().all(ScanRecord::complete));
        let (first, second) = (only_track(&records, 0), only_track(&records, 1));
        for (model, lin) in [
            (BiasModel::obem(), Linearisation::Measured),
            (BiasModel::merged(), Linearisation::Measured),
            (BiasModel::merged(), Linearisation::Fused),
        ] {
            let label = format!("run {run} {} {lin:?}", model.name());
            smaller(
                &label,
                &sigmas(&study, &first, &model, &lin),
                &sigmas(&study, &second, &model, &lin),
                &sigmas(&study, &records, &model, &lin),
            );
        }
    }
}

#[test]
fn a_two_target_scenario_gives_every_obem_bias_a_smaller_sigma_than_one_target_scenarios() {
    // Each scenario's own recording; the targets on their nominal tracks (see the module docs).
    let model = BiasModel::obem();
    let lin = Linearisation::Measured;
    for run in 0..4 {
        let of = |first, second| {
            let study = Study::new(nominal(with_targets(first, second))).unwrap();
            let records = study.recording(run).unwrap();
            assert!(records.iter().all(ScanRecord::complete));
            sigmas(&study, &records, &model, &lin)
        };
        smaller(
            &format!("run {run} obem scenarios"),
            &of(true, false),
            &of(false, true),
            &of(true, true),
        );
    }
}
