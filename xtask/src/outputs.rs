//! Everything reproduce-paper writes: figures, CSVs, summary.json and report.md.

use super::*;
use registration_estimators::{Component, ComponentKind};
use registration_plot::{Series, Style};
use registration_sim::bounds::ScanBounds;

/// Writes every output into a fresh folder next to `out`, then moves it into place.
pub(crate) fn write_all(sc: &Scenario, r: &Results, out: &Path) -> Res<()> {
    write_folder(out, |dir| write_into(sc, r, dir))
}

/// Runs `write` on a fresh folder next to `out`, then moves it into place (replacing `out`);
/// on failure the partial folder is removed and `out` is left as it was.
pub(crate) fn write_folder(out: &Path, write: impl FnOnce(&Path) -> Res<()>) -> Res<()> {
    let parent = out.parent().unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent)?;
    let tmp = parent.join(format!(
        ".{}.partial-{}",
        out.file_name().and_then(|s| s.to_str()).unwrap_or("out"),
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp)?;
    let result = write(&tmp);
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

/// What a bound curve bounds: radar `usize`'s gross range bias (offset plus gain times the true
/// range) or one of its components.
#[derive(Debug, Clone, Copy)]
enum Bounded {
    GrossRange(usize),
    Component(ComponentKind, usize),
}

/// A figure: file stem, title, y label, curves (metric, legend, style), the bounds drawn (what,
/// legend suffix, CRLB style, Bayesian bound style) and the true values drawn (legend, value).
struct Figure {
    stem: &'static str,
    title: &'static str,
    ylabel: &'static str,
    curves: Vec<(&'static str, &'static str, Style)>,
    bounds: Vec<(Bounded, &'static str, Style, Style)>,
    truths: Vec<(String, f64)>,
}

/// The bounds of a figure of both radars' `kind`, in the radars' colours.
fn per_radar(kind: Option<ComponentKind>) -> Vec<(Bounded, &'static str, Style, Style)> {
    use Style::*;
    let what = |r| match kind {
        Some(k) => Bounded::Component(k, r),
        None => Bounded::GrossRange(r),
    };
    vec![
        (what(0), "radar 1", RedDotted, RedLongDashed),
        (what(1), "radar 2", BlueDotted, BlueLongDashed),
    ]
}

/// One reference line per distinct true value of `values` (one per radar or platform,
/// `whose`), at its magnitude (the RMSE of an estimate that stays at zero), labelled with the
/// radars or platforms that have it.
fn truth_lines(name: &str, values: &[f64], whose: &str, unit: &str) -> Vec<(String, f64)> {
    let mut out: Vec<(String, f64)> = Vec::new();
    let mut seen: Vec<f64> = Vec::new();
    for v in values {
        if seen.contains(v) {
            continue;
        }
        seen.push(*v);
        let who: Vec<String> = (0..values.len())
            .filter(|i| values[*i] == *v)
            .map(|i| (i + 1).to_string())
            .collect();
        let plural = if who.len() > 1 { "s" } else { "" };
        out.push((
            format!(
                "true {name}: {v} {unit} ({whose}{plural} {})",
                who.join(", ")
            ),
            v.abs(),
        ));
    }
    out
}

fn figures(sc: &Scenario) -> Vec<Figure> {
    use ComponentKind as K;
    use Style::*;
    use pm::*;
    let radar = |i: usize| &sc.ships[i].radar;
    let pitch = [radar(0).pitch_deg, radar(1).pitch_deg];
    let roll = [radar(0).roll_deg, radar(1).roll_deg];
    let pr_truth = if pitch == roll {
        truth_lines("pitch and roll", &pitch, "platform", "deg")
    } else {
        let mut t = truth_lines("pitch", &pitch, "platform", "deg");
        t.extend(truth_lines("roll", &roll, "platform", "deg"));
        t
    };
    vec![
        Figure {
            stem: "fig8a_gross_range_bias",
            title: "Fig 8a: RMSE of the gross range bias",
            ylabel: "RMSE (m)",
            curves: vec![
                (GrossRangeAam1, "AAM radar 1", Red),
                (GrossRangeAam2, "AAM radar 2", Blue),
                (GrossRangeObem1, "OBEM radar 1", RedDashed),
                (GrossRangeObem2, "OBEM radar 2", BlueDashed),
            ],
            bounds: per_radar(None),
            truths: vec![],
        },
        Figure {
            stem: "fig8b_elevation_bias",
            title: "Fig 8b: RMSE of the elevation bias",
            ylabel: "RMSE (deg)",
            curves: vec![
                (ElevationAam1, "AAM radar 1", Red),
                (ElevationAam2, "AAM radar 2", Blue),
                (ElevationObem1, "OBEM radar 1", RedDashed),
                (ElevationObem2, "OBEM radar 2", BlueDashed),
            ],
            bounds: per_radar(Some(K::Elevation)),
            truths: truth_lines(
                "elevation bias",
                &[radar(0).elevation_offset_deg, radar(1).elevation_offset_deg],
                "radar",
                "deg",
            ),
        },
        Figure {
            stem: "fig8c_azimuth_minus_yaw",
            title: "Fig 8c: RMSE of azimuth bias minus yaw bias",
            ylabel: "RMSE (deg)",
            curves: vec![
                (AzYawAam1, "AAM radar 1", Red),
                (AzYawAam2, "AAM radar 2", Blue),
                (AzYawObem1, "OBEM radar 1", RedDashed),
                (AzYawObem2, "OBEM radar 2", BlueDashed),
            ],
            bounds: per_radar(Some(K::AzimuthMinusYaw)),
            truths: vec![],
        },
        Figure {
            stem: "fig9_pitch_roll",
            title: "Fig 9: RMSE of AAM pitch and roll biases",
            ylabel: "RMSE (deg)",
            curves: vec![
                (PitchAam1, "pitch, platform 1", Red),
                (PitchAam2, "pitch, platform 2", Blue),
                (RollAam1, "roll, platform 1", RedDashed),
                (RollAam2, "roll, platform 2", BlueDashed),
            ],
            bounds: vec![
                (
                    Bounded::Component(K::Pitch, 0),
                    "pitch, platform 1",
                    RedDotted,
                    RedLongDashed,
                ),
                (
                    Bounded::Component(K::Pitch, 1),
                    "pitch, platform 2",
                    BlueDotted,
                    BlueLongDashed,
                ),
                (
                    Bounded::Component(K::Roll, 0),
                    "roll, platform 1",
                    OrangeDotted,
                    OrangeLongDashed,
                ),
                (
                    Bounded::Component(K::Roll, 1),
                    "roll, platform 2",
                    PurpleDotted,
                    PurpleLongDashed,
                ),
            ],
            truths: pr_truth,
        },
        Figure {
            stem: "fig10a_x",
            title: "Fig 10a: RMSE of radar 1 rectified, East (x)",
            ylabel: "RMSE (m)",
            curves: vec![
                (RawX, "raw measurements", Black),
                (ObemX, "OBEM", Red),
                (AamX, "AAM", Blue),
                (AamNoPrX, "AAM without pitch, roll", Green),
            ],
            bounds: vec![],
            truths: vec![],
        },
        Figure {
            stem: "fig10b_y",
            title: "Fig 10b: RMSE of radar 1 rectified, North (y)",
            ylabel: "RMSE (m)",
            curves: vec![
                (RawY, "raw measurements", Black),
                (ObemY, "OBEM", Red),
                (AamY, "AAM", Blue),
                (AamNoPrY, "AAM without pitch, roll", Green),
            ],
            bounds: vec![],
            truths: vec![],
        },
        Figure {
            stem: "fig10c_z",
            title: "Fig 10c: RMSE of radar 1 rectified, Up (z)",
            ylabel: "RMSE (m)",
            curves: vec![
                (RawZ, "raw measurements", Black),
                (ObemZ, "OBEM", Red),
                (AamZ, "AAM", Blue),
                (AamNoPrZ, "AAM without pitch, roll", Green),
            ],
            bounds: vec![],
            truths: vec![],
        },
    ]
}

/// The bound's standard deviation of `what` after `scan` (m or deg): the CRLB, or with
/// `bayesian` the Bayesian bound; NaN where there is none.
fn bound_sd(b: &ScanBounds, what: Bounded, scan: usize, bayesian: bool) -> f64 {
    match what {
        Bounded::GrossRange(r) => b.sd_of(
            scan,
            bayesian,
            &[
                (Component::new(ComponentKind::RangeOffset, r), 1.0),
                (
                    Component::new(ComponentKind::RangeGain, r),
                    b.range_m(scan, 0, r),
                ),
            ],
        ),
        Bounded::Component(k, r) => b
            .sd_of(scan, bayesian, &[(Component::new(k, r), 1.0)])
            .to_degrees(),
    }
}

/// The CSV column name of a bound: `crlb_sd_` or `bayes_sd_` and the quantity's key.
fn bound_column(what: Bounded, bayesian: bool) -> String {
    let key = match what {
        Bounded::GrossRange(r) => format!("gross_range_{}_m", r + 1),
        Bounded::Component(k, r) => Component::new(k, r).key(),
    };
    format!("{}_sd_{key}", if bayesian { "bayes" } else { "crlb" })
}

fn write_into(sc: &Scenario, r: &Results, dir: &Path) -> Res<()> {
    let acc = &r.acc;
    let times: Vec<f64> = (0..acc.scans()).map(|k| k as f64 * sc.period_s).collect();
    let scans = acc.scans();
    let mut fig_list = Vec::new();
    for f in figures(sc) {
        let curve = |m: &str| acc.curve(m).expect("checked in reproduce");
        let band = |m: &str, high: bool| -> Vec<f64> {
            (0..scans)
                .map(|k| {
                    acc.interval(m, k)
                        .map_or(f64::NAN, |i| if high { i.high } else { i.low })
                })
                .collect()
        };
        let bound = |what: Bounded, bayesian: bool| -> Vec<f64> {
            (0..scans)
                .map(|k| bound_sd(&r.bounds, what, k, bayesian))
                .collect()
        };
        let mut labels: Vec<String> = Vec::new();
        for (_, suffix, _, _) in &f.bounds {
            labels.push(format!("√CRLB {suffix}"));
            labels.push(format!("√Bayesian bound {suffix}"));
        }
        let mut series: Vec<Series> = f
            .curves
            .iter()
            .map(|(m, label, style)| {
                Series::new(label, curve(m), *style).with_band(band(m, false), band(m, true))
            })
            .collect();
        for (i, (what, _, crlb_style, bayes_style)) in f.bounds.iter().enumerate() {
            series.push(Series::new(&labels[2 * i], bound(*what, false), *crlb_style).reference());
            series.push(
                Series::new(&labels[2 * i + 1], bound(*what, true), *bayes_style).reference(),
            );
        }
        for (label, v) in &f.truths {
            series.push(Series::new(label, vec![*v; scans], Style::Reference).reference());
        }
        let full_title = format!("{} ({}, {} runs)", f.title, sc.name, acc.runs());
        registration_plot::draw(
            &dir.join(format!("{}.svg", f.stem)),
            &dir.join(format!("{}.png", f.stem)),
            &full_title,
            f.ylabel,
            &times,
            &series,
        )?;
        // CSV: scan, time, per curve its RMSE and 95% interval, then the bounds (units in the
        // names).
        let mut csv = String::from("scan,time_s");
        for (m, _, _) in &f.curves {
            csv.push_str(&format!(",{m},{m}_low95,{m}_high95"));
        }
        for (what, _, _, _) in &f.bounds {
            csv.push_str(&format!(
                ",{},{}",
                bound_column(*what, false),
                bound_column(*what, true)
            ));
        }
        csv.push('\n');
        for (k, t) in times.iter().enumerate() {
            csv.push_str(&format!("{},{t}", k + 1));
            for (m, _, _) in &f.curves {
                let i = acc.interval(m, k);
                csv.push_str(&format!(
                    ",{},{},{}",
                    acc.value(m, k).expect("checked in reproduce"),
                    i.map_or(f64::NAN, |i| i.low),
                    i.map_or(f64::NAN, |i| i.high)
                ));
            }
            for (what, _, _, _) in &f.bounds {
                csv.push_str(&format!(
                    ",{},{}",
                    bound_sd(&r.bounds, *what, k, false),
                    bound_sd(&r.bounds, *what, k, true)
                ));
            }
            csv.push('\n');
        }
        std::fs::write(dir.join(format!("{}.csv", f.stem)), csv)?;
        fig_list.push((f.stem, f.title));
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

    let claims = claims(sc, acc, Some((r.aam_update_ns, r.obem_update_ns)));
    let summary = json!({
        "scenario": sc.name, "runs": acc.runs(), "scans": acc.scans(), "seed": sc.seed,
        "final_rmse": final_rmse(acc),
        "claims": claims_json(&claims),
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

/// The claims as summary.json lists them: `verdict` with the Monte Carlo intervals, `holds` on
/// the final RMSEs alone.
pub(crate) fn claims_json(claims: &[Claim]) -> serde_json::Value {
    claims
        .iter()
        .map(|c| json!({"id": c.id, "statement": c.statement, "verdict": c.verdict.name(), "holds": c.holds, "evidence": c.evidence}))
        .collect()
}

/// summary.json's `final_rmse`: the paper's quantities at the last scan.
pub(crate) fn final_rmse(acc: &Accumulator) -> serde_json::Value {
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
    json!({
        "radar1": radar(0), "radar2": radar(1),
        "rectified_radar1_m": {
            "raw": [v(RawX), v(RawY), v(RawZ)], "obem": [v(ObemX), v(ObemY), v(ObemZ)],
            "aam": [v(AamX), v(AamY), v(AamZ)], "aam_without_pitch_roll": [v(AamNoPrX), v(AamNoPrY), v(AamNoPrZ)]
        }
    })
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
    s.push_str(&format!(
        "## The paper's claims\n\nThe verdict uses each final RMSE's Monte Carlo 95% interval, from the per-run squared \
         errors' sum and sum of squares over the {} runs (the central-limit interval of the mean square error, its ends \
         square-rooted; not a bootstrap: the study keeps per-scan sums, which shards merge exactly, not every run's \
         values): **holds** when every comparison holds with the intervals apart (or the interval on the claimed side of \
         the threshold), **does not hold** when one fails with the intervals apart, **undecided at 95%** otherwise. \
         Intervals apart is a stricter test than a 95% test of the difference. \"On the RMSEs\" is the comparison of \
         the point values alone. Claim 5 is about timing and has no Monte Carlo interval. Definitions: docs/model.md.\n\n\
         | # | claim | verdict | on the RMSEs | evidence |\n|---|---|---|---|---|\n",
        acc.runs()
    ));
    for c in claims {
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} |\n",
            c.id,
            c.statement,
            c.verdict.name(),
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
    s.push_str(
        "## Figures\n\nAAM solid, OBEM dashed; radar 1 red, radar 2 blue (Fig 9: pitch solid, roll dashed, \
         platform 1 red, platform 2 blue). Shaded: each curve's Monte Carlo 95% band (as for the claims). Dotted: \
         √CRLB, long thin dashes: √Bayesian bound (with the prior), both of the merged 12-state model over run 0's \
         true trajectory, after each scan; a bound above the plotted range is named so in the legend. Thin grey: the \
         true value (the RMSE of an estimate that stays at zero). Fig 10 has no bound (none is computed for \
         rectified plots). Exact definitions: docs/model.md. Data (RMSE, interval ends, bounds) in the CSV of the \
         same name.\n\n",
    );
    for (stem, title) in figs {
        s.push_str(&format!("### {title}\n\n![{title}]({stem}.png)\n\n"));
    }
    s
}
