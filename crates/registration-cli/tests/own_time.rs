//! `estimate` with `timing = "own"` (every plot at its own time, the joint smoother) on
//! recordings `simulate` writes of radars that do not scan together, end to end through the
//! command line.

mod common;

use common::{checks, estimate, write};
use std::path::{Path, PathBuf};

fn scenario_file(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../scenarios/{name}"))
}

/// `simulate --model merged` then `estimate` of `seed`; the checks against the truth.
fn simulated_and_estimated(dir: &Path, scenario: &Path, seed: u64) -> Vec<common::Check> {
    let rec = common::simulate(dir, scenario, seed, "merged");
    let out = dir.join(format!("out-{seed}"));
    estimate(&rec.join("estimate.toml"), &out);
    checks(&rec, &out)
}

/// Over `seeds`: the share of estimates within 3σ and the mean z² of the keys `pick` keeps.
fn consistency(all: &[Vec<common::Check>], pick: impl Fn(&str) -> bool) -> (f64, f64, usize) {
    let z2: Vec<f64> = all
        .iter()
        .flatten()
        .filter(|c| pick(&c.key))
        .map(|c| c.z() * c.z())
        .collect();
    let within = z2.iter().filter(|v| **v <= 9.0).count() as f64 / z2.len() as f64;
    (within, z2.iter().sum::<f64>() / z2.len() as f64, z2.len())
}

#[test]
fn asynchronous_radars_are_estimated_consistently_through_the_cli() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = scenario_file("async-two-ships.toml");
    let all: Vec<_> = (1..=20)
        .map(|seed| simulated_and_estimated(dir.path(), &scenario, seed))
        .collect();
    let text = std::fs::read_to_string(dir.path().join("rec-1/estimate.toml")).unwrap();
    assert!(text.contains("timing = \"own\""), "{text}");
    let (within, mean_z2, n) = consistency(&all, |_| true);
    eprintln!(
        "async-two-ships, 20 seeds: {n} estimates, within 3σ {within:.3}, mean z² {mean_z2:.3}"
    );
    assert_eq!(n, 20 * 12);
    assert!(within >= 0.97, "within 3σ {within}");
    assert!((0.5..=2.0).contains(&mean_z2), "mean z² {mean_z2}");
    let b = common::toml_file(&dir.path().join("out-1/biases.toml"));
    assert_eq!(b["timing"].as_str(), Some("own"));
    assert_eq!(b["tracks"].as_integer(), Some(1));
    let residuals = std::fs::read_to_string(dir.path().join("out-1/residuals.csv")).unwrap();
    assert!(residuals.starts_with("plot,radar,line,time_s,track,nis,dof\n"));
    // 200 plots of radar 1 and 134 of radar 2, one row each.
    assert_eq!(residuals.lines().count(), 1 + 200 + 134);
}

/// async-three-targets (three targets, detection probability 0.7 on both radars, merged
/// model): the default estimator (MAP) over 20 seeds and `estimator = "ml"` (maximum
/// likelihood, the prior's information out of every Gauss–Newton step) over the first 10,
/// each against issue 12's criteria, and ML reported as ML (no fallback to MAP).
#[test]
fn missed_detections_and_three_targets_map_and_ml() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = scenario_file("async-three-targets.toml");
    let mut all = Vec::new();
    let mut map = Vec::new();
    for seed in 1..=20 {
        let rec = common::simulate(dir.path(), &scenario, seed, "merged");
        let map_cfg = std::fs::read_to_string(rec.join("estimate.toml")).unwrap();
        assert!(map_cfg.contains("estimator = \"map\""), "{map_cfg}");
        let map_out = dir.path().join(format!("map-{seed}"));
        estimate(&rec.join("estimate.toml"), &map_out);
        map.push(checks(&rec, &map_out));
        if seed > 10 {
            continue;
        }
        let ml = write(
            &rec,
            "ml.toml",
            &map_cfg.replace("estimator = \"map\"", "estimator = \"ml\""),
        );
        let ml_out = dir.path().join(format!("ml-{seed}"));
        let (_, err) = estimate(&ml, &ml_out);
        assert!(!err.contains("failed"), "seed {seed}: {err}");
        let b = common::toml_file(&ml_out.join("biases.toml"));
        assert_eq!(b["estimator"].as_str(), Some("ml"));
        all.push(checks(&rec, &ml_out));
    }
    for (what, all, runs) in [("MAP", &map, 20), ("ML", &all, 10)] {
        let (within, mean_z2, n) = consistency(all, |_| true);
        eprintln!(
            "{what}, async-three-targets, {runs} seeds: {n} estimates, within 3σ {within:.3}, mean z² {mean_z2:.3}"
        );
        assert_eq!(n, runs * 12);
        assert!(within >= 0.97, "{what}: within 3σ {within}");
        assert!((0.5..=2.0).contains(&mean_z2), "{what}: mean z² {mean_z2}");
    }
}

/// AAM's azimuth offsets and yaws are not separable (Proposition 1): maximum likelihood has no
/// solution, and the MAP estimate is reported with a warning that says so.
#[test]
fn maximum_likelihood_of_an_unobservable_model_falls_back_to_map() {
    let dir = tempfile::tempdir().unwrap();
    let rec = common::simulate(dir.path(), &scenario_file("async-two-ships.toml"), 1, "aam");
    let cfg = std::fs::read_to_string(rec.join("estimate.toml")).unwrap();
    let ml = write(
        &rec,
        "ml.toml",
        &cfg.replace("estimator = \"map\"", "estimator = \"ml\""),
    );
    let out = dir.path().join("out");
    let (_, err) = estimate(&ml, &out);
    assert!(
        err.contains("estimator \"ml\" failed (not observable"),
        "{err}"
    );
    let b = common::toml_file(&out.join("biases.toml"));
    assert_eq!(b["estimator"].as_str(), Some("map"));
}

/// Radar 2's clock 0.8 s ahead on three targets, 20 seeds: `simulate` asks for the clock
/// offsets, `time_offset_2_s` comes out within 3σ of 0.8 s, and the biases stay consistent.
#[test]
fn a_clock_offset_is_estimated_through_the_cli() {
    let dir = tempfile::tempdir().unwrap();
    // async-three-targets with radar 2's clock 0.8 s ahead.
    let scenario = scenario_file("async-clock.toml");
    let all: Vec<_> = (1..=20)
        .map(|seed| simulated_and_estimated(dir.path(), &scenario, seed))
        .collect();
    let text = std::fs::read_to_string(dir.path().join("rec-1/estimate.toml")).unwrap();
    assert!(text.contains("clock_offsets = true"), "{text}");
    let clock: Vec<&common::Check> = all
        .iter()
        .flatten()
        .filter(|c| c.key == "time_offset_2_s")
        .collect();
    assert_eq!(clock.len(), 20);
    for c in &clock {
        eprintln!(
            "time_offset_2_s {:.3} ± {:.3} s (truth {})",
            c.value, c.sigma, c.truth
        );
        assert_eq!(c.truth, 0.8);
    }
    let within = clock.iter().filter(|c| c.z().abs() <= 3.0).count();
    let rmse_s = (clock
        .iter()
        .map(|c| (c.value - c.truth).powi(2))
        .sum::<f64>()
        / 20.0)
        .sqrt();
    let mean_sigma_s = clock.iter().map(|c| c.sigma).sum::<f64>() / 20.0;
    eprintln!(
        "time_offset_2_s within 3σ in {within} of 20 seeds, RMSE {rmse_s:.3} s, mean σ {mean_sigma_s:.3} s"
    );
    // At least 19 of 20: 3σ holds with probability 0.997 per seed.
    assert!(
        within >= 19,
        "time_offset_2_s within 3σ in {within} of 20 seeds"
    );
    let (within, mean_z2, _) = consistency(&all, |k| !k.starts_with("time_offset"));
    eprintln!("the biases: within 3σ {within:.3}, mean z² {mean_z2:.3}");
    assert!(within >= 0.97, "within 3σ {within}");
    assert!((0.5..=2.0).contains(&mean_z2), "mean z² {mean_z2}");
    // Three targets on different courses separate the offset: no warning.
    let b = common::toml_file(&dir.path().join("out-1/biases.toml"));
    let t = &b["estimates"]["time_offset_2_s"];
    let ratio = t["sigma"].as_float().unwrap() / t["sigma_if_biases_known"].as_float().unwrap();
    eprintln!("σ against σ with the biases known: {ratio:.2}");
    assert!(ratio < 10.0, "{ratio}");
}

/// One target on a straight course: the clock offset is not separable from radar 2's offsets,
/// and `estimate` says so.
#[test]
fn an_inseparable_clock_offset_is_reported() {
    let dir = tempfile::tempdir().unwrap();
    let rec = common::simulate(
        dir.path(),
        &scenario_file("async-two-ships.toml"),
        1,
        "merged",
    );
    let config = std::fs::read_to_string(rec.join("estimate.toml")).unwrap();
    let path = write(
        &rec,
        "clock.toml",
        &config.replace("timing = \"own\"", "timing = \"own\"\nclock_offsets = true"),
    );
    let (_, err) = estimate(&path, &dir.path().join("out"));
    assert!(err.contains("time_offset_2_s"), "{err}");
    assert!(
        err.contains("cannot be told apart from the biases"),
        "{err}"
    );
}

#[test]
fn own_timing_settings_are_checked() {
    let dir = tempfile::tempdir().unwrap();
    let rec = common::simulate(
        dir.path(),
        &scenario_file("async-two-ships.toml"),
        1,
        "obem",
    );
    let config = std::fs::read_to_string(rec.join("estimate.toml")).unwrap();
    for (from, to, expected) in [
        (
            "timing = \"own\"",
            "timing = \"later\"",
            "unknown timing `later`",
        ),
        (
            "estimator = \"map\"",
            "estimator = \"kalman\"",
            "estimator must be \"map\", \"ml\" or left out",
        ),
        (
            "target_process_noise = [4.0, 4.0, 0.04000000000000001]",
            "target_process_noise = [4.0, -1.0]",
            "three finite numbers >= 0",
        ),
        (
            "timing = \"own\"",
            "timing = \"paired\"",
            "target_process_noise applies to timing = \"own\" only",
        ),
        (
            "timing = \"own\"\ntarget_process_noise = [4.0, 4.0, 0.04000000000000001]",
            "timing = \"paired\"",
            "pairing_tolerance_s is missing",
        ),
        (
            "estimator = \"map\"",
            "estimator = \"ukf\"",
            "timing = \"own\" uses the joint smoother",
        ),
    ] {
        assert!(config.contains(from), "{from} not in {config}");
        let path = write(&rec, "bad.toml", &config.replace(from, to));
        let e = common::refused(&path, &dir.path().join("bad-out"));
        assert!(e.contains(expected), "{expected}: {e}");
    }
    // Without `timing` and without a tolerance every plot is at its own time.
    let implicit = write(
        &rec,
        "implicit.toml",
        &config.replace("timing = \"own\"", ""),
    );
    let out = dir.path().join("implicit");
    estimate(&implicit, &out);
    let b = common::toml_file(&out.join("biases.toml"));
    assert_eq!(b["timing"].as_str(), Some("own"));
    let ukf = write(
        &rec,
        "implicit-ukf.toml",
        &config
            .replace("timing = \"own\"", "")
            .replace("estimator = \"map\"", "estimator = \"ukf\""),
    );
    let e = common::refused(&ukf, &dir.path().join("bad-out"));
    assert!(
        e.contains(
            "timing = \"own\" (the default without pairing_tolerance_s) uses the joint smoother"
        ),
        "{e}"
    );
}

/// Nearest-time pairing of radars that do not scan together is warned about, with how far
/// apart the paired plots are.
#[test]
fn pairing_plots_of_asynchronous_radars_is_warned() {
    let dir = tempfile::tempdir().unwrap();
    let rec = common::simulate(
        dir.path(),
        &scenario_file("async-two-ships.toml"),
        2,
        "merged",
    );
    let config = std::fs::read_to_string(rec.join("estimate.toml")).unwrap();
    let paired = config
        .replace(
            "timing = \"own\"",
            "timing = \"paired\"\npairing_tolerance_s = 2.0",
        )
        .lines()
        .filter(|l| !l.starts_with("target_process_noise"))
        .collect::<Vec<_>>()
        .join("\n");
    let (_, err) = estimate(
        &write(&rec, "paired.toml", &paired),
        &dir.path().join("out"),
    );
    // Radar 1 every 4 s from 0 s, radar 2 every 6 s from 1.7 s: pairs 0.3 s or 1.7 s apart.
    assert!(
        err.contains("warning: the paired plots are not simultaneous: their times differ by 1.0")
            && err.contains("timing = \"own\" uses every plot at its own time"),
        "{err}"
    );
}

/// `observability` with every plot at its own time: the information of the joint smoother's
/// estimate (no pairs to count), full rank for the merged model, AAM's azimuth + yaw null.
#[test]
fn observability_with_every_plot_at_its_own_time() {
    let dir = tempfile::tempdir().unwrap();
    let rec = common::simulate(
        dir.path(),
        &scenario_file("async-three-targets.toml"),
        1,
        "merged",
    );
    let config = rec.join("estimate.toml");
    let observe = |cfg: &Path| common::ok(&["observability", "--config", cfg.to_str().unwrap()]);
    let out = observe(&config);
    let plots = common::rows(&rec.join("radar1_plots.csv")).len()
        + common::rows(&rec.join("radar2_plots.csv")).len();
    assert!(
        out.contains(&format!("over {plots} plots at their own times"))
            && out.contains("rank: 12 of 12")
            && out.contains("null directions: none"),
        "{out}"
    );
    let text = std::fs::read_to_string(&config).unwrap();
    let aam = write(
        &rec,
        "aam.toml",
        &text.replace("model = \"merged\"", "model = \"aam\""),
    );
    let out = observe(&aam);
    assert!(out.contains("rank: 12 of 14"), "{out}");
    assert!(
        out.contains("  Δθ1 + Δφ1") && out.contains("  Δθ2 + Δφ2"),
        "{out}"
    );
}

/// `truth.toml` names every bias as `biases.toml` does: each model's estimates (and the clock
/// offset) are keys of truth.toml's `[radarN]` tables, and the models together use every one of
/// them. The values' signs are checked by the tests above, which compare key with key.
#[test]
fn truth_toml_keys_are_biases_toml_keys() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = scenario_file("async-clock.toml");
    let mut used = std::collections::BTreeSet::new();
    let mut truth_keys = std::collections::BTreeSet::new();
    for model in ["obem", "merged", "aam"] {
        let rec = common::simulate(&dir.path().join(model), &scenario, 2, model);
        let out = dir.path().join(model).join("out");
        common::estimate(&rec.join("estimate.toml"), &out);
        let truth = common::toml_file(&rec.join("truth.toml"));
        let biases = common::toml_file(&out.join("biases.toml"));
        for n in [1, 2] {
            let table = truth[&format!("radar{n}")].as_table().unwrap();
            truth_keys.extend(table.keys().cloned());
        }
        for key in biases["estimates"].as_table().unwrap().keys() {
            let radar = registration_estimators::Component::from_key(key)
                .map(|c| c.radar)
                .or_else(|| registration_estimators::clock_offset_radar(key))
                .unwrap_or_else(|| panic!("{key} is no component"))
                + 1;
            let table = truth[&format!("radar{radar}")].as_table().unwrap();
            assert!(
                table.contains_key(key),
                "{model}: {key} not in truth.toml [radar{radar}]"
            );
            used.insert(key.clone());
        }
    }
    assert!(used.contains("time_offset_2_s"), "{used:?}");
    assert_eq!(used, truth_keys);
}
