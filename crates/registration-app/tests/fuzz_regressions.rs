//! The fuzz targets' inputs as ordinary tests (`fuzz/`: cargo-fuzz needs nightly): the seeds in
//! `fuzz/seeds/TARGET/` and the inputs that found bugs in `fuzz/regressions/TARGET/` go through
//! what each target runs, and must end in a value or an error, never a panic.

use registration_app::config::Config;
use registration_recording::csvio::{NavReader, PlotReader, decoded};
use registration_recording::{NavTrack, text::utf8_text};
use registration_sim::Scenario;
use std::path::{Path, PathBuf};

/// What an input is expected to give: seeds named `valid*` (CSV) or `*.toml` are good files,
/// the other seeds must be refused; inputs that found bugs need only not panic.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Expect {
    Good,
    Refused,
    NoPanic,
}

/// Every input kept for `target`, with its path (for the failure message) and what it must give.
fn inputs(target: &str) -> Vec<(PathBuf, Vec<u8>, Expect)> {
    let fuzz = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fuzz");
    let mut out = Vec::new();
    for kind in ["seeds", "regressions"] {
        let Ok(dir) = std::fs::read_dir(fuzz.join(kind).join(target)) else {
            continue;
        };
        for e in dir.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            let expect = match kind {
                "regressions" => Expect::NoPanic,
                _ if name.starts_with("valid") || name.ends_with(".toml") => Expect::Good,
                _ => Expect::Refused,
            };
            out.push((e.path(), std::fs::read(e.path()).unwrap(), expect));
        }
    }
    out.sort_by(|a, b| a.0.cmp(&b.0));
    assert!(!out.is_empty(), "no inputs for {target}");
    out
}

/// Checks a result against what was expected of the input at `path`.
fn check<T: std::fmt::Debug>(path: &Path, expect: Expect, r: Result<T, String>) {
    match (expect, &r) {
        (Expect::Good, Ok(_)) | (Expect::Refused | Expect::NoPanic, Err(_)) => {}
        (Expect::NoPanic, Ok(_)) => {}
        _ => panic!("{}: {expect:?}, got {r:?}", path.display()),
    }
    if let Err(e) = r {
        assert!(e.len() < 600, "{}: a long message: {e}", path.display());
    }
}

fn bytes(data: &[u8]) -> registration_recording::csvio::Bytes {
    decoded(Box::new(std::io::Cursor::new(data.to_vec())))
        .unwrap()
        .0
}

/// Plots read, or the error.
fn plots(data: &[u8]) -> Result<usize, String> {
    let mut r = PlotReader::from_reader(bytes(data), "f.csv").map_err(|e| e.to_string())?;
    let mut n = 0;
    while r.next_plot().map_err(|e| e.to_string())?.is_some() {
        n += 1;
    }
    Ok(n)
}

#[test]
fn plot_inputs() {
    for (path, data, expect) in inputs("plots") {
        check(
            &path,
            expect,
            plots(&data).and_then(|n| match n {
                0 => Err("no plots".into()),
                n => Ok(n),
            }),
        );
    }
}

#[test]
fn navigation_inputs() {
    for (path, data, expect) in inputs("navigation") {
        let r = NavReader::from_reader(bytes(&data), "n.csv")
            .and_then(|mut r| NavTrack::new("n.csv", Box::new(move || r.next_fix())))
            .map(|mut track| {
                (0..64)
                    .filter(|k| track.at(f64::from(*k) * 0.5 - 1.0, "p.csv", 1).is_ok())
                    .count()
            })
            .map_err(|e| e.to_string());
        check(&path, expect, r);
    }
}

#[test]
fn configuration_inputs() {
    for (path, data, expect) in inputs("config") {
        let r = utf8_text(data).map_err(|e| e.message).and_then(|text| {
            Config::from_toml_str(&text, "c.toml", Path::new(".")).map_err(|e| e.to_string())
        });
        check(&path, expect, r);
    }
}

#[test]
fn scenario_inputs() {
    for (path, data, expect) in inputs("scenario") {
        let r = utf8_text(data)
            .map_err(|e| e.message)
            .and_then(|text| Scenario::from_toml_str(&text, "s.toml").map_err(|e| e.to_string()));
        check(&path, expect, r);
    }
}
