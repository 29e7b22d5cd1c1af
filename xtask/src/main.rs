//! Project tasks. Run `cargo xtask --help`.

mod check;
mod claims;
mod compare;
mod outputs;
mod paper_metrics;

use claims::{Claim, claims};
use outputs::write_all;
use paper_metrics as pm;

use clap::{Parser, Subcommand};
use registration_estimators::{
    BiasModel, Gramian, PairBlocks, PriorSigmas, RadarObservation, RegistrationFilter,
};
use registration_frames::EnuFrame;
use registration_plot::{Series, Style};
use registration_sensor::{
    AttitudeBiases, Radar, attitude_induced_errors_exact, proposition2_first_order,
};
use registration_sim::{Accumulator, Scenario, Study};
use serde_json::json;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Project tasks for the registration workspace.
#[derive(Parser)]
#[command(name = "xtask", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Rebuild the paper's Figures 8–10, their data, a summary and a report from a scenario.
    ///
    /// Example: cargo xtask reproduce-paper --scenario scenarios/paper-2013-arcmin.toml --runs 20
    ///
    /// With --check, the study is run as usual (into a temporary folder unless --out is given) and
    /// its summary.json is compared with the committed docs/figures/NAME/summary.json: every number
    /// within 1e-9 relative (1e-12 absolute near zero), strings and booleans exactly, except what
    /// depends on the machine's speed (the `timing` object, and `holds` and `evidence` of the claim
    /// about computation). Each difference is printed; the exit code is 1 if there is any.
    ///
    /// Example: cargo xtask reproduce-paper --check
    ReproducePaper {
        /// Scenario file (TOML).
        #[arg(long, default_value = "scenarios/paper-2013.toml")]
        scenario: PathBuf,
        /// Override the number of Monte Carlo runs.
        #[arg(long)]
        runs: Option<usize>,
        /// Override the seed.
        #[arg(long)]
        seed: Option<u64>,
        /// Output folder [default: target/reproduce-paper/NAME, NAME the scenario's name; with
        /// --check, a temporary folder, removed afterwards].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Compare the fresh summary.json with docs/figures/NAME/summary.json (NAME the scenario's
        /// name; an error if that folder does not exist); exit code 1 on any difference.
        #[arg(long)]
        check: bool,
    },
    /// Compare every estimator (kf-aam, kf-obem, kf-merged, kf-merged-iterated, ukf-merged,
    /// srukf-merged, abcm-srukf, ml, map) with the Cramér–Rao bound over a scenario's runs:
    /// comparison.json, comparison.csv, report.md and figures of RMSE over the bound.
    ///
    /// Example: cargo xtask compare-estimators --scenario scenarios/paper-2013-arcmin.toml --runs 100
    CompareEstimators {
        /// Scenario file (TOML).
        #[arg(long, default_value = "scenarios/paper-2013.toml")]
        scenario: PathBuf,
        /// Override the number of Monte Carlo runs.
        #[arg(long)]
        runs: Option<usize>,
        /// Override the seed.
        #[arg(long)]
        seed: Option<u64>,
        /// Output folder [default: target/compare-estimators/NAME, NAME the scenario's name].
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

fn main() {
    let cli = Cli::parse();
    match cli.command {
        Command::CompareEstimators {
            scenario,
            runs,
            seed,
            out,
        } => {
            let (root, sc) = load_scenario(scenario, runs, seed);
            let out = out.unwrap_or_else(|| root.join("target/compare-estimators").join(&sc.name));
            if let Err(e) = compare::compare_estimators(sc, &out) {
                eprintln!("error: {e}");
                std::process::exit(1);
            }
        }
        Command::ReproducePaper {
            scenario,
            runs,
            seed,
            out,
            check,
        } => {
            let (root, sc) = load_scenario(scenario, runs, seed);
            let root = root.as_path();
            if check {
                let name = format!("docs/figures/{}", sc.name);
                let committed = root.join(&name).join("summary.json");
                if !root.join(&name).is_dir() || !committed.is_file() {
                    eprintln!(
                        "error: --check: no committed outputs for scenario `{}`: {} does not exist",
                        sc.name,
                        committed.display()
                    );
                    std::process::exit(2);
                }
                match check_against(sc, out, &committed, &name) {
                    Ok(true) => {}
                    Ok(false) => std::process::exit(1),
                    Err(e) => {
                        eprintln!("error: {e}");
                        std::process::exit(1);
                    }
                }
                return;
            }
            let out = out.unwrap_or_else(|| root.join("target/reproduce-paper").join(&sc.name));
            if let Err(e) = reproduce(sc, &out) {
                eprintln!("error: {e}");
                std::process::exit(1);
            }
        }
    }
}

/// The workspace root and the scenario at `path` (relative to the root unless it exists as
/// given) with `runs` and `seed` applied; exits with code 2 on a bad scenario or `--runs 0`.
fn load_scenario(path: PathBuf, runs: Option<usize>, seed: Option<u64>) -> (PathBuf, Scenario) {
    // Paths are relative to the workspace root, wherever cargo was started.
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("workspace root")
        .to_path_buf();
    let path = if path.is_absolute() || path.exists() {
        path
    } else {
        root.join(path)
    };
    let mut sc = match Scenario::load(&path) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    };
    if let Some(r) = runs {
        if r == 0 {
            eprintln!("error: --runs must be at least 1");
            std::process::exit(2);
        }
        sc.runs = r;
    }
    if let Some(s) = seed {
        sc.seed = s;
    }
    (root, sc)
}

type Res<T> = Result<T, Box<dyn std::error::Error>>;

/// `--check`: runs the study into `out` (a temporary folder if `None`, removed on return) and
/// compares its summary.json with `committed_path`, named `name` in the messages. Only the output
/// files are read, so this does not depend on the simulation's types. `Ok(false)`: differences
/// (printed).
fn check_against(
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
struct Results {
    acc: Accumulator,
    study_s: f64,
    aam_update_ns: f64,
    obem_update_ns: f64,
    null_directions: Vec<String>,
    merged_condition: f64,
    merged_first_full_rank: Option<usize>,
    exact_merged_rank: usize,
    exact_merged_eigen: [f64; 2],
    merged_eigen: [f64; 2],
    prop2: Vec<(String, f64, f64, f64)>,
}

fn reproduce(sc: Scenario, out: &Path) -> Res<()> {
    let study = Study::new(sc.clone())?;
    if study.radars().len() != 2 || sc.all_targets().len() != 1 {
        return Err("reproduce-paper needs the paper's shape: two ships and one target".into());
    }
    if let Some(missing) = pm::ALL.iter().find(|m| study.metrics().index(m).is_none()) {
        return Err(format!(
            "reproduce-paper needs the estimators `aam` and `obem` (models aam and obem): metric {missing} is missing"
        )
        .into());
    }
    let bar = indicatif::ProgressBar::new(sc.runs as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} runs, {elapsed}")?
            .progress_chars("=> "),
    );
    bar.set_message(sc.name.clone());
    let t = Instant::now();
    let acc = study.run(&|n| bar.set_position(n as u64))?;
    let study_s = t.elapsed().as_secs_f64();
    bar.finish_and_clear();
    eprintln!(
        "{}: {} runs × {} scans in {:.3} s",
        sc.name, sc.runs, sc.scans, study_s
    );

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
