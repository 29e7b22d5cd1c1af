//! Output folders under faults (issue 15 item 6): an unwritable place refused before the work,
//! concurrent runs into one `--out` in turn, leftovers of dead runs removed (and only those),
//! Ctrl-C cleaning up.

mod common;
use common::*;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn recording(dir: &Path) -> PathBuf {
    let scenario = write(dir, "small.toml", &set(&paper_scenario(), "scans", "30"));
    simulate(dir, &scenario, 3, "obem")
}

fn estimate(config: &Path, out: &Path) -> std::process::Output {
    run(&[
        "estimate",
        "--config",
        config.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ])
}

/// Files next to `out` that belong to it (temporary folders, lock files).
fn beside(out: &Path) -> Vec<String> {
    let name = format!(".{}.", out.file_name().unwrap().to_string_lossy());
    listing(out.parent().unwrap())
        .into_iter()
        .filter(|n| n.starts_with(&name))
        .collect()
}

/// A run that waits forever for its plots (a named pipe no one writes), with its temporary
/// folder already made.
fn stuck_run(dir: &Path, rec: &Path, out: &Path) -> Child {
    let fifo = dir.join("never.fifo");
    if !fifo.exists() {
        assert!(
            Command::new("mkfifo")
                .arg(&fifo)
                .status()
                .unwrap()
                .success()
        );
    }
    let text = std::fs::read_to_string(rec.join("estimate.toml"))
        .unwrap()
        .replacen(
            "plots = \"radar1_plots.csv\"",
            &format!("plots = \"{}\"", fifo.display()),
            1,
        );
    let config = write(rec, "stuck.toml", &text);
    let child = Command::new(BIN)
        .args(["estimate", "--config", config.to_str().unwrap(), "--out"])
        .arg(out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while !beside(out).iter().any(|n| n.contains(".partial-")) {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "no temporary folder"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    child
}

/// A folder this process cannot write into: a read-only one, or (when running as root, which
/// ignores permissions) the kernel's `/sys`.
fn unwritable(dir: &Path) -> Option<PathBuf> {
    use std::os::unix::fs::PermissionsExt;
    let ro = dir.join("read-only");
    std::fs::create_dir(&ro).unwrap();
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o555)).unwrap();
    if std::fs::create_dir(ro.join("probe")).is_err() {
        return Some(ro);
    }
    let sys = Path::new("/sys");
    (sys.is_dir() && std::fs::create_dir(sys.join("registration-probe")).is_err())
        .then(|| sys.to_path_buf())
}

#[test]
fn an_unwritable_place_is_refused_before_the_work() {
    let dir = tempfile::tempdir().unwrap();
    let rec = recording(dir.path());
    let Some(place) = unwritable(dir.path()) else {
        eprintln!("skipped: no unwritable folder on this machine");
        return;
    };
    for out in [place.join("result"), place.join("new").join("result")] {
        let o = estimate(&rec.join("estimate.toml"), &out);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(
            err.starts_with(&format!("error: {}: cannot ", out.display())),
            "{err}"
        );
        assert!(err.contains("choose another --out"), "{err}");
        assert!(!err.contains(".partial"), "names a temporary path: {err}");
        assert!(o.stdout.is_empty(), "the estimate ran");
    }
    let _ = std::fs::remove_dir(dir.path().join("read-only/probe"));
}

#[test]
fn a_missing_parent_is_made_and_removed_again_on_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let rec = recording(dir.path());
    let out = dir.path().join("a/b/result");
    ok(&[
        "estimate",
        "--config",
        rec.join("estimate.toml").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(out.join("biases.toml").exists());
    // Bad input found after the folders were made (a missing plot file): all removed again.
    let text = std::fs::read_to_string(rec.join("estimate.toml")).unwrap();
    let bad = write(
        &rec,
        "bad.toml",
        &text.replacen("radar1_plots.csv", "missing.csv", 1),
    );
    let o = estimate(&bad, &dir.path().join("c/d/result"));
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(!dir.path().join("c").exists(), "parents left behind");
}

#[test]
fn concurrent_runs_into_one_folder_succeed_in_turn() {
    let dir = tempfile::tempdir().unwrap();
    let rec = recording(dir.path());
    let out = dir.path().join("result");
    let config = rec.join("estimate.toml");
    let runs: Vec<Child> = (0..4)
        .map(|_| {
            Command::new(BIN)
                .args(["estimate", "--config", config.to_str().unwrap(), "--out"])
                .arg(&out)
                .stdout(Stdio::null())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap()
        })
        .collect();
    for r in runs {
        let o = r.wait_with_output().unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
    }
    assert_eq!(
        listing(&out),
        [
            "biases.json",
            "biases.toml",
            "estimates.png",
            "estimates.svg",
            "history.csv",
            "rectified_radar1.csv",
            "rectified_radar2.csv",
            "rejected.csv",
            "residuals.csv"
        ]
    );
    assert!(beside(&out).is_empty(), "{:?}", beside(&out));
}

#[test]
fn leftovers_of_dead_runs_are_removed_and_only_those() {
    let dir = tempfile::tempdir().unwrap();
    let rec = recording(dir.path());
    let out = dir.path().join("result");
    let config = rec.join("estimate.toml");
    // A run killed (no chance to clean up) leaves its temporary folder.
    let mut killed = stuck_run(dir.path(), &rec, &out);
    killed.kill().unwrap();
    killed.wait().unwrap();
    let dead: Vec<String> = beside(&out);
    assert_eq!(dead.len(), 1, "{dead:?}");
    // A live run's folder: its owner lock is held (here by this test).
    let live = dir.path().join(".result.partial-1-live");
    std::fs::create_dir(&live).unwrap();
    let owner = std::fs::File::create(live.join(".owner")).unwrap();
    owner.lock().unwrap();
    // A previous result moved aside by a run that died while renaming: put back.
    let old = dir.path().join(".result.old-1");
    std::fs::create_dir(&old).unwrap();
    std::fs::write(old.join("biases.toml"), "previous").unwrap();

    let o = estimate(&config, &out);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("removed"), "{}", stderr(&o));
    assert!(stderr(&o).contains("put back"), "{}", stderr(&o));
    assert_eq!(beside(&out), [".result.partial-1-live"]);
    assert!(!dir.path().join(&dead[0]).exists());
    // Once its owner is gone, the next run removes it too.
    drop(owner);
    let o = estimate(&config, &out);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(beside(&out).is_empty(), "{:?}", beside(&out));
}

#[test]
fn ctrl_c_removes_the_temporary_folder() {
    let dir = tempfile::tempdir().unwrap();
    let rec = recording(dir.path());
    let out = dir.path().join("result");
    for signal in ["-INT", "-TERM"] {
        let child = stuck_run(dir.path(), &rec, &out);
        let pid = child.id().to_string();
        assert!(
            Command::new("kill")
                .args([signal, &pid])
                .status()
                .unwrap()
                .success()
        );
        let o = child.wait_with_output().unwrap();
        assert_eq!(o.status.code(), Some(130), "{signal}: {}", stderr(&o));
        assert!(stderr(&o).contains("interrupted"), "{}", stderr(&o));
        assert!(beside(&out).is_empty(), "{signal}: {:?}", beside(&out));
        assert!(!out.exists());
    }
}
