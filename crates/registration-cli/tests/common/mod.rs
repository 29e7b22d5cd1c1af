//! Helpers shared by the integration tests: run the binary, write scenarios, read results.
#![allow(dead_code)]

use registration_estimators::{Component, ComponentKind, clock_offset_radar};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The binary under test.
pub const BIN: &str = env!("CARGO_BIN_EXE_radar-registration");

/// Runs the binary with `args`, progress bars off (stderr is a pipe).
pub fn run(args: &[&str]) -> Output {
    Command::new(BIN)
        .args(args)
        .output()
        .expect("run radar-registration")
}

/// Runs and asserts success, returning stdout.
pub fn ok(args: &[&str]) -> String {
    let o = run(args);
    assert!(
        o.status.success(),
        "{args:?} failed ({:?}):\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The paper's scenario text.
pub fn paper_scenario() -> String {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper-2013.toml");
    std::fs::read_to_string(p).expect("scenarios/paper-2013.toml")
}

/// Replaces every `key = old` line of a TOML text by `key = new` (asserting one exists).
pub fn set(text: &str, key: &str, new: &str) -> String {
    let mut found = false;
    let out: Vec<String> = text
        .lines()
        .map(|l| {
            let t = l.trim_start();
            if t.starts_with(&format!("{key} ")) || t.starts_with(&format!("{key}=")) {
                found = true;
                format!("{key} = {new}")
            } else {
                l.to_string()
            }
        })
        .collect();
    assert!(found, "no key {key}");
    out.join("\n") + "\n"
}

/// Writes `text` as `name` in `dir` and returns the path.
pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// `simulate` into `dir/rec` and returns that folder.
pub fn simulate(dir: &Path, scenario: &Path, seed: u64, model: &str) -> PathBuf {
    let rec = dir.join(format!("rec-{seed}"));
    ok(&[
        "simulate",
        "--scenario",
        scenario.to_str().unwrap(),
        "--out",
        rec.to_str().unwrap(),
        "--seed",
        &seed.to_string(),
        "--model",
        model,
    ]);
    rec
}

pub fn toml_file(p: &Path) -> toml::Table {
    let text = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    toml::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// One estimated component: key, value and σ (display units), true value.
#[derive(Debug, Clone)]
pub struct Check {
    pub key: String,
    pub value: f64,
    pub sigma: f64,
    pub truth: f64,
}

impl Check {
    pub fn z(&self) -> f64 {
        (self.value - self.truth) / self.sigma
    }
}

/// Compares `biases.toml` in `result` with `truth.toml` in `rec`, key by key: `truth.toml`
/// keys its `[radarN]` tables as `biases.toml` keys its estimates (a radar with merged azimuth,
/// pitch and roll is compared with the exact merged form, `[merged.radarN]`).
pub fn checks(rec: &Path, result: &Path) -> Vec<Check> {
    let truth = toml_file(&rec.join("truth.toml"));
    let biases = toml_file(&result.join("biases.toml"));
    let est = biases["estimates"].as_table().expect("[estimates]");
    let comps: Vec<Component> = est.keys().filter_map(|k| Component::from_key(k)).collect();
    est.iter()
        .map(|(key, v)| {
            let (radar, table) = match Component::from_key(key) {
                Some(c) => {
                    let merged = [
                        ComponentKind::AzimuthMinusYaw,
                        ComponentKind::Pitch,
                        ComponentKind::Roll,
                    ];
                    let exact = merged.contains(&c.kind)
                        && merged
                            .iter()
                            .all(|k| comps.contains(&Component::new(*k, c.radar)));
                    (c.radar, if exact { "merged" } else { "" })
                }
                None => (
                    clock_offset_radar(key).unwrap_or_else(|| panic!("component {key}")),
                    "",
                ),
            };
            let name = format!("radar{}", radar + 1);
            let table = if table.is_empty() {
                &truth[&name]
            } else {
                &truth[table][&name]
            };
            Check {
                key: key.clone(),
                value: v["value"].as_float().unwrap(),
                sigma: v["sigma"].as_float().unwrap(),
                truth: table[key.as_str()]
                    .as_float()
                    .unwrap_or_else(|| panic!("truth.toml [{name}] has no {key}")),
            }
        })
        .collect()
}

/// Files in a folder, sorted.
pub fn listing(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .map(|d| {
            d.flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// `estimate --config CONFIG --out OUT`, whatever its outcome.
pub fn run_estimate(config: &Path, out: &Path) -> Output {
    run(&[
        "estimate",
        "--config",
        config.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ])
}

/// `estimate --config CONFIG --out OUT`, which must be refused as bad input (exit 2, `out` not
/// written): its stderr.
pub fn refused(config: &Path, out: &Path) -> String {
    let o = run_estimate(config, out);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(!out.exists(), "the output folder was created");
    stderr(&o)
}

/// `estimate --config CONFIG --out OUT`, which must succeed: its stdout and stderr.
pub fn estimate(config: &Path, out: &Path) -> (String, String) {
    let o = run_estimate(config, out);
    assert!(o.status.success(), "{}", stderr(&o));
    (String::from_utf8_lossy(&o.stdout).into_owned(), stderr(&o))
}

/// Key, value and σ of every estimate in `result/biases.toml`.
pub fn estimates(result: &Path) -> Vec<(String, f64, f64)> {
    let b = toml_file(&result.join("biases.toml"));
    b["estimates"]
        .as_table()
        .unwrap()
        .iter()
        .map(|(k, v)| {
            (
                k.clone(),
                v["value"].as_float().unwrap(),
                v["sigma"].as_float().unwrap(),
            )
        })
        .collect()
}

// Logger formats: ISO times, NMEA sentences.

/// `seconds` after 2026-12-15T08:00:00Z (within that day) as ISO 8601 UTC, to the millisecond.
pub fn iso(seconds: f64) -> String {
    let ms = ((8.0 * 3600.0 + seconds) * 1000.0).round() as i64;
    let (h, rest) = (ms / 3_600_000, ms % 3_600_000);
    let (m, rest) = (rest / 60_000, rest % 60_000);
    format!(
        "2026-12-15T{h:02}:{m:02}:{:02}.{:03}Z",
        rest / 1000,
        rest % 1000
    )
}

pub fn rows(path: &Path) -> Vec<Vec<f64>> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect()
}

/// An NMEA sentence with its checksum.
pub fn sentence(body: &str) -> String {
    let sum = body.bytes().fold(0u8, |a, b| a ^ b);
    format!("${body}*{sum:02X}")
}

/// Degrees as NMEA `ddmm.mmmmmmm` (or `dddmm...`) and the degrees that text stands for.
pub fn nmea_angle(deg: f64, width: usize) -> (String, f64) {
    let d = deg.abs().trunc();
    let minutes = (deg.abs() - d) * 60.0;
    let text = format!("{:0width$}{:010.7}", d as u32, minutes);
    let back: f64 = d + text[width..].parse::<f64>().unwrap() / 60.0;
    (text, back.copysign(deg))
}

/// NMEA RMC + GGA sentences at 1 Hz, linear between the simulated fixes, with a geoid
/// separation of −8.5 m; times of day after 08:00:00 on 2026-12-15.
pub fn nmea_1hz(fixes: &[Vec<f64>]) -> String {
    nmea_1hz_and_csv(fixes).0
}

/// [`nmea_1hz`] and the same fixes as CSV (`time_unix_s,lat_deg,lon_deg,height_m`: the values
/// the NMEA text stands for, ellipsoidal heights).
pub fn nmea_1hz_and_csv(fixes: &[Vec<f64>]) -> (String, String) {
    let mut nmea = String::new();
    let mut csv = "time_unix_s,lat_deg,lon_deg,height_m\n".to_string();
    let sep = -8.5;
    for w in fixes.windows(2) {
        let last = w[1][0] == fixes.last().unwrap()[0];
        let steps = (w[1][0] - w[0][0]) as usize;
        for s in 0..(if last { steps + 1 } else { steps }) {
            let t = w[0][0] + s as f64;
            let a = s as f64 / (w[1][0] - w[0][0]);
            let at = |i: usize| w[0][i] + a * (w[1][i] - w[0][i]);
            let (lat, lat_deg) = nmea_angle(at(1), 2);
            let (lon, lon_deg) = nmea_angle(at(2), 3);
            let alt = ((at(3) - sep) * 1000.0).round() / 1000.0;
            let secs = 8 * 3600 + t as u32;
            let hms = format!("{:02}{:02}{:02}.00", secs / 3600, secs / 60 % 60, secs % 60);
            nmea += &sentence(&format!(
                "GPRMC,{hms},A,{lat},N,{lon},E,19.4,45.0,151226,,,A"
            ));
            nmea += "\r\n";
            nmea += &sentence(&format!(
                "GPGGA,{hms},{lat},N,{lon},E,1,09,0.9,{alt:.3},M,{sep:.1},M,,"
            ));
            nmea += "\r\n";
            csv += &format!(
                "{},{lat_deg},{lon_deg},{}\n",
                1_797_321_600.0 + t,
                alt + sep
            );
        }
    }
    (nmea, csv)
}
