//! The fuzz targets' inputs as ordinary tests (`fuzz/`: cargo-fuzz needs nightly): the seeds in
//! `fuzz/seeds/TARGET/` and the inputs that found bugs in `fuzz/regressions/TARGET/` go through
//! what each target runs, and must end in a value or an error, never a panic.

use registration_cli::config::EstimateConfig;
use registration_recording::csvio::{NavReader, PlotReader, decoded};
use registration_recording::{NavTrack, text::utf8_text};
use registration_sim::Scenario;
use std::path::{Path, PathBuf};

/// Every input kept for `target`, with its path (for the failure message).
fn inputs(target: &str) -> Vec<(PathBuf, Vec<u8>)> {
    let fuzz = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fuzz");
    let mut out = Vec::new();
    for kind in ["seeds", "regressions"] {
        let Ok(dir) = std::fs::read_dir(fuzz.join(kind).join(target)) else {
            continue;
        };
        for e in dir.flatten() {
            out.push((e.path(), std::fs::read(e.path()).unwrap()));
        }
    }
    out.sort();
    assert!(!out.is_empty(), "no inputs for {target}");
    out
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
    for (path, data) in inputs("plots") {
        let r = plots(&data);
        // The seeds named `valid` are good files; the others must be refused, with a short
        // message.
        let valid = path
            .file_name()
            .unwrap()
            .to_string_lossy()
            .starts_with("valid");
        match r {
            Ok(n) => assert!(valid && n > 0, "{}: {n} plots", path.display()),
            Err(e) => assert!(!valid && e.len() < 600, "{}: {e}", path.display()),
        }
    }
}

#[test]
fn navigation_inputs() {
    for (path, data) in inputs("navigation") {
        let Ok(mut r) = NavReader::from_reader(bytes(&data), "n.csv") else {
            continue;
        };
        let Ok(mut track) = NavTrack::new("n.csv", Box::new(move || r.next_fix())) else {
            continue;
        };
        let ok = (0..64)
            .filter(|k| track.at(f64::from(*k) * 0.5 - 1.0, "p.csv", 1).is_ok())
            .count();
        let valid = path
            .file_name()
            .unwrap()
            .to_string_lossy()
            .starts_with("valid");
        assert!(!valid || ok > 0, "{}", path.display());
    }
}

#[test]
fn configuration_inputs() {
    for (path, data) in inputs("config") {
        let Ok(text) = utf8_text(data) else { continue };
        let r = EstimateConfig::from_toml_str(&text, "c.toml", Path::new("."));
        let valid = path.extension().is_some_and(|e| e == "toml");
        assert_eq!(r.is_ok(), valid, "{}: {r:?}", path.display());
    }
}

#[test]
fn scenario_inputs() {
    for (path, data) in inputs("scenario") {
        let Ok(text) = utf8_text(data) else { continue };
        let r = Scenario::from_toml_str(&text, "s.toml");
        let valid = path.extension().is_some_and(|e| e == "toml");
        assert_eq!(r.is_ok(), valid, "{}: {:?}", path.display(), r.err());
    }
}
