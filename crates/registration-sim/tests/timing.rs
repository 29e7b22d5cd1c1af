//! Recordings with real timing (`registration_sim::record`): each radar's own scan times, missed
//! detections, clock offsets, several targets; with the defaults, the study's recording.

mod common;

use common::{paper, scenario};
use nalgebra::Vector3;
use registration_frames::{EnuFrame, Geodetic};
use registration_sim::{Recording, Scenario, Study, record};

/// The scenario with radar `i`'s timing keys set (`None` leaves a key absent).
fn timed(
    mut sc: Scenario,
    i: usize,
    period_s: Option<f64>,
    first_scan_s: Option<f64>,
    detection_probability: Option<f64>,
    clock_offset_s: Option<f64>,
) -> Scenario {
    let r = &mut sc.ships[i].radar;
    r.period_s = period_s;
    r.first_scan_s = first_scan_s;
    r.detection_probability = detection_probability;
    r.clock_offset_s = clock_offset_s;
    sc
}

/// `Study::recording` (the engine's synchronous path, which knows nothing of the timing keys)
/// against `record`: the same plots, bit for bit, in the same order, at the scans' times, and
/// the same navigation.
fn assert_same_as_study(sc: &Scenario, run: usize) {
    let study = Study::new(sc.clone()).unwrap();
    let scans = study.recording(run).unwrap();
    let rec = record(sc, run).unwrap();
    let n = sc.ships.len();
    for i in 0..n {
        let mut expected = Vec::new();
        for s in &scans {
            for (track, row) in s.measurements.iter().enumerate() {
                if let Some(m) = row[i] {
                    expected.push((
                        s.scan as f64 * sc.period_s,
                        track,
                        m,
                        s.target_enu_m[track][i],
                    ));
                }
            }
        }
        let got: Vec<_> = rec.plots[i]
            .iter()
            .map(|p| (p.time_s, p.track, p.measurement, p.target_enu_m))
            .collect();
        assert_eq!(got, expected, "radar {}", i + 1);
        let nav: Vec<(f64, Geodetic)> = scans
            .iter()
            .map(|s| (s.scan as f64 * sc.period_s, s.ships[i]))
            .collect();
        let got: Vec<(f64, Geodetic)> = rec.navigation[i]
            .iter()
            .map(|f| (f.time_s, f.position))
            .collect();
        assert_eq!(got, nav, "ship {}", i + 1);
    }
}

#[test]
fn with_the_defaults_the_recording_is_the_studys() {
    let paper = paper();
    assert_same_as_study(&paper, 0);
    assert_same_as_study(&paper, 7);
    // Given explicitly, the defaults change nothing either.
    let mut explicit = paper.clone();
    for i in 0..2 {
        explicit = timed(
            explicit,
            i,
            Some(paper.period_s),
            Some(0.0),
            Some(1.0),
            Some(0.0),
        );
    }
    assert_eq!(record(&explicit, 3).unwrap(), record(&paper, 3).unwrap());
    assert_same_as_study(&explicit, 3);
    // Three ships, several targets.
    assert_same_as_study(&scenario("three-ships.toml"), 2);
    let mut two = paper.clone();
    two.targets.push(registration_sim::TargetSpec {
        position_m: [40000.0, -20000.0, 3000.0],
        velocity_mps: [100.0, 120.0, 0.0],
        process_noise_mps2: [1.0, 1.0, 0.1],
    });
    assert_same_as_study(&two, 1);
}

/// The paper's ships with radar 1 every 4 s from 0 s and radar 2 every 6 s from 1.7 s.
fn four_and_six() -> Scenario {
    scenario("async-two-ships.toml")
}

#[test]
fn each_radar_scans_at_its_own_times() {
    let sc = four_and_six();
    let span = sc.span_s();
    assert_eq!(span, 800.0);
    let rec = record(&sc, 0).unwrap();
    for (i, (first, period)) in [(0.0, 4.0), (1.7, 6.0)].into_iter().enumerate() {
        let plots = &rec.plots[i];
        // Every plot is reported (detection probability 1, no plot beyond the zenith).
        assert_eq!(rec.missed[i] + rec.beyond_zenith[i], 0);
        let expected = ((span - first) / period).ceil() as usize;
        assert_eq!(plots.len(), expected, "radar {}", i + 1);
        for (k, p) in plots.iter().enumerate() {
            assert_eq!(p.scan, k);
            assert_eq!(p.true_time_s, first + k as f64 * period);
            assert_eq!(p.time_s, p.true_time_s);
            assert!(p.time_s < span);
        }
    }
    assert_eq!(rec.plots[0].len(), 200);
    assert_eq!(rec.plots[1].len(), 134);
    // The navigation covers every plot: 0 s to 800 s every 4 s (radar 2's last plot is at
    // 799.7 s, after the last scan of the grid, 796 s).
    for nav in &rec.navigation {
        let times: Vec<f64> = nav.iter().map(|f| f.time_s).collect();
        let expected: Vec<f64> = (0..=200).map(|j| j as f64 * 4.0).collect();
        assert_eq!(times, expected);
    }
    // Run-by-run determinism.
    assert_eq!(record(&sc, 0).unwrap(), rec);
    assert_ne!(record(&sc, 1).unwrap().plots, rec.plots);
}

/// With no process noise, ships and targets fly straight: every plot's true target position,
/// between the grid times as well, is the straight track's at the plot's true time.
#[test]
fn positions_between_the_grid_times_are_the_trajectorys() {
    let mut sc = four_and_six();
    for s in &mut sc.ships {
        s.process_noise_mps2 = [0.0; 3];
    }
    let t = sc.target.as_mut().unwrap();
    t.process_noise_mps2 = [0.0; 3];
    let target = *t;
    let rec = record(&sc, 0).unwrap();
    let g = sc.fusion_centre.unwrap();
    let centre = EnuFrame::at(Geodetic::from_degrees(g.lat_deg, g.lon_deg, g.height_m).unwrap());
    let mut worst = 0.0f64;
    for (i, plots) in rec.plots.iter().enumerate() {
        let s = &sc.ships[i];
        let st = s.start;
        let frame =
            EnuFrame::at(Geodetic::from_degrees(st.lat_deg, st.lon_deg, st.height_m).unwrap());
        for p in plots {
            let at =
                |p0: [f64; 3], v: [f64; 3]| Vector3::from(p0) + Vector3::from(v) * p.true_time_s;
            let site = EnuFrame::at(
                frame
                    .point(at(s.position_m, s.velocity_mps))
                    .to_geodetic()
                    .unwrap(),
            );
            let ecef = centre
                .point(at(target.position_m, target.velocity_mps))
                .to_ecef();
            let x = site.point_from_ecef(&ecef).xyz();
            worst = worst.max((x - p.target_enu_m).norm());
        }
    }
    // Metres over 100 km: rounding only.
    assert!(worst < 1e-6, "{worst} m");
}

#[test]
fn missed_detections_are_about_the_probability_and_change_nothing_else() {
    let all = scenario("async-three-targets.toml");
    let mut every = all.clone();
    for s in &mut every.ships {
        s.radar.detection_probability = None;
    }
    let full = record(&every, 0).unwrap();
    let kept = record(&all, 0).unwrap();
    assert_eq!(
        kept,
        record(&all, 0).unwrap(),
        "the same seed, the same plots"
    );
    let mut lower = all.clone();
    for s in &mut lower.ships {
        s.radar.detection_probability = Some(0.4);
    }
    let fewer = record(&lower, 0).unwrap();
    for i in 0..2 {
        let n = full.plots[i].len();
        assert_eq!(full.missed[i], 0);
        assert_eq!(kept.plots[i].len() + kept.missed[i], n);
        let (pd, nf) = (0.7, n as f64);
        let sigma = (nf * pd * (1.0 - pd)).sqrt();
        let k = kept.plots[i].len() as f64;
        assert!(
            (k - nf * pd).abs() < 4.0 * sigma,
            "radar {}: {k} of {n} kept",
            i + 1
        );
        // Every kept plot is the full recording's plot of that scan and track, bit for bit;
        // a lower probability keeps a subset.
        let key = |p: &registration_sim::Plot| (p.scan, p.track);
        for (subset, of) in [(&kept, &full), (&fewer, &kept)] {
            for p in &subset.plots[i] {
                let q = of.plots[i].iter().find(|q| key(q) == key(p)).unwrap();
                assert_eq!(p, q);
            }
        }
        assert!(fewer.plots[i].len() < kept.plots[i].len());
    }
    // The navigation does not depend on the detections.
    assert_eq!(kept.navigation, full.navigation);
}

#[test]
fn several_targets_each_with_its_track() {
    let mut sc = scenario("async-three-targets.toml");
    for s in &mut sc.ships {
        s.radar.detection_probability = None;
    }
    let rec = record(&sc, 0).unwrap();
    for (i, plots) in rec.plots.iter().enumerate() {
        assert_eq!(rec.beyond_zenith[i], 0);
        let scans = plots.len() / 3;
        assert_eq!(plots.len(), 3 * scans);
        // Time by time, the three targets in track order.
        for (j, p) in plots.iter().enumerate() {
            assert_eq!((p.scan, p.track), (j / 3, j % 3), "radar {}", i + 1);
        }
        // Different targets: different ranges at one time.
        for w in plots.chunks(3) {
            assert!(w[0].measurement.range_m() != w[1].measurement.range_m());
            assert!(w[1].measurement.range_m() != w[2].measurement.range_m());
        }
    }
}

#[test]
fn a_clock_offset_shifts_the_times_only() {
    let sc = four_and_six();
    let plain = record(&sc, 2).unwrap();
    for offset in [0.8, -2.5, 250.0] {
        let mut off = sc.clone();
        off.ships[1].radar.clock_offset_s = Some(offset);
        let rec = record(&off, 2).unwrap();
        assert_eq!(rec.plots[0], plain.plots[0]);
        assert_eq!(rec.plots[1].len(), plain.plots[1].len());
        for (p, q) in rec.plots[1].iter().zip(&plain.plots[1]) {
            assert_eq!(p.time_s, q.true_time_s + offset);
            assert_eq!(
                (p.true_time_s, p.measurement, p.target_enu_m, p.site),
                (q.true_time_s, q.measurement, q.target_enu_m, q.site)
            );
        }
        // The navigation (true time) covers every plot time of both clocks.
        for (nav, plots) in rec.navigation.iter().zip(&rec.plots) {
            let (first, last) = (nav[0].time_s, nav[nav.len() - 1].time_s);
            for p in plots {
                assert!(
                    first <= p.time_s.min(p.true_time_s),
                    "{first} > {}",
                    p.time_s
                );
                assert!(last >= p.time_s.max(p.true_time_s), "{last} < {}", p.time_s);
            }
            // On the grid, with the fixes of the recording without the offset where both have one.
            for f in nav {
                assert_eq!(f.time_s / 4.0, (f.time_s / 4.0).round());
            }
        }
        for (a, b) in rec.navigation.iter().zip(&plain.navigation) {
            for f in b {
                assert!(a.contains(f));
            }
        }
        if offset < 0.0 {
            // Radar 2's first plot at 1.7 − 2.5 = −0.8 s of its clock: fixes from −4 s.
            assert_eq!(rec.navigation[1][0].time_s, -4.0);
        }
    }
}

/// A key of radar 2 set to `value` in the async scenario's text: the error's key and line.
fn refused(key: &str, value: &str) -> registration_sim::InputError {
    let path = format!(
        "{}/../../scenarios/async-two-ships.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(path).unwrap();
    // Radar 2's section is the last: the key is appended to it (replacing a line if present).
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let last_radar = lines.iter().rposition(|l| l == "[ships.radar]").unwrap();
    let at = lines[last_radar..]
        .iter()
        .position(|l| l.starts_with(&format!("{key} ")))
        .map(|p| p + last_radar);
    let line = match at {
        Some(p) => {
            lines[p] = format!("{key} = {value}");
            p + 1
        }
        None => {
            lines.push(format!("{key} = {value}"));
            lines.len()
        }
    };
    let e = Scenario::from_toml_str(&(lines.join("\n") + "\n"), "async.toml").unwrap_err();
    assert_eq!(e.file, "async.toml");
    assert_eq!(e.key_name(), format!("ships[1].radar.{key}"), "{e}");
    assert_eq!(e.position().map(|(l, _)| l as usize), Some(line), "{e}");
    e
}

#[test]
fn bad_timing_is_refused_naming_the_key() {
    for (key, value, says) in [
        ("period_s", "0.0", "must be > 0 s"),
        ("period_s", "-6.0", "must be > 0 s"),
        ("period_s", "nan", "finite"),
        ("period_s", "inf", "finite"),
        ("period_s", "1e-6", "more than 1e7 scans"),
        ("first_scan_s", "-0.5", "must be >= 0 s"),
        ("first_scan_s", "800.0", "before the end of the recording"),
        ("first_scan_s", "nan", "finite"),
        ("detection_probability", "0.0", "(0, 1]"),
        ("detection_probability", "1.5", "(0, 1]"),
        ("detection_probability", "nan", "(0, 1]"),
        ("clock_offset_s", "800.0", "less than the recording's span"),
        ("clock_offset_s", "-900.0", "less than the recording's span"),
        ("clock_offset_s", "inf", "finite"),
    ] {
        let e = refused(key, value);
        assert!(e.message.contains(says), "{key} = {value}: {e}");
    }
    // Just inside the bounds: accepted.
    let mut sc = four_and_six();
    let r = &mut sc.ships[1].radar;
    r.first_scan_s = Some(799.9);
    r.detection_probability = Some(1e-9);
    r.clock_offset_s = Some(-799.9);
    sc.validate().unwrap();
    let rec = record(&sc, 0).unwrap();
    // One scan at most; its plot reported or missed.
    assert_eq!(rec.plots[1].len() + rec.missed[1], 1);
}

#[test]
fn the_study_refuses_asynchronous_radars_naming_the_key() {
    let base = paper();
    for (sc, key, says) in [
        (
            timed(base.clone(), 1, Some(6.0), None, None, None),
            "period_s",
            "radar 2 has period_s = 6 s (the scenario's is 5 s)",
        ),
        (
            timed(base.clone(), 0, None, Some(1.7), None, None),
            "first_scan_s",
            "radar 1 has first_scan_s = 1.7 s",
        ),
        (
            timed(base.clone(), 1, None, None, Some(0.7), None),
            "detection_probability",
            "radar 2 has detection_probability = 0.7",
        ),
        (
            timed(base.clone(), 1, None, None, None, Some(0.8)),
            "clock_offset_s",
            "radar 2 has clock_offset_s = 0.8 s",
        ),
    ] {
        let i = if key == "first_scan_s" { 0 } else { 1 };
        let e = Study::new(sc.clone()).unwrap_err().to_string();
        assert!(e.contains(&format!("ships[{i}].radar.{key}")), "{e}");
        assert!(e.contains(says), "{e}");
        assert!(e.contains("radar-registration simulate"), "{e}");
        // `record` simulates it.
        let rec: Recording = record(&sc, 0).unwrap();
        assert!(!rec.plots[i].is_empty());
    }
    // From a file: the file, line and key.
    let path = format!(
        "{}/../../scenarios/async-two-ships.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let e = Scenario::load_for_study(std::path::Path::new(&path)).unwrap_err();
    assert_eq!(e.key_name(), "ships[1].radar.period_s");
    let text = std::fs::read_to_string(&path).unwrap();
    let line = text
        .lines()
        .enumerate()
        .filter(|(_, l)| l.starts_with("period_s = 6.0"))
        .map(|(n, _)| n + 1)
        .next();
    assert_eq!(e.position().map(|(l, _)| l as usize), line);
    assert!(e.file.ends_with("async-two-ships.toml"));
    assert!(
        Scenario::load_for_study(std::path::Path::new(
            &path.replace("async-two-ships", "paper-2013")
        ))
        .is_ok()
    );
}
