//! Project tasks. Run `cargo xtask --help`.

mod check;
mod claims;
mod compare;
mod compare_async;
mod outputs;
mod paper_metrics;
mod reproduce;
mod shards;
mod sweep;

use claims::{Claim, Verdict, claims};
use outputs::write_all;
use paper_metrics as pm;
use reproduce::Results;

use clap::{Parser, Subcommand};
use registration_sim::{Accumulator, Scenario, ShardSpec, Study};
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
    /// depends on the machine's speed (the `timing` object, and `holds`, `verdict` and `evidence` of the claim
    /// about computation). Each difference is printed; the exit code is 1 if there is any.
    ///
    /// Example: cargo xtask reproduce-paper --check
    ///
    /// With --shard K/N, only the K-th of N parts of the runs (whole blocks of 16 runs) is run and
    /// its partial result (the exact per-scan sums, the scenario, its SHA-256, seed, runs and
    /// version) is written to DIR/shard-K-of-N.json; --merge then writes every usual output,
    /// bit for bit those of the unsharded run (timings aside).
    ///
    /// Example: for k in 1 2 3 4; do cargo xtask reproduce-paper --shard $k/4 --out shards; done;
    /// cargo xtask reproduce-paper --merge shards/shard-*.json --out result
    ReproducePaper {
        /// Scenario file (TOML) [default: scenarios/paper-2013.toml; with --merge, the shards'
        /// scenario, which a given file must match].
        #[arg(long)]
        scenario: Option<PathBuf>,
        /// Override the number of Monte Carlo runs.
        #[arg(long)]
        runs: Option<usize>,
        /// Override the seed.
        #[arg(long)]
        seed: Option<u64>,
        /// Output folder [default: target/reproduce-paper/NAME, NAME the scenario's name; with
        /// --check, a temporary folder, removed afterwards; with --shard, the folder the shard
        /// file is written into (required)].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Compare the fresh summary.json with docs/figures/NAME/summary.json (NAME the scenario's
        /// name; an error if that folder does not exist); exit code 1 on any difference.
        #[arg(long, conflicts_with_all = ["shard", "merge"])]
        check: bool,
        /// Run only shard K of N (1 <= K <= N) and write its partial result into --out.
        #[arg(long, value_name = "K/N", requires = "out")]
        shard: Option<ShardSpec>,
        /// Merge these shard files (every shard 1..N of one study) into the usual outputs.
        #[arg(long, value_name = "FILE", num_args = 1.., conflicts_with_all = ["runs", "seed", "shard"])]
        merge: Vec<PathBuf>,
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
    /// The paper's study at each value of one parameter: sweep.json (the final RMSEs and claims
    /// 1–4 of summary.json per value, where each claim changes), sweep.csv, report.md and
    /// figures of every final RMSE against the value.
    ///
    /// Example: cargo xtask sweep --angle-noise-deg 0.0083,0.02,0.05,0.1,0.2,0.5,1.0 --runs 1000
    ///
    /// Example: cargo xtask sweep --set ships.radar.sigma_range_m=10,50,200 --out target/s
    ///
    /// --shard K/N and --merge FILE... work as for reproduce-paper (every value's runs split
    /// alike).
    Sweep {
        /// Scenario file (TOML) [default: scenarios/paper-2013.toml; with --merge, the shards'].
        #[arg(long)]
        scenario: Option<PathBuf>,
        /// Every radar's azimuth and elevation noise σ, degrees: a comma-separated list,
        /// strictly increasing.
        #[arg(long, value_name = "LIST", conflicts_with = "set")]
        angle_noise_deg: Option<String>,
        /// Any numeric scenario key and its values, KEY=LIST: a dotted path (`period_s`,
        /// `ships[1].radar.sigma_range_m`, `target.position_m[2]`); a key under `ships` without
        /// an index sets every ship.
        #[arg(long, value_name = "KEY=LIST")]
        set: Option<String>,
        /// Override the number of Monte Carlo runs (of every value).
        #[arg(long)]
        runs: Option<usize>,
        /// Override the seed.
        #[arg(long)]
        seed: Option<u64>,
        /// Output folder [default: target/sweep/NAME-PARAMETER; with --shard, the folder the
        /// shard file is written into (required)].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Run only shard K of N of every value and write the partial results into --out.
        #[arg(long, value_name = "K/N", requires = "out")]
        shard: Option<ShardSpec>,
        /// Merge these shard files into the usual outputs.
        #[arg(long, value_name = "FILE", num_args = 1.., conflicts_with_all = ["runs", "seed", "shard", "angle_noise_deg", "set"])]
        merge: Vec<PathBuf>,
    },
}

fn main() {
    let cli = Cli::parse();
    let root = root();
    match cli.command {
        Command::CompareEstimators {
            scenario,
            runs,
            seed,
            out,
        } => {
            // Radars at their own times: the joint estimators against the bound for
            // asynchronous data; otherwise the Monte Carlo study's estimators.
            let mut sc = Scenario::load(&resolve(&root, &scenario))
                .unwrap_or_else(|e| fail(2, e.to_string()));
            if sc.check_synchronous().is_ok() {
                sc = load_scenario(&root, scenario, runs, seed);
                let out =
                    out.unwrap_or_else(|| root.join("target/compare-estimators").join(&sc.name));
                exit_on(compare::compare_estimators(sc, &out));
            } else {
                override_runs_seed(&mut sc, runs, seed);
                let out =
                    out.unwrap_or_else(|| root.join("target/compare-estimators").join(&sc.name));
                exit_on(compare_async::compare_estimators_async(sc, &out));
            }
        }
        Command::ReproducePaper {
            scenario,
            runs,
            seed,
            out,
            check,
            shard,
            merge,
        } => {
            if !merge.is_empty() {
                let m = shards::read_and_merge(&merge, shards::PAPER, scenario.as_deref(), &root);
                let out = out
                    .unwrap_or_else(|| root.join("target/reproduce-paper").join(&m.scenario.name));
                exit_on(reproduce::from_merged(m, &out));
                return;
            }
            let sc = load_scenario(&root, default_scenario(scenario), runs, seed);
            if let Some(shard) = shard {
                let out = out.expect("clap requires --out with --shard");
                exit_on(reproduce::shard(sc, shard, &out));
                return;
            }
            if check {
                let name = format!("docs/figures/{}", sc.name);
                let committed = root.join(&name).join("summary.json");
                if !root.join(&name).is_dir() || !committed.is_file() {
                    fail(
                        2,
                        format!(
                            "--check: no committed outputs for scenario `{}`: {} does not exist",
                            sc.name,
                            committed.display()
                        ),
                    );
                }
                match reproduce::check_against(sc, out, &committed, &name) {
                    Ok(true) => {}
                    Ok(false) => std::process::exit(1),
                    Err(e) => fail(1, e.to_string()),
                }
                return;
            }
            let out = out.unwrap_or_else(|| root.join("target/reproduce-paper").join(&sc.name));
            exit_on(reproduce::reproduce(sc, &out));
        }
        Command::Sweep {
            scenario,
            angle_noise_deg,
            set,
            runs,
            seed,
            out,
            shard,
            merge,
        } => {
            if !merge.is_empty() {
                let m = shards::read_and_merge(&merge, shards::SWEEP, scenario.as_deref(), &root);
                exit_on(sweep::from_merged(m, out, &root));
                return;
            }
            let path = default_scenario(scenario);
            let sc = load_scenario(&root, path.clone(), runs, seed);
            let spec = sweep::spec(angle_noise_deg.as_deref(), set.as_deref());
            let sw = sweep::prepare(sc, spec, &path.display().to_string());
            match shard {
                Some(shard) => {
                    let out = out.expect("clap requires --out with --shard");
                    exit_on(sweep::shard(&sw, shard, &out));
                }
                None => exit_on(sweep::run(&sw, out, &root)),
            }
        }
    }
}

/// The workspace root: paths are relative to it, wherever cargo was started.
fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("workspace root")
        .to_path_buf()
}

fn default_scenario(given: Option<PathBuf>) -> PathBuf {
    given.unwrap_or_else(|| PathBuf::from("scenarios/paper-2013.toml"))
}

/// `path` relative to the workspace root unless it exists as given.
fn resolve(root: &Path, path: &Path) -> PathBuf {
    if path.is_absolute() || path.exists() {
        path.to_path_buf()
    } else {
        root.join(path)
    }
}

/// The scenario at `path` with `runs` and `seed` applied; exits with code 2 on a bad scenario,
/// one the Monte Carlo study cannot run (asynchronous radars: file, line and key named) or
/// `--runs 0`.
fn load_scenario(root: &Path, path: PathBuf, runs: Option<usize>, seed: Option<u64>) -> Scenario {
    let mut sc =
        Scenario::load_for_study(&resolve(root, &path)).unwrap_or_else(|e| fail(2, e.to_string()));
    override_runs_seed(&mut sc, runs, seed);
    sc
}

/// `--runs` (at least 1) and `--seed` over the scenario's.
fn override_runs_seed(sc: &mut Scenario, runs: Option<usize>, seed: Option<u64>) {
    if let Some(r) = runs {
        if r == 0 {
            fail(2, "--runs must be at least 1".into());
        }
        sc.runs = r;
    }
    if let Some(s) = seed {
        sc.seed = s;
    }
}

/// Prints `error: message` and exits with `code`.
fn fail(code: i32, message: String) -> ! {
    eprintln!("error: {message}");
    std::process::exit(code)
}

/// Exits with code 1 on an error (bad input exits with 2 before this).
fn exit_on(result: Res<()>) {
    if let Err(e) = result {
        fail(1, e.to_string());
    }
}

type Res<T> = Result<T, Box<dyn std::error::Error>>;
