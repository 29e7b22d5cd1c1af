//! Unit tests of the configuration reader.

use super::*;

const GOOD: &str = r#"
model = "obem"
pairing_tolerance_s = 0.5

[radar1]
plots = "radar1_plots.csv"
navigation = "ship1_nav.csv"
sigma_range_m = 50.0
sigma_azimuth_deg = 0.5
sigma_elevation_deg = 0.5

[radar2]
plots = "radar2_plots.csv"
site = { lat_deg = 40.75, lon_deg = 115.34, height_m = 10 }
sigma_range_m = 50
sigma_azimuth_deg = 0.5
sigma_elevation_deg = 0.5
"#;

fn parse(text: &str) -> Result<Config, InputError> {
    Config::from_toml_str(text, "rec/estimate.toml", Path::new("rec"))
}

#[test]
fn good_config_resolves_paths_and_defaults() {
    let c = parse(GOOD).unwrap();
    assert_eq!(c.model.name(), "obem");
    assert_eq!(c.radars[0].plots, Path::new("rec/radar1_plots.csv"));
    assert!(matches!(c.radars[1].site, SiteInput::Fixed(_)));
    assert_eq!(c.prior, PriorSigmas::default());
    assert!((c.radars[0].noise.azimuth_rad() - 0.5f64.to_radians()).abs() < 1e-15);
    let e = c.tolerance_error("no pairs".into());
    assert_eq!(
        e.to_string(),
        "rec/estimate.toml:3:23: key `pairing_tolerance_s`: no pairs"
    );
}

fn as_list(text: &str, radars: usize) -> String {
    let head = &text[..text.find("[radar1]").unwrap()];
    let body = &text[text.find("[radar1]").unwrap() + "[radar1]".len()..];
    let one = &body[..body.find("[radar2]").unwrap()];
    let mut out = head.to_string();
    for i in 0..radars {
        out += &format!("[[radars]]\nname = \"R{}\"{one}", i + 1);
    }
    out
}

#[test]
fn radars_as_a_list() {
    let c = parse(&as_list(GOOD, 3)).unwrap();
    assert_eq!(c.radars.len(), 3);
    assert_eq!(c.radars[2].name, "R3");
    assert_eq!(c.model.len(), 12, "obem of three radars");
    assert_eq!(parse(GOOD).unwrap().radars[1].name, "radar 2");
    let e = parse(&as_list(GOOD, 1)).unwrap_err().to_string();
    assert!(
        e.contains("key `radars`") && e.contains("two or more"),
        "{e}"
    );
    let both = GOOD.to_string() + &as_list(GOOD, 2)[GOOD.find("[radar1]").unwrap()..];
    let e = parse(&both).unwrap_err().to_string();
    assert!(e.contains("not both"), "{e}");
    let none = &GOOD[..GOOD.find("[radar1]").unwrap()];
    let e = parse(none).unwrap_err().to_string();
    assert!(e.contains("the radars are missing"), "{e}");
    let e = parse(&as_list(GOOD, 3).replace("sigma_range_m = 50.0", "sigma_range_m = -5"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("key `radars[0].sigma_range_m`"), "{e}");
}

#[test]
fn component_lists() {
    let c = parse(&GOOD.replace(
        "model = \"obem\"",
        "model = [\"range_offset_1_m\", \"elevation_2\", \"roll_1_deg\"]",
    ))
    .unwrap();
    assert_eq!(c.model.len(), 3);
    assert_eq!(c.model.components()[1].key(), "elevation_2_deg");
    let e = parse(&GOOD.replace(
        "model = \"obem\"",
        "model = [\"range_offset_1_m\", \"bogus_1\"]",
    ))
    .unwrap_err();
    assert!(
        e.to_string()
            .starts_with("rec/estimate.toml:2:30: key `model`: unknown component `bogus_1`"),
        "{e}"
    );
    let e = parse(&GOOD.replace("model = \"obem\"", "model = [\"roll_1\", \"roll_1_deg\"]"))
        .unwrap_err();
    assert!(e.message.contains("twice"), "{e}");
    let e = parse(&GOOD.replace("\"obem\"", "\"obm\"")).unwrap_err();
    assert!(e.message.contains("unknown model `obm`"), "{e}");
    let e = parse(&GOOD.replace("\"obem\"", "3")).unwrap_err();
    assert!(e.message.contains("a model name"), "{e}");
}

#[test]
fn bad_keys_and_values_are_located() {
    let e = parse(&GOOD.replace("sigma_range_m = 50.0", "sigma_range_m = 50.0\ncolour = 1"))
        .unwrap_err();
    assert_eq!(e.line, Some(9), "{e}");
    assert!(e.message.contains("unknown field `colour`"), "{e}");
    let e =
        parse(&GOOD.replace("pairing_tolerance_s = 0.5", "pairing_tolerance = 0.5")).unwrap_err();
    assert!(e.message.contains("pairing_tolerance"), "{e}");
    let e = parse(&GOOD.replace("sigma_range_m = 50.0", "sigma_range_m = -5.0")).unwrap_err();
    assert_eq!(e.line, Some(8), "{e}");
    assert!(e.to_string().contains("key `radar1.sigma_range_m`"), "{e}");
    let e = parse(&GOOD.replace("lat_deg = 40.75", "lat_deg = 95.0")).unwrap_err();
    assert!(e.to_string().contains("key `radar2.site`"), "{e}");
    let e = parse(&GOOD.replace(
        "navigation = \"ship1_nav.csv\"",
        "navigation = \"a.csv\"\nsite = { lat_deg = 1.0, lon_deg = 2.0, height_m = 0.0 }",
    ))
    .unwrap_err();
    assert!(e.message.contains("not both"), "{e}");
    let e = parse(&GOOD.replace("navigation = \"ship1_nav.csv\"", "")).unwrap_err();
    assert!(e.to_string().contains("key `radar1`"), "{e}");
    let e = parse(&GOOD.replace("prior_angle_deg", "x").replace(
        "pairing_tolerance_s = 0.5",
        "pairing_tolerance_s = 0.5\nprior_angle_deg = 0.0",
    ))
    .unwrap_err();
    assert!(e.to_string().contains("key `prior_angle_deg`"), "{e}");
    let e = parse("").unwrap_err();
    assert!(e.message.contains("empty"), "{e}");
    // A value of the wrong type names its key, table included.
    let e = parse(&GOOD.replace("sigma_range_m = 50.0", "sigma_range_m = \"fifty\"")).unwrap_err();
    assert!(e.to_string().contains("key `radar1.sigma_range_m`"), "{e}");
    let e = parse(&as_list(GOOD, 2).replacen("sigma_range_m = 50.0", "sigma_range_m = \"x\"", 2))
        .unwrap_err();
    assert!(
        e.to_string().contains("key `radars[0].sigma_range_m`"),
        "{e}"
    );
}

#[test]
fn linearisation_names_are_the_catalogues() {
    for name in registration_estimators::Linearisation::NAMES {
        let l = registration_estimators::Linearisation::parse(name).unwrap();
        assert_eq!(l.name(), name);
    }
    let e = registration_estimators::Linearisation::parse("exact").unwrap_err();
    assert!(e.contains("`exact`") && e.contains("\"fused\""), "{e}");
}

#[test]
fn a_bad_linearisation_is_refused_at_its_key_with_the_names() {
    let text = GOOD.replace(
        "model = \"obem\"",
        "model = \"obem\"\nestimator = \"kalman\"\nlinearisation = \"exact\"",
    );
    let e = parse(&text).unwrap_err();
    assert_eq!(e.key_name(), "linearisation");
    assert_eq!(e.line, Some(4));
    assert!(
        e.message
            .contains("use \"measured\" (the paper's), \"fused\" or \"iterated\""),
        "{e}"
    );
    let ok = parse(&text.replace("\"exact\"", "\"iterated\"")).unwrap();
    assert_eq!(ok.method.linearisation(), Some(&Linearisation::Iterated));
}
