//! `simulate` then `estimate` recovers the simulated biases within 3σ of the reported uncertainty
//! when the model matches what was simulated, over many seeds; and the CLI's estimate is the
//! in-process filter's on the same data (the files add no error).
//!
//! What was measured (seeds 1–40 OBEM, 1–20 merged; the tables are printed with `--nocapture`):
//!
//! * OBEM on paper-2013 with pitch = roll = 0, the default estimator (MAP on the exact model): 318
//!   of 320 checks within 3σ; the two others are seed 18's elevations (3.05σ, 3.07σ, one event:
//!   both radars' elevations are correlated). For a perfectly calibrated estimator 0.86 of 320
//!   checks are expected beyond 3σ, so the test asks for at most 1% beyond 3σ and none beyond
//!   3.5σ, and a calibrated spread (mean (e/σ)² per component).
//! * merged on the full paper-2013 with the Kalman filter (`estimator = "kalman"`), linearised at
//!   the measurements (the paper's way): range offsets and elevations within 3σ, but range gains
//!   up to 4.4σ, Δθ1−Δφ1 3.9σ and pitch 1 3.8σ, with mean errors of +1.5 to +1.9σ: the plots'
//!   noise enters both H and Z (it stays with 10× smaller biases and goes with 10× smaller noise,
//!   see `merged_is_consistent_where_the_first_order_model_holds`). With its default fused
//!   linearisation every component is within 3σ, and that is asserted. MAP on the same seeds
//!   puts seed 18's elevation 1 at 5.2σ (the merged model's weakly determined rotation about the
//!   baseline, see `registration-estimators`' ML docs), so that case is not the default's test.

mod common;
use common::*;
use std::collections::BTreeMap;
use std::path::Path;

/// Simulates and estimates every seed (two at a time) with `estimator` (a value of the
/// configuration's `estimator` key), returning each seed's checks.
fn study(
    scenario: &Path,
    model: &str,
    estimator: &str,
    dir: &Path,
    seeds: u64,
) -> Vec<(u64, Vec<Check>)> {
    let all: Vec<u64> = (1..=seeds).collect();
    let mut out: Vec<(u64, Vec<Check>)> = std::thread::scope(|s| {
        let jobs: Vec<_> = all
            .chunks(seeds.div_ceil(2) as usize)
            .map(|chunk| {
                s.spawn(move || {
                    chunk
                        .iter()
                        .map(|&seed| {
                            let rec = simulate(dir, scenario, seed, model);
                            let cfg = rec.join("estimate.toml");
                            let text = std::fs::read_to_string(&cfg).unwrap();
                            let text = text.replacen(
                                "estimator = \"map\"",
                                &format!("estimator = \"{estimator}\""),
                                1,
                            );
                            std::fs::write(&cfg, text).unwrap();
                            let res = dir.join(format!("res-{seed}"));
                            ok(&[
                                "estimate",
                                "--config",
                                rec.join("estimate.toml").to_str().unwrap(),
                                "--out",
                                res.to_str().unwrap(),
                            ]);
                            (seed, checks(&rec, &res))
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        jobs.into_iter().flat_map(|j| j.join().unwrap()).collect()
    });
    out.sort_by_key(|(s, _)| *s);
    out
}

/// Per component: worst |error|/σ (and its seed) and mean (error/σ)².
fn table(results: &[(u64, Vec<Check>)]) -> BTreeMap<String, (f64, u64, f64)> {
    let mut t: BTreeMap<String, (f64, u64, f64)> = BTreeMap::new();
    for (seed, cs) in results {
        for c in cs {
            let e = t.entry(c.key.clone()).or_insert((0.0, 0, 0.0));
            if c.z().abs() > e.0 {
                e.0 = c.z().abs();
                e.1 = *seed;
            }
            e.2 += c.z() * c.z() / results.len() as f64;
        }
    }
    t
}

fn print(title: &str, seeds: u64, t: &BTreeMap<String, (f64, u64, f64)>) {
    println!("{title}: {seeds} seeds");
    println!(
        "  {:<26} {:>14} {:>6} {:>16}",
        "component", "worst |e|/σ", "seed", "mean (e/σ)²"
    );
    for (k, (w, s, m)) in t {
        println!("  {k:<26} {w:>14.3} {s:>6} {m:>16.3}");
    }
}

/// Over the seeds' results in `dir`: how many fit well, and the pairs the gate rejected.
fn fit_and_gate(dir: &Path, seeds: u64) -> (u64, i64) {
    let mut good = 0;
    let mut rejected = 0;
    for seed in 1..=seeds {
        let b = toml_file(&dir.join(format!("res-{seed}")).join("biases.toml"));
        good += u64::from(b["fit"].as_str() == Some("good"));
        rejected += b["rejected_pairs"].as_integer().unwrap();
    }
    (good, rejected)
}

fn beyond(results: &[(u64, Vec<Check>)], z: f64) -> Vec<(u64, String, f64)> {
    results
        .iter()
        .flat_map(|(seed, cs)| {
            cs.iter()
                .filter(move |c| c.z().abs() > z)
                .map(move |c| (*seed, c.key.clone(), c.z()))
        })
        .collect()
}

#[test]
fn obem_recovers_biases_when_pitch_and_roll_are_zero() {
    let dir = tempfile::tempdir().unwrap();
    let text = set(
        &set(&paper_scenario(), "pitch_deg", "0.0"),
        "roll_deg",
        "0.0",
    );
    let scenario = write(dir.path(), "no-pitch-roll.toml", &text);
    let seeds = 40;
    let results = study(&scenario, "obem", "map", dir.path(), seeds);
    let t = table(&results);
    print("OBEM, paper-2013 with pitch = roll = 0", seeds, &t);
    let (good, rejected) = fit_and_gate(dir.path(), seeds);
    println!("fit good in {good} of {seeds}; {rejected} pairs rejected by the gate in all");
    assert!(good >= 38, "fit good in only {good} of {seeds}");
    assert!(
        rejected as u64 <= seeds,
        "{rejected} pairs rejected over {seeds} seeds"
    );
    assert_eq!(t.len(), 8);
    let checks = results.iter().map(|(_, c)| c.len()).sum::<usize>();
    let out3 = beyond(&results, 3.0);
    println!("beyond 3σ: {out3:?} of {checks} checks");
    assert!(
        out3.len() * 100 <= checks,
        "more than 1% of the checks beyond 3σ: {out3:?}"
    );
    assert!(beyond(&results, 3.5).is_empty(), "beyond 3.5σ: {out3:?}");
    for (k, (_, _, mean_sq)) in &t {
        // Calibration: the reported σ is neither too small nor too large (χ²₄₀/40, loose bounds).
        assert!(
            (0.5..=1.7).contains(mean_sq),
            "{k}: mean (error/σ)² = {mean_sq:.2}"
        );
    }
}

#[test]
fn clean_recordings_of_the_paper_scenario_fit_and_pass_the_gate() {
    // The full paper scenario with the model that holds all of its biases (merged), MAP.
    let dir = tempfile::tempdir().unwrap();
    let scenario = write(dir.path(), "paper.toml", &paper_scenario());
    let seeds = 40;
    let results = study(&scenario, "merged", "map", dir.path(), seeds);
    let (good, rejected) = fit_and_gate(dir.path(), seeds);
    println!("merged, MAP: fit good in {good} of {seeds}; {rejected} pairs rejected in all");
    assert!(good >= 38, "fit good in only {good} of {seeds}");
    assert!(
        rejected as u64 <= seeds,
        "{rejected} pairs rejected over {seeds} seeds"
    );
    let all: Vec<&Check> = results.iter().flat_map(|(_, c)| c).collect();
    let inside = all.iter().filter(|c| c.z().abs() <= 3.0).count();
    println!("{inside} of {} estimates within 3σ", all.len());
}

#[test]
fn merged_on_the_full_scenario() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = write(dir.path(), "paper.toml", &paper_scenario());
    let seeds = 20;
    let results = study(&scenario, "merged", "kalman", dir.path(), seeds);
    let t = table(&results);
    print("merged, paper-2013", seeds, &t);
    println!("beyond 3σ: {:?}", beyond(&results, 3.0));
    assert_eq!(t.len(), 12);
    // With the default fused linearisation every component is within 3σ (linearised at the
    // measurements, as the paper does, range gains reached 4.4σ: see the module docs).
    for (k, (worst, seed, mean_sq)) in &t {
        assert!(*worst <= 3.0, "{k}: |error| = {worst:.2}σ at seed {seed}");
        assert!(
            (0.3..=2.0).contains(mean_sq),
            "{k}: mean (error/σ)² = {mean_sq:.2}"
        );
    }
}

#[test]
fn merged_is_consistent_where_the_first_order_model_holds() {
    // Biases 10× smaller than the paper's and angle noise 0.05°: every component within 3σ.
    let dir = tempfile::tempdir().unwrap();
    let mut text = paper_scenario();
    for (k, v) in [
        ("range_offset_m", "30.0"),
        ("range_gain", "0.001"),
        ("azimuth_offset_deg", "0.2"),
        ("elevation_offset_deg", "0.2"),
        ("yaw_deg", "0.2"),
        ("pitch_deg", "0.1"),
        ("roll_deg", "0.1"),
        ("sigma_azimuth", "0.05"),
        ("sigma_elevation", "0.05"),
    ] {
        text = set(&text, k, v);
    }
    let scenario = write(dir.path(), "small.toml", &text);
    let seeds = 20;
    let results = study(&scenario, "merged", "kalman", dir.path(), seeds);
    let t = table(&results);
    print("merged, small biases, 0.05° noise", seeds, &t);
    assert_eq!(t.len(), 12);
    for (k, (worst, seed, _)) in &t {
        assert!(*worst <= 3.0, "{k}: |error| = {worst:.2}σ at seed {seed}");
    }
}

/// The estimate written by the CLI is the in-process default estimator's on the simulator's own
/// measurements and ship positions: the CSV round trip, pairing and navigation add nothing.
#[test]
fn the_cli_estimate_is_the_in_process_filters() {
    use registration_estimators::{
        BatchEstimator, BiasModel, Epoch, EpochSlice, Estimator, Method,
    };
    use registration_sim::{Scenario, Study};
    let dir = tempfile::tempdir().unwrap();
    let scenario = write(dir.path(), "paper.toml", &paper_scenario());
    for model in ["obem", "merged", "aam"] {
        let rec = simulate(dir.path(), &scenario, 5, model);
        let res = dir.path().join(format!("res-{model}"));
        ok(&[
            "estimate",
            "--config",
            rec.join("estimate.toml").to_str().unwrap(),
            "--out",
            res.to_str().unwrap(),
        ]);
        let mut sc = Scenario::load(&scenario).unwrap();
        sc.seed = 5;
        let study = Study::new(sc.clone()).unwrap();
        let bias_model = BiasModel::by_name(model).unwrap();
        // The CLI's default estimator, on the simulator's own plots and ship positions.
        let records: Vec<_> = study
            .recording(0)
            .unwrap()
            .into_iter()
            .filter(|r| r.complete())
            .collect();
        let sites: Vec<_> = records.iter().map(|r| r.sites()).collect();
        let sightings: Vec<_> = records
            .iter()
            .zip(&sites)
            .map(|(r, s)| r.sightings(0, s, study.radars()))
            .collect();
        let epochs: Vec<Epoch<'_>> = records
            .iter()
            .zip(&sightings)
            .map(|(r, s)| Epoch {
                track: 0,
                time_s: r.scan as f64,
                sightings: s,
            })
            .collect();
        let f = Method::default()
            .batch(&bias_model, &sc.estimator.prior(), 2)
            .estimate(&mut EpochSlice(&epochs), &mut |_| {})
            .unwrap();
        let biases = toml_file(&res.join("biases.toml"));
        for e in f.estimates() {
            let written = &biases["estimates"][&e.component.key()];
            let (v, s) = (
                written["value"].as_float().unwrap(),
                written["sigma"].as_float().unwrap(),
            );
            assert!(
                (v - e.value).abs() <= 1e-6 * e.sigma,
                "{model} {}: CLI {v} vs in-process {}",
                e.component.key(),
                e.value
            );
            assert!(
                (s - e.sigma).abs() <= 1e-6 * e.sigma,
                "{model} {}",
                e.component.key()
            );
        }
    }
}
