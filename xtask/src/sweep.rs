//! `sweep`: the paper's study at each value of one parameter (registration_sim::sweep), and its
//! outputs: sweep.json, sweep.csv, report.md and figures of the final RMSEs against the value.

use super::*;
use registration_plot::{ComparisonPanel, ComparisonStyle, Curve, draw_comparison};
use registration_sim::shard::{Merged, ShardFile, scenario_fingerprint};
use registration_sim::sweep::{
    ANGLE_NOISE_DEG, Sweep, SweepSpec, crossovers, describe, log_axis_fits, parse_set, parse_values,
};
use std::fmt::Write as _;

/// The sweep of `--angle-noise-deg LIST` or `--set KEY=LIST`; exits with code 2 unless exactly
/// one is given and it parses.
pub(crate) fn spec(angle_noise_deg: Option<&str>, set: Option<&str>) -> SweepSpec {
    let parsed = match (angle_noise_deg, set) {
        (Some(list), None) => {
            parse_values(list, "--angle-noise-deg").map(|values| SweepSpec {
                parameter: ANGLE_NOISE_DEG.into(),
                values,
            })
        }
        (None, Some(set)) => parse_set(set),
        _ => fail(
            2,
            "sweep needs what to sweep: --angle-noise-deg LIST or --set KEY=LIST (or --merge FILE...)"
                .into(),
        ),
    };
    parsed.unwrap_or_else(|e| fail(2, e.to_string()))
}

/// The sweep of `spec` on `sc` (`file` names it in errors), every value's scenario checked;
/// exits with code 2 on a bad key or value, or a scenario without the paper's shape.
pub(crate) fn prepare(sc: Scenario, spec: SweepSpec, file: &str) -> Sweep {
    let sweep = Sweep::new(sc, spec, file).unwrap_or_else(|e| fail(2, e.to_string()));
    for study in sweep.studies() {
        reproduce::check_shape(study).unwrap_or_else(|e| fail(2, format!("sweep: {e}")));
    }
    sweep
}

/// Runs `runs` of every value with one progress bar: the partials (or, for all the runs, the
/// accumulators) and the seconds it took.
fn run_all<T>(
    sw: &Sweep,
    runs: std::ops::Range<usize>,
    run: impl FnOnce(&(dyn Fn(usize, usize) + Sync)) -> Result<Vec<T>, registration_sim::SimError>,
) -> Res<(Vec<T>, f64)> {
    let per = runs.len();
    let bar = reproduce::bar(per * sw.studies().len(), &sw.base().name)?;
    let t = Instant::now();
    let partials = run(&|i, n| bar.set_position((i * per + n) as u64))?;
    let seconds = t.elapsed().as_secs_f64();
    bar.finish_and_clear();
    eprintln!(
        "{}: {} values × {per} runs × {} scans in {seconds:.1} s",
        sw.base().name,
        sw.studies().len(),
        sw.base().scans
    );
    Ok((partials, seconds))
}

/// The whole sweep, then its outputs into `out` (default `target/sweep/NAME-PARAMETER`).
pub(crate) fn run(sw: &Sweep, out: Option<PathBuf>, root: &Path) -> Res<()> {
    let (accs, seconds) = run_all(sw, 0..sw.base().runs, |p| sw.run(p))?;
    write(sw, accs, seconds, 1, &out_dir(sw, out, root))
}

/// Shard `shard` of every value, written to `dir/shard-K-of-N.json`.
pub(crate) fn shard(sw: &Sweep, shard: ShardSpec, dir: &Path) -> Res<()> {
    let runs = shard.runs(sw.base().runs);
    let (partials, seconds) = run_all(sw, runs.clone(), |p| sw.run_partial(runs, p))?;
    let file = ShardFile::new(
        shards::SWEEP,
        sw.base(),
        Some(sw.spec().clone()),
        shard,
        partials,
        seconds,
    );
    shards::write_shard(dir, &file)
}

/// The outputs of merged shards.
pub(crate) fn from_merged(m: Merged, out: Option<PathBuf>, root: &Path) -> Res<()> {
    let spec = m.header.sweep.clone().ok_or("the shards are of no sweep")?;
    let sw = prepare(m.scenario.clone(), spec, "the shards' scenario");
    let accs = m.partials.iter().map(|p| p.accumulator()).collect();
    write(&sw, accs, m.seconds, m.shards, &out_dir(&sw, out, root))
}

fn out_dir(sw: &Sweep, out: Option<PathBuf>, root: &Path) -> PathBuf {
    out.unwrap_or_else(|| {
        let p: String = sw
            .spec()
            .parameter
            .chars()
            .map(|c| if c.is_ascii_alphanumeric() { c } else { '-' })
            .collect();
        root.join("target/sweep")
            .join(format!("{}-{p}", sw.base().name))
    })
}

/// A figure: file stem, title, y label per panel, panels (caption, curves: metric, legend).
type Figure = (
    &'static str,
    &'static str,
    Vec<(String, &'static str, Vec<(&'static str, &'static str)>)>,
);

fn figures() -> Vec<Figure> {
    use pm::*;
    let pair = |a, o| vec![(a, "AAM"), (o, "OBEM")];
    let rect = |raw, o, a, n| {
        // AAM and OBEM first: the same colours as in the figure of the biases.
        vec![
            (a, "AAM"),
            (o, "OBEM"),
            (n, "AAM without pitch, roll"),
            (raw, "raw measurements"),
        ]
    };
    vec![
        (
            "sweep_biases",
            "Final RMSE of the biases",
            vec![
                (
                    "gross range bias, radar 1".into(),
                    "RMSE (m)",
                    pair(GrossRangeAam1, GrossRangeObem1),
                ),
                (
                    "gross range bias, radar 2".into(),
                    "RMSE (m)",
                    pair(GrossRangeAam2, GrossRangeObem2),
                ),
                (
                    "elevation bias, radar 1".into(),
                    "RMSE (deg)",
                    pair(ElevationAam1, ElevationObem1),
                ),
                (
                    "elevation bias, radar 2".into(),
                    "RMSE (deg)",
                    pair(ElevationAam2, ElevationObem2),
                ),
                (
                    "Δθ − Δφ, radar 1".into(),
                    "RMSE (deg)",
                    pair(AzYawAam1, AzYawObem1),
                ),
                (
                    "Δθ − Δφ, radar 2".into(),
                    "RMSE (deg)",
                    pair(AzYawAam2, AzYawObem2),
                ),
                (
                    "pitch bias, platform 1".into(),
                    "RMSE (deg)",
                    vec![(PitchAam1, "AAM")],
                ),
                (
                    "pitch bias, platform 2".into(),
                    "RMSE (deg)",
                    vec![(PitchAam2, "AAM")],
                ),
                (
                    "roll bias, platform 1".into(),
                    "RMSE (deg)",
                    vec![(RollAam1, "AAM")],
                ),
                (
                    "roll bias, platform 2".into(),
                    "RMSE (deg)",
                    vec![(RollAam2, "AAM")],
                ),
            ],
        ),
        (
            "sweep_rectified",
            "Final RMSE of radar 1's plots rectified",
            vec![
                (
                    "East (x)".into(),
                    "RMSE (m)",
                    rect(RawX, ObemX, AamX, AamNoPrX),
                ),
                (
                    "North (y)".into(),
                    "RMSE (m)",
                    rect(RawY, ObemY, AamY, AamNoPrY),
                ),
                (
                    "Up (z)".into(),
                    "RMSE (m)",
                    rect(RawZ, ObemZ, AamZ, AamNoPrZ),
                ),
            ],
        ),
    ]
}

/// Every output of the sweep: `accs` one accumulator per value, `seconds` of study in all.
fn write(sw: &Sweep, accs: Vec<Accumulator>, seconds: f64, shards: usize, out: &Path) -> Res<()> {
    let spec = sw.spec();
    let values = &spec.values;
    let last = |a: &Accumulator| a.scans() - 1;
    let final_of = |m: &str| -> Vec<f64> {
        accs.iter()
            .map(|a| a.value(m, last(a)).expect("checked in prepare"))
            .collect()
    };
    let claims: Vec<Vec<Claim>> = sw
        .studies()
        .iter()
        .zip(&accs)
        .map(|(s, a)| claims(s.scenario(), a, None))
        .collect();
    let ids: Vec<(u32, &str)> = claims[0].iter().map(|c| (c.id, c.statement)).collect();
    let holds = |k: usize| claims.iter().map(|c| c[k].holds).collect::<Vec<_>>();
    let margins = |k: usize| claims.iter().map(|c| c[k].margin).collect::<Vec<_>>();
    let where_holds: Vec<String> = (0..ids.len())
        .map(|k| describe(spec.symbol(), spec.unit(), values, &holds(k), &margins(k)))
        .collect();
    let (_, hash) = scenario_fingerprint(sw.base());
    let base = sw.base();
    let json = json!({
        "scenario": base.name, "scenario_sha256": hash, "runs": base.runs, "scans": base.scans,
        "seed": base.seed, "parameter": spec.parameter, "axis": spec.axis_label(), "values": values,
        "results": values.iter().zip(&accs).zip(&claims).map(|((v, a), c)| json!({
            "value": v, "final_rmse": outputs::final_rmse(a), "claims": outputs::claims_json(c)
        })).collect::<Vec<_>>(),
        "crossovers": ids.iter().enumerate().map(|(k, (id, statement))| json!({
            "claim": id, "statement": statement, "holds": holds(k),
            "verdicts": claims.iter().map(|c| c[k].verdict.name()).collect::<Vec<_>>(),
            "where": where_holds[k],
            "changes": crossovers(values, &holds(k), &margins(k)).iter().map(|c| json!({
                "before": c.before, "after": c.after, "holds_after": c.holds_after, "estimate": c.estimate
            })).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
        "timing": {"study_s": seconds, "shards": shards},
    });
    // CSV: the value, claims 1-4, every metric's final value (display units).
    let set = accs[0].metrics();
    let mut csv = spec.parameter.replace(',', ";");
    for (id, _) in &ids {
        write!(csv, ",claim{id}_holds,claim{id}_verdict")?;
    }
    for m in set.metrics() {
        write!(csv, ",{}", m.name())?;
    }
    csv.push('\n');
    for (i, a) in accs.iter().enumerate() {
        write!(csv, "{}", values[i])?;
        for c in &claims[i] {
            write!(csv, ",{},{}", c.holds, c.verdict.name())?;
        }
        for k in 0..set.len() {
            write!(csv, ",{}", a.value_at(k, last(a)))?;
        }
        csv.push('\n');
    }
    outputs::write_folder(out, |dir| {
        std::fs::write(
            dir.join("sweep.json"),
            serde_json::to_string_pretty(&json)? + "\n",
        )?;
        std::fs::write(dir.join("sweep.csv"), &csv)?;
        let mut figs = Vec::new();
        for (stem, title, panels) in figures() {
            let data: Vec<Vec<Vec<f64>>> = panels
                .iter()
                .map(|(_, _, curves)| curves.iter().map(|(m, _)| final_of(m)).collect())
                .collect();
            let curves: Vec<Vec<Curve>> = panels
                .iter()
                .zip(&data)
                .map(|((_, _, cs), d)| {
                    cs.iter()
                        .zip(d)
                        .map(|((_, label), values)| Curve { label, values })
                        .collect()
                })
                .collect();
            let shown: Vec<ComparisonPanel> = panels
                .iter()
                .zip(&curves)
                .map(|((caption, y_label, _), curves)| ComparisonPanel {
                    title: caption.clone(),
                    y_label: y_label.to_string(),
                    x: values,
                    curves,
                })
                .collect();
            let all: Vec<f64> = data.iter().flatten().flatten().copied().collect();
            let style = ComparisonStyle {
                x_label: spec.axis_label(),
                log_y: log_axis_fits(&all),
                log_x: spec.log_axis(),
                reference: None,
            };
            let full = format!(
                "{title} against {} ({}, {} runs per value)",
                spec.symbol(),
                base.name,
                base.runs
            );
            draw_comparison(
                &dir.join(format!("{stem}.svg")),
                &dir.join(format!("{stem}.png")),
                &full,
                &style,
                &shown,
            )?;
            figs.push((stem, full));
        }
        let report = report(sw, &accs, &claims, &where_holds, seconds, shards, &figs);
        std::fs::write(dir.join("report.md"), report)?;
        Ok(())
    })
}

/// A claim's cell in the report's table: its verdict with the Monte Carlo intervals, and the
/// point estimates' where that is undecided.
fn cell(c: &Claim) -> &'static str {
    match (c.verdict, c.holds) {
        (Verdict::Holds, _) => "holds | ",
        (Verdict::DoesNotHold, _) => "no | ",
        (Verdict::Undecided, true) => "undecided (holds) | ",
        (Verdict::Undecided, false) => "undecided (no) | ",
    }
}

fn report(
    sw: &Sweep,
    accs: &[Accumulator],
    claims: &[Vec<Claim>],
    where_holds: &[String],
    seconds: f64,
    shards: usize,
    figs: &[(&str, String)],
) -> String {
    let (spec, base) = (sw.spec(), sw.base());
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# Sweep of `{}` on `{}`\n\n{}: {}. {} Monte Carlo runs × {} scans per value, seed {}: the same \
         random draws at every value. Study time {seconds:.1} s in all{}. Claim 5 (computation) \
         is left out: it is about the machine, not the parameter.\n",
        spec.parameter,
        base.name,
        spec.axis_label(),
        spec.values
            .iter()
            .map(|v| v.to_string())
            .collect::<Vec<_>>()
            .join(", "),
        base.runs,
        base.scans,
        base.seed,
        if shards > 1 {
            format!(" over {shards} shards")
        } else {
            String::new()
        },
    );
    s.push_str("## Where the paper's claims hold\n\n| claim | ");
    for v in &spec.values {
        let _ = write!(s, "{} = {v} | ", spec.symbol());
    }
    s.push_str("where it holds |\n|---|");
    s.push_str(&"---|".repeat(spec.values.len() + 1));
    s.push('\n');
    for (k, w) in where_holds.iter().enumerate() {
        let _ = write!(s, "| {}. {} | ", claims[0][k].id, claims[0][k].statement);
        for c in claims {
            s.push_str(cell(&c[k]));
        }
        let _ = writeln!(s, "{w} |");
    }
    s.push_str(
        "\nEach cell is the claim's verdict with the Monte Carlo 95% intervals of the RMSEs it \
         compares (`holds`: every comparison holds with the intervals apart; `no`: one fails \
         with them apart; `undecided`: the runs cannot tell at 95%, with the point estimates' \
         verdict in brackets). The last column is located on the point estimates: crossovers are \
         interpolated linearly in the logarithm of the value (of the parameter, against the \
         logarithm of the ratio the claim compares).\n\n## Final RMSE\n\n",
    );
    let _ = writeln!(
        s,
        "| {} | elevation 1, AAM / OBEM (deg) | Δθ1 − Δφ1, AAM / OBEM (deg) | pitch 1, roll 1, AAM (deg) | radar 1 rectified Up, raw / OBEM / AAM (m) |\n|---|---|---|---|---|",
        spec.symbol()
    );
    for (v, a) in spec.values.iter().zip(accs) {
        let f = |m: &str| a.value(m, a.scans() - 1).expect("checked in prepare");
        use pm::*;
        let _ = writeln!(
            s,
            "| {v} | {:.4} / {:.4} | {:.4} / {:.4} | {:.3}, {:.3} | {:.0} / {:.0} / {:.0} |",
            f(ElevationAam1),
            f(ElevationObem1),
            f(AzYawAam1),
            f(AzYawObem1),
            f(PitchAam1),
            f(RollAam1),
            f(RawZ),
            f(ObemZ),
            f(AamZ)
        );
    }
    s.push_str("\nEvery value's final RMSEs and claims with their evidence: `sweep.json`; every metric: `sweep.csv`.\n\n## Figures\n\n");
    for (stem, title) in figs {
        let _ = writeln!(s, "### {title}\n\n![{title}]({stem}.png)\n");
    }
    s
}
