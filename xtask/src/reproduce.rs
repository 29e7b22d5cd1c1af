//! `reproduce-paper`: the study, the measurements beside it (run 0's geometry, update timings,
//! Propositions 1 and 2), its shards, and `--check`.

use super::*;
use registration_estimators::{
    BiasModel, Gramian, PairBlocks, PriorSigmas, RadarObservation, RegistrationFilter,
};
use registration_frames::EnuFrame;
use registration_sensor::{
    AttitudeBiases, Radar, attitude_induced_errors_exact, proposition2_first_order,
};
use registration_sim::bounds::ScanBounds;
use registration_sim::shard::{Merged, ShardFile};

/// `--check`: runs the study into `out` (a temporary folder if `None`, removed on return) and
/// compares its summary.json with `committed_path`, named `name` in the messages. Only the output
/// files are read, so this does not depend on the simulation's types. `Ok(false)`: differences
/// (printed).
pub(crate) fn check_against(
    sc: Scenario,
    out: Option<PathBuf>,
    committed_path: &Path,
    name: &str,
) -> Res<bool> {
    let read = |p: &Path| -> Res<serde_json::Value> {
        let text = std::fs::read_to_string(p).map_err(|e| format!("{}: {e}", p.display()))?;
        Ok(serde_json::from_str(&text).map_err(|e| format!("{}: {e}", p.display()))?)
    };
    let committed = read(committed_path)?;
    let tmp; // Removed when this function returns.
    let out = match out {
        Some(o) => o,
        None => {
            tmp = tempfile::tempdir()?;
            tmp.path().join(&sc.name)
        }
    };
    reproduce(sc, &out)?;
    let fresh = read(&out.join("summary.json"))?;
    let c = check::compare_summaries(&committed, &fresh);
    for d in &c.differences {
        println!("{d}");
    }
    for i in &c.ignored {
        eprintln!("not compared: {i}");
    }
    if c.matches() {
        println!(
            "matches {} within {:e} ({} numbers compared)",
            name,
            check::RELATIVE_TOLERANCE,
            c.numbers
        );
        Ok(true)
    } else {
        eprintln!(
            "error: {} difference(s) from {} ({} numbers compared)",
            c.differences.len(),
            committed_path.display(),
            c.numbers
        );
        Ok(false)
    }
}

/// Everything that is measured, before anything is written.
pub(crate) struct Results {
    pub(crate) acc: Accumulator,
    pub(crate) study_s: f64,
    pub(crate) aam_update_ns: f64,
    pub(crate) obem_update_ns: f64,
    pub(crate) null_directions: Vec<String>,
    pub(crate) merged_condition: f64,
    pub(crate) merged_first_full_rank: Option<usize>,
    pub(crate) exact_merged_rank: usize,
    pub(crate) exact_merged_eigen: [f64; 2],
    pub(crate) merged_eigen: [f64; 2],
    pub(crate) prop2: Vec<(String, f64, f64, f64)>,
    /// The merged model's CRLB and Bayesian bound after every scan of run 0's trajectory.
    pub(crate) bounds: ScanBounds,
}

/// The study of `sc`, refused unless it has the paper's shape (two ships, one target, the
/// estimators `aam` and `obem`).
pub(crate) fn paper_study(sc: Scenario) -> Res<Study> {
    let study = Study::new(sc)?;
    check_shape(&study)?;
    Ok(study)
}

/// Refuses a study without the paper's shape.
pub(crate) fn check_shape(study: &Study) -> Res<()> {
    if study.radars().len() != 2 || study.scenario().all_targets().len() != 1 {
        return Err("reproduce-paper needs the paper's shape: two ships and one target".into());
    }
    if let Some(missing) = pm::ALL.iter().find(|m| study.metrics().index(m).is_none()) {
        return Err(format!(
            "reproduce-paper needs the estimators `aam` and `obem` (models aam and obem): metric {missing} is missing"
        )
        .into());
    }
    Ok(())
}

/// A progress bar of `runs` runs named `name`.
pub(crate) fn bar(runs: usize, name: &str) -> Res<indicatif::ProgressBar> {
    let bar = indicatif::ProgressBar::new(runs as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} runs, {elapsed}")?
            .progress_chars("=> "),
    );
    bar.set_message(name.to_string());
    Ok(bar)
}

/// The whole study of `sc`, then every output into `out`.
pub(crate) fn reproduce(sc: Scenario, out: &Path) -> Res<()> {
    let study = paper_study(sc.clone())?;
    let bar = bar(sc.runs, &sc.name)?;
    let t = Instant::now();
    let acc = study.run(&|n| bar.set_position(n as u64))?;
    let study_s = t.elapsed().as_secs_f64();
    bar.finish_and_clear();
    eprintln!(
        "{}: {} runs × {} scans in {:.3} s",
        sc.name, sc.runs, sc.scans, study_s
    );
    finish(&study, acc, study_s, out)
}

/// Shard `shard` of the study of `sc`, written to `dir/shard-K-of-N.json`.
pub(crate) fn shard(sc: Scenario, shard: ShardSpec, dir: &Path) -> Res<()> {
    let study = paper_study(sc.clone())?;
    let runs = shard.runs(sc.runs);
    let bar = bar(runs.len(), &format!("{} shard {shard}", sc.name))?;
    let t = Instant::now();
    let partial = study.run_partial(runs.clone(), &|n| bar.set_position(n as u64))?;
    let seconds = t.elapsed().as_secs_f64();
    bar.finish_and_clear();
    eprintln!(
        "{}: shard {shard}, runs {}..{} × {} scans in {seconds:.3} s",
        sc.name, runs.start, runs.end, sc.scans
    );
    let file = ShardFile::new(shards::PAPER, &sc, None, shard, vec![partial], seconds);
    shards::write_shard(dir, &file)
}

/// Every output of merged shards into `out`.
pub(crate) fn from_merged(m: Merged, out: &Path) -> Res<()> {
    let study = paper_study(m.scenario.clone())?;
    let acc = m.partials[0].accumulator();
    eprintln!(
        "{}: merged {} shards ({} runs; {:.3} s of study in all)",
        m.scenario.name,
        m.shards,
        acc.runs(),
        m.seconds
    );
    finish(&study, acc, m.seconds, out)
}

/// What is measured beside the study (run 0's geometry, update timings, Propositions 1 and 2),
/// then every output into `out`.
fn finish(study: &Study, acc: Accumulator, study_s: f64, out: &Path) -> Res<()> {
    let sc = study.scenario().clone();
    // Geometry of run 0, for the update timings and the observability checks.
    let run0 = study.replay(0)?;
    let radars = study.radars();
    let sites: Vec<[EnuFrame; 2]> = run0
        .iter()
        .map(|r| [0, 1].map(|i| EnuFrame::at(r.ships[i])))
        .collect();
    let plot = |k: usize, i: usize| run0[k].measurements[0][i].expect("complete scan");
    let blocks = |k: usize| {
        let o = [0, 1].map(|i| RadarObservation {
            measurement: plot(k, i),
            site: &sites[k][i],
            noise: radars[i].noise,
        });
        PairBlocks::new(&o[0], &o[1])
    };
    let prior = sc.estimator.prior();
    let aam_update_ns = time_updates::<14>(&BiasModel::aam(), &prior, run0.len(), &blocks)?;
    let obem_update_ns = time_updates::<8>(&BiasModel::obem(), &prior, run0.len(), &blocks)?;
    let mut g_aam = Gramian::new(&BiasModel::aam(), true);
    let mut g_merged = Gramian::new(&BiasModel::merged(), true).tracking_rank();
    for k in 0..run0.len() {
        let b = blocks(k);
        g_aam.add(&b)?;
        g_merged.add(&b)?;
    }
    let aam_rep = g_aam.report()?;
    let merged_rep = g_merged.report()?;
    // The same geometry with exact positions (bias- and noise-free plots): what the geometry
    // itself can separate, without help from errors in the measured positions.
    let mut g_exact = Gramian::new(&BiasModel::merged(), true);
    for (k, rec) in run0.iter().enumerate() {
        let o = [0, 1].map(|i| RadarObservation {
            measurement: Radar::default()
                .measure_exact(&rec.target_enu_m[0][i])
                .expect("above the horizon"),
            site: &sites[k][i],
            noise: radars[i].noise,
        });
        g_exact.add(&PairBlocks::new(&o[0], &o[1]))?;
    }
    let exact_rep = g_exact.report()?;

    // Proposition 2 on this scenario: the target's first position seen by radar 1.
    let x = run0[0].target_enu_m[0][0];
    let a = radars[0].attitude;
    let prop2 = prop2_rows(&x, &a);

    // The bound the figures draw: the merged model (the truth's observable parametrisation)
    // over run 0's true trajectory, scan by scan.
    let bounds = study.bounds_per_scan(0, &BiasModel::merged())?;

    let results = Results {
        acc,
        study_s,
        aam_update_ns,
        obem_update_ns,
        null_directions: aam_rep.null_space.iter().map(|d| d.label.clone()).collect(),
        merged_condition: merged_rep.condition_number,
        merged_first_full_rank: merged_rep.first_full_rank_at,
        exact_merged_rank: exact_rep.rank,
        exact_merged_eigen: [exact_rep.eigenvalues[0], exact_rep.eigenvalues[1]],
        merged_eigen: [merged_rep.eigenvalues[0], merged_rep.eigenvalues[1]],
        prop2,
        bounds,
    };
    write_all(&sc, &results, out)
}

fn time_updates<const N: usize>(
    model: &BiasModel,
    prior: &PriorSigmas,
    pairs: usize,
    blocks: &dyn Fn(usize) -> PairBlocks,
) -> Res<f64> {
    // Build Z, H, R and update, as in the study; repeat so that each sample is well above the
    // clock, and keep the fastest of seven samples (robust to other load on the machine).
    let repeats = (5_000 / pairs.max(1)).max(1);
    let mut sink = 0.0;
    let mut ns = f64::INFINITY;
    for _ in 0..7 {
        let t = Instant::now();
        for _ in 0..repeats {
            let mut f = RegistrationFilter::<N>::new(model, prior)?;
            for k in 0..pairs {
                sink += f.update(&blocks(k))?.nis;
            }
        }
        ns = ns.min(t.elapsed().as_secs_f64() * 1e9 / (repeats * pairs) as f64);
    }
    std::hint::black_box(sink);
    Ok(ns)
}

fn prop2_rows(x: &nalgebra::Vector3<f64>, a: &AttitudeBiases) -> Vec<(String, f64, f64, f64)> {
    let e1 = attitude_induced_errors_exact(x, a);
    let l1 = proposition2_first_order(x, a);
    let e2 = attitude_induced_errors_exact(x, &a.scaled(0.5));
    let l2 = proposition2_first_order(x, &a.scaled(0.5));
    let ratio = |r1: f64, r2: f64| {
        if r2.abs() > 0.0 {
            r1.abs() / r2.abs()
        } else {
            f64::INFINITY
        }
    };
    vec![
        ("Δr_c (m)".into(), e1.range_m, l1.range_m, f64::NAN),
        (
            "Δθ_c (deg)".into(),
            e1.azimuth_rad.to_degrees(),
            l1.azimuth_rad.to_degrees(),
            ratio(
                e1.azimuth_rad - l1.azimuth_rad,
                e2.azimuth_rad - l2.azimuth_rad,
            ),
        ),
        (
            "Δε_c (deg)".into(),
            e1.elevation_rad.to_degrees(),
            l1.elevation_rad.to_degrees(),
            ratio(
                e1.elevation_rad - l1.elevation_rad,
                e2.elevation_rad - l2.elevation_rad,
            ),
        ),
    ]
}
