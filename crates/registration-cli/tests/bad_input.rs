//! Bad input: a clear error naming the file and line (and column or key), exit code 2, and no
//! output at all (the output folder is not created, no temporary folder is left behind).

mod common;
use common::*;
use std::path::{Path, PathBuf};

/// A small valid recording (30 scans of the paper's scenario), made once per test.
fn recording(dir: &Path) -> PathBuf {
    let text = set(&paper_scenario(), "scans", "30");
    let scenario = write(dir, "small.toml", &text);
    let rec = dir.join("rec");
    ok(&[
        "simulate",
        "--scenario",
        scenario.to_str().unwrap(),
        "--out",
        rec.to_str().unwrap(),
    ]);
    rec
}

fn read(rec: &Path, name: &str) -> Vec<String> {
    std::fs::read_to_string(rec.join(name))
        .unwrap()
        .lines()
        .map(String::from)
        .collect()
}

fn put(rec: &Path, name: &str, lines: &[String]) {
    std::fs::write(rec.join(name), lines.join("\n") + "\n").unwrap();
}

/// Replaces field `col` of data line `line` (1-based file line) of a CSV file.
fn set_field(rec: &Path, name: &str, line: usize, col: usize, value: &str) {
    let mut l = read(rec, name);
    let mut f: Vec<String> = l[line - 1].split(',').map(String::from).collect();
    f[col] = value.to_string();
    l[line - 1] = f.join(",");
    put(rec, name, &l);
}

/// Runs `estimate` and `observability` on the (broken) recording and checks the failure.
fn assert_refused(dir: &Path, rec: &Path, expect: &[&str]) {
    let out = dir.join("result");
    let config = rec.join("estimate.toml");
    let o = run_estimate(&config, &out);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "stderr: {err}");
    for e in expect {
        assert!(err.contains(e), "expected `{e}` in stderr:\n{err}");
    }
    assert!(err.contains("error: "), "{err}");
    assert!(!out.exists(), "the output folder was created");
    let leftovers: Vec<String> = listing(dir)
        .into_iter()
        .filter(|n| n.starts_with(".result"))
        .collect();
    assert!(
        leftovers.is_empty(),
        "temporary folders left: {leftovers:?}"
    );
    assert!(o.stdout.is_empty(), "estimate printed results");
    // The same input through `observability`.
    let o = run(&["observability", "--config", config.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "observability: {}", stderr(&o));
    assert!(stderr(&o).contains(expect[0]), "{}", stderr(&o));
}

fn case(expect: &[&str], breaks: impl FnOnce(&Path)) {
    let dir = tempfile::tempdir().unwrap();
    let rec = recording(dir.path());
    breaks(&rec);
    assert_refused(dir.path(), &rec, expect);
}

fn f(rec: &Path, name: &str) -> String {
    rec.join(name).display().to_string()
}

#[test]
fn missing_header() {
    let dir = tempfile::tempdir().unwrap();
    let rec = recording(dir.path());
    let mut l = read(&rec, "radar1_plots.csv");
    l.remove(0);
    put(&rec, "radar1_plots.csv", &l);
    let file = f(&rec, "radar1_plots.csv");
    assert_refused(
        dir.path(),
        &rec,
        &[&format!("{file}:1:"), "must be a header", "looks like data"],
    );
}

#[test]
fn misnamed_header() {
    case(
        &["ship2_nav.csv:1:", "missing column `lon_deg`", "longitude"],
        |rec| {
            let mut l = read(rec, "ship2_nav.csv");
            l[0] = "time_s,lat_deg,longitude,height_m".into();
            put(rec, "ship2_nav.csv", &l);
        },
    );
}

#[test]
fn non_numeric_value() {
    case(
        &[
            "radar1_plots.csv:6: column `azimuth_deg`",
            "`12,5` is not a number",
        ],
        |rec| set_field(rec, "radar1_plots.csv", 6, 2, "\"12,5\""),
    );
}

#[test]
fn non_finite_value() {
    case(
        &[
            "ship2_nav.csv:9: column `height_m`",
            "`inf` is not a finite number",
        ],
        |rec| set_field(rec, "ship2_nav.csv", 9, 3, "inf"),
    );
}

#[test]
fn nan_value() {
    case(
        &[
            "radar2_plots.csv:3: column `range_m`",
            "`NaN` is not a finite number",
        ],
        |rec| set_field(rec, "radar2_plots.csv", 3, 1, "NaN"),
    );
}

#[test]
fn times_not_increasing() {
    case(
        &[
            "radar2_plots.csv:12: column `time_s`",
            "increase strictly",
            "line 11",
        ],
        |rec| set_field(rec, "radar2_plots.csv", 12, 0, "40"),
    );
}

#[test]
fn navigation_times_not_increasing() {
    case(
        &["ship1_nav.csv:20: column `time_s`", "increase strictly"],
        |rec| set_field(rec, "ship1_nav.csv", 20, 0, "5"),
    );
}

#[test]
fn latitude_outside_90() {
    case(
        &[
            "ship1_nav.csv:4: column `lat_deg`",
            "latitude must be within [-90, 90]",
        ],
        |rec| set_field(rec, "ship1_nav.csv", 4, 1, "90.5"),
    );
}

#[test]
fn negative_range() {
    case(
        &[
            "radar1_plots.csv:31: column `range_m`",
            "range must be > 0 m",
        ],
        // The last data line: caught by the validation pass, before any estimation.
        |rec| set_field(rec, "radar1_plots.csv", 31, 1, "-10"),
    );
}

#[test]
fn elevation_outside_90() {
    case(
        &["radar2_plots.csv:2: column `elevation_deg`", "[-90, 90]"],
        |rec| set_field(rec, "radar2_plots.csv", 2, 3, "-91"),
    );
}

#[test]
fn navigation_does_not_cover_the_plots() {
    case(
        &[
            "radar1_plots.csv:30: column `time_s`",
            "after the last navigation fix",
            "ship1_nav.csv, line 29",
            "navigation must cover every plot time",
        ],
        |rec| {
            let mut l = read(rec, "ship1_nav.csv");
            l.truncate(l.len() - 2);
            put(rec, "ship1_nav.csv", &l);
        },
    );
}

#[test]
fn navigation_starts_too_late() {
    case(
        &[
            "radar2_plots.csv:2: column `time_s`",
            "before the first navigation fix",
        ],
        |rec| {
            let mut l = read(rec, "ship2_nav.csv");
            l.remove(1);
            put(rec, "ship2_nav.csv", &l);
        },
    );
}

#[test]
fn no_pairs_within_the_tolerance() {
    case(
        &[
            "estimate.toml:6:23: key `pairing_tolerance_s`",
            "no plot pairs within 1.25 s",
        ],
        |rec| {
            // Radar 2's clock 2 s late (its last plot dropped, so that navigation still covers it).
            let l = read(rec, "radar2_plots.csv");
            let mut shifted = vec![l[0].clone()];
            for row in &l[1..l.len() - 1] {
                let mut f: Vec<String> = row.split(',').map(String::from).collect();
                f[0] = (f[0].parse::<f64>().unwrap() + 2.0).to_string();
                shifted.push(f.join(","));
            }
            put(rec, "radar2_plots.csv", &shifted);
        },
    );
}

#[test]
fn empty_file() {
    case(&["radar2_plots.csv:1:", "the file is empty"], |rec| {
        std::fs::write(rec.join("radar2_plots.csv"), "").unwrap()
    });
}

#[test]
fn header_without_data() {
    case(&["ship1_nav.csv:2:", "no data rows"], |rec| {
        std::fs::write(
            rec.join("ship1_nav.csv"),
            "time_s,lat_deg,lon_deg,height_m\n",
        )
        .unwrap()
    });
}

#[test]
fn wrong_number_of_fields() {
    case(
        &["radar1_plots.csv:8:", "3 fields, but the header has 4"],
        |rec| {
            let mut l = read(rec, "radar1_plots.csv");
            l[7] = "35,1000,20".into();
            put(rec, "radar1_plots.csv", &l);
        },
    );
}

#[test]
fn unknown_config_key() {
    case(
        &["estimate.toml:14:1", "unknown field `sigma_range`"],
        |rec| {
            let text = std::fs::read_to_string(rec.join("estimate.toml")).unwrap();
            let text = text.replacen("sigma_range_m", "sigma_range", 1);
            std::fs::write(rec.join("estimate.toml"), text).unwrap();
        },
    );
}

#[test]
fn unknown_top_level_config_key() {
    case(&["estimate.toml:7:1", "unknown field `tolerance`"], |rec| {
        let text = std::fs::read_to_string(rec.join("estimate.toml")).unwrap();
        let text = text.replacen("prior_range_m", "tolerance", 1);
        std::fs::write(rec.join("estimate.toml"), text).unwrap();
    });
}

#[test]
fn bad_config_values() {
    case(
        &[
            "estimate.toml:4:",
            "key `model`",
            "`yaw_3_deg` names radar 3, but the configuration has 2 radars",
        ],
        |rec| {
            let text = std::fs::read_to_string(rec.join("estimate.toml")).unwrap();
            let text = text.replacen(
                "model = \"obem\"",
                "model = [\"range_offset_1_m\", \"yaw_3_deg\"]",
                1,
            );
            std::fs::write(rec.join("estimate.toml"), text).unwrap();
        },
    );
    case(
        &[
            "estimate.toml:22:",
            "key `radar2.sigma_azimuth_deg`",
            "must be finite and > 0",
        ],
        |rec| {
            let text = std::fs::read_to_string(rec.join("estimate.toml")).unwrap();
            let at = text.find("[radar2]").unwrap();
            let (a, b) = text.split_at(at);
            let b = b.replacen("sigma_azimuth_deg = 0.5", "sigma_azimuth_deg = -0.5", 1);
            std::fs::write(rec.join("estimate.toml"), format!("{a}{b}")).unwrap();
        },
    );
}

#[test]
fn missing_file() {
    case(&["radar2_plots.csv: cannot open the file"], |rec| {
        std::fs::remove_file(rec.join("radar2_plots.csv")).unwrap()
    });
}

#[test]
fn bad_scenario_and_foreign_output_folder() {
    let dir = tempfile::tempdir().unwrap();
    let text = set(&paper_scenario(), "sigma_range_m", "-1.0");
    let scenario = write(dir.path(), "bad.toml", &text);
    let out = dir.path().join("rec");
    let o = run(&[
        "simulate",
        "--scenario",
        scenario.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let line = 1 + text
        .lines()
        .position(|l| l.starts_with("sigma_range_m"))
        .unwrap();
    assert!(
        stderr(&o).contains(&format!(
            "bad.toml:{line}:1: key `ships[0].radar.sigma_range_m`"
        )),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());

    // An output folder holding someone else's files is refused, and left alone.
    let rec = recording(dir.path());
    let mine = dir.path().join("mine");
    std::fs::create_dir(&mine).unwrap();
    std::fs::write(mine.join("notes.txt"), "keep me").unwrap();
    let o = run(&[
        "estimate",
        "--config",
        rec.join("estimate.toml").to_str().unwrap(),
        "--out",
        mine.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("`notes.txt`"), "{}", stderr(&o));
    assert_eq!(listing(&mine), ["notes.txt"]);
}

#[test]
fn bad_estimator_choices() {
    case(
        &[
            "estimate.toml:5:",
            "key `estimator`",
            "unknown estimator `kf`: use one of \"kalman\", \"ukf\", \"srukf\", \"ml\", \"map\"",
        ],
        |rec| {
            let text = std::fs::read_to_string(rec.join("estimate.toml")).unwrap();
            let text = text.replacen("estimator = \"map\"", "estimator = \"kf\"", 1);
            std::fs::write(rec.join("estimate.toml"), text).unwrap();
        },
    );
    case(
        &[
            "key `estimator`",
            "linearisation applies to estimator = \"kalman\" only, not to \"map\"",
        ],
        |rec| {
            let text = std::fs::read_to_string(rec.join("estimate.toml")).unwrap();
            let text = text.replacen(
                "estimator = \"map\"",
                "estimator = \"map\"\nlinearisation = \"iterated\"",
                1,
            );
            std::fs::write(rec.join("estimate.toml"), text).unwrap();
        },
    );
}
