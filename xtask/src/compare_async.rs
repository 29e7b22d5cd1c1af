//! `compare-estimators` on a scenario whose radars scan at their own times: the joint smoother
//! and the joint filter against the bound for asynchronous data
//! ([`registration_sim::asynchronous`]); comparison.json, comparison.csv, report.md, a figure.

use super::*;
use registration_sim::asynchronous::{AsyncComparison, compare_async};
use std::fmt::Write as _;

/// Runs the comparison on `sc` (radars at their own times) and writes it into `out`.
pub(crate) fn compare_estimators_async(sc: Scenario, out: &Path) -> Res<()> {
    eprintln!(
        "{}: joint-map, joint-ml, joint-ekf and joint-ukf × {} runs (radars at their own times) ...",
        sc.name, sc.runs
    );
    let t = Instant::now();
    let c = compare_async(&sc)?;
    let seconds = t.elapsed().as_secs_f64();
    eprintln!("{}: compared in {seconds:.1} s", sc.name);
    outputs::write_folder(out, |dir| write(&sc, &c, seconds, dir))
}

fn write(sc: &Scenario, c: &AsyncComparison, seconds: f64, dir: &Path) -> Res<()> {
    let fin = c.times_s.len() - 1;
    let show = |k: usize, x: f64| c.components[k].unit().display(x);
    let clock_keys: Vec<String> = (0..c.contenders[0].clock_rmse[fin].len())
        .map(|i| registration_estimators::clock_offset_key(i + 1))
        .collect();
    let mut estimators = serde_json::Map::new();
    for e in &c.contenders {
        let mut rmse = serde_json::Map::new();
        for (k, comp) in c.components.iter().enumerate() {
            rmse.insert(comp.key(), json!(show(k, e.rmse[fin][k])));
        }
        for (i, key) in clock_keys.iter().enumerate() {
            rmse.insert(key.clone(), json!(e.clock_rmse[fin][i]));
        }
        estimators.insert(
            e.name.clone(),
            json!({
                "final_rmse": rmse,
                "final_mean_nees": e.mean_nees[fin],
                "nees_dof": c.components.len() + clock_keys.len(),
                "final_within_3_sigma": e.within_3_sigma[fin],
                "runs_used": e.runs_used[fin],
                "seconds_per_run": e.seconds_per_run,
            }),
        );
    }
    let mut bound = serde_json::Map::new();
    let mut crlb = serde_json::Map::new();
    for (k, comp) in c.components.iter().enumerate() {
        bound.insert(comp.key(), json!(show(k, c.bound_sd[fin][k])));
        crlb.insert(comp.key(), json!(show(k, c.crlb_sd[fin][k])));
    }
    for (i, key) in clock_keys.iter().enumerate() {
        bound.insert(key.clone(), json!(c.clock_bound_sd[fin][i]));
        crlb.insert(key.clone(), json!(c.clock_crlb_sd[fin][i]));
    }
    let summary = json!({
        "scenario": c.scenario, "runs": c.runs, "timing": "own",
        "plots_per_run": c.plots_per_run, "estimators": estimators,
        "bound_final_sd": bound, "crlb_final_sd": crlb, "seconds": seconds,
    });
    std::fs::write(
        dir.join("comparison.json"),
        serde_json::to_string_pretty(&summary)? + "\n",
    )?;
    let nb = c.components.len();
    let mut csv = String::from("estimator,component,time_s,rmse,bound_sd,rmse_over_bound\n");
    for e in &c.contenders {
        for (i, t) in c.times_s.iter().enumerate() {
            for (k, comp) in c.components.iter().enumerate() {
                let (v, b) = (e.rmse[i][k], c.bound_for(e, i, k));
                let _ = writeln!(
                    csv,
                    "{},{},{t},{},{},{}",
                    e.name,
                    comp.key(),
                    show(k, v),
                    show(k, b),
                    v / b
                );
            }
            for (j, key) in clock_keys.iter().enumerate() {
                let (v, b) = (e.clock_rmse[i][j], c.bound_for(e, i, nb + j));
                let _ = writeln!(csv, "{},{key},{t},{v},{b},{}", e.name, v / b);
            }
        }
    }
    std::fs::write(dir.join("comparison.csv"), csv)?;
    let title = figure(c, dir)?;
    std::fs::write(
        dir.join("report.md"),
        report(sc, c, seconds, &clock_keys, &title),
    )?;
    Ok(())
}

/// RMSE over the bound per component (and clock offset) at the checkpoints, one curve per
/// estimator.
fn figure(c: &AsyncComparison, dir: &Path) -> Res<String> {
    let clocks = c.contenders[0].clock_rmse[0].len();
    let panels_n = c.components.len() + clocks;
    let ratio = |e: usize, k: usize| -> Vec<f64> {
        let x = &c.contenders[e];
        (0..c.times_s.len())
            .map(|i| {
                if k < c.components.len() {
                    x.rmse[i][k] / c.bound_for(x, i, k)
                } else {
                    let j = k - c.components.len();
                    x.clock_rmse[i][j] / c.bound_for(x, i, k)
                }
            })
            .collect()
    };
    let ratios: Vec<Vec<Vec<f64>>> = (0..c.contenders.len())
        .map(|e| (0..panels_n).map(|k| ratio(e, k)).collect())
        .collect();
    let curves: Vec<Vec<registration_plot::Curve<'_>>> = (0..panels_n)
        .map(|k| {
            c.contenders
                .iter()
                .zip(&ratios)
                .map(|(e, r)| registration_plot::Curve {
                    label: &e.name,
                    values: &r[k],
                })
                .collect()
        })
        .collect();
    let panels: Vec<registration_plot::ComparisonPanel<'_>> = (0..panels_n)
        .map(|k| registration_plot::ComparisonPanel {
            title: if k < c.components.len() {
                let comp = &c.components[k];
                format!("{} ({})", comp.symbol(), comp.key())
            } else {
                let radar = k - c.components.len() + 1;
                format!(
                    "δt{} ({})",
                    radar + 1,
                    registration_estimators::clock_offset_key(radar)
                )
            },
            y_label: "RMSE / bound".into(),
            x: &c.times_s,
            curves: &curves[k],
        })
        .collect();
    let title = format!(
        "RMSE over the bound for asynchronous data: {}, {} runs (1 = efficient)",
        c.scenario, c.runs
    );
    registration_plot::draw_comparison(
        &dir.join("rmse_over_bound.svg"),
        &dir.join("rmse_over_bound.png"),
        &title,
        &registration_plot::ComparisonStyle {
            x_label: "time of the last plot used (s)".into(),
            log_y: true,
            log_x: false,
            reference: Some((1.0, "bound (joint-ml: CRLB without the prior)".into())),
        },
        &panels,
    )?;
    Ok(title)
}

fn report(
    sc: &Scenario,
    c: &AsyncComparison,
    seconds: f64,
    clock_keys: &[String],
    title: &str,
) -> String {
    let fin = c.times_s.len() - 1;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# Estimators against the bound for asynchronous data: {}\n\n{} runs, {:.0} plots per run \
         on average, seed {}, radars at their own times; compared in {seconds:.1} s on this \
         machine. Generated by `cargo xtask compare-estimators`.\n\n\
         The bound is the covariance of the problem linearised at the truth (biases{}, every \
         target's trajectory with the scenario's process noise, the prior), per component the \
         root mean over runs; statistics at ten checkpoints, the plots up to k/10 of the span. \
         `joint-map`: the joint smoother (batch MAP over the biases and every track's \
         trajectory); `joint-ml`: the same without the prior (maximum likelihood, its ratio \
         taken against the Cramér–Rao bound without the prior); `joint-ekf`: the joint filter, two passes (the second linearised in the \
         biases at the first's estimate); `joint-ukf`: the joint filter's unscented form, one \
         pass (its square-root form gives the same numbers to 10⁻¹¹ σ).\n",
        c.scenario,
        c.runs,
        c.plots_per_run,
        sc.seed,
        if c.clock_offsets {
            ", clock offsets"
        } else {
            ""
        }
    );
    s.push_str(
        "## Final RMSE over the bound\n\n| component | bound (1σ) | CRLB without the prior (1σ) |",
    );
    for e in &c.contenders {
        let _ = write!(s, " {} RMSE | ratio |", e.name);
    }
    s.push_str("\n|---|---|---|");
    s.push_str(&"---|---|".repeat(c.contenders.len()));
    s.push('\n');
    for (k, comp) in c.components.iter().enumerate() {
        let d = |x: f64| comp.unit().display(x);
        let _ = write!(
            s,
            "| {} | {:.4} | {:.4} |",
            comp.key(),
            d(c.bound_sd[fin][k]),
            d(c.crlb_sd[fin][k])
        );
        for e in &c.contenders {
            let _ = write!(
                s,
                " {:.4} | {:.2} |",
                d(e.rmse[fin][k]),
                e.rmse[fin][k] / c.bound_for(e, fin, k)
            );
        }
        s.push('\n');
    }
    for (j, key) in clock_keys.iter().enumerate() {
        let _ = write!(
            s,
            "| {key} | {:.4} | {:.4} |",
            c.clock_bound_sd[fin][j], c.clock_crlb_sd[fin][j]
        );
        for e in &c.contenders {
            let nb = c.components.len();
            let _ = write!(
                s,
                " {:.4} | {:.2} |",
                e.clock_rmse[fin][j],
                e.clock_rmse[fin][j] / c.bound_for(e, fin, nb + j)
            );
        }
        s.push('\n');
    }
    let dof = c.components.len() + clock_keys.len();
    s.push_str("\n## Consistency and speed\n\n| estimator | mean NEES | dof | within 3σ | runs | seconds per run |\n|---|---|---|---|---|---|\n");
    for e in &c.contenders {
        let _ = writeln!(
            s,
            "| {} | {:.2} | {dof} | {:.3} | {} | {:.4} |",
            e.name, e.mean_nees[fin], e.within_3_sigma[fin], e.runs_used[fin], e.seconds_per_run
        );
    }
    let _ = writeln!(s, "\n## Figure\n\n![{title}](rmse_over_bound.png)");
    s
}
