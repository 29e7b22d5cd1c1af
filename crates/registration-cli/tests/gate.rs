//! The outlier gate on recorded files: one plot turned by 180° in azimuth is rejected, listed
//! with its file and line, and the estimates are those of the clean recording.

mod common;

use common::*;
use std::path::Path;

/// Turns the azimuth of data line `line` (1-based file line) of a plot file by 180°.
fn turn_azimuth(plots: &Path, line: usize) {
    let text = std::fs::read_to_string(plots).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let header: Vec<&str> = lines[0].split(',').collect();
    let col = header.iter().position(|h| *h == "azimuth_deg").unwrap();
    let mut fields: Vec<String> = lines[line - 1].split(',').map(String::from).collect();
    let az: f64 = fields[col].parse().unwrap();
    fields[col] = format!("{}", (az + 180.0) % 360.0);
    lines[line - 1] = fields.join(",");
    std::fs::write(plots, lines.join("\n") + "\n").unwrap();
}

#[test]
fn a_turned_plot_is_rejected_and_the_estimates_stay() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = write(dir.path(), "paper.toml", &paper_scenario());
    let rec = simulate(dir.path(), &scenario, 3, "merged");
    let cfg = rec.join("estimate.toml");
    let clean = dir.path().join("clean");
    estimate(&cfg, &clean);
    let reference = estimates(&clean);
    let b = toml_file(&clean.join("biases.toml"));
    let clean_rejected = b["rejected_pairs"].as_integer().unwrap();

    // Plot 8 of radar 1 (file line 9) and plot 150 (line 151): early and late.
    for line in [9, 151] {
        let bad = dir.path().join(format!("bad-{line}"));
        std::fs::create_dir_all(&bad).unwrap();
        for f in std::fs::read_dir(&rec).unwrap() {
            let f = f.unwrap().path();
            std::fs::copy(&f, bad.join(f.file_name().unwrap())).unwrap();
        }
        turn_azimuth(&bad.join("radar1_plots.csv"), line);
        let res = dir.path().join(format!("res-{line}"));
        let (_, err) = estimate(&bad.join("estimate.toml"), &res);
        let b = toml_file(&res.join("biases.toml"));
        let rejected = b["rejected_pairs"].as_integer().unwrap();
        assert!(
            rejected >= 1 && rejected <= 1 + clean_rejected,
            "{rejected}: {err}"
        );
        assert_eq!(b["fit"].as_str(), Some("good"), "{err}");
        let csv = std::fs::read_to_string(res.join("rejected.csv")).unwrap();
        assert!(
            csv.lines().any(|l| {
                let f: Vec<&str> = l.split(',').collect();
                f[3] == "1" && f[4].ends_with("radar1_plots.csv") && f[5] == line.to_string()
            }),
            "line {line} not listed:\n{csv}"
        );
        for ((k, v, _), (k0, v0, s0)) in estimates(&res).iter().zip(&reference) {
            assert_eq!(k, k0);
            let z = (v - v0) / s0;
            assert!(
                z.abs() < 0.5,
                "{k}: {z:.2}σ from the clean estimate (line {line})"
            );
        }
        // With the gate off the same plot moves the estimates (the test above can fail).
        let text = std::fs::read_to_string(bad.join("estimate.toml")).unwrap();
        let off = bad.join("off.toml");
        std::fs::write(&off, format!("gate = 0\n{text}")).unwrap();
        let res_off = dir.path().join(format!("off-{line}"));
        estimate(&off, &res_off);
        let b = toml_file(&res_off.join("biases.toml"));
        assert_eq!(b["rejected_pairs"].as_integer(), Some(0));
        let moved = estimates(&res_off)
            .iter()
            .zip(&reference)
            .map(|((_, v, _), (_, v0, s0))| ((v - v0) / s0).abs())
            .fold(0.0, f64::max);
        println!("line {line}: ungated, the estimates move by up to {moved:.1}σ");
        assert!(moved > 1.0, "{moved}");
    }
}

#[test]
fn a_bad_gate_is_refused_at_its_key() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = write(
        dir.path(),
        "paper.toml",
        &set(&paper_scenario(), "scans", "20"),
    );
    let rec = simulate(dir.path(), &scenario, 1, "obem");
    let text = std::fs::read_to_string(rec.join("estimate.toml")).unwrap();
    for bad in ["0.5", "-1e-4", "nan"] {
        let cfg = rec.join("bad.toml");
        std::fs::write(&cfg, format!("gate = {bad}\n{text}")).unwrap();
        let e = refused(&cfg, &dir.path().join("out"));
        assert!(
            e.contains("bad.toml:1") && e.contains("gate") && e.contains("(0, 0.05]"),
            "{e}"
        );
    }
}
