//! A study split into shards at block boundaries, written to shard files, read back and merged,
//! gives the unsharded study's sums bit for bit; mismatched or missing shards are refused.

mod common;
use common::in_pool;

use registration_sim::shard::{ShardFile, merge, scenario_fingerprint};
use registration_sim::sweep::{ANGLE_NOISE_DEG, Sweep, SweepSpec};
use registration_sim::*;

fn paper(runs: usize, scans: usize) -> Scenario {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/paper-2013.toml"
    );
    let mut s = Scenario::load(std::path::Path::new(path)).unwrap();
    s.runs = runs;
    s.scans = scans;
    s
}

/// Every sum, count and the runs, as bits.
fn bits(acc: &Accumulator) -> (Vec<u64>, Vec<usize>, usize) {
    let sums = (0..acc.scans())
        .flat_map(|k| acc.sums(k).iter().map(|x| x.to_bits()))
        .collect();
    let counts = (0..acc.scans()).map(|k| acc.count(k)).collect();
    (sums, counts, acc.runs())
}

/// Shard `k` of `n` of `sc`, through its file's text.
fn shard(study: &Study, k: usize, n: usize) -> (String, ShardFile) {
    let spec = ShardSpec { index: k, count: n };
    let p = study
        .run_partial(spec.runs(study.scenario().runs), &|_| {})
        .unwrap();
    let file = ShardFile::new("test", study.scenario(), None, spec, vec![p], 0.5);
    let name = spec.file_name();
    let text = file.to_json();
    (name.clone(), ShardFile::from_json(&text, &name).unwrap())
}

#[test]
fn shards_merge_into_the_unsharded_bits() {
    // Ten whole blocks, and ten and one of a single run.
    for runs in [10 * BLOCK_RUNS, 10 * BLOCK_RUNS + 1] {
        let study = Study::new(paper(runs, 25)).unwrap();
        let whole = in_pool(2, || study.run(&|_| {}).unwrap());
        assert_eq!(whole, in_pool(1, || study.run(&|_| {}).unwrap()));
        // Twelve shards of ten or eleven blocks: some are empty.
        for n in [1, 2, 3, 4, 7, 12] {
            let mut files: Vec<(String, ShardFile)> = (1..=n)
                .map(|k| in_pool(1 + k % 2, || shard(&study, k, n)))
                .collect();
            files.reverse(); // The order of the files does not matter.
            let merged = merge(&files).unwrap();
            assert_eq!(merged.shards, n);
            assert_eq!(merged.partials.len(), 1);
            let acc = merged.partials[0].accumulator();
            assert_eq!(bits(&acc), bits(&whole), "{runs} runs in {n} shards");
            assert_eq!(acc, whole);
            assert_eq!(merged.seconds, 0.5 * n as f64);
            assert_eq!(merged.scenario, *study.scenario());
        }
    }
}

#[test]
fn shards_of_a_sweep_merge_into_the_unsharded_sweep() {
    let spec = SweepSpec {
        parameter: ANGLE_NOISE_DEG.into(),
        values: vec![0.05, 0.5],
    };
    let sweep = Sweep::new(paper(20, 15), spec.clone(), "paper").unwrap();
    let whole = sweep.run_partial(0..20, &|_, _| {}).unwrap();
    let n = 3;
    let files: Vec<(String, ShardFile)> = (1..=n)
        .map(|k| {
            let s = ShardSpec { index: k, count: n };
            let parts = sweep.run_partial(s.runs(20), &|_, _| {}).unwrap();
            let f = ShardFile::new("sweep", sweep.base(), Some(spec.clone()), s, parts, 0.0);
            let text = f.to_json();
            (s.file_name(), ShardFile::from_json(&text, "f").unwrap())
        })
        .collect();
    let merged = merge(&files).unwrap();
    assert_eq!(merged.header.sweep.as_ref(), Some(&spec));
    assert_eq!(merged.partials.len(), 2);
    for (m, w) in merged.partials.iter().zip(&whole) {
        assert_eq!(bits(&m.accumulator()), bits(&w.accumulator()));
    }
    // The values differ: the sweep did set the noise.
    assert_ne!(whole[0].accumulator(), whole[1].accumulator());
    // Run whole, each value kept as its accumulator: the same bits.
    let accs = sweep.run(&|_, _| {}).unwrap();
    assert_eq!(accs.len(), 2);
    for (a, w) in accs.iter().zip(&whole) {
        assert_eq!(bits(a), bits(&w.accumulator()));
    }
    // And each value's study is the study of its scenario alone.
    let alone = Study::new(spec.scenario_at(sweep.base(), 0.5, "paper").unwrap())
        .unwrap()
        .run(&|_| {})
        .unwrap();
    assert_eq!(bits(&alone), bits(&accs[1]));
}

#[test]
fn shards_cover_the_runs_in_whole_blocks() {
    for runs in [1, 4, 5, 40, 41, 1000] {
        for n in 1..=9 {
            let mut next = 0;
            for k in 1..=n {
                let r = ShardSpec { index: k, count: n }.runs(runs);
                assert_eq!(r.start, next, "{runs} runs, shard {k}/{n}");
                assert!(r.start.is_multiple_of(BLOCK_RUNS));
                assert!(r.end.is_multiple_of(BLOCK_RUNS) || r.end == runs);
                next = r.end;
            }
            assert_eq!(next, runs);
        }
    }
    // As even as whole blocks allow: 63 blocks of 16 runs (the last of 8) in 4 shards (15, 16,
    // 16, 16 blocks).
    let sizes: Vec<usize> = (1..=4)
        .map(|k| ShardSpec { index: k, count: 4 }.runs(1000).len())
        .collect();
    assert_eq!(BLOCK_RUNS, 16);
    assert_eq!(sizes, [240, 256, 256, 248]);
    assert_eq!(
        "2/4".parse::<ShardSpec>().unwrap(),
        ShardSpec { index: 2, count: 4 }
    );
    for bad in ["0/4", "5/4", "a/4", "4", "", "1/0", "-1/4"] {
        let e = bad.parse::<ShardSpec>().unwrap_err();
        assert!(e.contains("use K/N with 1 <= K <= N"), "{bad}: {e}");
    }
    assert_eq!(
        ShardSpec { index: 3, count: 8 }.file_name(),
        "shard-3-of-8.json"
    );
}

#[test]
fn missing_duplicate_and_mismatched_shards_are_refused() {
    let study = Study::new(paper(16, 5)).unwrap();
    let files: Vec<(String, ShardFile)> = (1..=4).map(|k| shard(&study, k, 4)).collect();
    let err = |files: &[(String, ShardFile)]| merge(files).unwrap_err().to_string();

    let e = err(&[files[0].clone(), files[1].clone(), files[3].clone()]);
    assert_eq!(
        e,
        "--merge: shard 3/4 missing (every shard 1/4 to 4/4 is needed)"
    );
    let e = err(&files[..1]);
    assert!(e.contains("shards 2/4, 3/4, 4/4 missing"), "{e}");
    let mut twice = files.clone();
    twice.push(("copy.json".into(), files[2].1.clone()));
    assert_eq!(
        err(&twice),
        "copy.json: shard 3/4 is also given as shard-3-of-4.json"
    );
    assert_eq!(err(&[]), "--merge: no shard files given");

    // Another seed, other runs, another scenario, another split.
    let other = |sc: Scenario, k: usize, n: usize| shard(&Study::new(sc).unwrap(), k, n);
    let mut seed = paper(16, 5);
    seed.seed = 2;
    let mut mixed = files.clone();
    mixed[1] = other(seed, 2, 4);
    let e = err(&mixed);
    assert_eq!(
        e,
        "shard-2-of-4.json: seed 2 differs from shard-1-of-4.json's 1: shards of different studies cannot be merged"
    );
    mixed[1] = other(paper(20, 5), 2, 4);
    assert!(err(&mixed).contains("runs 20 differs from shard-1-of-4.json's 16"));
    let mut noise = paper(16, 5);
    noise.ships[1].radar.sigma_range_m = 51.0;
    mixed[1] = other(noise, 2, 4);
    assert!(
        err(&mixed).contains(": scenario (SHA-256) "),
        "{}",
        err(&mixed)
    );
    mixed[1] = other(paper(16, 5), 2, 3);
    assert!(err(&mixed).contains("shard count 3 differs from shard-1-of-4.json's 4"));
    let mut task = files.clone();
    task[3].1.header.task = "sweep".into();
    assert!(err(&task).contains("task sweep differs"));
}

#[test]
fn bad_shard_files_are_refused_with_the_reason() {
    // Two blocks, one per shard.
    let runs = 2 * BLOCK_RUNS;
    let study = Study::new(paper(runs, 3)).unwrap();
    let spec = ShardSpec { index: 1, count: 2 };
    let p = study.run_partial(spec.runs(runs), &|_| {}).unwrap();
    let text = ShardFile::new("t", study.scenario(), None, spec, vec![p], 0.0).to_json();
    let read = |t: &str| ShardFile::from_json(t, "s.json").unwrap_err().to_string();
    assert!(read("{").starts_with("s.json: not a shard file (not JSON"));
    // A file of the format before the sums of squares is refused by name.
    assert!(
        read(&text.replace("registration-sim shard 2", "registration-sim shard 1"))
            .contains("format `registration-sim shard 1` is not `registration-sim shard 2`")
    );
    assert_eq!(
        read("{}"),
        "s.json: not a shard file (no `format`; shard files say `registration-sim shard 2`)"
    );
    assert!(
        read(&text.replace("registration-sim shard 2", "other 2"))
            .contains("format `other 2` is not `registration-sim shard 2`")
    );
    let v = env!("CARGO_PKG_VERSION");
    assert!(
        read(&text.replace(&format!("\"version\":\"{v}\""), "\"version\":\"0.0.1\""))
            .contains("written by registration-sim 0.0.1, this is")
    );
    // An edited scenario no longer matches its hash.
    let edited = text.replace("sigma_range_m = 50.0", "sigma_range_m = 5.0");
    assert_ne!(edited, text);
    assert!(read(&edited).contains("does not match its scenario_sha256"));
    assert!(
        read(&text.replace(
            &format!("\"run_range\":[0,{BLOCK_RUNS}]"),
            &format!("\"run_range\":[0,{runs}]")
        ))
        .contains(&format!("runs 0..{runs} are not shard 1/2's"))
    );
    assert!(
        read(&text.replace("\"shard\":[1,2]", "\"shard\":[3,2]")).contains("shard 3/2 is not K/N")
    );
    assert!(
        read(&text.replace(
            &format!("\"block_runs\":{BLOCK_RUNS}"),
            &format!("\"block_runs\":{runs}")
        ))
        .contains(&format!("blocks of {runs} runs"))
    );
    // A sum's partials are read back exactly, in any order.
    let back = ShardFile::from_json(&text, "s.json").unwrap();
    let a = back.partials[0].accumulator();
    let b = study
        .run_partial(spec.runs(runs), &|_| {})
        .unwrap()
        .accumulator();
    assert_eq!(a, b);
}

#[test]
fn the_scenario_hash_ignores_layout_and_comments() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/paper-2013.toml"
    );
    let text = std::fs::read_to_string(path).unwrap();
    let a = Scenario::from_toml_str(&text, "a").unwrap();
    let commented = format!("# another comment\n\n{}", text.replace(" = ", "="));
    let b = Scenario::from_toml_str(&commented, "b").unwrap();
    let (ta, ha) = scenario_fingerprint(&a);
    assert_eq!(ha, scenario_fingerprint(&b).1);
    assert_eq!(ha.len(), 64);
    // The text is the scenario.
    assert_eq!(Scenario::from_toml_str(&ta, "t").unwrap(), a);
    let mut c = a.clone();
    c.seed = 2;
    assert_ne!(scenario_fingerprint(&c).1, ha);
}
