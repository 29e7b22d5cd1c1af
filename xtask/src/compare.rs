//! `compare-estimators`: every estimator against the Cramér–Rao bound (comparison.json,
//! comparison.csv, report.md, figures).

use super::*;
use registration_estimators::Component;
use registration_sim::compare::{Comparison, Contender, ContenderResult, Efficiency, compare};
use statrs::distribution::{ChiSquared, ContinuousCDF};
use std::fmt::Write as _;

/// Runs the comparison of the standard estimators on `sc` and writes it into `out`.
pub(crate) fn compare_estimators(sc: Scenario, out: &Path) -> Res<()> {
    let study = Study::new(sc.clone())?;
    let contenders = Contender::standard(study.radars().len());
    eprintln!(
        "{}: {} estimators × {} runs × {} scans ...",
        sc.name,
        contenders.len(),
        sc.runs,
        sc.scans
    );
    let t = Instant::now();
    let c = compare(&study, &contenders)?;
    let seconds = t.elapsed().as_secs_f64();
    eprintln!("{}: compared in {seconds:.1} s", sc.name);
    outputs::write_folder(out, |dir| write_comparison(&sc, &c, seconds, dir))
}

fn display(c: &Component, x: f64) -> f64 {
    c.unit().display(x)
}

/// The 95% band of the mean NEES over `runs` runs of `dof` states.
fn nees_band(dof: usize, runs: usize) -> (f64, f64) {
    let d = (dof * runs.max(1)) as f64;
    let chi = ChiSquared::new(d).expect("positive degrees of freedom");
    let r = runs.max(1) as f64;
    (chi.inverse_cdf(0.025) / r, chi.inverse_cdf(0.975) / r)
}

fn write_comparison(sc: &Scenario, c: &Comparison, seconds: f64, dir: &Path) -> Res<()> {
    let keys: Vec<String> = c.components.iter().map(|k| k.key()).collect();
    let fin = c.checkpoints.len() - 1;
    // comparison.json
    let mut estimators = serde_json::Map::new();
    for e in &c.contenders {
        let mut rmse = serde_json::Map::new();
        for (k, comp) in c.components.iter().enumerate() {
            if let Some(v) = e.rmse[fin][k] {
                rmse.insert(comp.key(), json!(display(comp, v)));
            }
        }
        let mut efficiency = serde_json::Map::new();
        for (k, comp) in c.components.iter().enumerate() {
            if let Some(f) = e.final_efficiency[k] {
                efficiency.insert(
                    comp.key(),
                    json!({
                        "runs": f.runs,
                        "pooled": f.pooled,
                        "pooled_se": f.pooled_se,
                        "run_by_run": f.run_by_run,
                        "run_by_run_se": f.run_by_run_se,
                        "effective_runs": f.effective_runs,
                    }),
                );
            }
        }
        let band = nees_band(e.states, e.runs_used[fin]);
        estimators.insert(
            e.name.clone(),
            json!({
                "final_rmse": rmse,
                "final_mean_nees": e.mean_nees[fin],
                "nees_dof": e.states,
                "nees_band_95": [band.0, band.1],
                "runs_used": e.runs_used[fin],
                "rectified_radar1_m": e.rectified_radar1_m,
                "seconds_per_run": e.seconds_per_run,
                "final_e2_over_crlb": efficiency,
            }),
        );
    }
    let bound = |b: &[Vec<f64>]| {
        let mut m = serde_json::Map::new();
        for (k, comp) in c.components.iter().enumerate() {
            m.insert(comp.key(), json!(display(comp, b[fin][k])));
        }
        m
    };
    let summary = json!({
        "scenario": c.scenario,
        "runs": c.runs,
        "scans": sc.scans,
        "estimators": estimators,
        "crlb_final_sd": bound(&c.crlb_sd),
        "bayes_bound_final_sd": bound(&c.bayes_sd),
        "seconds": seconds,
    });
    std::fs::write(
        dir.join("comparison.json"),
        serde_json::to_string_pretty(&summary)? + "\n",
    )?;
    // comparison.csv, long format, display units.
    let mut csv = String::from(
        "estimator,component,scan,time_s,rmse,crlb_sd,bayes_sd,rmse_over_crlb,rmse_over_bayes\n",
    );
    for e in &c.contenders {
        for (i, scan) in c.checkpoints.iter().enumerate() {
            for (k, comp) in c.components.iter().enumerate() {
                let Some(v) = e.rmse[i][k] else { continue };
                let (cr, ba) = (c.crlb_sd[i][k], c.bayes_sd[i][k]);
                let _ = writeln!(
                    csv,
                    "{},{},{scan},{},{},{},{},{},{}",
                    e.name,
                    keys[k],
                    c.times_s[i],
                    display(comp, v),
                    display(comp, cr),
                    display(comp, ba),
                    v / cr,
                    v / ba
                );
            }
        }
    }
    std::fs::write(dir.join("comparison.csv"), csv)?;
    let figs = figures(c, dir)?;
    std::fs::write(dir.join("report.md"), report(sc, c, seconds, &figs))?;
    Ok(())
}

/// The figures: RMSE over the bound per component and checkpoint, one curve per estimator.
fn figures(c: &Comparison, dir: &Path) -> Res<Vec<(String, String)>> {
    let mut written = Vec::new();
    for (stem, bound, name) in [
        ("rmse_over_crlb", &c.crlb_sd, "the Cramér–Rao bound"),
        (
            "rmse_over_bayes",
            &c.bayes_sd,
            "the Bayesian bound (with the prior)",
        ),
    ] {
        let ratios: Vec<Vec<Vec<f64>>> = c
            .contenders
            .iter()
            .map(|e| {
                (0..c.components.len())
                    .map(|k| {
                        (0..c.checkpoints.len())
                            .map(|i| e.rmse[i][k].map_or(f64::NAN, |v| v / bound[i][k]))
                            .collect()
                    })
                    .collect()
            })
            .collect();
        let curves: Vec<Vec<registration_plot::Curve<'_>>> = (0..c.components.len())
            .map(|k| {
                c.contenders
                    .iter()
                    .zip(&ratios)
                    .filter(|(_, r)| r[k].iter().any(|v| v.is_finite()))
                    .map(|(e, r)| registration_plot::Curve {
                        label: &e.name,
                        values: &r[k],
                    })
                    .collect()
            })
            .collect();
        let panels: Vec<registration_plot::ComparisonPanel<'_>> = c
            .components
            .iter()
            .zip(&curves)
            .map(|(comp, cv)| registration_plot::ComparisonPanel {
                title: format!("{} ({})", comp.symbol(), comp.key()),
                y_label: "RMSE / bound".into(),
                x: &c.times_s,
                curves: cv,
            })
            .collect();
        let title = format!(
            "RMSE over {name}: {}, {} runs (1 = efficient)",
            c.scenario, c.runs
        );
        registration_plot::draw_comparison(
            &dir.join(format!("{stem}.svg")),
            &dir.join(format!("{stem}.png")),
            &title,
            &registration_plot::ComparisonStyle {
                x_label: "time (s)".into(),
                log_y: true,
                log_x: false,
                reference: Some((1.0, "bound".into())),
            },
            &panels,
        )?;
        written.push((stem.to_string(), title));
    }
    Ok(written)
}

fn fmt(x: Option<f64>, digits: usize) -> String {
    match x {
        Some(v) if v.is_finite() => format!("{v:.digits$}"),
        _ => "–".into(),
    }
}

fn report(sc: &Scenario, c: &Comparison, seconds: f64, figs: &[(String, String)]) -> String {
    let fin = c.checkpoints.len() - 1;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# Estimators against the Cramér–Rao bound: {}\n\n{} runs × {} scans (period {} s), seed {}; \
         compared in {seconds:.1} s on this machine. Generated by `cargo xtask compare-estimators`.\n",
        c.scenario, c.runs, sc.scans, sc.period_s, sc.seed
    );
    let _ = writeln!(
        s,
        "Errors are stated in the merged model's exact parametrisation (azimuth−yaw, pitch and \
         roll the rotation vector of the platform's bias rotation; see \
         `registration_sensor::merged_equivalent`). Estimators that \
         estimate azimuth and yaw apart (kf-aam, abcm-srukf) are converted exactly; kf-obem has no \
         pitch and roll and is compared on its own components. The bound is the Fisher information \
         of the merged model at the true biases and targets, per run; its root mean over runs is \
         shown. ML and MAP are solved again on the recording up to each checkpoint.\n"
    );
    let header = |s: &mut String, first: &str| {
        let _ = write!(s, "| {first} |");
        for comp in &c.components {
            let _ = write!(s, " {} |", comp.key());
        }
        let _ = write!(s, "\n|---|");
        for _ in &c.components {
            let _ = write!(s, "---:|");
        }
        s.push('\n');
    };
    let _ = writeln!(s, "## Final RMSE / √CRLB\n");
    header(&mut s, "estimator");
    for e in &c.contenders {
        let _ = write!(s, "| {} |", e.name);
        for k in 0..c.components.len() {
            let _ = write!(
                s,
                " {} |",
                fmt(e.rmse[fin][k].map(|v| v / c.crlb_sd[fin][k]), 2)
            );
        }
        s.push('\n');
    }
    efficiency_tables(&mut s, c, &header);
    let _ = writeln!(s, "\n## Final RMSE (m, 1, deg) and the bounds\n");
    header(&mut s, "estimator");
    for e in &c.contenders {
        let _ = write!(s, "| {} |", e.name);
        for (k, comp) in c.components.iter().enumerate() {
            let _ = write!(s, " {} |", fmt(e.rmse[fin][k].map(|v| display(comp, v)), 4));
        }
        s.push('\n');
    }
    for (name, b) in [("√CRLB", &c.crlb_sd), ("Bayesian bound", &c.bayes_sd)] {
        let _ = write!(s, "| **{name}** |");
        for (k, comp) in c.components.iter().enumerate() {
            let _ = write!(s, " {} |", fmt(Some(display(comp, b[fin][k])), 4));
        }
        s.push('\n');
    }
    let _ = writeln!(
        s,
        "\n## Consistency: mean NEES against its 95% χ² band\n\n\
         | estimator | states | runs | mean NEES | 95% band | in band |\n|---|---:|---:|---:|---|---|"
    );
    for e in &c.contenders {
        let band = nees_band(e.states, e.runs_used[fin]);
        let nees = e.mean_nees[fin];
        let inside = nees.is_some_and(|v| v >= band.0 && v <= band.1);
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | [{:.2}, {:.2}] | {} |",
            e.name,
            e.states,
            e.runs_used[fin],
            fmt(nees, 2),
            band.0,
            band.1,
            if inside { "yes" } else { "no" }
        );
    }
    let _ = writeln!(
        s,
        "\n## Radar 1's plots rectified with the final estimate (every scan), RMSE (m)\n\n\
         | estimator | east | north | up |\n|---|---:|---:|---:|"
    );
    for e in &c.contenders {
        let r = e.rectified_radar1_m;
        let _ = writeln!(
            s,
            "| {} | {:.1} | {:.1} | {:.1} |",
            e.name, r[0], r[1], r[2]
        );
    }
    let _ = writeln!(s, "\n{}", better_than_obem(&c.contenders));
    let _ = writeln!(s, "\n{}", attitude_bound(sc, c));
    let _ = writeln!(
        s,
        "\n## Time per 200-scan run\n\nWall clock of one estimate over a whole recording on this \
         machine (criterion benches give the careful numbers):\n\n| estimator | ms per run |\n|---|---:|"
    );
    for e in &c.contenders {
        let _ = writeln!(s, "| {} | {:.2} |", e.name, 1e3 * e.seconds_per_run);
    }
    let _ = writeln!(s, "\n## Figures\n");
    for (stem, title) in figs {
        let _ = writeln!(s, "![{title}]({stem}.png)\n");
    }
    s
}

/// RMSE within this factor of √CRLB is "efficient" in the report's verdicts.
const EFFICIENT_WITHIN: f64 = 1.1;

/// Fewer effective runs than this give no verdict: the normal interval of the ratio is not
/// to be trusted on them (its errors are heavy-tailed: with a third of 300 runs effective it
/// covers about 92%, tested in `registration_sim::compare`).
const MIN_EFFECTIVE_RUNS: f64 = 30.0;

/// Whether `Σe²/ΣCRLB ≤ EFFICIENT_WITHIN²` at 95% (two-sided normal interval of the ratio).
fn efficient_verdict(f: &Efficiency) -> &'static str {
    if f.effective_runs < MIN_EFFECTIVE_RUNS {
        return "?";
    }
    let limit = EFFICIENT_WITHIN * EFFICIENT_WITHIN;
    let half = 1.96 * f.pooled_se;
    if f.pooled + half <= limit {
        "yes"
    } else if f.pooled - half > limit {
        "no"
    } else {
        "?"
    }
}

/// The final errors against each run's own bound: the pooled ratio with its Monte Carlo error,
/// the run-by-run mean, and the verdict on "RMSE within 10% of √CRLB".
fn efficiency_tables(s: &mut String, c: &Comparison, header: &dyn Fn(&mut String, &str)) {
    let _ = writeln!(
        s,
        "\n## Efficiency with its Monte Carlo error\n\n\
         The ratio above, squared, is Σe²/ΣCRLB over the runs. Where the runs' bounds differ \
         by tens of times a few runs decide it, so it is shown here with its Monte Carlo \
         standard error (delta method, from the runs' own spread) and, after the slash, the mean \
         of e²/CRLB run by run (each run's error against its own bound) with its standard \
         error. Both are 1 for an efficient estimator. The last row is the effective number of \
         runs of the pooled ratio, (ΣCRLB)²/ΣCRLB², of the first estimator that has the \
         component.\n"
    );
    header(s, "estimator");
    for e in &c.contenders {
        let _ = write!(s, "| {} |", e.name);
        for f in &e.final_efficiency {
            let _ = match f {
                Some(f) => write!(
                    s,
                    " {:.2} ± {:.2} / {:.2} ± {:.2} |",
                    f.pooled, f.pooled_se, f.run_by_run, f.run_by_run_se
                ),
                None => write!(s, " – |"),
            };
        }
        s.push('\n');
    }
    let _ = write!(s, "| *effective runs* |");
    for k in 0..c.components.len() {
        let eff = c
            .contenders
            .iter()
            .find_map(|e| e.final_efficiency[k].map(|f| f.effective_runs));
        let _ = write!(s, " {} |", fmt(eff, 0));
    }
    s.push('\n');
    let _ = writeln!(
        s,
        "\nRMSE within {:.0}% of √CRLB (Σe²/ΣCRLB ≤ {:.2}) at 95% (a normal interval of the \
         pooled ratio, approximate: it covers a little less where few runs are effective): yes, \
         no, or ? (undecided with these runs, or fewer than {MIN_EFFECTIVE_RUNS} effective \
         runs).\n",
        100.0 * (EFFICIENT_WITHIN - 1.0),
        EFFICIENT_WITHIN * EFFICIENT_WITHIN
    );
    header(s, "estimator");
    for e in &c.contenders {
        let _ = write!(s, "| {} |", e.name);
        for f in &e.final_efficiency {
            let _ = write!(s, " {} |", f.as_ref().map_or("–", efficient_verdict));
        }
        s.push('\n');
    }
}

/// The bound on pitch and roll against their true values: where the bound is larger, estimating
/// them cannot be expected to improve the rectification over leaving them at zero (OBEM).
fn attitude_bound(sc: &Scenario, c: &Comparison) -> String {
    let fin = c.checkpoints.len() - 1;
    let mut parts = Vec::new();
    for (k, comp) in c.components.iter().enumerate() {
        if matches!(
            comp.kind,
            registration_estimators::ComponentKind::Pitch
                | registration_estimators::ComponentKind::Roll
        ) {
            let r = &sc.ships[comp.radar].radar;
            let truth = if comp.kind == registration_estimators::ComponentKind::Pitch {
                r.pitch_deg
            } else {
                r.roll_deg
            };
            parts.push(format!(
                "{}: true {truth}°, √CRLB {:.3}°, Bayesian bound {:.3}°",
                comp.key(),
                c.crlb_sd[fin][k].to_degrees(),
                c.bayes_sd[fin][k].to_degrees()
            ));
        }
    }
    format!(
        "What the bound says of pitch and roll at the end (a rectification with them helps only \
         where their error is below their size): {}.",
        parts.join("; ")
    )
}

/// Which estimators rectify radar 1's plots better than kf-obem on every axis, and by how much.
fn better_than_obem(contenders: &[ContenderResult]) -> String {
    let Some(obem) = contenders.iter().find(|e| e.name == "kf-obem") else {
        return String::new();
    };
    let o = obem.rectified_radar1_m;
    let better: Vec<String> = contenders
        .iter()
        .filter(|e| e.name != "kf-obem" && (0..3).all(|a| e.rectified_radar1_m[a] < o[a]))
        .map(|e| {
            let pct: Vec<String> = (0..3)
                .map(|a| format!("{:.0}%", 100.0 * (1.0 - e.rectified_radar1_m[a] / o[a])))
                .collect();
            format!("{} ({} lower east/north/up)", e.name, pct.join("/"))
        })
        .collect();
    if better.is_empty() {
        "No estimator rectifies radar 1's plots better than kf-obem on all three axes.".into()
    } else {
        format!(
            "Lower than kf-obem on all three axes: {}.",
            better.join("; ")
        )
    }
}
