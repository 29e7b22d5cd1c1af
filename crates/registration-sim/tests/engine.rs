//! Determinism, replay, truth geometry and zero-error checks of the Monte Carlo engine.

mod common;
use common::in_pool;

use registration_frames::{EnuFrame, Geodetic};
use registration_sim::*;

fn paper() -> Scenario {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/paper-2013.toml"
    );
    Scenario::load(std::path::Path::new(path)).unwrap()
}

fn with_runs(mut s: Scenario, runs: usize, scans: usize) -> Scenario {
    s.runs = runs;
    s.scans = scans;
    s
}

#[test]
fn same_seed_same_numbers_on_one_and_two_threads() {
    let study = Study::new(with_runs(paper(), 13, 40)).unwrap();
    let one = in_pool(1, || study.run(&|_| {}).unwrap());
    let two = in_pool(2, || study.run(&|_| {}).unwrap());
    assert_eq!(one, two);
    assert_eq!(one.runs(), 13);
    let other = Study::new(Scenario {
        seed: 2,
        ..with_runs(paper(), 13, 40)
    })
    .unwrap()
    .run(&|_| {})
    .unwrap();
    assert_ne!(one, other);
}

#[test]
fn a_run_replayed_alone_matches_its_part_of_the_batch() {
    let study = Study::new(with_runs(paper(), 6, 30)).unwrap();
    let part = study.run_range(4..5, &|_| {}).unwrap();
    let alone = study.replay(4).unwrap();
    assert_eq!(alone.len(), 30);
    for rec in &alone {
        assert_eq!(part.sums(rec.scan), &rec.metrics, "scan {}", rec.scan);
    }
    // And the batch of runs 0..4 is the in-order sum of the replays.
    let batch = study.run_range(0..4, &|_| {}).unwrap();
    let replays: Vec<_> = (0..4).map(|r| study.replay(r).unwrap()).collect();
    for k in 0..30 {
        let mut s = vec![0.0; study.metrics().len()];
        for r in &replays {
            assert_eq!(r[k].metrics.len(), s.len());
            for (a, b) in s.iter_mut().zip(&r[k].metrics) {
                *a += b;
            }
        }
        assert_eq!(batch.sums(k), &s[..]);
    }
}

#[test]
fn truth_generator_agrees_with_frames() {
    let mut sc = with_runs(paper(), 1, 50);
    sc.target.as_mut().unwrap().process_noise_mps2 = [0.0; 3];
    sc.ships[0].process_noise_mps2 = [0.0; 3];
    let target = sc.target.unwrap();
    let study = Study::new(sc.clone()).unwrap();
    let rec = study.replay(0).unwrap();
    assert_eq!(rec.len(), 50);
    let centre = EnuFrame::at(Geodetic::from_degrees(40.0, 116.0, 10.0).unwrap());
    let start1 = EnuFrame::at(Geodetic::from_degrees(40.0, 116.0, 10.0).unwrap());
    for (k, r) in rec.iter().enumerate() {
        let t = k as f64 * sc.period_s;
        let tp = nalgebra::Vector3::from(target.position_m)
            + nalgebra::Vector3::from(target.velocity_mps) * t;
        let sp = nalgebra::Vector3::from(sc.ships[0].velocity_mps) * t;
        let ship = start1.point(sp).to_geodetic().unwrap();
        assert!((ship.lat_deg() - r.ships[0].lat_deg()).abs() < 1e-11);
        let expected = centre.point(tp).in_frame(&EnuFrame::at(ship)).xyz();
        assert!(
            (expected - r.target_enu_m[0][0]).norm() < 1e-6,
            "scan {k}: {}",
            (expected - r.target_enu_m[0][0]).norm()
        );
    }
}

#[test]
fn zero_noise_and_zero_biases_give_zero_errors() {
    let mut sc = with_runs(paper(), 2, 200);
    for s in sc.ships.iter_mut() {
        let r = &mut s.radar;
        (
            r.range_offset_m,
            r.range_gain,
            r.azimuth_offset_deg,
            r.elevation_offset_deg,
        ) = (0.0, 0.0, 0.0, 0.0);
        (r.yaw_deg, r.pitch_deg, r.roll_deg) = (0.0, 0.0, 0.0);
        // The filters need R > 0 (and a covariance that round-off cannot break): tiny noise,
        // 0.1 m and 1e-5° (2 cm across at 100 km).
        (r.sigma_range_m, r.sigma_azimuth, r.sigma_elevation) = (0.1, 1e-5, 1e-5);
    }
    let acc = Study::new(sc).unwrap().run(&|_| {}).unwrap();
    // Every radar's rectified and raw plots are there, not only radar 1's.
    for name in [
        "aam_rectified_2_up_m",
        "aam_without_pitch_roll_rectified_2_north_m",
        "obem_rectified_2_east_m",
        "raw_2_east_m",
    ] {
        assert!(acc.metrics().index(name).is_some(), "{name}");
    }
    for (i, m) in acc.metrics().metrics().iter().enumerate() {
        if m.is_mean() {
            continue;
        }
        // Raw errors are the noise from the first scan; the estimates need the geometry to
        // develop first (after 20 scans the weakly observed combinations still carry metres).
        // Radar 2 rectified with AAM's offsets alone (without its pitch and roll) takes longer:
        // the offsets absorb part of the weakly observed platform rotation, and leaving pitch
        // and roll out leaves it in the plot (seen: 5.4 m up at scan 90, 2.4 m at 108, below
        // 0.5 m from scan 135). Radar 1's (what this test checked before every radar had
        // metrics) settles from scan 100; radar 2's is checked at the end.
        let from = match m.quantity {
            Quantity::Raw { .. } => 0,
            Quantity::Rectified {
                radar: 1..,
                without_pitch_roll: true,
                ..
            } => 190,
            _ => 100,
        };
        for k in from..200 {
            let v = acc.value_at(i, k);
            let tol = if m.is_angle() { 5e-3 } else { 2.0 };
            assert!(v < tol, "{}: {v} at scan {k}", m.name());
        }
    }
    // And both filters stay consistent: NEES near the state dimension.
    assert!(acc.value("obem_nees", 199).unwrap() < 3.0 * 8.0);
    assert!(acc.value("aam_nees", 199).unwrap() < 3.0 * 14.0);
}

#[test]
fn bad_scenarios_name_the_key_and_line() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/paper-2013.toml"
    ))
    .unwrap();
    let neg = text.replacen("sigma_range_m = 50.0", "sigma_range_m = -5.0", 1);
    let e = Scenario::from_toml_str(&neg, "s.toml").unwrap_err();
    assert_eq!(e.key_name(), "ships[0].radar.sigma_range_m");
    let line = text
        .lines()
        .position(|l| l.starts_with("sigma_range_m"))
        .unwrap()
        + 1;
    assert_eq!(e.position().map(|x| x.0 as usize), Some(line), "{e}");
    let lat = text.replacen("lat_deg = 40.75", "lat_deg = 95.0", 1);
    let e = Scenario::from_toml_str(&lat, "s.toml").unwrap_err();
    assert_eq!(e.key_name(), "ships[1].start.lat_deg");
    assert!(e.to_string().contains("[-90, 90]"), "{e}");
    let unknown = text.replacen("seed = 1", "seed = 1\nsede = 2", 1);
    let e = Scenario::from_toml_str(&unknown, "s.toml").unwrap_err();
    assert!(e.message.contains("sede"), "{e}");
    assert_eq!(
        e.position().map(|x| x.0 as usize),
        Some(text.lines().position(|l| l.starts_with("seed")).unwrap() + 2)
    );
    let wrong = text.replacen("runs = 100", "runs = \"many\"", 1);
    assert!(
        Scenario::from_toml_str(&wrong, "s.toml")
            .unwrap_err()
            .position()
            .is_some()
    );
    let zero = text.replacen("scans = 200", "scans = 0", 1);
    assert_eq!(
        Scenario::from_toml_str(&zero, "s.toml")
            .unwrap_err()
            .key_name(),
        "scans"
    );
    assert!(
        Scenario::from_toml_str("  \n", "s.toml")
            .unwrap_err()
            .message
            .contains("empty")
    );
    let nan = text.replacen("period_s = 5.0", "period_s = nan", 1);
    assert_eq!(
        Scenario::from_toml_str(&nan, "s.toml")
            .unwrap_err()
            .key_name(),
        "period_s"
    );
    // Two or more ships: one is refused, three are accepted.
    let second = text.find("[[ships]]\nname = \"ship 2\"").unwrap();
    let one = &text[..second];
    let e = Scenario::from_toml_str(one, "s.toml").unwrap_err();
    assert_eq!(e.key_name(), "ships");
    assert!(e.message.contains("two or more"), "{e}");
    let three = format!("{text}\n{}", text[second..].replacen("ship 2", "ship 3", 1));
    let sc = Scenario::from_toml_str(&three, "s.toml").unwrap();
    assert_eq!(sc.ships.len(), 3);
    // A model naming a radar the scenario lacks is refused with its key.
    let custom = text.replacen(
        "[[ships]]",
        "[[estimators]]\nmodel = [\"range_offset_1_m\", \"roll_3_deg\"]\n\n[[ships]]",
        1,
    );
    let e = Scenario::from_toml_str(&custom, "s.toml").unwrap_err();
    let listed = text.matches("[[estimators]]").count();
    assert_eq!(e.key_name(), format!("estimators[{listed}].model"), "{e}");
}

#[test]
fn plots_beyond_the_zenith_are_dropped_and_counted() {
    // A target passing right over ship 1: with a +2° elevation bias, its plots near the zenith
    // would have an elevation above 90°, which no radar reports.
    let mut sc = with_runs(paper(), 4, 40);
    let target = sc.target.as_mut().unwrap();
    target.position_m = [-2000.0, 0.0, 8000.0];
    target.velocity_mps = [100.0, 0.0, 0.0];
    target.process_noise_mps2 = [0.0; 3];
    let study = Study::new(sc).unwrap();
    let acc = study.run(&|_| {}).unwrap();
    assert!(acc.dropped_pairs() > 0);
    // Runs that lose a plot while the others of their SIMD lanes do not: the same numbers as
    // one filter per run.
    assert_eq!(acc, study.clone().with_lanes(false).run(&|_| {}).unwrap());
    let short: Vec<usize> = (0..40).filter(|k| acc.count(*k) < 4).collect();
    assert!(!short.is_empty() && short.len() < 40, "{short:?}");
    for (i, m) in acc.metrics().metrics().iter().enumerate() {
        for k in (0..40).filter(|k| acc.count(*k) > 0) {
            assert!(acc.value_at(i, k).is_finite(), "{} at {k}", m.name());
        }
    }
    assert_eq!(
        study.replay(0).unwrap().len(),
        40 - (0..40).filter(|k| acc.count(*k) == 0).count()
    );
}

#[test]
fn toml_type_errors_name_the_key() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/paper-2013.toml"
    ))
    .unwrap();
    for (from, to, key) in [
        ("scans = 200", "scans = \"many\"", "scans"),
        (
            "sigma_range_m = 50.0      # paper",
            "sigma_range_m = \"fifty\"",
            "ships[0].radar.sigma_range_m",
        ),
        (
            "start = { lat_deg = 40.75, lon_deg = 115.34",
            "start = { lat_deg = \"N\", lon_deg = 115.34",
            "ships[1].start.lat_deg",
        ),
    ] {
        assert!(text.contains(from), "{from}");
        let e = Scenario::from_toml_str(&text.replacen(from, to, 1), "s.toml").unwrap_err();
        assert_eq!(e.key_name(), key, "{e}");
        assert!(e.position().is_some(), "{e}");
    }
}

#[test]
fn simd_lanes_give_the_numbers_of_one_filter_per_run() {
    // 7 runs: one full group of lanes and one of three (lanes without runs). Lanes without
    // data at some scans: `plots_beyond_the_zenith_are_dropped_and_counted`.
    let study = Study::new(with_runs(paper(), 7, 60)).unwrap();
    let lanes = study.run(&|_| {}).unwrap();
    let each = study.clone().with_lanes(false).run(&|_| {}).unwrap();
    assert_eq!(lanes, each);
    assert_eq!(lanes.runs(), 7);
    let replay = study.replay(5).unwrap();
    let replay_each = study.clone().with_lanes(false).replay(5).unwrap();
    assert_eq!(replay, replay_each);
}

#[test]
fn redrawn_plots_keep_the_truth_and_differ_only_in_their_noise() {
    use registration_frames::Ecef;
    let mut sc = common::paper();
    sc.runs = 2;
    let study = registration_sim::Study::new(sc).unwrap();
    // (time, radar, range, azimuth, elevation) of every plot, and the epochs' targets.
    type Plots = (Vec<(f64, usize, f64, f64, f64)>, Vec<Ecef>);
    let plots = |epochs: &[registration_estimators::Epoch<'_>], targets: &[Ecef]| -> Plots {
        let p = epochs
            .iter()
            .flat_map(|e| {
                e.sightings.iter().map(|s| {
                    let m = &s.observation.measurement;
                    (
                        e.time_s,
                        s.radar,
                        m.range_m(),
                        m.azimuth_rad(),
                        m.elevation_rad(),
                    )
                })
            })
            .collect();
        (p, targets.to_vec())
    };
    let own = study.with_epochs(1, plots).unwrap();
    let a = study.with_redrawn_epochs(1, 0, plots).unwrap();
    let again = study.with_redrawn_epochs(1, 0, plots).unwrap();
    let b = study.with_redrawn_epochs(1, 1, plots).unwrap();
    assert_eq!(a, again, "the same draw gives the same plots");
    for other in [&a, &b] {
        assert_eq!(other.1, own.1, "the targets are the run's");
        assert_eq!(
            other.0.len(),
            own.0.len(),
            "no plot of this run leaves the model"
        );
    }
    // Each plot differs from the run's own by about two noise σ (the difference of two draws),
    // never by much more, and the two draws differ from each other.
    let mut z2 = 0.0;
    for ((x, y), w) in own.0.iter().zip(&a.0).zip(&b.0) {
        assert_eq!((x.0, x.1), (y.0, y.1));
        let noise = study.radars()[x.1].noise;
        assert_ne!(y.2, w.2);
        let dr = (y.2 - x.2) / noise.range_m();
        let de = (y.4 - x.4) / noise.elevation_rad();
        assert!(dr.abs() < 12.0 && de.abs() < 12.0, "{dr} {de}");
        z2 += (dr * dr + de * de) / 2.0;
    }
    let mean = z2 / own.0.len() as f64;
    assert!(
        (1.6..2.4).contains(&mean),
        "mean squared difference {mean} (2 expected)"
    );
}

#[test]
fn the_first_failing_run_decides_the_error_on_any_thread_count() {
    // Range noise so large that some runs measure a negative range at some scan: each failing
    // run fails on its own, and the study reports the first of them in run order, whichever
    // block or thread met it first.
    let mut s = with_runs(paper(), 40, 30);
    for ship in &mut s.ships {
        ship.radar.sigma_range_m = 2.0e4;
    }
    let study = Study::new(s).unwrap();
    let alone: Vec<Option<String>> = (0..40)
        .map(|k| {
            study
                .run_partial(k..k + 1, &|_| {})
                .err()
                .map(|e| e.to_string())
        })
        .collect();
    let failing: Vec<usize> = (0..40).filter(|k| alone[*k].is_some()).collect();
    assert!(
        failing.len() >= 2 && failing[0] >= 8,
        "the test needs failures in more than one run, the first beyond run 7: {failing:?}"
    );
    let first = alone[failing[0]].clone().unwrap();
    for threads in [1, 2] {
        let err = in_pool(threads, || study.run(&|_| {})).unwrap_err();
        assert_eq!(err.to_string(), first, "{threads} threads");
    }
}
