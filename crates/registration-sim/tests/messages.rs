//! Scenario errors quote the file safely and name the key: duplicates, encodings, control
//! characters, long values.

use registration_sim::{BUILT_IN, Scenario};

fn paper() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/paper-2013.toml"
    ))
    .unwrap()
}

#[test]
fn a_duplicate_key_or_table_is_named() {
    let text = paper();
    let e = Scenario::from_toml_str(
        &text.replacen("scans = 200", "scans = 200\nscans = 3", 1),
        "s",
    )
    .unwrap_err();
    assert_eq!(e.key_name(), "scans", "{e}");
    let line = text[..text.find("scans = 200").unwrap()].lines().count() + 2;
    assert_eq!(e.position().map(|(l, _)| l as usize), Some(line), "{e}");
    assert!(e.message.contains("given once"), "{e}");
    let e = Scenario::from_toml_str(
        &text.replacen(
            "[fusion_centre]",
            "[estimator]\nprior_range_m = 1.0\n[fusion_centre]",
            1,
        ),
        "s",
    )
    .unwrap_err();
    assert!(e.key_name().starts_with("estimator"), "{e}");
    let e = Scenario::from_toml_str(
        &text.replacen(
            "sigma_range_m = 50.0",
            "sigma_range_m = 50.0\nsigma_range_m = 5.0",
            1,
        ),
        "s",
    )
    .unwrap_err();
    assert_eq!(e.key_name(), "ships[0].radar.sigma_range_m", "{e}");
}

#[test]
fn a_latin1_file_is_refused_at_its_line() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("latin1.toml");
    let mut bytes = paper().into_bytes();
    let at = bytes.windows(4).position(|w| w == b"Wang").unwrap();
    bytes[at + 1] = 0xe9; // "Wéng" in Latin-1
    std::fs::write(&p, &bytes).unwrap();
    let e = Scenario::load(&p).unwrap_err();
    let before = &bytes[..at];
    let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
    let col = at
        - before
            .iter()
            .rposition(|&b| b == b'\n')
            .map_or(0, |i| i + 1)
        + 2;
    assert_eq!(e.position(), Some((line as u64, col as u64)), "{e}");
    assert!(e.to_string().contains("`\\xE9ng"), "{e}");
    assert!(e.message.contains("not UTF-8"), "{e}");
}

#[test]
fn control_characters_are_escaped_and_long_names_cut() {
    let text = paper().replacen("model = \"aam\"", "model = \"a\\u001b[2Jam\"", 1);
    let e = Scenario::from_toml_str(&text, "s").unwrap_err().to_string();
    assert!(!e.contains('\x1b') && e.contains("a\\u{1b}[2Jam"), "{e}");
    let long = "y".repeat(5000);
    let text = paper().replacen("scans = 200", &format!("scans = 200\nx{long} = 1"), 1);
    let e = Scenario::from_toml_str(&text, "s").unwrap_err().to_string();
    assert!(e.len() < 600 && e.contains("(5001 characters)"), "{e}");
    let text = paper().replacen("model = \"aam\"", &format!("model = \"{long}\""), 1);
    let e = Scenario::from_toml_str(&text, "s").unwrap_err().to_string();
    assert!(e.len() < 600 && e.contains("(5000 characters)"), "{e}");
    let e = Scenario::from_toml_str(&paper().replacen("scans = 200", "scans = \"many\"", 1), "s")
        .unwrap_err();
    assert_eq!(e.key_name(), "scans", "{e}");
}

#[test]
fn a_huge_file_is_not_read_whole() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("big.toml");
    std::fs::write(&p, vec![b'#'; 3 << 20]).unwrap();
    let e = Scenario::load(&p).unwrap_err();
    assert!(e.message.contains("larger than 1048576 bytes"), "{e}");
}

#[test]
fn keys_after_wide_characters_are_found() {
    // A bare key right after a two-byte character (was a panic: found by fuzzing).
    let text = "\u{63b}scans = x";
    assert_eq!(
        registration_sim::toml_key_at(text, text.len()).as_deref(),
        Some("scans")
    );
    assert!(Scenario::from_toml_str(text, "s").is_err());
}

/// A built-in scenario by name is the repository's file of that name; every one of them loads;
/// a path that is neither a file nor a built-in name is refused naming the built-in ones.
#[test]
fn built_in_scenarios_are_the_repositorys_files() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    assert_eq!(
        files.len(),
        BUILT_IN.len(),
        "every scenario file is built in"
    );
    for (name, text) in BUILT_IN {
        let file = dir.join(format!("{name}.toml"));
        assert_eq!(std::fs::read_to_string(&file).unwrap(), text, "{name}");
        let by_name = Scenario::load(std::path::Path::new(name)).unwrap();
        assert_eq!(by_name, Scenario::load(&file).unwrap(), "{name}");
    }
    let e = Scenario::load(std::path::Path::new("paper-2014")).unwrap_err();
    assert_eq!(e.file, "paper-2014");
    assert!(
        e.message.contains("a built-in scenario: paper-2013, "),
        "{e}"
    );
}
