use super::*;

fn paper() -> Scenario {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/paper-2013.toml"
    );
    Scenario::load(std::path::Path::new(path)).unwrap()
}

fn arcmin() -> Scenario {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/paper-2013-arcmin.toml"
    );
    Scenario::load(std::path::Path::new(path)).unwrap()
}

fn spec(parameter: &str, values: &[f64]) -> SweepSpec {
    SweepSpec {
        parameter: parameter.into(),
        values: values.to_vec(),
    }
}

fn key_message(parameter: &str, value: f64) -> String {
    match spec(parameter, &[value]).scenario_at(&paper(), value, "paper.toml") {
        Err(SweepError::Key { key, message }) => {
            assert_eq!(key, parameter);
            message
        }
        other => panic!("{parameter}: expected a key error, got {other:?}"),
    }
}

#[test]
fn lists_parse_and_bad_ones_are_named() {
    assert_eq!(
        parse_values("0.0083, 0.02,0.05,1", "--angle-noise-deg").unwrap(),
        [0.0083, 0.02, 0.05, 1.0]
    );
    assert_eq!(parse_values("-3", "x").unwrap(), [-3.0]);
    let e = parse_values("0.1,abc", "--angle-noise-deg").unwrap_err();
    assert_eq!(
        e.to_string(),
        "--angle-noise-deg: item 2 `abc` is not a number: give numbers separated by commas, e.g. 0.1,0.2,0.5"
    );
    assert!(
        parse_values("0.1,,0.2", "x")
            .unwrap_err()
            .to_string()
            .contains("item 2 `` is not a number")
    );
    assert!(
        parse_values("0.1,inf", "x")
            .unwrap_err()
            .to_string()
            .contains("item 2 `inf` is not finite")
    );
    let e = parse_values("0.2,0.1", "x").unwrap_err().to_string();
    assert!(
        e.contains("strictly increasing: item 2 (0.1) is not above 0.2"),
        "{e}"
    );
    assert!(parse_values("1,1", "x").is_err());
    let s = parse_set("ships.radar.sigma_range_m=10,50").unwrap();
    assert_eq!(s, spec("ships.radar.sigma_range_m", &[10.0, 50.0]));
    let e = parse_set("period_s").unwrap_err().to_string();
    assert!(e.starts_with("--set: `period_s` is not KEY=LIST"), "{e}");
    let e = parse_set("period_s=1,x").unwrap_err().to_string();
    assert!(e.starts_with("--set period_s: item 2 `x`"), "{e}");
}

#[test]
fn the_angle_noise_sets_both_angles_of_every_radar_in_degrees() {
    let s = spec(ANGLE_NOISE_DEG, &[0.02]);
    for base in [paper(), arcmin()] {
        let sc = s.scenario_at(&base, 0.02, "f").unwrap();
        for ship in &sc.ships {
            assert_eq!(ship.radar.sigma_azimuth, 0.02);
            assert_eq!(ship.radar.sigma_elevation, 0.02);
            assert_eq!(ship.radar.angle_noise_unit, AngleUnit::Deg);
            assert_eq!(ship.radar.sigma_range_m, 50.0);
        }
        // Nothing else changes.
        let mut back = sc.clone();
        for (b, o) in back.ships.iter_mut().zip(&base.ships) {
            b.radar.sigma_azimuth = o.radar.sigma_azimuth;
            b.radar.sigma_elevation = o.radar.sigma_elevation;
            b.radar.angle_noise_unit = o.radar.angle_noise_unit;
        }
        assert_eq!(back, base);
        let noise = Study::new(sc).unwrap().radars()[1].noise;
        assert!((noise.azimuth_rad().to_degrees() - 0.02).abs() < 1e-15);
    }
    assert_eq!(s.symbol(), "σ");
    assert_eq!(s.unit(), "deg");
    assert!(s.axis_label().ends_with("(deg)"));
}

#[test]
fn keys_set_every_ship_unless_indexed() {
    let base = paper();
    let every = spec("ships.radar.sigma_range_m", &[10.0])
        .scenario_at(&base, 10.0, "f")
        .unwrap();
    assert!(every.ships.iter().all(|s| s.radar.sigma_range_m == 10.0));
    let one = spec("ships[1].radar.sigma_range_m", &[10.0])
        .scenario_at(&base, 10.0, "f")
        .unwrap();
    assert_eq!(one.ships[0].radar.sigma_range_m, 50.0);
    assert_eq!(one.ships[1].radar.sigma_range_m, 10.0);
    let up = spec("target.position_m[2]", &[7000.0])
        .scenario_at(&base, 7000.0, "f")
        .unwrap();
    assert_eq!(up.target.unwrap().position_m, [60000.0, 30000.0, 7000.0]);
    let period = spec("period_s", &[2.5])
        .scenario_at(&base, 2.5, "f")
        .unwrap();
    assert_eq!(period.period_s, 2.5);
    let mut expected = base.clone();
    expected.period_s = 2.5;
    assert_eq!(period, expected);
    let scans = spec("scans", &[50.0])
        .scenario_at(&base, 50.0, "f")
        .unwrap();
    assert_eq!(scans.scans, 50);
    let prior = spec("estimator.prior_angle_deg", &[1.0])
        .scenario_at(&base, 1.0, "f")
        .unwrap();
    assert_eq!(prior.estimator.prior_angle_deg, 1.0);
    let lat = spec("ships.start.lat_deg", &[41.0])
        .scenario_at(&base, 41.0, "f")
        .unwrap();
    assert!(lat.ships.iter().all(|s| s.start.lat_deg == 41.0));
    assert_eq!(spec("ships.start.lat_deg", &[]).unit(), "deg");
    assert_eq!(spec("target.velocity_mps[0]", &[]).unit(), "m/s");
    assert_eq!(spec("ships.process_noise_mps2[0]", &[]).unit(), "m/s²");
    assert_eq!(spec("ships.radar.range_gain", &[]).unit(), "");
    assert_eq!(
        spec("ships[0].radar.sigma_range_m", &[]).axis_label(),
        "ships[0].radar.sigma_range_m (m)"
    );
}

#[test]
fn bad_keys_are_named_with_what_is_allowed() {
    let m = key_message("radar.sigma_range_m", 1.0);
    assert!(m.starts_with("`radar` is not in this scenario."), "{m}");
    // The allowed keys are listed.
    for k in [
        "seed",
        "scans",
        "period_s",
        "target.position_m[0..2]",
        "ships.radar.sigma_range_m",
        "ships.start.lat_deg",
        "estimator.prior_range_m",
        "fusion_centre.lat_deg",
    ] {
        assert!(m.contains(k), "{k} missing from {m}");
    }
    assert!(!m.contains("ships.radar.angle_noise_unit"), "{m}");
    assert!(!m.contains("runs,"), "{m}");
    let m = key_message("ships.radar.angle_noise_unit", 1.0);
    assert!(
        m.starts_with("`ships.radar.angle_noise_unit` is not a number but a text"),
        "{m}"
    );
    let m = key_message("name", 1.0);
    assert!(m.starts_with("`name` is not a number but a text"), "{m}");
    let m = key_message("ships.radar", 1.0);
    assert!(
        m.starts_with("`ships.radar` is not a number but a table"),
        "{m}"
    );
    let m = key_message("target.position_m", 1.0);
    assert!(
        m.starts_with(
            "`target.position_m` is a list of 3: give an index, e.g. target.position_m[0]"
        ),
        "{m}"
    );
    let m = key_message("ships[2].radar.sigma_range_m", 1.0);
    assert!(
        m.starts_with("`ships[2]`: index out of range, `ships` has 2 entries (0 to 1)"),
        "{m}"
    );
    let m = key_message("scans", 50.5);
    assert!(
        m.starts_with("`scans` is a whole number: 50.5 is not one"),
        "{m}"
    );
    let m = key_message("runs", 5.0);
    assert!(m.starts_with("`runs` is not swept: use --runs"), "{m}");
    let m = key_message("Ships..x", 5.0);
    assert!(m.starts_with("is not a key path"), "{m}");
    let m = key_message("ships[x].radar", 5.0);
    assert!(m.starts_with("is not a key path"), "{m}");
    let e = spec("period_s", &[1.0])
        .scenario_at(&paper(), 1.0, "f")
        .map(|_| ());
    assert!(e.is_ok());
}

#[test]
fn values_go_through_the_scenarios_validation() {
    let s = spec("ships.radar.sigma_range_m", &[-1.0, 10.0]);
    let e = Sweep::new(paper(), s, "scenarios/paper-2013.toml").unwrap_err();
    let SweepError::Value(e) = e else {
        panic!("{e:?}")
    };
    assert_eq!(e.file, "scenarios/paper-2013.toml");
    assert_eq!(e.key_name(), "ships[0].radar.sigma_range_m");
    assert_eq!(
        e.to_string(),
        "scenarios/paper-2013.toml: key `ships[0].radar.sigma_range_m`: standard deviations must be >= 0, got -1 (with ships.radar.sigma_range_m = -1)"
    );
    let e = Sweep::new(paper(), spec("period_s", &[0.0]), "f").unwrap_err();
    assert!(
        e.to_string().contains("key `period_s`: must be > 0 s"),
        "{e}"
    );
    let e = Sweep::new(paper(), spec(ANGLE_NOISE_DEG, &[]), "f").unwrap_err();
    assert_eq!(e.to_string(), "angle_noise_deg: no values");
    let ok = Sweep::new(paper(), spec(ANGLE_NOISE_DEG, &[0.1, 0.5]), "f").unwrap();
    assert_eq!(ok.studies().len(), 2);
    assert_eq!(
        ok.studies()[0].radars()[0].noise.elevation_rad(),
        0.1f64.to_radians()
    );
    assert_eq!(ok.base(), &paper());
}

#[test]
fn crossovers_are_found_and_interpolated() {
    let values = [0.01, 0.1, 1.0, 10.0];
    let holds = [false, false, true, true];
    let margins = [-2.0, -1.0, 1.0, 3.0];
    let c = crossovers(&values, &holds, &margins);
    assert_eq!(c.len(), 1);
    assert_eq!(
        (c[0].before, c[0].after, c[0].holds_after),
        (0.1, 1.0, true)
    );
    // Halfway in the logarithm between 0.1 and 1.
    let e = c[0].estimate.unwrap();
    assert!((e - 10f64.powf(-0.5)).abs() < 1e-12, "{e}");
    // Linear interpolation where a value is not positive.
    let c = crossovers(&[-1.0, 3.0], &[true, false], &[1.0, -3.0]);
    assert_eq!(c[0].estimate, Some(0.0));
    // Margins that disagree with `holds` give no estimate.
    let c = crossovers(&[1.0, 2.0], &[true, false], &[-1.0, -3.0]);
    assert_eq!(c[0].estimate, None);
    assert!(crossovers(&values, &[true; 4], &margins).is_empty());
    let several = crossovers(
        &values,
        &[true, false, false, true],
        &[1.0, -1.0, -1.0, 1.0],
    );
    assert_eq!(several.len(), 2);
    assert!(!several[0].holds_after && several[1].holds_after);
}

#[test]
fn descriptions_name_the_crossover() {
    let values = [0.0083, 0.02, 0.05, 0.1];
    let m = [-1.0, -0.5, 0.5, 1.0];
    assert_eq!(
        describe("σ", "deg", &values, &[false, false, true, true], &m),
        "holds for σ ≥ 0.05 deg, not for σ ≤ 0.02 deg (crossover ≈ 0.032 deg)"
    );
    let neg: Vec<f64> = m.iter().map(|x| -x).collect();
    assert_eq!(
        describe("σ", "deg", &values, &[true, true, false, false], &neg),
        "holds for σ ≤ 0.02 deg, not for σ ≥ 0.05 deg (crossover ≈ 0.032 deg)"
    );
    assert_eq!(
        describe("σ", "deg", &values, &[true; 4], &m),
        "holds at every value (σ = 0.0083 to 0.1 deg)"
    );
    assert_eq!(
        describe("k", "", &values, &[false; 4], &m),
        "holds at no value (k = 0.0083 to 0.1)"
    );
    assert_eq!(
        describe(
            "σ",
            "deg",
            &values,
            &[true, false, false, true],
            &[1.0, -1.0, 1.0, 1.0]
        ),
        "holds at σ = 0.0083, 0.1 deg, not at 0.02–0.05 deg (crossovers ≈ 0.013 deg, between 0.05 and 0.1 deg)"
    );
    assert_eq!(significant(0.031623, 2), "0.032");
    assert_eq!(significant(1234.4, 2), "1234");
    assert_eq!(significant(0.5, 2), "0.5");
    assert_eq!(significant(0.0, 2), "0");
    assert!(log_axis_fits(&values) && !log_axis_fits(&[1.0, 5.0]));
    assert!(!log_axis_fits(&[0.0, 10.0]) && !log_axis_fits(&[]));
}
