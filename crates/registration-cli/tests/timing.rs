//! `simulate` with real timing: each radar's own scan times and clock, missed detections,
//! several targets; with the defaults, the recording of the study's engine.

mod common;

use common::{estimate, ok, paper_scenario, rows, simulate, toml_file, write};
use registration_app::simulate::{RecordingRows, recording_rows};
use registration_sim::{Scenario, Study};
use std::path::{Path, PathBuf};

fn scenario_file(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios")
        .join(name)
}

/// The rows the study's engine gives (`Study::recording`, which knows nothing of the timing
/// keys), converted as `simulate` converted them before the timing keys: every scan at
/// `scan × period_s`, every plot the radar could report, one fix per scan.
fn rows_of_the_study(sc: &Scenario) -> RecordingRows {
    let n = sc.ships.len();
    let records = Study::new(sc.clone()).unwrap().recording(0).unwrap();
    let (mut plots, mut nav) = (vec![Vec::new(); n], vec![Vec::new(); n]);
    for r in &records {
        let t = r.scan as f64 * sc.period_s;
        for i in 0..n {
            for (track, row) in r.measurements.iter().enumerate() {
                if let Some(m) = &row[i] {
                    plots[i].push([
                        t,
                        m.range_m(),
                        m.azimuth_deg(),
                        m.elevation_deg(),
                        track as f64,
                    ]);
                }
            }
            let g = &r.ships[i];
            nav[i].push([t, g.lat_deg(), g.lon_deg(), g.height_m()]);
        }
    }
    RecordingRows {
        plots,
        navigation: nav,
        tracks: sc.all_targets().len(),
    }
}

#[test]
fn with_the_defaults_simulate_writes_what_the_study_simulates() {
    for name in ["paper-2013.toml", "three-ships.toml"] {
        let sc = Scenario::load(&scenario_file(name)).unwrap();
        let rows = recording_rows(&sc, name).unwrap();
        assert_eq!(rows, rows_of_the_study(&sc), "{name}");
    }
}

/// The plot times (first column) of a plots file.
fn times(path: &Path) -> Vec<f64> {
    rows(path).iter().map(|r| r[0]).collect()
}

#[test]
fn simulate_writes_asynchronous_radars_and_estimate_reads_them() {
    let dir = tempfile::tempdir().unwrap();
    let rec = simulate(
        dir.path(),
        &scenario_file("async-two-ships.toml"),
        3,
        "merged",
    );
    let one = times(&rec.join("radar1_plots.csv"));
    let two = times(&rec.join("radar2_plots.csv"));
    assert_eq!(one, (0..200).map(|k| k as f64 * 4.0).collect::<Vec<_>>());
    assert_eq!(
        two,
        (0..134).map(|k| 1.7 + k as f64 * 6.0).collect::<Vec<_>>()
    );
    for ship in ["ship1_nav.csv", "ship2_nav.csv"] {
        let nav = times(&rec.join(ship));
        assert_eq!(nav, (0..=200).map(|j| j as f64 * 4.0).collect::<Vec<_>>());
    }
    let text = std::fs::read_to_string(rec.join("estimate.toml")).unwrap();
    assert!(text.contains("Nearest-time pairing"), "{text}");
    assert!(text.contains("is an\n# approximation"), "{text}");
    let config = toml_file(&rec.join("estimate.toml"));
    assert_eq!(config["timing"].as_str(), Some("own"));
    assert!(config.get("pairing_tolerance_s").is_none());
    // The target's 1 m/s², 0.1 m/s² per 4 s step as white noise: σ² × 4 s.
    let q: Vec<f64> = config["target_process_noise"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_float().unwrap())
        .collect();
    assert_eq!(q.len(), 3);
    for (q, expected) in q.iter().zip([4.0, 4.0, 0.04]) {
        assert!((q - expected).abs() < 1e-12, "{q} against {expected}");
    }
    let truth = toml_file(&rec.join("truth.toml"));
    for (r, period, first) in [("radar1", 4.0, 0.0), ("radar2", 6.0, 1.7)] {
        let t = &truth["timing"][r];
        assert_eq!(t["period_s"].as_float(), Some(period));
        assert_eq!(t["first_scan_s"].as_float(), Some(first));
        assert_eq!(t["detection_probability"].as_float(), Some(1.0));
        assert_eq!(t["clock_offset_s"].as_float(), Some(0.0));
    }
    assert_eq!(truth["radar2"]["time_offset_2_s"].as_float(), Some(0.0));
    assert!(truth["radar1"].get("time_offset_1_s").is_none());
    // Paired by nearest time instead (the comment's alternative): every plot of radar 2 finds
    // one of radar 1 within 2 s but the last (799.7 s; radar 1's last is at 796 s).
    let paired = text
        .lines()
        .filter(|l| !l.starts_with("target_process_noise"))
        .map(|l| {
            if l == "timing = \"own\"" {
                "timing = \"paired\"\npairing_tolerance_s = 2.0"
            } else {
                l
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    let paired = write(&rec, "paired.toml", &paired);
    let out = dir.path().join("est");
    estimate(&paired, &out);
    let biases = toml_file(&out.join("biases.toml"));
    let count = |table: &str, r: &str| biases[table][r].as_integer();
    assert_eq!(
        (count("plots", "radar1"), count("plots", "radar2")),
        (Some(200), Some(134))
    );
    assert_eq!(count("unpaired", "radar2"), Some(1));
    assert_eq!(count("unpaired", "radar1"), Some(200 - 133));
}

#[test]
fn simulate_writes_missed_detections_of_three_targets() {
    let dir = tempfile::tempdir().unwrap();
    let rec = simulate(
        dir.path(),
        &scenario_file("async-three-targets.toml"),
        5,
        "merged",
    );
    for (file, scans) in [("radar1_plots.csv", 200.0), ("radar2_plots.csv", 134.0)] {
        let text = std::fs::read_to_string(rec.join(file)).unwrap();
        assert!(text.starts_with("time_s,range_m,azimuth_deg,elevation_deg,track\n"));
        let r = rows(&rec.join(file));
        let n = 3.0 * scans;
        let sigma = (n * 0.7 * 0.3_f64).sqrt();
        assert!(
            (r.len() as f64 - 0.7 * n).abs() < 4.0 * sigma,
            "{file}: {} of {n}",
            r.len()
        );
        for track in 0..3 {
            assert!(
                r.iter().any(|p| p[4] == track as f64),
                "{file}: track {track}"
            );
        }
        // In time order.
        assert!(r.windows(2).all(|w| w[0][0] <= w[1][0]));
    }
    let truth = toml_file(&rec.join("truth.toml"));
    assert_eq!(
        truth["timing"]["radar2"]["detection_probability"].as_float(),
        Some(0.7)
    );
}

#[test]
fn simulate_writes_a_clock_offset_into_the_plot_times_and_truth() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(scenario_file("async-two-ships.toml")).unwrap()
        + "clock_offset_s = 0.8\n";
    let offset = write(dir.path(), "offset.toml", &text);
    let plain = simulate(
        dir.path(),
        &scenario_file("async-two-ships.toml"),
        4,
        "merged",
    );
    let shifted = dir.path().join("shifted");
    ok(&[
        "simulate",
        "--scenario",
        offset.to_str().unwrap(),
        "--out",
        shifted.to_str().unwrap(),
        "--seed",
        "4",
    ]);
    let (a, b) = (
        rows(&plain.join("radar2_plots.csv")),
        rows(&shifted.join("radar2_plots.csv")),
    );
    assert_eq!(a.len(), b.len());
    for (p, q) in a.iter().zip(&b) {
        assert_eq!(q[0], p[0] + 0.8);
        assert_eq!(q[1..], p[1..]);
    }
    assert_eq!(
        std::fs::read(plain.join("radar1_plots.csv")).unwrap(),
        std::fs::read(shifted.join("radar1_plots.csv")).unwrap()
    );
    let truth = toml_file(&shifted.join("truth.toml"));
    // The bias's sign: radar 2's plot times are 0.8 s late, and so its clock offset.
    assert_eq!(truth["radar2"]["time_offset_2_s"].as_float(), Some(0.8));
    assert_eq!(
        truth["timing"]["radar2"]["clock_offset_s"].as_float(),
        Some(0.8)
    );
    assert_eq!(
        truth["timing"]["radar1"]["clock_offset_s"].as_float(),
        Some(0.0)
    );
    let config = std::fs::read_to_string(shifted.join("estimate.toml")).unwrap();
    assert!(config.contains("# clock_offset_s = 0.8"), "{config}");
}

#[test]
fn the_study_scenario_keys_are_refused_by_the_study_with_file_line_and_key() {
    // The study (through the library, as the xtask does): radar 2's period named.
    let e = Scenario::load_for_study(&scenario_file("async-two-ships.toml")).unwrap_err();
    let text = e.to_string();
    assert!(text.contains("key `ships[1].radar.period_s`"), "{text}");
    assert!(text.contains("radar 2 has period_s = 6 s"), "{text}");
    // A bad value through `simulate`: exit 2, the key named, nothing written.
    let dir = tempfile::tempdir().unwrap();
    let bad = paper_scenario() + "detection_probability = 1.5\n";
    let path = write(dir.path(), "bad.toml", &bad);
    let out = dir.path().join("out");
    let o = common::run(&[
        "simulate",
        "--scenario",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = common::stderr(&o);
    assert!(
        err.contains("ships[1].radar.detection_probability"),
        "{err}"
    );
    assert!(err.contains("(0, 1]"), "{err}");
    assert!(!out.exists());
}
