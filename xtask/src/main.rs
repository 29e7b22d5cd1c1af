//! Project tasks. Run `cargo xtask --help`.

mod check;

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
}

fn main() {
    let cli = Cli::parse();
    match cli.command {
        Command::ReproducePaper {
            scenario,
            runs,
            seed,
            out,
            check,
        } => {
            // Paths are relative to the workspace root, wherever cargo was started.
            let root = Path::new(env!("CARGO_MANIFEST_DIR"))
                .parent()
                .expect("workspace root");
            let resolve = |p: PathBuf| {
                if p.is_absolute() || p.exists() {
                    p
                } else {
                    root.join(p)
                }
            };
            let mut sc = match Scenario::load(&resolve(scenario)) {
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

type Res<T> = Result<T, Box<dyn std::error::Error>>;

/// The study's metrics that the paper's figures and claims use (registration-sim names).
#[allow(non_upper_case_globals)]
mod pm {
    pub const GrossRangeAam1: &str = "aam_gross_range_1_m";
    pub const GrossRangeAam2: &str = "aam_gross_range_2_m";
    pub const GrossRangeObem1: &str = "obem_gross_range_1_m";
    pub const GrossRangeObem2: &str = "obem_gross_range_2_m";
    pub const ElevationAam1: &str = "aam_elevation_1_deg";
    pub const ElevationAam2: &str = "aam_elevation_2_deg";
    pub const ElevationObem1: &str = "obem_elevation_1_deg";
    pub const ElevationObem2: &str = "obem_elevation_2_deg";
    pub const AzYawAam1: &str = "aam_azimuth_minus_yaw_1_deg";
    pub const AzYawAam2: &str = "aam_azimuth_minus_yaw_2_deg";
    pub const AzYawObem1: &str = "obem_azimuth_minus_yaw_1_deg";
    pub const AzYawObem2: &str = "obem_azimuth_minus_yaw_2_deg";
    pub const PitchAam1: &str = "aam_pitch_1_deg";
    pub const PitchAam2: &str = "aam_pitch_2_deg";
    pub const RollAam1: &str = "aam_roll_1_deg";
    pub const RollAam2: &str = "aam_roll_2_deg";
    pub const RawX: &str = "raw_1_east_m";
    pub const RawY: &str = "raw_1_north_m";
    pub const RawZ: &str = "raw_1_up_m";
    pub const ObemX: &str = "obem_rectified_1_east_m";
    pub const ObemY: &str = "obem_rectified_1_north_m";
    pub const ObemZ: &str = "obem_rectified_1_up_m";
    pub const AamX: &str = "aam_rectified_1_east_m";
    pub const AamY: &str = "aam_rectified_1_north_m";
    pub const AamZ: &str = "aam_rectified_1_up_m";
    pub const AamNoPrX: &str = "aam_without_pitch_roll_rectified_1_east_m";
    pub const AamNoPrY: &str = "aam_without_pitch_roll_rectified_1_north_m";
    pub const AamNoPrZ: &str = "aam_without_pitch_roll_rectified_1_up_m";
    pub const NeesAam: &str = "aam_nees";
    pub const NeesObem: &str = "obem_nees";
    /// Every one of them.
    pub const ALL: [&str; 30] = [
        GrossRangeAam1,
        GrossRangeAam2,
        GrossRangeObem1,
        GrossRangeObem2,
        ElevationAam1,
        ElevationAam2,
        ElevationObem1,
        ElevationObem2,
        AzYawAam1,
        AzYawAam2,
        AzYawObem1,
        AzYawObem2,
        PitchAam1,
        PitchAam2,
        RollAam1,
        RollAam2,
        RawX,
        RawY,
        RawZ,
        ObemX,
        ObemY,
        ObemZ,
        AamX,
        AamY,
        AamZ,
        AamNoPrX,
        AamNoPrY,
        AamNoPrZ,
        NeesAam,
        NeesObem,
    ];
}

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

struct Claim {
    id: u32,
    statement: &'static str,
    holds: bool,
    evidence: String,
}

fn claims(sc: &Scenario, r: &Results) -> Vec<Claim> {
    let acc = &r.acc;
    let last = acc.scans() - 1;
    let v = |m: &str| acc.value(m, last).expect("checked in reproduce");
    use pm::*;
    let (ea1, ea2, eo1, eo2) = (
        v(ElevationAam1),
        v(ElevationAam2),
        v(ElevationObem1),
        v(ElevationObem2),
    );
    let az = [v(AzYawAam1), v(AzYawAam2), v(AzYawObem1), v(AzYawObem2)];
    let az_max = az.iter().fold(0.0f64, |m, x| m.max(*x));
    let pr = [v(PitchAam1), v(PitchAam2), v(RollAam1), v(RollAam2)];
    let truth_pr = [
        sc.ships[0].radar.pitch_deg,
        sc.ships[1].radar.pitch_deg,
        sc.ships[0].radar.roll_deg,
        sc.ships[1].radar.roll_deg,
    ];
    let pr_rel: Vec<f64> = pr
        .iter()
        .zip(&truth_pr)
        .map(|(e, t)| e / t.abs().max(1e-12))
        .collect();
    let rect_o = [v(ObemX), v(ObemY), v(ObemZ)];
    let rect_a = [v(AamX), v(AamY), v(AamZ)];
    let ratio = r.obem_update_ns / r.aam_update_ns;
    vec![
        Claim {
            id: 1,
            statement: "OBEM's elevation-bias RMSE is lower than AAM's (Fig 8b)",
            holds: eo1 < ea1 && eo2 < ea2,
            evidence: format!(
                "final RMSE radar 1: OBEM {eo1:.3}° vs AAM {ea1:.3}°; radar 2: OBEM {eo2:.3}° vs AAM {ea2:.3}°"
            ),
        },
        Claim {
            id: 2,
            statement: "The RMSE of Δθ − Δφ is below 0.5° (Fig 8c)",
            holds: az_max < 0.5,
            evidence: format!(
                "final RMSE AAM {:.3}°, {:.3}°; OBEM {:.3}°, {:.3}° (radar 1, radar 2)",
                az[0], az[1], az[2], az[3]
            ),
        },
        Claim {
            id: 3,
            statement: "AAM's pitch and roll estimates deviate from the truth significantly (Fig 9)",
            holds: pr_rel.iter().all(|x| *x >= 0.5),
            evidence: format!(
                "final RMSE pitch {:.3}°, {:.3}°, roll {:.3}°, {:.3}° (platform 1, 2), i.e. {:.0}–{:.0}% of the true biases (threshold 50%)",
                pr[0],
                pr[1],
                pr[2],
                pr[3],
                100.0 * pr_rel.iter().fold(f64::INFINITY, |m, x| m.min(*x)),
                100.0 * pr_rel.iter().fold(0.0f64, |m, x| m.max(*x))
            ),
        },
        Claim {
            id: 4,
            statement: "Radar 1's measurements rectified with OBEM are closer to the truth than with AAM (Fig 10)",
            holds: rect_o.iter().zip(&rect_a).all(|(o, a)| o < a),
            evidence: format!(
                "final RMSE x, y, z: OBEM {:.0}, {:.0}, {:.0} m vs AAM {:.0}, {:.0}, {:.0} m (raw {:.0}, {:.0}, {:.0} m)",
                rect_o[0],
                rect_o[1],
                rect_o[2],
                rect_a[0],
                rect_a[1],
                rect_a[2],
                v(RawX),
                v(RawY),
                v(RawZ)
            ),
        },
        Claim {
            id: 5,
            statement: "OBEM's state is 8 instead of 14, with about 80% less computation",
            holds: ratio <= 0.3,
            evidence: format!(
                "8 vs 14 states; one update (build Z, H, R + filter) {:.0} ns vs {:.0} ns: {:.0}% less measured (threshold 70%); the N³ operation count gives (8/14)³ = 0.19, i.e. 81% less",
                r.obem_update_ns,
                r.aam_update_ns,
                100.0 * (1.0 - ratio)
            ),
        },
    ]
}

/// Writes every output into a fresh folder next to `out`, then moves it into place.
fn write_all(sc: &Scenario, r: &Results, out: &Path) -> Res<()> {
    let parent = out.parent().unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent)?;
    let tmp = parent.join(format!(
        ".{}.partial-{}",
        out.file_name().and_then(|s| s.to_str()).unwrap_or("out"),
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp)?;
    let result = write_into(sc, r, &tmp);
    if let Err(e) = result {
        let _ = std::fs::remove_dir_all(&tmp);
        return Err(e);
    }
    if out.exists() {
        let old = parent.join(format!(
            ".{}.old-{}",
            out.file_name().and_then(|s| s.to_str()).unwrap_or("out"),
            std::process::id()
        ));
        std::fs::rename(out, &old)?;
        std::fs::rename(&tmp, out)?;
        let _ = std::fs::remove_dir_all(&old);
    } else {
        std::fs::rename(&tmp, out)?;
    }
    eprintln!("wrote {}", out.display());
    Ok(())
}

/// The figures: file stem, title, y label, curves (metric, legend, series style).
/// A figure: file stem, title, y label, curves (metric, legend, series style).
type Figure = (
    &'static str,
    &'static str,
    &'static str,
    Vec<(&'static str, &'static str, Style)>,
);

fn figures() -> Vec<Figure> {
    use Style::*;
    use pm::*;
    vec![
        (
            "fig8a_gross_range_bias",
            "Fig 8a: RMSE of the gross range bias",
            "RMSE (m)",
            vec![
                (GrossRangeAam1, "AAM radar 1", Red),
                (GrossRangeAam2, "AAM radar 2", Blue),
                (GrossRangeObem1, "OBEM radar 1", RedDashed),
                (GrossRangeObem2, "OBEM radar 2", BlueDashed),
            ],
        ),
        (
            "fig8b_elevation_bias",
            "Fig 8b: RMSE of the elevation bias",
            "RMSE (deg)",
            vec![
                (ElevationAam1, "AAM radar 1", Red),
                (ElevationAam2, "AAM radar 2", Blue),
                (ElevationObem1, "OBEM radar 1", RedDashed),
                (ElevationObem2, "OBEM radar 2", BlueDashed),
            ],
        ),
        (
            "fig8c_azimuth_minus_yaw",
            "Fig 8c: RMSE of azimuth bias minus yaw bias",
            "RMSE (deg)",
            vec![
                (AzYawAam1, "AAM radar 1", Red),
                (AzYawAam2, "AAM radar 2", Blue),
                (AzYawObem1, "OBEM radar 1", RedDashed),
                (AzYawObem2, "OBEM radar 2", BlueDashed),
            ],
        ),
        (
            "fig9_pitch_roll",
            "Fig 9: RMSE of AAM pitch and roll biases",
            "RMSE (deg)",
            vec![
                (PitchAam1, "pitch, platform 1", Red),
                (PitchAam2, "pitch, platform 2", Blue),
                (RollAam1, "roll, platform 1", RedDashed),
                (RollAam2, "roll, platform 2", BlueDashed),
            ],
        ),
        (
            "fig10a_x",
            "Fig 10a: RMSE of radar 1 rectified, East (x)",
            "RMSE (m)",
            vec![
                (RawX, "raw measurements", Black),
                (ObemX, "OBEM", Red),
                (AamX, "AAM", Blue),
                (AamNoPrX, "AAM without pitch, roll", Green),
            ],
        ),
        (
            "fig10b_y",
            "Fig 10b: RMSE of radar 1 rectified, North (y)",
            "RMSE (m)",
            vec![
                (RawY, "raw measurements", Black),
                (ObemY, "OBEM", Red),
                (AamY, "AAM", Blue),
                (AamNoPrY, "AAM without pitch, roll", Green),
            ],
        ),
        (
            "fig10c_z",
            "Fig 10c: RMSE of radar 1 rectified, Up (z)",
            "RMSE (m)",
            vec![
                (RawZ, "raw measurements", Black),
                (ObemZ, "OBEM", Red),
                (AamZ, "AAM", Blue),
                (AamNoPrZ, "AAM without pitch, roll", Green),
            ],
        ),
    ]
}

fn write_into(sc: &Scenario, r: &Results, dir: &Path) -> Res<()> {
    let acc = &r.acc;
    let times: Vec<f64> = (0..acc.scans()).map(|k| k as f64 * sc.period_s).collect();
    let mut fig_list = Vec::new();
    for (stem, title, ylabel, curves) in figures() {
        let series: Vec<Series> = curves
            .iter()
            .map(|(m, label, style)| Series {
                label,
                values: acc.curve(m).expect("checked in reproduce"),
                style: *style,
            })
            .collect();
        let full_title = format!("{title} ({}, {} runs)", sc.name, acc.runs());
        registration_plot::draw(
            &dir.join(format!("{stem}.svg")),
            &dir.join(format!("{stem}.png")),
            &full_title,
            ylabel,
            &times,
            &series,
        )?;
        // CSV: scan, time, one column per curve with units.
        let mut csv = String::from("scan,time_s");
        for (m, _, _) in &curves {
            csv.push(',');
            csv.push_str(m);
        }
        csv.push('\n');
        for (k, t) in times.iter().enumerate() {
            csv.push_str(&format!("{},{t}", k + 1));
            for (m, _, _) in &curves {
                csv.push_str(&format!(
                    ",{}",
                    acc.value(m, k).expect("checked in reproduce")
                ));
            }
            csv.push('\n');
        }
        std::fs::write(dir.join(format!("{stem}.csv")), csv)?;
        fig_list.push((stem, title));
    }
    let nees: String = std::iter::once("scan,time_s,aam_nees,obem_nees\n".to_string())
        .chain((0..acc.scans()).map(|k| {
            format!(
                "{},{},{},{}\n",
                k + 1,
                times[k],
                acc.value(pm::NeesAam, k).expect("checked in reproduce"),
                acc.value(pm::NeesObem, k).expect("checked in reproduce")
            )
        }))
        .collect();
    std::fs::write(dir.join("nees.csv"), nees)?;

    let claims = claims(sc, r);
    let last = acc.scans() - 1;
    let v = |m: &str| acc.value(m, last).expect("checked in reproduce");
    use pm::*;
    let radar = |i: usize| {
        let p = |a: &str, b: &str| if i == 0 { v(a) } else { v(b) };
        json!({
            "aam": {"gross_range_m": p(GrossRangeAam1, GrossRangeAam2), "elevation_deg": p(ElevationAam1, ElevationAam2),
                    "azimuth_minus_yaw_deg": p(AzYawAam1, AzYawAam2), "pitch_deg": p(PitchAam1, PitchAam2), "roll_deg": p(RollAam1, RollAam2)},
            "obem": {"gross_range_m": p(GrossRangeObem1, GrossRangeObem2), "elevation_deg": p(ElevationObem1, ElevationObem2),
                     "azimuth_minus_yaw_deg": p(AzYawObem1, AzYawObem2)}
        })
    };
    let summary = json!({
        "scenario": sc.name, "runs": acc.runs(), "scans": acc.scans(), "seed": sc.seed,
        "final_rmse": {
            "radar1": radar(0), "radar2": radar(1),
            "rectified_radar1_m": {
                "raw": [v(RawX), v(RawY), v(RawZ)], "obem": [v(ObemX), v(ObemY), v(ObemZ)],
                "aam": [v(AamX), v(AamY), v(AamZ)], "aam_without_pitch_roll": [v(AamNoPrX), v(AamNoPrY), v(AamNoPrZ)]
            }
        },
        "claims": claims.iter().map(|c| json!({"id": c.id, "statement": c.statement, "holds": c.holds, "evidence": c.evidence})).collect::<Vec<_>>(),
        "propositions": {"aam_gramian_null_directions": r.null_directions, "merged_gramian_condition": r.merged_condition,
                         "merged_gramian_rank_exact_positions": r.exact_merged_rank, "merged_smallest_eigenvalues_exact_positions": r.exact_merged_eigen},
        "timing": {"study_s": r.study_s, "aam_update_ns": r.aam_update_ns, "obem_update_ns": r.obem_update_ns}
    });
    std::fs::write(
        dir.join("summary.json"),
        serde_json::to_string_pretty(&summary)? + "\n",
    )?;
    std::fs::write(dir.join("report.md"), report(sc, r, &claims, &fig_list))?;
    Ok(())
}

fn report(sc: &Scenario, r: &Results, claims: &[Claim], figs: &[(&str, &str)]) -> String {
    let mut s = String::new();
    let acc = &r.acc;
    s.push_str(&format!(
        "# Reproduction of Wang et al. (2013): `{}`\n\n{}\n\n",
        sc.name, sc.description
    ));
    s.push_str(&format!(
        "{} Monte Carlo runs × {} scans (T = {} s), seed {}. Both radars: Δr = {} m, k = {}, Δθ = {}°, Δε = {}°; \
         platforms: yaw {}°, pitch {}°, roll {}°; noise σ_r = {} m, σ_θ = {} {}, σ_ε = {} {}. Prior 1σ: {} m, {}, {}°.\n\n",
        acc.runs(),
        acc.scans(),
        sc.period_s,
        sc.seed,
        sc.ships[0].radar.range_offset_m,
        sc.ships[0].radar.range_gain,
        sc.ships[0].radar.azimuth_offset_deg,
        sc.ships[0].radar.elevation_offset_deg,
        sc.ships[0].radar.yaw_deg,
        sc.ships[0].radar.pitch_deg,
        sc.ships[0].radar.roll_deg,
        sc.ships[0].radar.sigma_range_m,
        sc.ships[0].radar.sigma_azimuth,
        sc.ships[0].radar.angle_noise_unit.name(),
        sc.ships[0].radar.sigma_elevation,
        sc.ships[0].radar.angle_noise_unit.name(),
        sc.estimator.prior_range_m,
        sc.estimator.prior_range_gain,
        sc.estimator.prior_angle_deg,
    ));
    s.push_str("## The paper's claims\n\n| # | claim | holds | evidence |\n|---|---|---|---|\n");
    for c in claims {
        s.push_str(&format!(
            "| {} | {} | {} | {} |\n",
            c.id,
            c.statement,
            if c.holds { "holds" } else { "does not hold" },
            c.evidence
        ));
    }
    s.push_str("\n## Proposition 1 (observability) on this scenario\n\n");
    s.push_str(&format!(
        "Fisher-weighted Gramian over run 0's {} pairs. AAM null directions: {}. The merged 12-state model \
         (azimuth and yaw merged) is positive definite from pair {}, condition number {:.3e} (Jacobi-scaled).\n\n",
        acc.scans(),
        r.null_directions.iter().map(|d| format!("`{d}`")).collect::<Vec<_>>().join(", "),
        r.merged_first_full_rank.map_or("never".to_string(), |n| n.to_string()),
        r.merged_condition
    ));
    s.push_str(&format!(
        "With exact positions (the same geometry, bias- and noise-free plots) the merged Gramian has rank {} of 12 \
         and its two smallest scaled eigenvalues are {:.2e} and {:.2e} (with the measured plots: {:.2e} and {:.2e}). \
         A common rotation of both platforms about the baseline moves both plots of every pair alike: it is seen \
         only through changes of the baseline's direction (here the ships sail in parallel, so only through their \
         process noise) and through the errors in the measured positions, so AAM's pitch and roll estimates follow \
         model error more than data (claim 3).\n\n",
        r.exact_merged_rank, r.exact_merged_eigen[0], r.exact_merged_eigen[1], r.merged_eigen[0], r.merged_eigen[1]
    ));
    s.push_str("## Proposition 2 (attitude-induced errors) on this scenario\n\nTarget at its first position seen by radar 1, radar 1's attitude biases.\n\n| error | exact | first order | residual ratio when the biases are halved |\n|---|---|---|---|\n");
    for (name, e, l, ratio) in &r.prop2 {
        let ratio = if ratio.is_nan() {
            "— (exact error is zero)".to_string()
        } else {
            format!("{ratio:.2}")
        };
        s.push_str(&format!("| {name} | {e:.6} | {l:.6} | {ratio} |\n"));
    }
    s.push_str(&format!(
        "\n## Timing\n\nStudy (simulation, both filters, every metric; no figures or files): {:.3} s. \
         One update (build Z, H, R + filter): AAM {:.0} ns, OBEM {:.0} ns (ratio {:.2}).\n\n",
        r.study_s,
        r.aam_update_ns,
        r.obem_update_ns,
        r.obem_update_ns / r.aam_update_ns
    ));
    s.push_str("## Figures\n\nAAM solid, OBEM dashed; radar 1 red, radar 2 blue. Data in the CSV of the same name.\n\n");
    for (stem, title) in figs {
        s.push_str(&format!("### {title}\n\n![{title}]({stem}.png)\n\n"));
    }
    s
}
