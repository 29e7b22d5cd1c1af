//! Recordings as loggers write them: ISO 8601 UTC times, ranges in km, a track id column, a
//! quality column to filter on, a radar whose clock is 1.7 s late, read through the
//! configuration's column maps without a converter; and unit mistakes warned about.

mod common;

use common::*;
use std::path::Path;

/// Writes radar `k`'s plots as a logger would: ISO times shifted by `−late_s` (a clock that
/// is late), range in km, a track id (the simulator's, else 5), and a bad row (quality `BAD`)
/// after every tenth.
fn logger_plots(from: &Path, to: &Path, header: &str, late_s: f64) {
    let mut text = format!("{header}\n");
    for (i, r) in rows(from).iter().enumerate() {
        let t = iso(r[0] - late_s);
        // The simulator's track (several targets), or 5.
        let track = r.get(4).map_or(5, |k| *k as u32);
        text += &format!("{t},{},{},{},{track},OK\n", r[1] / 1000.0, r[2], r[3]);
        if i % 10 == 0 {
            text += &format!("{t},0.001,400,99,{track},BAD\n");
        }
    }
    std::fs::write(to, text).unwrap();
}

fn logger_navigation(from: &Path, to: &Path) {
    let mut text = "time_utc,lat_deg,lon_deg,height_m\n".to_string();
    for r in rows(from) {
        text += &format!("{},{},{},{}\n", iso(r[0]), r[1], r[2], r[3]);
    }
    std::fs::write(to, text).unwrap();
}

#[test]
fn a_logger_recording_needs_no_converter() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = write(dir.path(), "paper.toml", &paper_scenario());
    let rec = simulate(dir.path(), &scenario, 2, "obem");
    let clean = dir.path().join("clean");
    estimate(&rec.join("estimate.toml"), &clean);

    // Radar 1 with unit-suffixed headers, radar 2 with a column map and a late clock.
    logger_plots(
        &rec.join("radar1_plots.csv"),
        &rec.join("r1.log.csv"),
        "time_utc,range_km,azimuth_deg,elevation_deg,track_id,quality",
        0.0,
    );
    logger_plots(
        &rec.join("radar2_plots.csv"),
        &rec.join("r2.log.csv"),
        "stamp,rng,az,el,tid,quality",
        1.7,
    );
    for k in [1, 2] {
        logger_navigation(
            &rec.join(format!("ship{k}_nav.csv")),
            &rec.join(format!("ship{k}.log.csv")),
        );
    }
    let cfg = std::fs::read_to_string(rec.join("estimate.toml"))
        .unwrap()
        .replace("\"radar1_plots.csv\"", "\"r1.log.csv\"\nfilter = { quality = \"OK\" }")
        .replace(
            "\"radar2_plots.csv\"",
            "\"r2.log.csv\"\nfilter = { quality = \"OK\" }\n\
             columns = { time = \"stamp\", range = \"rng\", azimuth = \"az\", elevation = \"el\", track = \"tid\" }\n\
             units = { time = \"iso8601\", range = \"km\", angles = \"deg\" }\n\
             clock_offset_s = -1.7",
        )
        .replace("ship1_nav.csv", "ship1.log.csv")
        .replace("ship2_nav.csv", "ship2.log.csv");
    let logger = write(&rec, "logger.toml", &cfg);
    let res = dir.path().join("logger");
    let o = run_estimate(&logger, &res);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stderr(&o).contains("warning"), "{}", stderr(&o));
    let b = toml_file(&res.join("biases.toml"));
    assert_eq!(b["pairs_used"].as_integer(), Some(200));
    for ((k, v, s), (k0, v0, s0)) in estimates(&res).iter().zip(&estimates(&clean)) {
        assert_eq!(k, k0);
        assert!(
            (v - v0).abs() < 1e-4 * s0 && (s / s0 - 1.0).abs() < 1e-6,
            "{k}: {v} ± {s} against {v0} ± {s0}"
        );
    }

    // ISO times: the figure's time axis is UTC, ticks at times of day; seconds without them.
    let svg = std::fs::read_to_string(res.join("estimates.svg")).unwrap();
    assert!(
        svg.contains("time (UTC), 2026-12-15") && svg.contains("08:05:00"),
        "no UTC axis"
    );
    let plain = std::fs::read_to_string(clean.join("estimates.svg")).unwrap();
    assert!(plain.contains("time since the first plot (s)") && !plain.contains("UTC"));
    // And the rectified plots carry the time as ISO 8601 UTC too (radar 2's corrected by its
    // clock offset, as time_s is).
    for k in [1, 2] {
        let text = std::fs::read_to_string(res.join(format!("rectified_radar{k}.csv"))).unwrap();
        let mut lines = text.lines();
        assert!(lines.next().unwrap().ends_with(",centre_up_m,time_utc"));
        for l in lines {
            let (t, iso) = (l.split(',').next().unwrap(), l.rsplit(',').next().unwrap());
            let t: f64 = t.parse().unwrap();
            let back = registration_recording::csvio::parse_iso8601(iso).unwrap();
            assert!((back - t).abs() < 1e-6, "{l}");
        }
    }
    let plain = std::fs::read_to_string(clean.join("rectified_radar1.csv")).unwrap();
    assert!(plain.lines().next().unwrap().ends_with(",centre_up_m"));

    // Without the clock offset radar 2's first plot is 1.7 s before its ship's first fix
    // (2026-12-15T08:00:00Z is 1797321600 Unix seconds).
    let no_offset = write(
        &rec,
        "no-offset.toml",
        &cfg.replace("clock_offset_s = -1.7", ""),
    );
    let o = run_estimate(&no_offset, &dir.path().join("x"));
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains(
            "r2.log.csv:2: column `stamp`: time 1797321598.3 s is before the first navigation fix"
        ),
        "{}",
        stderr(&o)
    );
}

#[test]
fn kilometres_under_a_metre_header_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = write(dir.path(), "paper.toml", &paper_scenario());
    let rec = simulate(dir.path(), &scenario, 1, "obem");
    let plots = rec.join("radar1_plots.csv");
    let mut text = "time_s,range_m,azimuth_deg,elevation_deg\n".to_string();
    for r in rows(&plots) {
        text += &format!("{},{},{},{}\n", r[0], r[1] / 1000.0, r[2], r[3]);
    }
    std::fs::write(&plots, text).unwrap();
    let o = run_estimate(&rec.join("estimate.toml"), &dir.path().join("res"));
    let err = stderr(&o);
    assert!(
        err.contains("warning: ")
            && err.contains("radar1_plots.csv: the median range is")
            && err.contains("are the ranges in kilometres"),
        "{err}"
    );
}

#[test]
fn bad_column_maps_are_refused_at_their_keys() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = write(
        dir.path(),
        "paper.toml",
        &set(&paper_scenario(), "scans", "20"),
    );
    let rec = simulate(dir.path(), &scenario, 1, "obem");
    let text = std::fs::read_to_string(rec.join("estimate.toml")).unwrap();
    for (add, what) in [
        (
            "units = { range = \"ft\" }",
            "unknown unit `ft` for range: use \"m\", \"km\", \"nmi\"",
        ),
        ("columns = { speed = \"v\" }", "unknown quantity `speed`"),
        (
            "columns = { range = \"rng\" }",
            "missing column `rng` (columns.range",
        ),
        (
            "clock_offset_s = nan",
            "a clock offset must be a finite number",
        ),
        // The old key, a correction of the opposite sign: refused with the new key's value.
        (
            "time_offset_s = 1.7",
            "is now clock_offset_s, the radar's clock minus true time, with the opposite sign \
             (the sign of every bias): write clock_offset_s = -1.7",
        ),
        (
            "navigation_units = { height = \"km\" }",
            "unknown unit `km` for height",
        ),
    ] {
        let cfg = write(
            &rec,
            "bad.toml",
            &text.replacen(
                "\"radar1_plots.csv\"",
                &format!("\"radar1_plots.csv\"\n{add}"),
                1,
            ),
        );
        let e = refused(&cfg, &dir.path().join("out"));
        assert!(e.contains(what), "{add}: {e}");
    }
}

#[test]
fn nmea_navigation_at_one_hertz() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = write(dir.path(), "paper.toml", &paper_scenario());
    let rec = simulate(dir.path(), &scenario, 4, "obem");
    // Plots with Unix times (2026-12-15T08:00:00Z + t).
    for k in [1, 2] {
        let mut text = "time_unix_s,range_m,azimuth_deg,elevation_deg\n".to_string();
        for r in rows(&rec.join(format!("radar{k}_plots.csv"))) {
            text += &format!("{},{},{},{}\n", 1_797_321_600.0 + r[0], r[1], r[2], r[3]);
        }
        std::fs::write(rec.join(format!("r{k}.csv")), text).unwrap();
    }
    // Navigation at 1 Hz (linear between the simulated 5 s fixes), as NMEA GGA + RMC with a
    // geoid separation of −8.5 m, and the same fixes as CSV.
    for k in [1, 2] {
        let fixes = rows(&rec.join(format!("ship{k}_nav.csv")));
        let (nmea, csv) = nmea_1hz_and_csv(&fixes);
        std::fs::write(rec.join(format!("ship{k}.nmea")), nmea).unwrap();
        std::fs::write(rec.join(format!("ship{k}_1hz.csv")), csv).unwrap();
    }
    let base = std::fs::read_to_string(rec.join("estimate.toml"))
        .unwrap()
        .replace("radar1_plots.csv", "r1.csv")
        .replace("radar2_plots.csv", "r2.csv");
    let mut results = Vec::new();
    for (name, nav) in [("nmea", ".nmea"), ("csv", "_1hz.csv")] {
        let cfg = base
            .replace("ship1_nav.csv", &format!("ship1{nav}"))
            .replace("ship2_nav.csv", &format!("ship2{nav}"));
        let cfg = write(&rec, &format!("{name}.toml"), &cfg);
        let res = dir.path().join(name);
        let o = run_estimate(&cfg, &res);
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        results.push(estimates(&res));
    }
    for ((k, v, s), (_, v0, _)) in results[0].iter().zip(&results[1]) {
        assert!((v - v0).abs() < 1e-6 * s, "{k}: NMEA {v}, CSV {v0} (σ {s})");
    }
    // And the simulated recording itself (5 s fixes, seconds from 0): the same biases, to the
    // interpolation and the rounding of the NMEA text.
    let clean = dir.path().join("clean");
    estimate(&rec.join("estimate.toml"), &clean);
    for ((k, v, _), (_, v0, s0)) in results[0].iter().zip(&estimates(&clean)) {
        assert!(
            (v - v0).abs() < 0.01 * s0,
            "{k}: NMEA {v}, simulated {v0} (σ {s0})"
        );
    }
}

/// Radars that do not scan together (async-three-targets: three targets, detection probability
/// 0.7), radar 2's clock 1.7 s late, as loggers write them (ISO UTC times, `range_km`,
/// `track_id`, a quality column, NMEA at 1 Hz with a geoid separation): `init` chooses `timing =
/// "own"`; with the documented edits (the filter, the model, the targets' process noise and
/// `clock_offsets = true`) `time_offset_2_s` comes out within 3σ of −1.7 s (the clock's bias:
/// plot time = true time + offset) and the biases within theirs.
#[test]
fn a_late_clock_is_estimated_from_logger_files() {
    let dir = tempfile::tempdir().unwrap();
    let scenarios = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios");
    let text = std::fs::read_to_string(scenarios.join("async-three-targets.toml")).unwrap();
    // Radar 2's section is the file's last.
    let scenario = write(
        dir.path(),
        "late.toml",
        &format!("{text}\nclock_offset_s = -1.7\n"),
    );
    let mut all = Vec::new();
    for seed in 1..=3 {
        let rec = simulate(dir.path(), &scenario, seed, "merged");
        for k in [1, 2] {
            logger_plots(
                &rec.join(format!("radar{k}_plots.csv")),
                &rec.join(format!("r{k}.log.csv")),
                "time_utc,range_km,azimuth_deg,elevation_deg,track_id,quality",
                0.0,
            );
            let fixes = rows(&rec.join(format!("ship{k}_nav.csv")));
            std::fs::write(rec.join(format!("ship{k}.nmea")), nmea_1hz(&fixes)).unwrap();
        }
        let cfg = rec.join("init.toml");
        let o = run(&[
            "init",
            "--plots",
            rec.join("r1.log.csv").to_str().unwrap(),
            "--plots",
            rec.join("r2.log.csv").to_str().unwrap(),
            "--navigation",
            rec.join("ship1.nmea").to_str().unwrap(),
            "--navigation",
            rec.join("ship2.nmea").to_str().unwrap(),
            "--out",
            cfg.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let out = String::from_utf8_lossy(&o.stdout);
        assert!(
            out.contains("timing = \"own\": the radars' plots are a median"),
            "{out}"
        );
        let text = std::fs::read_to_string(&cfg).unwrap();
        assert!(text.contains("\ntiming = \"own\"\n"), "{text}");
        assert!(!text.contains("\npairing_tolerance_s"), "{text}");
        let edited = text
            .replace(
                "# filter = { quality = \"...\" }",
                "filter = { quality = \"OK\" }",
            )
            .replace("model = \"obem\"", "model = \"merged\"")
            .replace(
                "target_process_noise = [1.0, 1.0, 0.1]",
                "target_process_noise = [4.0, 4.0, 0.04]",
            )
            .replace("# clock_offsets = true", "clock_offsets = true");
        let res = dir.path().join(format!("out-{seed}"));
        let (_, err) = estimate(&write(&rec, "edited.toml", &edited), &res);
        assert!(!err.contains("warning"), "{err}");
        let c = checks(&rec, &res);
        let t = c
            .iter()
            .find(|c| c.key == "time_offset_2_s")
            .expect("clock");
        eprintln!(
            "seed {seed}: time_offset_2_s {:.3} ± {:.3} s (truth {})",
            t.value, t.sigma, t.truth
        );
        assert_eq!(t.truth, -1.7);
        assert!(t.z().abs() <= 3.0, "{t:?}");
        all.extend(c);
    }
    let biases: Vec<&Check> = all.iter().filter(|c| c.key != "time_offset_2_s").collect();
    let within = biases.iter().filter(|c| c.z().abs() <= 3.0).count();
    eprintln!("the biases: {within} of {} within 3σ", biases.len());
    assert!(within + 1 >= biases.len(), "{within} of {}", biases.len());
}
