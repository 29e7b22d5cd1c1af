//! Everything reproduce-paper writes: figures, CSVs, summary.json and report.md.

use super::*;
use registration_plot::{Series, Style};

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

/// The claims as summary.json lists them.
pub(crate) fn claims_json(claims: &[Claim]) -> serde_json::Value {
    claims
        .iter()
        .map(|c| json!({"id": c.id, "statement": c.statement, "holds": c.holds, "evidence": c.evidence}))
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
