//! Three radars with different biases (`scenarios/three-ships.toml`): the merged model of all
//! three, estimated in two passes on each run's recording, is consistent; and the engine runs
//! the scenario's estimators.

mod common;

use common::{scenario, two_pass, z_scores};
use registration_estimators::{BiasModel, Estimator};
use registration_sim::{ScanRecord, Study};

fn three_ships() -> registration_sim::Scenario {
    scenario("three-ships.toml")
}

/// True elevation (degrees) of every target from every radar over a run.
fn elevations(records: &[ScanRecord]) -> impl Iterator<Item = f64> + '_ {
    records
        .iter()
        .flat_map(|r| r.target_enu_m.iter().flatten())
        .map(|x| x.z.atan2(x.xy().norm()).to_degrees())
}

#[test]
fn the_third_ship_sees_the_target_on_every_scan() {
    // On the nominal track (no process noise) the target is above every radar's horizon and
    // well below its zenith for all 200 scans.
    let mut nominal = three_ships();
    nominal.runs = 1;
    for t in nominal.target.iter_mut().chain(nominal.targets.iter_mut()) {
        t.process_noise_mps2 = [0.0; 3];
    }
    for s in nominal.ships.iter_mut() {
        s.process_noise_mps2 = [0.0; 3];
    }
    let study = Study::new(nominal).unwrap();
    assert_eq!(study.radars().len(), 3);
    assert_ne!(study.truth()[2], study.truth()[0]);
    let records = study.recording(0).unwrap();
    assert_eq!(records.len(), 200);
    assert!(records.iter().all(ScanRecord::complete));
    let ship3: Vec<f64> = records
        .iter()
        .map(|r| {
            let x = r.target_enu_m[0][2];
            x.z.atan2(x.xy().norm()).to_degrees()
        })
        .collect();
    let (lo, hi) = ship3
        .iter()
        .fold((f64::MAX, f64::MIN), |(l, h), e| (l.min(*e), h.max(*e)));
    eprintln!("nominal track from ship 3: true elevation {lo:.2}° to {hi:.2}°");
    assert!(lo > 1.0 && hi < 70.0, "{lo}..{hi}");
    for e in elevations(&records) {
        assert!(e > 1.0 && e < 70.0, "{e}");
    }
    // With the target's random walk, over the scenario's 100 runs radar 3 never loses a plot
    // beyond the zenith.
    let sc = three_ships();
    let study = Study::new(sc.clone()).unwrap();
    for run in 0..sc.runs {
        let records = study.recording(run).unwrap();
        assert_eq!(records.len(), sc.scans);
        for r in &records {
            assert!(r.measurements[0][2].is_some(), "run {run}, scan {}", r.scan);
        }
    }
}

#[test]
fn the_engine_runs_the_three_estimators_on_three_radars() {
    let sc = registration_sim::Scenario {
        runs: 4,
        ..three_ships()
    };
    let study = Study::new(sc).unwrap();
    let names: Vec<&str> = study.estimators().iter().map(|e| e.name.as_str()).collect();
    assert_eq!(names, ["merged", "aam", "obem"]);
    let sizes: Vec<usize> = study.estimators().iter().map(|e| e.model.len()).collect();
    assert_eq!(sizes, [18, 21, 12]);
    let acc = study.run(&|_| {}).unwrap();
    assert_eq!(acc.dropped_pairs(), 0);
    let last = acc.scans() - 1;
    for name in [
        "merged_roll_3_deg",
        "merged_gross_range_3_m",
        "merged_rectified_3_up_m",
        "aam_azimuth_minus_yaw_3_deg",
        "obem_elevation_3_deg",
        "raw_3_north_m",
        "merged_nees",
    ] {
        let v = acc
            .value(name, last)
            .unwrap_or_else(|| panic!("no metric {name}"));
        assert!(v.is_finite(), "{name} = {v}");
    }
}

#[test]
fn the_merged_model_of_three_radars_is_consistent_over_twenty_runs() {
    // Runs 0..20 of the scenario; per run the merged model of all three radars (18 states) in
    // two passes on the recording: relinearised at the running estimate, then linearised at
    // that pass's final estimate (a single pass is known to be overconfident).
    let sc = three_ships();
    let study = Study::new(sc).unwrap();
    let model = BiasModel::merged_for(3);
    let keys: Vec<String> = model.components().iter().map(|c| c.key()).collect();
    let runs = 20;
    let mut within = 0;
    let mut worst = (0.0f64, String::new(), 0);
    let mut rms = vec![0.0; model.len()];
    let mut nees = Vec::new();
    for run in 0..runs {
        let records = study.recording(run).unwrap();
        let f = two_pass(&study, &records, &model);
        for (i, z) in z_scores(&study, &f).into_iter().enumerate() {
            within += (z.abs() <= 3.0) as usize;
            rms[i] += z * z / runs as f64;
            if z.abs() > worst.0 {
                worst = (z.abs(), keys[i].clone(), run);
            }
        }
        nees.push(f.nees(study.truth()));
    }
    let cases = runs * model.len();
    let share = within as f64 / cases as f64;
    let mean_nees = nees.iter().sum::<f64>() / runs as f64;
    eprintln!(
        "{within} of {cases} within 3σ ({:.1}%); worst {:.2}σ ({}, run {}); mean NEES {mean_nees:.1} \
         (18 states), per run {nees:.1?}",
        100.0 * share,
        worst.0,
        worst.1,
        worst.2
    );
    for (k, r) in keys.iter().zip(&rms) {
        eprintln!("  {k:28} rms z {:.2}", r.sqrt());
    }
    assert_eq!(cases, 360);
    assert!(share >= 0.97, "{within} of {cases} within 3σ");
}
