//! The paper study (default scenario, 100 runs, seed 1) reproduces the committed final RMSEs of
//! docs/figures/paper-2013/summary.json, and `--check` refuses a scenario without committed
//! outputs. Only the output files are read, not the simulation's types.

use serde_json::Value;
use std::path::Path;
use std::process::Command;

#[allow(dead_code)]
#[path = "../src/check.rs"]
mod check;

const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/..");

fn read_json(p: &Path) -> Value {
    let text = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn final_rmse_matches_the_committed_summary() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("paper-2013");
    let o = Command::new(env!("CARGO_BIN_EXE_xtask"))
        .current_dir(ROOT)
        .args(["reproduce-paper", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "reproduce-paper failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let fresh = read_json(&out.join("summary.json"));
    let committed = read_json(&Path::new(ROOT).join("docs/figures/paper-2013/summary.json"));
    for (k, v) in [("runs", 100), ("seed", 1)] {
        assert_eq!(fresh[k], v, "fresh {k}");
        assert_eq!(committed[k], v, "committed {k}");
    }
    let c = check::compare_trees(&committed["final_rmse"], &fresh["final_rmse"], "final_rmse");
    assert!(
        c.matches(),
        "final_rmse differs from docs/figures/paper-2013/summary.json:\n{}",
        c.differences.join("\n")
    );
    assert_eq!(c.numbers, 28, "numbers compared under final_rmse");
}

#[test]
fn check_without_committed_outputs_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(Path::new(ROOT).join("scenarios/paper-2013.toml")).unwrap();
    let file = dir.path().join("nodocs.toml");
    std::fs::write(
        &file,
        text.replacen("name = \"paper-2013\"", "name = \"no-such-docs-folder\"", 1),
    )
    .unwrap();
    let out = dir.path().join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_xtask"))
        .current_dir(ROOT)
        .args(["reproduce-paper", "--check", "--scenario"])
        .arg(&file)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("docs/figures/no-such-docs-folder"), "{err}");
    assert!(!out.exists(), "output written despite the error");
}

#[test]
fn check_reports_differences_with_exit_code_1() {
    // Two runs instead of the committed 100: `runs` and the RMSEs differ.
    let o = Command::new(env!("CARGO_BIN_EXE_xtask"))
        .current_dir(ROOT)
        .args(["reproduce-paper", "--check", "--runs", "2"])
        .output()
        .unwrap();
    let (out, err) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    assert_eq!(o.status.code(), Some(1), "{out}\n{err}");
    assert!(
        out.lines()
            .any(|l| l == "runs: committed 100, fresh 2 (relative difference 9.800e-1)"),
        "{out}"
    );
    // The committed value as the committed file holds it (regenerating the figures moves it
    // in its last digits).
    let committed = read_json(&Path::new(ROOT).join("docs/figures/paper-2013/summary.json"));
    let pitch = &committed["final_rmse"]["radar1"]["aam"]["pitch_deg"];
    assert!(pitch.is_number(), "{pitch}");
    let want = format!("final_rmse.radar1.aam.pitch_deg: committed {pitch}, fresh ");
    assert!(out.lines().any(|l| l.starts_with(&want)), "{want}\n{out}");
    assert!(!out.contains("matches"), "{out}");
}
