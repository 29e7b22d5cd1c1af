//! Inputs read once (issue 15 item 4): plots through a named pipe, standard input and gzip give
//! the estimate of the plain file; an endless line is refused at its line without reading the
//! rest. Messages (item 5): control characters, invalid UTF-8 and long fields made safe, the key
//! named in TOML errors. Every refusal: exit code 2, the place named, nothing written.

mod common;
use common::*;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

fn recording(dir: &Path) -> PathBuf {
    let scenario = write(dir, "small.toml", &set(&paper_scenario(), "scans", "30"));
    simulate(dir, &scenario, 5, "obem")
}

fn config_with(rec: &Path, name: &str, from: &str, to: &str) -> PathBuf {
    let text = std::fs::read_to_string(rec.join("estimate.toml")).unwrap();
    assert!(text.contains(from), "{from}");
    write(rec, name, &text.replacen(from, to, 1))
}

fn estimate_args(config: &Path, out: &Path) -> Vec<String> {
    ["estimate", "--config", config.to_str().unwrap()]
        .into_iter()
        .map(String::from)
        .chain(["--out".to_string(), out.display().to_string()])
        .collect()
}

/// The `[estimates]` table of a result.
fn estimates(out: &Path) -> toml::Value {
    toml_file(&out.join("biases.toml"))["estimates"].clone()
}

fn mkfifo(path: &Path) {
    let ok = Command::new("mkfifo").arg(path).status().unwrap();
    assert!(ok.success(), "mkfifo {}", path.display());
}

/// Writes `bytes` into the FIFO `path` on a thread; returns the bytes it could write (the reader
/// may close the pipe early).
fn feed(path: &Path, bytes: Vec<u8>) -> std::thread::JoinHandle<usize> {
    let path = path.to_path_buf();
    std::thread::spawn(move || {
        let mut f = std::fs::OpenOptions::new().write(true).open(path).unwrap();
        let mut written = 0;
        for chunk in bytes.chunks(1 << 16) {
            if f.write_all(chunk).is_err() {
                break;
            }
            written += chunk.len();
        }
        written
    })
}

/// Asserts a refusal: exit code 2, each of `expect` in the message, no output folder and no
/// temporary folder or lock file next to it.
fn assert_refused(o: &std::process::Output, out: &Path, expect: &[&str]) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    for e in expect {
        assert!(err.contains(e), "expected `{e}` in:\n{err}");
    }
    assert!(
        !err.contains('\x1b') && !err.contains('\0'),
        "raw bytes: {err:?}"
    );
    assert!(!out.exists(), "the output was written");
    let name = format!(".{}", out.file_name().unwrap().to_string_lossy());
    let left: Vec<String> = listing(out.parent().unwrap())
        .into_iter()
        .filter(|n| n.starts_with(&name))
        .collect();
    assert!(left.is_empty(), "left behind: {left:?}");
}

#[test]
fn pipes_standard_input_and_gzip_give_the_plain_files_estimate() {
    let dir = tempfile::tempdir().unwrap();
    let rec = recording(dir.path());
    let plain = dir.path().join("plain");
    ok(&estimate_args(&rec.join("estimate.toml"), &plain)
        .iter()
        .map(String::as_str)
        .collect::<Vec<_>>());
    let reference = estimates(&plain);
    let plots1 = std::fs::read(rec.join("radar1_plots.csv")).unwrap();
    let nav2 = std::fs::read(rec.join("ship2_nav.csv")).unwrap();

    // Radar 1's plots and ship 2's navigation through named pipes (each can be read once).
    let (fifo_plots, fifo_nav) = (dir.path().join("plots.fifo"), dir.path().join("nav.fifo"));
    mkfifo(&fifo_plots);
    mkfifo(&fifo_nav);
    let cfg = config_with(
        &rec,
        "fifo.toml",
        "plots = \"radar1_plots.csv\"",
        &format!("plots = \"{}\"", fifo_plots.display()),
    );
    let text = std::fs::read_to_string(&cfg).unwrap().replacen(
        "navigation = \"ship2_nav.csv\"",
        &format!("navigation = \"{}\"", fifo_nav.display()),
        1,
    );
    std::fs::write(&cfg, text).unwrap();
    let writers = [feed(&fifo_plots, plots1.clone()), feed(&fifo_nav, nav2)];
    let out = dir.path().join("fifo");
    let mut child = Command::new(BIN)
        .args(estimate_args(&cfg, &out))
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // A reader that opened a pipe twice would wait forever: give it a minute.
    let start = std::time::Instant::now();
    while child.try_wait().unwrap().is_none() {
        assert!(
            start.elapsed().as_secs() < 60,
            "estimate hangs on a named pipe"
        );
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    assert!(child.wait().unwrap().success());
    for w in writers {
        w.join().unwrap();
    }
    assert_eq!(estimates(&out), reference, "named pipes");

    // Radar 1's plots on standard input.
    let cfg = config_with(
        &rec,
        "stdin.toml",
        "plots = \"radar1_plots.csv\"",
        "plots = \"-\"",
    );
    let out = dir.path().join("stdin");
    let mut child = Command::new(BIN)
        .args(estimate_args(&cfg, &out))
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child.stdin.take().unwrap().write_all(&plots1).unwrap();
    let o = child.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(estimates(&out), reference, "standard input");

    // Radar 2's plots gzip-compressed (in two gzip members, as `cat a.gz b.gz` makes).
    let plots2 = std::fs::read(rec.join("radar2_plots.csv")).unwrap();
    let half = plots2.len() / 2;
    let mut gz = Vec::new();
    for part in [&plots2[..half], &plots2[half..]] {
        let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
        e.write_all(part).unwrap();
        gz.extend(e.finish().unwrap());
    }
    std::fs::write(rec.join("radar2_plots.csv.gz"), gz).unwrap();
    let cfg = config_with(
        &rec,
        "gz.toml",
        "plots = \"radar2_plots.csv\"",
        "plots = \"radar2_plots.csv.gz\"",
    );
    let out = dir.path().join("gz");
    ok(&estimate_args(&cfg, &out)
        .iter()
        .map(String::as_str)
        .collect::<Vec<_>>());
    assert_eq!(estimates(&out), reference, "gzip");
    let rectified = |d: &Path| std::fs::read(d.join("rectified_radar2.csv")).unwrap();
    assert_eq!(rectified(&out), rectified(&plain));

    // Standard input named twice is one input: read as plots, refused as navigation.
    let cfg = config_with(
        &rec,
        "twice.toml",
        "navigation = \"ship1_nav.csv\"",
        "navigation = \"-\"",
    );
    let text = std::fs::read_to_string(&cfg).unwrap().replacen(
        "plots = \"radar2_plots.csv\"",
        "plots = \"-\"",
        1,
    );
    std::fs::write(&cfg, text).unwrap();
    let out = dir.path().join("twice");
    let mut child = Command::new(BIN)
        .args(estimate_args(&cfg, &out))
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let _ = child.stdin.take().unwrap().write_all(&plots1);
    let o = child.wait_with_output().unwrap();
    assert_refused(&o, &out, &["<stdin>:1: missing column `lat_deg`"]);
}

#[test]
fn an_endless_line_is_refused_without_reading_the_rest() {
    let dir = tempfile::tempdir().unwrap();
    let rec = recording(dir.path());
    // 256 MiB of NUL bytes without a line break, through a pipe: refused after about 128 KiB.
    let fifo = dir.path().join("nul.fifo");
    mkfifo(&fifo);
    let cfg = config_with(
        &rec,
        "nul.toml",
        "plots = \"radar1_plots.csv\"",
        &format!("plots = \"{}\"", fifo.display()),
    );
    let writer = feed(&fifo, vec![0u8; 256 << 20]);
    let out = dir.path().join("result");
    let o = Command::new(BIN)
        .args(estimate_args(&cfg, &out))
        .output()
        .unwrap();
    let fifo_name = fifo.display().to_string();
    assert_refused(
        &o,
        &out,
        &[
            &format!("{fifo_name}:1: the line is longer than 65536 bytes"),
            "NUL bytes",
        ],
    );
    let written = writer.join().unwrap();
    assert!(written < 16 << 20, "{written} bytes were read");
    assert!(stderr(&o).len() < 400, "{}", stderr(&o));

    // CR-only line ends: line 1, a short message, whatever the file's length.
    for rows in [30usize, 3000] {
        let text = std::fs::read_to_string(rec.join("radar2_plots.csv")).unwrap();
        let cr: String = text
            .lines()
            .cycle()
            .take(rows)
            .collect::<Vec<_>>()
            .join("\r");
        std::fs::write(rec.join("cr.csv"), cr).unwrap();
        let cfg = config_with(&rec, "cr.toml", "radar2_plots.csv", "cr.csv");
        let o = run(&estimate_args(&cfg, &out)
            .iter()
            .map(String::as_str)
            .collect::<Vec<_>>());
        assert_refused(&o, &out, &["cr.csv:1: ", "CR alone"]);
        assert!(stderr(&o).len() < 400, "{}", stderr(&o));
    }
}

#[test]
fn messages_escape_the_input_and_name_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let rec = recording(dir.path());
    let out = dir.path().join("result");
    let refused = |config: &Path, expect: &[&str]| {
        let args = estimate_args(config, &out);
        let o = run(&args.iter().map(String::as_str).collect::<Vec<_>>());
        assert_refused(&o, &out, expect);
    };
    // An escape sequence and a NUL in a value.
    let mut lines: Vec<String> = std::fs::read_to_string(rec.join("radar1_plots.csv"))
        .unwrap()
        .lines()
        .map(String::from)
        .collect();
    lines[4] = format!("\x1b[2J\0{}", lines[4]);
    std::fs::write(rec.join("esc.csv"), lines.join("\n")).unwrap();
    let cfg = config_with(&rec, "esc.toml", "radar1_plots.csv", "esc.csv");
    refused(&cfg, &["esc.csv:5: column `time_s`: `\\u{1b}[2J\\u{0}"]);
    // A Latin-1 byte in a value, and in the configuration.
    let mut bytes = std::fs::read(rec.join("radar1_plots.csv")).unwrap();
    let at = bytes.iter().position(|&b| b == b'\n').unwrap() + 2;
    bytes.insert(at, 0xe9);
    std::fs::write(rec.join("latin1.csv"), bytes).unwrap();
    let cfg = config_with(&rec, "latin1.toml", "radar1_plots.csv", "latin1.csv");
    refused(
        &cfg,
        &["latin1.csv:2: column `time_s`: `", "\\xE9", "not UTF-8"],
    );
    let text = std::fs::read_to_string(rec.join("estimate.toml")).unwrap();
    let line = 1 + text.lines().position(|l| l.starts_with("model")).unwrap();
    let mut bytes = text.replacen("\"obem\"", "\"\u{1}bem\"", 1).into_bytes();
    let at = bytes.iter().position(|&b| b == 1).unwrap();
    bytes[at] = 0xe9; // "ébem" in Latin-1
    std::fs::write(rec.join("latin1-config.toml"), bytes).unwrap();
    refused(
        &rec.join("latin1-config.toml"),
        &[&format!(
            "latin1-config.toml:{line}:10: the file is not UTF-8 text"
        )],
    );
    // TOML type errors and duplicate keys name the key.
    let cfg = config_with(
        &rec,
        "t.toml",
        "sigma_range_m = 50.0",
        "sigma_range_m = \"fifty\"",
    );
    refused(&cfg, &["key `radar1.sigma_range_m`", "invalid type"]);
    let cfg = config_with(
        &rec,
        "d.toml",
        "sigma_range_m = 50.0",
        "sigma_range_m = 50.0\nsigma_range_m = 40.0",
    );
    refused(&cfg, &["key `radar1.sigma_range_m`: duplicate key"]);
    // Long names and escape sequences in the configuration are cut and escaped.
    let long = "y".repeat(5000);
    let cfg = config_with(&rec, "l.toml", "\"obem\"", &format!("\"obem\"\n{long} = 1"));
    refused(&cfg, &["(5000 characters)"]);
    let cfg = config_with(&rec, "m.toml", "\"obem\"", &format!("\"{long}\\u001b[2J\""));
    refused(&cfg, &["key `model`: unknown model", "(5004 characters)"]);
    let cfg = config_with(&rec, "n.toml", "\"obem\"", "\"o\\u001b[2Jbem\"");
    refused(&cfg, &["unknown model `o\\u{1b}[2Jbem`"]);
}
