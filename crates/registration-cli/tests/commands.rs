//! `observability`, `--help`, and `simulate`'s outputs.

mod common;
use common::*;
use std::path::Path;

fn recording(dir: &std::path::Path, model: &str) -> std::path::PathBuf {
    let scenario = write(dir, "paper.toml", &paper_scenario());
    simulate(dir, &scenario, 1, model)
}

fn observability(config: &std::path::Path) -> String {
    ok(&["observability", "--config", config.to_str().unwrap()])
}

#[test]
fn observability_names_what_aam_cannot_separate() {
    let dir = tempfile::tempdir().unwrap();
    let rec = recording(dir.path(), "aam");
    let text = observability(&rec.join("estimate.toml"));
    assert!(
        text.contains("model `aam` (14 components) over 200 plot pairs"),
        "{text}"
    );
    assert!(text.contains("rank: 12 of 14"), "{text}");
    // Singular: infinite, or (when round-off leaves the smallest eigenvalue a hair above zero)
    // beyond the reciprocal of the rank tolerance.
    let cond = text
        .lines()
        .find_map(|l| l.trim().strip_prefix("condition number: "))
        .expect("a condition number line");
    let cond: f64 = cond.split_whitespace().next().unwrap().parse().unwrap();
    assert!(
        cond > 1.0 / registration_estimators::RANK_TOLERANCE,
        "condition number {cond}"
    );
    assert!(text.contains("CANNOT separate"), "{text}");
    assert!(text.contains("\n  Δθ1 + Δφ1\n"), "{text}");
    assert!(text.contains("\n  Δθ2 + Δφ2\n"), "{text}");
}

#[test]
fn observability_of_obem_and_merged() {
    let dir = tempfile::tempdir().unwrap();
    let rec = recording(dir.path(), "obem");
    let text = observability(&rec.join("estimate.toml"));
    assert!(text.contains("rank: 8 of 8"), "{text}");
    assert!(text.contains("positive definite from 3 pairs on"), "{text}");
    assert!(text.contains("null directions: none"), "{text}");
    // The expected 1σ (first order, at the plots) is what the Kalman filter then reports.
    let cfg = std::fs::read_to_string(rec.join("estimate.toml")).unwrap();
    std::fs::write(
        rec.join("estimate.toml"),
        cfg.replacen("estimator = \"map\"", "estimator = \"kalman\"", 1),
    )
    .unwrap();
    let res = dir.path().join("res");
    ok(&[
        "estimate",
        "--config",
        rec.join("estimate.toml").to_str().unwrap(),
        "--out",
        res.to_str().unwrap(),
    ]);
    let b = toml_file(&res.join("biases.toml"));
    let sigma = b["estimates"]["elevation_1_deg"]["sigma"]
        .as_float()
        .unwrap();
    let line = text
        .lines()
        .find(|l| l.contains("elevation_1_deg"))
        .expect("elevation_1 line");
    let expected: f64 = line
        .split_whitespace()
        .nth(3)
        .unwrap()
        .trim_end_matches('°')
        .parse()
        .unwrap();
    assert!(
        (expected - sigma).abs() <= 0.006 * sigma,
        "{expected} vs {sigma}"
    );

    // Merged: full rank, and the least determined combination is the common rotation of both
    // platforms (pitch and roll of both).
    let config = std::fs::read_to_string(rec.join("estimate.toml"))
        .unwrap()
        .replacen("model = \"obem\"", "model = \"merged\"", 1);
    let merged = write(&rec, "merged.toml", &config);
    let text = observability(&merged);
    assert!(text.contains("rank: 12 of 12"), "{text}");
    let weakest = text
        .lines()
        .skip_while(|l| !l.starts_with("least determined"))
        .nth(2)
        .expect("a least determined combination");
    for s in ["Δη1", "Δψ1", "Δη2", "Δψ2"] {
        assert!(weakest.contains(s), "{weakest}");
    }
}

#[test]
fn every_command_has_help_with_an_example() {
    let top = ok(&["--help"]);
    assert!(top.contains("Example session"), "{top}");
    for c in ["simulate", "estimate", "observability"] {
        assert!(top.contains(c), "{top}");
        let h = ok(&[c, "--help"]);
        assert!(h.contains("Example:"), "{c}: {h}");
        assert!(
            h.contains(&format!("radar-registration {c} --")),
            "{c}: {h}"
        );
    }
    let e = ok(&["estimate", "--help"]);
    for key in [
        "pairing_tolerance_s",
        "sigma_azimuth_deg",
        "site = {",
        "prior_angle_deg",
    ] {
        assert!(e.contains(key), "{e}");
    }
    // Usage errors exit with 2 as well.
    let o = run(&["estimate", "--config"]);
    assert_eq!(o.status.code(), Some(2));
    let o = run(&[
        "simulate",
        "--scenario",
        "x.toml",
        "--out",
        "y",
        "--model",
        "bogus",
    ]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn simulate_writes_a_recording_ready_for_estimate() {
    let dir = tempfile::tempdir().unwrap();
    let text = set(&paper_scenario(), "scans", "12");
    let scenario = write(dir.path(), "s.toml", &text);
    let rec = simulate(dir.path(), &scenario, 9, "merged");
    assert_eq!(
        listing(&rec),
        [
            "estimate.toml",
            "radar1_plots.csv",
            "radar2_plots.csv",
            "ship1_nav.csv",
            "ship2_nav.csv",
            "truth.toml"
        ]
    );
    let truth = toml_file(&rec.join("truth.toml"));
    assert_eq!(truth["seed"].as_integer(), Some(9));
    for n in [1, 2] {
        for (k, v) in [
            ("range_offset_N_m", 300.0),
            ("range_gain_N", 0.01),
            ("azimuth_N_deg", 2.0),
            ("elevation_N_deg", 2.0),
            ("yaw_N_deg", 2.0),
            ("pitch_N_deg", 1.0),
            ("roll_N_deg", 1.0),
            ("azimuth_minus_yaw_N_deg", 0.0),
        ] {
            let k = k.replace('N', &n.to_string());
            assert_eq!(
                truth[&format!("radar{n}")][&k].as_float(),
                Some(v),
                "radar{n}.{k}"
            );
        }
    }
    let config = toml_file(&rec.join("estimate.toml"));
    assert_eq!(config["model"].as_str(), Some("merged"));
    assert_eq!(config["radar2"]["sigma_azimuth_deg"].as_float(), Some(0.5));
    let plots = std::fs::read_to_string(rec.join("radar1_plots.csv")).unwrap();
    let times: Vec<f64> = plots
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(times, (0..12).map(|k| k as f64 * 5.0).collect::<Vec<_>>());
    let nav = std::fs::read_to_string(rec.join("ship2_nav.csv")).unwrap();
    assert_eq!(nav.lines().count(), 13);
    assert!(
        nav.starts_with("time_s,lat_deg,lon_deg,height_m\n0,40.75,115.34,"),
        "{nav}"
    );
    // The same seed gives the same recording; another seed another.
    let again = dir.path().join("again");
    ok(&[
        "simulate",
        "--scenario",
        scenario.to_str().unwrap(),
        "--out",
        again.to_str().unwrap(),
        "--seed",
        "9",
    ]);
    assert_eq!(
        std::fs::read(rec.join("radar2_plots.csv")).unwrap(),
        std::fs::read(again.join("radar2_plots.csv")).unwrap()
    );
    let other = simulate(dir.path(), &scenario, 10, "obem");
    assert_ne!(
        std::fs::read(rec.join("radar2_plots.csv")).unwrap(),
        std::fs::read(other.join("radar2_plots.csv")).unwrap()
    );
}

#[test]
fn every_estimator_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let rec = recording(dir.path(), "obem");
    let cfg = std::fs::read_to_string(rec.join("estimate.toml")).unwrap();
    let mut values = Vec::new();
    // The catalogue's every name, each documented in `estimate --help`.
    let help = ok(&["estimate", "--help"]);
    for name in registration_estimators::Method::NAMES {
        assert!(
            help.contains(&format!("\"{name}\"")),
            "{name} not in estimate --help"
        );
    }
    let names = ["map", "ml", "ukf", "srukf", "kalman"];
    let mut catalogue = registration_estimators::Method::NAMES.to_vec();
    catalogue.sort_unstable();
    assert_eq!(catalogue, {
        let mut n = names.to_vec();
        n.sort_unstable();
        n
    });
    for name in names {
        std::fs::write(
            rec.join("estimate.toml"),
            cfg.replacen("estimator = \"map\"", &format!("estimator = \"{name}\""), 1),
        )
        .unwrap();
        let res = dir.path().join(format!("res-{name}"));
        ok(&[
            "estimate",
            "--config",
            rec.join("estimate.toml").to_str().unwrap(),
            "--out",
            res.to_str().unwrap(),
        ]);
        let b = toml_file(&res.join("biases.toml"));
        assert_eq!(b["estimator"].as_str(), Some(name));
        let e = &b["estimates"]["range_offset_1_m"];
        values.push((
            name,
            e["value"].as_float().unwrap(),
            e["sigma"].as_float().unwrap(),
        ));
    }
    // Five estimators of one recording agree within their σ (they differ in how they use it).
    let (_, v0, s0) = values[0];
    for (name, v, s) in &values {
        assert!(
            (v - v0).abs() < 2.0 * s.max(s0),
            "{name}: {v} ± {s} vs map {v0} ± {s0}"
        );
    }
}

/// The keys `estimate.toml` may hold, as its reader knows them: from the reader's own refusal of
/// an unknown key, which lists every allowed one (top level with `top`, a radar's table
/// otherwise).
fn schema_keys(top: bool) -> Vec<String> {
    let radar = "plots = \"a.csv\"\nnavigation = \"b.csv\"\nsigma_range_m = 50.0\n\
                 sigma_azimuth_deg = 0.5\nsigma_elevation_deg = 0.5\n";
    let text = format!(
        "model = \"obem\"\n{}[radar1]\n{radar}{}[radar2]\n{radar}",
        if top { "not_a_key = 1\n" } else { "" },
        if top { "" } else { "not_a_key = 1\n" },
    );
    let e = registration_app::Config::from_toml_str(&text, "t.toml", Path::new(""))
        .expect_err("an unknown key is refused");
    let list = e
        .message
        .split("expected one of ")
        .nth(1)
        .unwrap_or_else(|| panic!("no key list in {e}"));
    list.split(", ")
        .map(|k| k.trim().trim_matches('`').to_string())
        .collect()
}

/// One schema: every key the reader accepts is in `estimate --help`'s key list and in the book's
/// configuration reference (the old `time_offset_s`, refused with its replacement, in the
/// reference only).
#[test]
fn every_configuration_key_is_documented() {
    let help = ok(&["estimate", "--help"]);
    let reference = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../docs/book/src/reference/configuration.md"),
    )
    .unwrap();
    let (top, radar) = (schema_keys(true), schema_keys(false));
    assert!(top.contains(&"gate".to_string()) && radar.contains(&"clock_offset_s".to_string()));
    for key in top.iter().chain(&radar) {
        // The radars' tables are written as tables.
        let (documented, shown) = match key.as_str() {
            "radars" => ("[[radars]]".to_string(), "[[radars]]".to_string()),
            k if k.starts_with("radar") => (format!("[{k}]"), format!("[{k}]")),
            k => (format!("`{k}`"), format!("{k} ")),
        };
        assert!(
            reference.contains(&documented),
            "{documented} is not in the book's configuration reference"
        );
        if key != "time_offset_s" {
            assert!(help.contains(&shown), "`{key}` is not in estimate --help");
        }
    }
}
