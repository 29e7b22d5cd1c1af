//! `estimate --compare`: the recommended model on recordings whose truth is known, over seeds.

mod common;

use common::*;
use std::path::Path;

/// The recommended model and the recommendation's text of `estimate --compare`.
fn recommended(dir: &Path, scenario: &Path, seed: u64) -> (String, String) {
    let rec = simulate(dir, scenario, seed, "merged");
    let res = dir.join(format!("res-{seed}"));
    let out = ok(&[
        "estimate",
        "--config",
        rec.join("estimate.toml").to_str().unwrap(),
        "--out",
        res.to_str().unwrap(),
        "--compare",
    ]);
    let csv = std::fs::read_to_string(res.join("models.csv")).unwrap();
    let chosen: Vec<String> = csv
        .lines()
        .skip(1)
        .filter(|l| l.split(',').nth(9) == Some("1"))
        .map(|l| l.split(',').next().unwrap().to_string())
        .collect();
    assert_eq!(chosen.len(), 1, "{csv}");
    let why = out
        .lines()
        .find(|l| l.starts_with("recommended: "))
        .unwrap_or_else(|| panic!("no recommendation:\n{out}"))
        .to_string();
    assert!(
        why.starts_with(&format!("recommended: {}:", chosen[0])),
        "{why}"
    );
    (chosen[0].clone(), why)
}

fn flat(text: &str) -> String {
    set(&set(text, "pitch_deg", "0.0"), "roll_deg", "0.0")
}

#[test]
fn pitch_and_roll_are_recommended_where_the_data_show_them() {
    // 0.5 arc-minute angle noise: 1° of pitch and roll are plain in the residuals.
    let dir = tempfile::tempdir().unwrap();
    let arcmin = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/paper-2013-arcmin.toml"
    ))
    .unwrap();
    let with = write(dir.path(), "with.toml", &arcmin);
    let without = write(dir.path(), "without.toml", &flat(&arcmin));
    for seed in 1..=3 {
        let (m, why) = recommended(&dir.path().join("with"), &with, seed);
        assert_eq!(m, "merged", "seed {seed}: {why}");
        let (m, why) = recommended(&dir.path().join("without"), &without, seed);
        assert_eq!(m, "obem", "seed {seed}: {why}");
        assert!(why.contains("do not pay for themselves"), "{why}");
    }
}

#[test]
fn where_the_data_cannot_tell_the_recommendation_says_so() {
    // 0.5° angle noise (paper-2013): 1° of pitch and roll (and range gains of 0.01) change
    // the misfit by what chance does; a simpler model is recommended, with the caution that
    // names the richer one the data cannot rule out.
    let dir = tempfile::tempdir().unwrap();
    let paper = write(dir.path(), "paper.toml", &paper_scenario());
    for seed in 1..=2 {
        let (m, why) = recommended(&dir.path().join("paper"), &paper, seed);
        assert!(m == "obem" || m == "offsets", "seed {seed}: {why}");
        assert!(why.contains("the data cannot tell whether"), "{why}");
    }
}

#[test]
fn with_every_plot_at_its_own_time_the_clock_offsets_are_candidates_too() {
    // Radars that do not scan together (async-three-targets: three targets, detection
    // probability 0.7) with 0.05° angle noise: radar 2's clock 0.8 s ahead and 1° of pitch and
    // roll show in the residuals; with neither, OBEM is enough.
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/async-three-targets.toml"
    ))
    .unwrap();
    let precise = set(
        &set(&text, "sigma_azimuth", "0.05"),
        "sigma_elevation",
        "0.05",
    );
    // Radar 2's section is the file's last.
    let late = write(
        dir.path(),
        "late.toml",
        &format!("{precise}\nclock_offset_s = 0.8\n"),
    );
    let plain = write(dir.path(), "plain.toml", &flat(&precise));
    for seed in 1..=2 {
        let (m, why) = recommended(&dir.path().join("late"), &late, seed);
        assert_eq!(m, "merged+clocks", "seed {seed}: {why}");
        let (m, why) = recommended(&dir.path().join("plain"), &plain, seed);
        assert_eq!(m, "obem", "seed {seed}: {why}");
    }
    let csv = std::fs::read_to_string(dir.path().join("late/res-1/models.csv")).unwrap();
    let names: Vec<&str> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap())
        .collect();
    assert_eq!(
        names,
        [
            "offsets",
            "offsets+clocks",
            "obem",
            "obem+clocks",
            "merged",
            "merged+clocks",
            "aam",
            "aam+clocks"
        ]
    );
}
