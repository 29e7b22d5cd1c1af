//! `init`: a configuration inferred from the radars' files, which `estimate` accepts; on a
//! logger recording (ISO times, `range_km`, `track_id`, a quality flag, NMEA navigation at 1 Hz,
//! radar 2's clock 1.7 s late) the estimates equal those of the same data as plain CSV.

mod common;

use common::*;
use registration_recording::csvio::{NavReader, parse_iso8601};
use std::path::{Path, PathBuf};
use std::process::Output;

fn init(args: &[&str]) -> Output {
    let mut all = vec!["init"];
    all.extend_from_slice(args);
    run(&all)
}

fn p(path: &Path) -> &str {
    path.to_str().unwrap()
}

/// `init` with `--plots` and `--navigation` for each radar (in order), then `rest`.
fn init_radars(plots: &[&Path], navigation: &[&Path], rest: &[&str]) -> Output {
    let mut args: Vec<&str> = Vec::new();
    for f in plots {
        args.extend(["--plots", p(f)]);
    }
    for f in navigation {
        args.extend(["--navigation", p(f)]);
    }
    args.extend_from_slice(rest);
    init(&args)
}

/// Asserts that the estimates of two results agree within `rel` relative, and returns the
/// largest relative difference of values and of σ.
fn same_estimates(a: &Path, b: &Path, rel: f64) -> f64 {
    let (ea, eb) = (estimates(a), estimates(b));
    assert_eq!(ea.len(), eb.len());
    let mut worst = 0f64;
    for ((k, v, s), (k0, v0, s0)) in ea.iter().zip(&eb) {
        assert_eq!(k, k0);
        let d = ((v - v0).abs() / v0.abs()).max((s - s0).abs() / s0);
        worst = worst.max(d);
        assert!(d <= rel, "{k}: {v} ± {s} against {v0} ± {s0}");
    }
    worst
}

/// The fixes the tool reads from a navigation file, written as plain CSV (shortest round-trip
/// numbers: the same values again).
fn plain_navigation(from: &Path, to: &Path) {
    let mut r = NavReader::open(from, "nav").unwrap();
    let mut text = "time_s,lat_deg,lon_deg,height_m\n".to_string();
    while let Some(f) = r.next_fix().unwrap() {
        text += &format!("{},{},{},{}\n", f.time_s, f.lat_deg, f.lon_deg, f.height_m);
    }
    std::fs::write(to, text).unwrap();
}

/// Radar `k`'s plots as a logger writes them (ISO times `late_s` early, km, a track id, a
/// quality column with a BAD row after every tenth) at `logger`, and the same kept rows as
/// plain CSV at `plain`, with the times the reader makes of the ISO text plus the offset.
fn logger_and_plain(from: &Path, logger: &Path, plain: &Path, time_header: &str, late_s: f64) {
    let mut log = format!("{time_header},range_km,azimuth_deg,elevation_deg,track_id,quality\n");
    let mut csv = "time_s,range_m,azimuth_deg,elevation_deg\n".to_string();
    for (i, r) in rows(from).iter().enumerate() {
        let t = iso(r[0] - late_s);
        let km = r[1] / 1000.0;
        log += &format!("{t},{km},{},{},5,OK\n", r[2], r[3]);
        // What the reader computes: the ISO time plus the offset, the km text times 1000.
        let time_s = parse_iso8601(&t).unwrap() + late_s;
        let m = format!("{km}").parse::<f64>().unwrap() * 1000.0;
        csv += &format!("{time_s},{m},{},{}\n", r[2], r[3]);
        if i % 10 == 0 {
            log += &format!("{t},0.001,400,99,5,BAD\n");
        }
    }
    std::fs::write(logger, log).unwrap();
    std::fs::write(plain, csv).unwrap();
}

#[test]
fn a_logger_recording_through_init_gives_the_estimates_of_plain_csv() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = write(dir.path(), "paper.toml", &paper_scenario());
    let rec = simulate(dir.path(), &scenario, 2, "obem");
    let logs = dir.path().join("logs");
    std::fs::create_dir(&logs).unwrap();
    for k in [1, 2] {
        // Radar 1's time under a plain `time` header, radar 2's under `time_utc`, 1.7 s late.
        let (header, late) = if k == 1 {
            ("time", 0.0)
        } else {
            ("time_utc", 1.7)
        };
        logger_and_plain(
            &rec.join(format!("radar{k}_plots.csv")),
            &logs.join(format!("r{k}.log.csv")),
            &rec.join(format!("p{k}.csv")),
            header,
            late,
        );
        // The simulated fixes at 5 s, as NMEA at 1 Hz from 2026-12-15T08:00:00Z.
        let fixes: Vec<Vec<f64>> = rows(&rec.join(format!("ship{k}_nav.csv")));
        let nmea = logs.join(format!("ship{k}.nmea"));
        std::fs::write(&nmea, nmea_1hz(&fixes)).unwrap();
        plain_navigation(&nmea, &rec.join(format!("n{k}.csv")));
    }
    let cfg = dir.path().join("logger.toml");
    let o = init_radars(
        &[&logs.join("r1.log.csv"), &logs.join("r2.log.csv")],
        &[&logs.join("ship1.nmea"), &logs.join("ship2.nmea")],
        &[
            "--clock-offset-s",
            "0",
            "--clock-offset-s",
            "-1.7",
            "--out",
            p(&cfg),
        ],
    );
    let (out, err) = (String::from_utf8_lossy(&o.stdout), stderr(&o));
    assert!(o.status.success(), "{err}");
    for what in [
        "time       `time` in iso8601: no unit in the header; its values are ISO 8601",
        "time       `time_utc` in iso8601: the header's unit suffix",
        "range      `range_km` in km: the header's unit suffix",
        "track      `track_id` in id",
        "flag?      `quality`: its name `quality` is a flag's; values \"OK\" (200), \"BAD\" (20)",
        "NMEA 0183 log (sentences GGA 996, RMC 996; 996 fixes, one every 1 s",
    ] {
        assert!(out.contains(what), "{what}:\n{out}");
    }
    assert!(
        err.contains(
            "warning: sigma_range_m, sigma_azimuth_deg, sigma_elevation_deg are placeholders"
        ),
        "{err}"
    );
    // The BAD rows are not filtered until the user says which value is good.
    assert!(
        err.contains("warning: estimate refuses the recording as configured")
            && err.contains("set the filter"),
        "{err}"
    );
    let text = std::fs::read_to_string(&cfg).unwrap();
    for what in [
        "plots = \"logs/r1.log.csv\"",
        "columns = { time = \"time\" }\nunits = { time = \"iso8601\" }",
        "# range: `range_km` in km: the header's unit suffix",
        "clock_offset_s = -1.7  # from --clock-offset-s",
        "navigation = \"logs/ship2.nmea\"",
        "sigma_range_m = 50.0",
    ] {
        assert!(text.contains(what), "{what}:\n{text}");
    }
    // The documented edit: uncomment the filter line and set the good rows' value.
    let commented = "# filter = { quality = \"...\" }";
    assert_eq!(text.matches(commented).count(), 2, "{text}");
    let edited = write(
        dir.path(),
        "logger-edited.toml",
        &text.replace(commented, "filter = { quality = \"OK\" }"),
    );
    let logger = dir.path().join("logger-result");
    let (_, err) = estimate(&edited, &logger);
    assert!(!err.contains("warning: the"), "{err}");

    // The same data as plain CSV, with the simulator's configuration.
    let plain_cfg = std::fs::read_to_string(rec.join("estimate.toml"))
        .unwrap()
        .replace("radar1_plots.csv", "p1.csv")
        .replace("radar2_plots.csv", "p2.csv")
        .replace("ship1_nav.csv", "n1.csv")
        .replace("ship2_nav.csv", "n2.csv");
    let plain = dir.path().join("plain-result");
    estimate(&write(&rec, "plain.toml", &plain_cfg), &plain);
    let b = toml_file(&logger.join("biases.toml"));
    assert_eq!(b["pairs_used"].as_integer(), Some(200));
    let worst = same_estimates(&logger, &plain, 1e-9);
    println!("logger recording against plain CSV: largest relative difference {worst:e}");
    // And without the filter, as init wrote it, estimate refuses the BAD rows (exit 2).
    let e = refused(&cfg, &dir.path().join("unfiltered"));
    assert!(e.contains("r1.log.csv:3"), "{e}");
}

#[test]
fn init_on_a_simulated_recording_gives_the_simulators_estimates() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = write(dir.path(), "paper.toml", &paper_scenario());
    let rec = simulate(dir.path(), &scenario, 3, "obem");
    let cfg = rec.join("init.toml");
    let o = init_radars(
        &[&rec.join("radar1_plots.csv"), &rec.join("radar2_plots.csv")],
        &[&rec.join("ship1_nav.csv"), &rec.join("ship2_nav.csv")],
        &["--out", p(&cfg)],
    );
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        out.contains("estimate reads the recording as configured: 200 + 200 plots, 200 pairs"),
        "{out}"
    );
    let t = toml_file(&cfg);
    assert_eq!(t["model"].as_str(), Some("obem"));
    assert_eq!(t["estimator"].as_str(), Some("map"));
    assert_eq!(t["pairing_tolerance_s"].as_float(), Some(1.25));
    let text = std::fs::read_to_string(&cfg).unwrap();
    assert!(
        text.contains("`estimate --compare` scores them") && text.contains("PLACEHOLDERS"),
        "{text}"
    );
    let (a, b) = (dir.path().join("init"), dir.path().join("sim"));
    estimate(&cfg, &a);
    estimate(&rec.join("estimate.toml"), &b);
    let worst = same_estimates(&a, &b, 1e-9);
    println!("init against the simulator's configuration: largest relative difference {worst:e}");

    // Run from the recording's folder with the default --out, and refused the second time.
    let files = [
        "--plots",
        "radar1_plots.csv",
        "--plots",
        "radar2_plots.csv",
        "--navigation",
        "site:40.0,116.0,10",
        "--navigation",
        "ship2_nav.csv",
    ];
    let in_rec = |extra: &[&str]| {
        std::process::Command::new(BIN)
            .current_dir(&rec)
            .arg("init")
            .args(files)
            .args(extra)
            .output()
            .unwrap()
    };
    std::fs::remove_file(rec.join("estimate.toml")).unwrap();
    let o = in_rec(&[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let t = toml_file(&rec.join("estimate.toml"));
    assert_eq!(t["radar1"]["site"]["lat_deg"].as_float(), Some(40.0));
    assert_eq!(t["radar1"]["plots"].as_str(), Some("radar1_plots.csv"));
    let before = std::fs::read(rec.join("estimate.toml")).unwrap();
    let o = in_rec(&[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("the file exists: give --force"),
        "{}",
        stderr(&o)
    );
    assert_eq!(std::fs::read(rec.join("estimate.toml")).unwrap(), before);
    let o = in_rec(&[
        "--force",
        "--clock-offset-s",
        "0",
        "--clock-offset-s",
        "0.5",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let t = toml_file(&rec.join("estimate.toml"));
    assert_eq!(t["radar2"]["clock_offset_s"].as_float(), Some(0.5));
    assert!(
        !listing(&rec).iter().any(|f| f.contains("partial")),
        "{:?}",
        listing(&rec)
    );
}

#[test]
fn bad_inputs_are_refused_and_nothing_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let good = write(
        d,
        "good.csv",
        "time_s,range_m,azimuth_deg,elevation_deg\n0,80000,30,2\n5,80100,30,2\n",
    );
    let nav = write(
        d,
        "nav.csv",
        "time_s,lat_deg,lon_deg,height_m\n0,40,116,10\n5,40,116,10\n",
    );
    let out = d.join("out.toml");
    let g = p(&good).to_string();
    let n = p(&nav).to_string();
    let cases: Vec<(Vec<String>, Vec<&str>)> = vec![
        (
            vec![
                p(&d.join("nope.csv")).into(),
                g.clone(),
                n.clone(),
                n.clone(),
            ],
            vec!["nope.csv: cannot open the file"],
        ),
        (
            vec![p(d).into(), g.clone(), n.clone(), n.clone()],
            vec!["cannot open the file", "folder"],
        ),
        (
            vec![
                p(&write(d, "empty.csv", "")).into(),
                g.clone(),
                n.clone(),
                n.clone(),
            ],
            vec!["empty.csv:1: the file is empty"],
        ),
        (
            vec![
                p(&write(d, "data.csv", "0,80000,30,2\n5,80000,30,2\n")).into(),
                g.clone(),
                n.clone(),
                n.clone(),
            ],
            vec!["data.csv:1: the first row `0,80000,30,2` looks like data"],
        ),
        (
            vec![
                p(&write(
                    d,
                    "cols.csv",
                    "time_s,foo,azimuth_deg,elevation_deg\n0,1,2,3\n",
                ))
                .into(),
                g.clone(),
                n.clone(),
                n.clone(),
            ],
            vec![
                "cols.csv:1: no column gives the range among the columns found (`time_s`, `foo`, `azimuth_deg`, `elevation_deg`)",
                "accepted names: `range_m`, `range_km`, `range_nmi`",
            ],
        ),
        (
            vec![
                g.clone(),
                g.clone(),
                n.clone(),
                p(&write(d, "nav2.csv", "time_s,lat_deg,lon_deg\n0,40,116\n")).into(),
            ],
            vec![
                "nav2.csv:1: no column gives the height",
                "`height_m`, `height_ft`",
            ],
        ),
        (
            vec![g.clone(), g.clone(), n.clone(), "site:40,116".into()],
            vec![
                "--navigation: `site:40,116`: 2 numbers, not 3",
                "site:LAT,LON,H",
            ],
        ),
        (
            vec![g.clone(), g.clone(), n.clone(), "site:91,116,0".into()],
            vec!["not a site"],
        ),
    ];
    for (files, whats) in cases {
        let args = [
            "--plots",
            &files[0],
            "--plots",
            &files[1],
            "--navigation",
            &files[2],
            "--navigation",
            &files[3],
            "--out",
            p(&out),
        ];
        let o = init(&args);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{files:?}: {e}");
        for w in whats {
            assert!(e.contains(w), "{w}:\n{e}");
        }
        assert!(!out.exists(), "{files:?}: the output was written");
    }
    // Counts that differ.
    let o = init(&[
        "--plots",
        &g,
        "--plots",
        &g,
        "--navigation",
        &n,
        "--out",
        p(&out),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("2 --plots but 1 --navigation: give one --navigation"),
        "{}",
        stderr(&o)
    );
    let o = init(&["--plots", &g, "--navigation", &n, "--out", p(&out)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("two or more radars"), "{}", stderr(&o));
    let o = init(&[
        "--plots",
        &g,
        "--plots",
        &g,
        "--navigation",
        &n,
        "--navigation",
        &n,
        "--clock-offset-s",
        "1",
        "--out",
        p(&out),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("2 --plots but 1 --clock-offset-s"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());
    let files: Vec<PathBuf> = std::fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert!(!files.iter().any(|f| p(f).contains("partial")), "{files:?}");
}

#[test]
fn kilometres_under_a_metre_header_are_named_and_a_bare_range_in_km_is_read_so() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = write(dir.path(), "paper.toml", &paper_scenario());
    let rec = simulate(dir.path(), &scenario, 1, "obem");
    let mut wrong = "time_s,range_m,azimuth_deg,elevation_deg\n".to_string();
    let mut bare = "time_s,range,azimuth_deg,elevation_deg\n".to_string();
    for r in rows(&rec.join("radar1_plots.csv")) {
        wrong += &format!("{},{},{},{}\n", r[0], r[1] / 1000.0, r[2], r[3]);
        bare += &format!("{},{},{},{}\n", r[0], r[1] / 1000.0, r[2], r[3]);
    }
    let args = |plots: &Path, out: &Path| -> Vec<String> {
        [
            "--plots",
            p(plots),
            "--plots",
            p(&rec.join("radar2_plots.csv")),
            "--navigation",
            p(&rec.join("ship1_nav.csv")),
            "--navigation",
            p(&rec.join("ship2_nav.csv")),
            "--out",
            p(out),
        ]
        .map(String::from)
        .to_vec()
    };
    let a = args(&write(&rec, "wrong.csv", &wrong), &rec.join("wrong.toml"));
    let o = init(&a.iter().map(String::as_str).collect::<Vec<_>>());
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("warning: ")
            && err.contains("wrong.csv: the median range is")
            && err.contains("are the ranges in kilometres"),
        "{err}"
    );
    let a = args(&write(&rec, "bare.csv", &bare), &rec.join("bare.toml"));
    let o = init(&a.iter().map(String::as_str).collect::<Vec<_>>());
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        out.contains("range      `range` in km: no unit in the header; its median")
            && out.contains("would be implausibly close in metres"),
        "{out}"
    );
    assert!(!stderr(&o).contains("kilometres"), "{}", stderr(&o));
    let text = std::fs::read_to_string(rec.join("bare.toml")).unwrap();
    assert!(
        text.contains("columns = { range = \"range\" }\nunits = { range = \"km\" }"),
        "{text}"
    );
    // Read as km, the estimates are those of the simulated metres (to the km text's rounding).
    let (x, y) = (dir.path().join("bare"), dir.path().join("sim"));
    estimate(&rec.join("bare.toml"), &x);
    estimate(&rec.join("estimate.toml"), &y);
    same_estimates(&x, &y, 1e-6);
}
