//! Recordings beyond the paper's shape: plots dropped at the zenith, noise-free plots, several
//! targets (track ids), more than two radars.

mod common;
use common::*;
use std::path::Path;

fn column(path: &Path, name: &str) -> Vec<f64> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let i = header.iter().position(|h| *h == name).unwrap();
    lines
        .map(|l| l.split(',').nth(i).unwrap().parse().unwrap())
        .collect()
}

fn estimate(rec: &Path, res: &Path) -> String {
    ok(&[
        "estimate",
        "--config",
        rec.join("estimate.toml").to_str().unwrap(),
        "--out",
        res.to_str().unwrap(),
    ])
}

/// Final 1σ per component key from a `biases.toml`.
fn sigmas(res: &Path) -> Vec<(String, f64)> {
    let b = toml_file(&res.join("biases.toml"));
    b["estimates"]
        .as_table()
        .unwrap()
        .iter()
        .map(|(k, v)| (k.clone(), v["sigma"].as_float().unwrap()))
        .collect()
}

#[test]
fn simulate_keeps_scan_times_when_plots_pass_the_zenith() {
    // Radar 1's elevation bias is so large that its plots pass the zenith in the middle of the
    // run, where the target is closest: those plots are left out, and every later plot keeps its
    // own scan's time.
    let dir = tempfile::tempdir().unwrap();
    let text = paper_scenario().replacen(
        "elevation_offset_deg = 2.0",
        "elevation_offset_deg = 84.0",
        1,
    );
    let scenario = write(dir.path(), "zenith.toml", &text);
    let rec = simulate(dir.path(), &scenario, 1, "obem");
    let all: Vec<f64> = (0..200).map(|k| k as f64 * 5.0).collect();
    assert_eq!(column(&rec.join("ship1_nav.csv"), "time_s"), all);
    assert_eq!(column(&rec.join("ship2_nav.csv"), "time_s"), all);
    assert_eq!(column(&rec.join("radar2_plots.csv"), "time_s"), all);
    let t1 = column(&rec.join("radar1_plots.csv"), "time_s");
    assert!(
        t1.len() < 180 && t1.len() > 20,
        "{} plots of radar 1",
        t1.len()
    );
    assert!(t1.iter().all(|t| all.contains(t)));
    // The gap is in the middle: plots before it and after it, the last at the last scan.
    let gap = t1
        .windows(2)
        .position(|w| w[1] - w[0] > 5.0)
        .expect("a gap");
    assert!(gap > 0);
    assert_eq!(t1.first(), Some(&0.0));
    assert_eq!(t1.last(), Some(&995.0));
    let t2 = t1;
    let res = dir.path().join("res");
    estimate(&rec, &res);
    let b = toml_file(&res.join("biases.toml"));
    assert_eq!(b["pairs_used"].as_integer(), Some(t2.len() as i64));
    assert_eq!(
        b["unpaired"]["radar2"].as_integer(),
        Some(200 - t2.len() as i64)
    );
}

#[test]
fn simulate_writes_noise_free_recordings() {
    let dir = tempfile::tempdir().unwrap();
    let mut text = paper_scenario();
    for (k, v) in [
        ("sigma_range_m", "1e-9"),
        ("sigma_azimuth", "0.0"),
        ("sigma_elevation", "1e-12"),
    ] {
        text = set(&text, k, v);
    }
    let scenario = write(dir.path(), "exact.toml", &text);
    let rec = simulate(dir.path(), &scenario, 1, "obem");
    assert_eq!(column(&rec.join("radar1_plots.csv"), "time_s").len(), 200);
}

/// Copies a recording keeping only the plots of `track`.
fn only_track(rec: &Path, dest: &Path, track: &str) {
    std::fs::create_dir_all(dest).unwrap();
    for entry in std::fs::read_dir(rec).unwrap() {
        let p = entry.unwrap().path();
        let name = p.file_name().unwrap().to_str().unwrap().to_string();
        let text = std::fs::read_to_string(&p).unwrap();
        let text = if name.ends_with("_plots.csv") {
            let mut lines = text.lines();
            let mut out = vec![lines.next().unwrap().to_string()];
            out.extend(
                lines
                    .filter(|l| l.rsplit(',').next() == Some(track))
                    .map(str::to_string),
            );
            out.join("\n") + "\n"
        } else {
            text
        };
        std::fs::write(dest.join(name), text).unwrap();
    }
}

#[test]
fn two_targets_give_smaller_sigmas_than_either_alone() {
    // One recording of two targets (track ids 0 and 1), estimated whole and with each track's
    // plots alone: with both, every component's 1σ is smaller.
    let dir = tempfile::tempdir().unwrap();
    let second = "\n[[targets]]\nposition_m = [40000.0, -20000.0, 3000.0]\nvelocity_mps = [100.0, 120.0, 0.0]\nprocess_noise_mps2 = [1.0, 1.0, 0.1]\n";
    let scenario = write(dir.path(), "two.toml", &(paper_scenario() + second));
    let rec = simulate(dir.path(), &scenario, 3, "obem");
    let header = std::fs::read_to_string(rec.join("radar1_plots.csv")).unwrap();
    assert!(header.lines().next().unwrap().ends_with(",track"));
    let res = dir.path().join("res-both");
    estimate(&rec, &res);
    let b = toml_file(&res.join("biases.toml"));
    assert_eq!(b["tracks"].as_integer(), Some(2));
    let both = sigmas(&res);
    for track in ["0", "1"] {
        let alone = dir.path().join(format!("rec-track-{track}"));
        only_track(&rec, &alone, track);
        let res = dir.path().join(format!("res-track-{track}"));
        estimate(&alone, &res);
        assert_eq!(
            toml_file(&res.join("biases.toml"))["tracks"].as_integer(),
            Some(1)
        );
        for ((k, with_both), (k2, one)) in both.iter().zip(sigmas(&res)) {
            assert_eq!(k, &k2);
            assert!(
                *with_both < one,
                "{k}: σ {with_both} with both targets vs {one} with track {track} alone"
            );
        }
    }
}

fn three_ships() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/three-ships.toml")
}

#[test]
fn three_radars_end_to_end() {
    // 20 seeds of scenarios/three-ships.toml, simulated and estimated by the binary with the
    // merged model (18 components) in two relinearised passes: ≥ 97% of the 360 estimates are
    // within 3σ of truth.toml.
    let dir = tempfile::tempdir().unwrap();
    let seeds: Vec<u64> = (1..=20).collect();
    let results: Vec<Vec<Check>> = std::thread::scope(|s| {
        let jobs: Vec<_> = seeds
            .chunks(10)
            .map(|chunk| {
                let dir = dir.path();
                s.spawn(move || {
                    chunk
                        .iter()
                        .map(|&seed| {
                            let rec = simulate(dir, &three_ships(), seed, "merged");
                            let cfg = rec.join("estimate.toml");
                            let text = std::fs::read_to_string(&cfg).unwrap();
                            assert!(text.contains("[[radars]]"));
                            // The default estimator (MAP on the exact model).
                            assert!(text.contains("estimator = \"map\""));
                            let res = dir.join(format!("res-{seed}"));
                            estimate(&rec, &res);
                            for i in 1..=3 {
                                assert!(res.join(format!("rectified_radar{i}.csv")).exists());
                            }
                            checks(&rec, &res)
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        jobs.into_iter().flat_map(|j| j.join().unwrap()).collect()
    });
    let all: Vec<&Check> = results.iter().flatten().collect();
    assert_eq!(all.len(), 360);
    let inside = all.iter().filter(|c| c.z().abs() <= 3.0).count();
    let worst = all.iter().map(|c| c.z().abs()).fold(0.0, f64::max);
    println!("three ships, merged, MAP: {inside} of 360 within 3σ, worst {worst:.2}σ");
    assert!(inside * 100 >= 97 * 360, "{inside} of 360 within 3σ");
}

#[test]
fn three_radars_observability_names_every_null_direction() {
    let dir = tempfile::tempdir().unwrap();
    let rec = simulate(dir.path(), &three_ships(), 1, "aam");
    let out = ok(&[
        "observability",
        "--config",
        rec.join("estimate.toml").to_str().unwrap(),
    ]);
    assert!(out.contains("rank: 18 of 21"), "{out}");
    for null in ["Δθ1 + Δφ1", "Δθ2 + Δφ2", "Δθ3 + Δφ3"] {
        assert!(out.contains(null), "{null} missing:\n{out}");
    }
}

#[test]
fn the_fit_is_tested_and_a_swapped_navigation_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = write(dir.path(), "paper.toml", &paper_scenario());
    let rec = simulate(dir.path(), &scenario, 1, "merged");
    let res = dir.path().join("good");
    estimate(&rec, &res);
    let b = toml_file(&res.join("biases.toml"));
    assert_eq!(b["fit"].as_str(), Some("good"), "{b:?}");
    // The two ships' navigation swapped: the innovations are far too large.
    let cfg = rec.join("estimate.toml");
    let text = std::fs::read_to_string(&cfg).unwrap();
    let swapped = text
        .replace("ship1_nav.csv", "SWAP")
        .replace("ship2_nav.csv", "ship1_nav.csv")
        .replace("SWAP", "ship2_nav.csv");
    std::fs::write(&cfg, swapped).unwrap();
    for strict in [false, true] {
        let out = dir.path().join(format!("poor-{strict}"));
        let mut args = vec![
            "estimate",
            "--config",
            cfg.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ];
        if strict {
            args.push("--strict");
        }
        let o = run(&args);
        assert_eq!(
            o.status.code(),
            Some(if strict { 3 } else { 0 }),
            "{}",
            stderr(&o)
        );
        let err = stderr(&o);
        assert!(
            err.contains("warning: the data do not fit the model"),
            "{err}"
        );
        assert!(err.contains("navigation of the wrong ship"), "{err}");
        let b = toml_file(&out.join("biases.toml"));
        assert_eq!(b["fit"].as_str(), Some("poor"));
        // Where MAP does not converge on data that do not fit, the Kalman estimate is reported,
        // and both the warning and biases.toml say so; else biases.toml names MAP.
        if err.contains("estimator \"map\" failed") {
            assert_eq!(b["estimator"].as_str(), Some("kalman"));
            assert_eq!(b["linearisation"].as_str(), Some("iterated"));
        } else {
            assert_eq!(b["estimator"].as_str(), Some("map"), "{err}");
        }
    }
}
