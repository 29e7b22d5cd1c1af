//! Bad scenario files: a clear error naming file, key and line; exit code 2; no output.

use std::process::Command;

fn paper() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenarios/paper-2013.toml"
    ))
    .unwrap()
}

fn run_bad(name: &str, text: &str) -> (i32, String, std::path::PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join(format!("{name}.toml"));
    std::fs::write(&file, text).unwrap();
    let out = dir.path().join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_xtask"))
        .args(["reproduce-paper", "--scenario"])
        .arg(&file)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let code = o.status.code().unwrap_or(-1);
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(!out.exists(), "{name}: output written despite the error");
    (code, err, file)
}

fn line_of(text: &str, prefix: &str) -> usize {
    text.lines().position(|l| l.starts_with(prefix)).unwrap() + 1
}

#[test]
fn unknown_key() {
    let t = paper().replacen("seed = 1", "seed = 1\nsede = 2", 1);
    let (code, err, file) = run_bad("unknown", &t);
    assert_eq!(code, 2);
    assert!(
        err.contains(&file.display().to_string()) && err.contains("sede"),
        "{err}"
    );
    assert!(err.contains(&format!(":{}:", line_of(&t, "sede"))), "{err}");
}

#[test]
fn wrong_type() {
    let t = paper().replacen("runs = 100", "runs = \"many\"", 1);
    let (code, err, _) = run_bad("type", &t);
    assert_eq!(code, 2);
    assert!(err.contains(&format!(":{}:", line_of(&t, "runs"))), "{err}");
}

#[test]
fn negative_sigma() {
    let t = paper().replacen("sigma_range_m = 50.0", "sigma_range_m = -5.0", 1);
    let (code, err, _) = run_bad("sigma", &t);
    assert_eq!(code, 2);
    assert!(
        err.contains("ships[0].radar.sigma_range_m") && err.contains(">= 0"),
        "{err}"
    );
    assert!(
        err.contains(&format!(":{}:", line_of(&t, "sigma_range_m"))),
        "{err}"
    );
}

#[test]
fn latitude_95() {
    let t = paper().replacen("lat_deg = 40.75", "lat_deg = 95.0", 1);
    let (code, err, _) = run_bad("lat", &t);
    assert_eq!(code, 2);
    assert!(
        err.contains("ships[1].start.lat_deg") && err.contains("[-90, 90]"),
        "{err}"
    );
}

#[test]
fn empty_file() {
    let (code, err, _) = run_bad("empty", "");
    assert_eq!(code, 2);
    assert!(err.contains("empty"), "{err}");
}
