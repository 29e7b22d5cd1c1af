//! The command-line sessions the book and the README show, run as written: each
//! `tests/sessions/NAME.md` is included into a chapter of `docs/book` and run here by trycmd, in
//! a scratch folder holding a copy of the repository's `scenarios/` (what the sessions' paths
//! name); the README's in an empty folder. In an output, `...` on its own line elides lines and
//! `[..]` part of a line.

use std::path::Path;

#[test]
fn the_books_sessions_run_as_written() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let scratch = tempfile::tempdir().unwrap();
    let mut sessions = 0;
    for entry in std::fs::read_dir(root.join("tests/sessions")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "md") {
            continue;
        }
        let name = path.file_stem().unwrap().to_str().unwrap().to_string();
        std::fs::copy(&path, scratch.path().join(format!("{name}.md"))).unwrap();
        // NAME.in is the sessions' working folder; NAME.out (empty) makes trycmd run them in a
        // copy of it, one after the other.
        let input = scratch.path().join(format!("{name}.in/scenarios"));
        std::fs::create_dir_all(&input).unwrap();
        for s in std::fs::read_dir(root.join("../../scenarios")).unwrap() {
            let s = s.unwrap().path();
            std::fs::copy(&s, input.join(s.file_name().unwrap())).unwrap();
        }
        let out = scratch.path().join(format!("{name}.out"));
        std::fs::create_dir_all(&out).unwrap();
        std::fs::write(out.join(".keep"), "").unwrap();
        sessions += 1;
    }
    assert!(sessions >= 3, "{sessions} sessions in tests/sessions");
    // The README's session, in an empty folder: it names a built-in scenario, no file.
    std::fs::copy(
        root.join("../../README.md"),
        scratch.path().join("readme.md"),
    )
    .unwrap();
    std::fs::create_dir_all(scratch.path().join("readme.in")).unwrap();
    std::fs::create_dir_all(scratch.path().join("readme.out")).unwrap();
    std::fs::write(scratch.path().join("readme.out/.keep"), "").unwrap();
    trycmd::TestCases::new()
        .register_bin(
            "radar-registration",
            trycmd::cargo::cargo_bin!("radar-registration"),
        )
        .case(scratch.path().join("*.md"));
}
