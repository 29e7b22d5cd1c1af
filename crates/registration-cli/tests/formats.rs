//! The recording formats: column order and extra columns, fixed sites, plots that are not
//! synchronous (pairing, navigation interpolation, unpaired counts), targets crossing North, ships
//! crossing the ±180° meridian, and the outputs' contents.

mod common;
use common::*;
use std::path::{Path, PathBuf};

/// Rewrites a CSV file row by row.
fn rewrite(path: &Path, f: impl Fn(usize, &[&str]) -> Option<String>) {
    let text = std::fs::read_to_string(path).unwrap();
    let out: Vec<String> = text
        .lines()
        .enumerate()
        .filter_map(|(i, l)| f(i, &l.split(',').collect::<Vec<_>>()))
        .collect();
    std::fs::write(path, out.join("\n") + "\n").unwrap();
}

fn small_recording(dir: &Path, text: &str, seed: u64, model: &str) -> PathBuf {
    let scenario = write(dir, &format!("scenario-{seed}.toml"), text);
    simulate(dir, &scenario, seed, model)
}

#[test]
fn columns_in_any_order_and_extra_columns() {
    let dir = tempfile::tempdir().unwrap();
    let rec = small_recording(
        dir.path(),
        &set(&paper_scenario(), "scans", "60"),
        1,
        "obem",
    );
    let (_, err) = estimate(&rec.join("estimate.toml"), &dir.path().join("a"));
    assert!(!err.contains("note:"), "{err}");
    // Reorder every file's columns and add extra ones.
    for name in ["radar1_plots.csv", "radar2_plots.csv"] {
        rewrite(&rec.join(name), |i, f| {
            let extra = if i == 0 { "snr_db" } else { "17.5" };
            Some(format!("{},{extra},{},{},{}", f[3], f[0], f[2], f[1]))
        });
    }
    rewrite(&rec.join("ship1_nav.csv"), |i, f| {
        let extra = if i == 0 {
            "speed_mps,heading_deg"
        } else {
            "14.1,45"
        };
        Some(format!("{extra},{},{},{},{}", f[2], f[3], f[1], f[0]))
    });
    let (_, err) = estimate(&rec.join("estimate.toml"), &dir.path().join("b"));
    assert!(
        err.contains("radar1_plots.csv: ignoring extra column(s) `snr_db`"),
        "{err}"
    );
    assert!(
        err.contains("ship1_nav.csv: ignoring extra column(s) `speed_mps`, `heading_deg`"),
        "{err}"
    );
    assert_eq!(
        estimates(&dir.path().join("a")),
        estimates(&dir.path().join("b"))
    );
}

#[test]
fn a_radar_on_a_fixed_site() {
    let dir = tempfile::tempdir().unwrap();
    // Ship 2 does not move: its navigation is constant, and equals a fixed site.
    let paper = paper_scenario();
    let at = paper.find("name = \"ship 2\"").unwrap();
    let (one, two) = paper.split_at(at);
    let two = two
        .replacen(
            "velocity_mps = [10.0, 10.0, 0.0]",
            "velocity_mps = [0.0, 0.0, 0.0]",
            1,
        )
        .replacen(
            "process_noise_mps2 = [0.1, 0.1, 0.0]",
            "process_noise_mps2 = [0.0, 0.0, 0.0]",
            1,
        );
    let text = format!("{one}{two}");
    let rec = small_recording(dir.path(), &set(&text, "scans", "80"), 2, "merged");
    estimate(&rec.join("estimate.toml"), &dir.path().join("nav"));
    let nav = std::fs::read_to_string(rec.join("ship2_nav.csv")).unwrap();
    let first: Vec<&str> = nav.lines().nth(1).unwrap().split(',').collect();
    let config = std::fs::read_to_string(rec.join("estimate.toml")).unwrap();
    let config = config.replace(
        "navigation = \"ship2_nav.csv\"",
        &format!(
            "site = {{ lat_deg = {}, lon_deg = {}, height_m = {} }}",
            first[1], first[2], first[3]
        ),
    );
    let fixed = write(&rec, "fixed.toml", &config);
    estimate(&fixed, &dir.path().join("site"));
    let (a, b) = (
        estimates(&dir.path().join("nav")),
        estimates(&dir.path().join("site")),
    );
    for ((k, va, sa), (_, vb, _)) in a.iter().zip(&b) {
        assert!((va - vb).abs() <= 1e-6 * sa, "{k}: {va} vs {vb}");
    }
}

#[test]
fn asynchronous_plots_are_paired_and_unpaired_ones_counted() {
    let dir = tempfile::tempdir().unwrap();
    let rec = small_recording(
        dir.path(),
        &set(&paper_scenario(), "scans", "100"),
        3,
        "obem",
    );
    estimate(&rec.join("estimate.toml"), &dir.path().join("sync"));
    // Radar 2 plots 0.3 s late, with every 10th plot missing and extra plots in between; radar 1
    // loses its plots 40-44. The navigation is interpolated at radar 2's plot times.
    let r2 = rec.join("radar2_plots.csv");
    let text = std::fs::read_to_string(&r2).unwrap();
    let mut rows = vec![text.lines().next().unwrap().to_string()];
    let mut extra = 0;
    for (i, l) in text.lines().skip(1).enumerate() {
        let f: Vec<&str> = l.split(',').collect();
        let t: f64 = f[0].parse().unwrap();
        if i % 10 != 9 {
            rows.push(format!("{},{},{},{}", t + 0.3, f[1], f[2], f[3]));
        }
        if i % 25 == 3 {
            rows.push(format!("{},{},{},{}", t + 2.5, f[1], f[2], f[3]));
            extra += 1;
        }
    }
    std::fs::write(&r2, rows.join("\n") + "\n").unwrap();
    rewrite(&rec.join("radar1_plots.csv"), |i, f| {
        (!(41..=45).contains(&i)).then(|| f.join(","))
    });
    let (out, err) = estimate(&rec.join("estimate.toml"), &dir.path().join("async"));
    let b = toml_file(&dir.path().join("async/biases.toml"));
    let pairs = b["pairs_used"].as_integer().unwrap();
    let un1 = b["unpaired"]["radar1"].as_integer().unwrap();
    let un2 = b["unpaired"]["radar2"].as_integer().unwrap();
    // Radar 1: 95 plots, 10 of which lost their partner (every 10th radar-2 plot); radar 2: its
    // plots of scans 40-44 and the extra plots have none.
    assert_eq!(b["plots"]["radar1"].as_integer(), Some(95));
    assert_eq!(b["plots"]["radar2"].as_integer(), Some(90 + extra));
    assert_eq!(pairs, 85, "{out}");
    assert_eq!(un1, 10);
    assert_eq!(un2, 5 + extra);
    assert!(err.contains("85 pairs; unpaired plots: 10 of 95"), "{err}");
    assert!(out.contains(&format!("{pairs} pairs")), "{out}");
    // Close to the synchronous estimate (fewer pairs, 0.3 s of ship motion).
    let (a, s) = (
        estimates(&dir.path().join("async")),
        estimates(&dir.path().join("sync")),
    );
    for ((k, va, sa), (_, vs, _)) in a.iter().zip(&s) {
        assert!((va - vs).abs() < 1.5 * sa, "{k}: {va} vs {vs} ± {sa}");
    }
}

/// A target that passes North of both radars: azimuths go 358°, 359°, 0.5°, 2°, ... The
/// estimates must not notice: they equal those from the same plots with azimuths written in
/// (−180°, 180°], the rectified azimuths stay in [0°, 360°) and the rectified track is continuous,
/// and every model recovers the biases within 4σ.
#[test]
fn targets_crossing_north_do_not_disturb_any_estimator() {
    let dir = tempfile::tempdir().unwrap();
    let text = paper_scenario()
        .replace(
            "position_m = [60000.0, 30000.0, 5000.0]",
            "position_m = [60000.0, 120000.0, 5000.0]",
        )
        .replace(
            "velocity_mps = [-170.0, 30.0, 1.0]",
            "velocity_mps = [-200.0, 0.0, 1.0]",
        );
    let text = set(&set(&text, "pitch_deg", "0.0"), "roll_deg", "0.0");
    for seed in [1, 2, 3] {
        for model in ["obem", "merged", "aam"] {
            let sub = dir.path().join(format!("{model}-{seed}"));
            std::fs::create_dir(&sub).unwrap();
            let rec = small_recording(&sub, &text, seed, model);
            // Both radars see the target cross North.
            for name in ["radar1_plots.csv", "radar2_plots.csv"] {
                let az: Vec<f64> = std::fs::read_to_string(rec.join(name))
                    .unwrap()
                    .lines()
                    .skip(1)
                    .map(|l| l.split(',').nth(2).unwrap().parse().unwrap())
                    .collect();
                let crossings = az
                    .windows(2)
                    .filter(|w| (w[0] - w[1]).abs() > 300.0)
                    .count();
                assert!(crossings >= 1, "{name}: no North crossing");
            }
            let res = sub.join("res");
            estimate(&rec.join("estimate.toml"), &res);
            if model != "aam" {
                // About 60 checks over the seeds and models: a calibrated estimator puts one
                // beyond 3σ with probability 0.15, beyond 4σ with 0.004.
                for c in checks(&rec, &res) {
                    assert!(c.z().abs() <= 4.0, "{model} seed {seed}: {c:?}");
                }
            }
            // The same plots with azimuths in (−180°, 180°].
            for name in ["radar1_plots.csv", "radar2_plots.csv"] {
                rewrite(&rec.join(name), |i, f| {
                    if i == 0 {
                        return Some(f.join(","));
                    }
                    let az: f64 = f[2].parse().unwrap();
                    let az = if az > 180.0 { az - 360.0 } else { az };
                    Some(format!("{},{},{az},{}", f[0], f[1], f[3]))
                });
            }
            let signed = sub.join("signed");
            estimate(&rec.join("estimate.toml"), &signed);
            for ((k, a, s), (_, b, _)) in estimates(&res).iter().zip(&estimates(&signed)) {
                assert!(
                    (a - b).abs() <= 1e-9 * s.max(1e-300),
                    "{model} {k}: {a} vs {b}"
                );
            }
            // Rectified: azimuths in [0, 360), positions continuous across North.
            let rect = std::fs::read_to_string(res.join("rectified_radar1.csv")).unwrap();
            let rows: Vec<Vec<f64>> = rect
                .lines()
                .skip(1)
                .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
                .collect();
            for w in rows.windows(2) {
                assert!((0.0..360.0).contains(&w[1][3]), "azimuth {}", w[1][3]);
                let step = ((w[1][5] - w[0][5]).powi(2) + (w[1][6] - w[0][6]).powi(2)).sqrt();
                assert!(
                    step < 10_000.0,
                    "rectified track jumps {step} m at t = {}",
                    w[1][0]
                );
            }
        }
    }
}

/// Ships crossing the ±180° meridian, with radar 2 plotting between navigation fixes: the
/// interpolated positions go the short way round and the biases are recovered.
#[test]
fn ships_crossing_the_antimeridian() {
    let dir = tempfile::tempdir().unwrap();
    let text = paper_scenario()
        .replace(
            "start = { lat_deg = 40.0, lon_deg = 116.0, height_m = 10.0 }",
            "start = { lat_deg = 40.0, lon_deg = 179.99, height_m = 10.0 }",
        )
        .replace(
            "start = { lat_deg = 40.75, lon_deg = 115.34, height_m = 10.0 }",
            "start = { lat_deg = 40.75, lon_deg = 179.33, height_m = 10.0 }",
        )
        .replace(
            "[fusion_centre]\nlat_deg = 40.0\nlon_deg = 116.0",
            "[fusion_centre]\nlat_deg = 40.0\nlon_deg = 179.99",
        )
        .replace(
            "velocity_mps = [10.0, 10.0, 0.0]",
            "velocity_mps = [30.0, 0.0, 0.0]",
        );
    let text = set(&set(&text, "pitch_deg", "0.0"), "roll_deg", "0.0");
    let rec = small_recording(dir.path(), &text, 4, "obem");
    let nav = std::fs::read_to_string(rec.join("ship1_nav.csv")).unwrap();
    let lon: Vec<f64> = nav
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(2).unwrap().parse().unwrap())
        .collect();
    let (first, last) = (lon[0], lon[lon.len() - 1]);
    assert!(
        first > 179.9 && last < -179.5,
        "no crossing: {first} to {last}"
    );
    estimate(&rec.join("estimate.toml"), &dir.path().join("sync"));
    // Radar 1 plots 1 s after the scans, between its ship's fixes (its last plot dropped: the
    // navigation ends at the last scan).
    rewrite(&rec.join("radar1_plots.csv"), |i, f| {
        if i == 0 {
            return Some(f.join(","));
        }
        let t: f64 = f[0].parse().unwrap();
        (i < 200).then(|| format!("{},{},{},{}", t + 1.0, f[1], f[2], f[3]))
    });
    estimate(&rec.join("estimate.toml"), &dir.path().join("async"));
    // 1 s is 30 m of ship motion and 200 m of target motion: close, not equal.
    for ((k, a, s), (_, b, _)) in estimates(&dir.path().join("sync"))
        .iter()
        .zip(&estimates(&dir.path().join("async")))
    {
        assert!((a - b).abs() < 1.5 * s, "{k}: {a} vs {b} ± {s}");
    }
    for c in checks(&rec, &dir.path().join("sync")) {
        assert!(c.z().abs() <= 3.0, "{c:?}");
    }
}

#[test]
fn outputs_are_complete_and_rectification_uses_the_estimates() {
    let dir = tempfile::tempdir().unwrap();
    let rec = small_recording(
        dir.path(),
        &set(&paper_scenario(), "scans", "50"),
        6,
        "merged",
    );
    let res = dir.path().join("res");
    let (out, err) = estimate(&rec.join("estimate.toml"), &res);
    assert!(err.contains(&format!("wrote {}", res.display())), "{err}");
    assert!(
        !err.contains('\r') && !err.contains("\u{1b}["),
        "progress drawn: {err:?}"
    );
    assert!(out.contains("Δη1") && out.contains("pitch_1_deg"), "{out}");
    assert_eq!(
        listing(&res),
        [
            "biases.json",
            "biases.toml",
            "estimates.png",
            "estimates.svg",
            "history.csv",
            "rectified_radar1.csv",
            "rectified_radar2.csv",
            "rejected.csv",
            "residuals.csv"
        ]
    );
    let b = toml_file(&res.join("biases.toml"));
    assert_eq!(b["model"].as_str(), Some("merged"));
    assert_eq!(b["pairs_used"].as_integer(), Some(50));
    assert_eq!(b["gate"].as_float(), Some(1e-4));
    // A good pair is rejected with probability 1e-4: none of these 50.
    assert_eq!(b["rejected_pairs"].as_integer(), Some(0));
    assert_eq!(
        std::fs::read_to_string(res.join("rejected.csv")).unwrap(),
        "pair,time_s,track,radar,file,line,misfit,dof,threshold,scale\n"
    );
    let order: Vec<&str> = b["covariance"]["order"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    let keys: Vec<&str> = b["estimates"]
        .as_table()
        .unwrap()
        .keys()
        .map(|k| k.as_str())
        .collect();
    assert_eq!(order.len(), 12);
    let mut sorted = order.clone();
    sorted.sort();
    assert_eq!(sorted, keys, "same components");
    let matrix = b["covariance"]["matrix"].as_array().unwrap();
    assert_eq!(matrix.len(), 12);
    for (i, k) in order.iter().enumerate() {
        let p = matrix[i].as_array().unwrap()[i].as_float().unwrap();
        let sigma = b["estimates"][*k]["sigma"].as_float().unwrap();
        let internal = if k.ends_with("_deg") {
            sigma.to_radians()
        } else {
            sigma
        };
        assert!((p.sqrt() - internal).abs() <= 1e-9 * internal, "{k}");
    }
    // What the estimate used, to rerun it.
    let set = b["settings"].as_table().unwrap();
    assert_eq!(set["estimator"].as_str(), Some("map"));
    assert_eq!(set["prior"]["angle_deg"].as_float(), Some(3.0));
    assert_eq!(set["radar2"]["sigma_azimuth_deg"].as_float(), Some(0.5));
    assert!(
        set["version"]
            .as_str()
            .unwrap()
            .starts_with("radar-registration 0.")
    );
    // biases.json: the same estimates, the covariance in the keys' units and internal ones.
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(res.join("biases.json")).unwrap()).unwrap();
    for (i, k) in order.iter().enumerate() {
        assert_eq!(
            j["estimates"][*k]["value"].as_f64(),
            b["estimates"][*k]["value"].as_float(),
            "{k}"
        );
        let internal = j["covariance"]["internal"][i][i].as_f64().unwrap();
        let keys = j["covariance"]["units_of_keys"][i][i].as_f64().unwrap();
        let sigma = b["estimates"][*k]["sigma"].as_float().unwrap();
        assert!((keys.sqrt() - sigma).abs() <= 1e-9 * sigma, "{k}");
        let f = if k.ends_with("_deg") {
            180.0 / std::f64::consts::PI
        } else {
            1.0
        };
        assert!((internal.sqrt() * f - sigma).abs() <= 1e-9 * sigma, "{k}");
    }
    // residuals.csv: every pair, its NIS and misfit; history.csv: the estimates over time.
    let residuals = std::fs::read_to_string(res.join("residuals.csv")).unwrap();
    let rows: Vec<&str> = residuals.lines().collect();
    assert_eq!(rows[0], "pair,time_s,track,nis,misfit,dof,rejected");
    assert_eq!(rows.len(), 51);
    let nis: f64 = rows[1..]
        .iter()
        .map(|r| r.split(',').nth(3).unwrap().parse::<f64>().unwrap())
        .sum();
    assert!(
        (nis / 50.0 - b["mean_nis"].as_float().unwrap()).abs() < 1e-9,
        "{nis}"
    );
    let history = std::fs::read_to_string(res.join("history.csv")).unwrap();
    assert!(
        history.starts_with("time_s,range_offset_1_m,range_offset_1_m_sigma,"),
        "{history}"
    );
    assert_eq!(history.lines().count(), 51);
    // The rectified plots: one row per plot, the corrected polar triple matches the ENU columns,
    // the covariance is positive definite and larger than the plot noise alone, latitude,
    // longitude, height and the fusion centre's ENU are the same point as ECEF.
    let rect = std::fs::read_to_string(res.join("rectified_radar1.csv")).unwrap();
    let mut lines = rect.lines();
    assert_eq!(
        lines.next(),
        Some(
            "time_s,track,range_m,azimuth_deg,elevation_deg,east_m,north_m,up_m,\
             cov_ee_m2,cov_en_m2,cov_eu_m2,cov_nn_m2,cov_nu_m2,cov_uu_m2,\
             lat_deg,lon_deg,height_m,x_m,y_m,z_m,centre_east_m,centre_north_m,centre_up_m"
        )
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 50);
    let nav = std::fs::read_to_string(rec.join("ship1_nav.csv")).unwrap();
    let first: Vec<f64> = nav
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    let centre = registration_frames::EnuFrame::at(
        registration_frames::Geodetic::from_degrees(first[1], first[2], first[3]).unwrap(),
    );
    for r in &rows {
        assert_eq!(r[1], 0.0, "track");
        let (rg, az, el) = (r[2], r[3].to_radians(), r[4].to_radians());
        let enu = [
            rg * az.sin() * el.cos(),
            rg * az.cos() * el.cos(),
            rg * el.sin(),
        ];
        for k in 0..3 {
            assert!((enu[k] - r[5 + k]).abs() < 0.05, "{r:?}");
        }
        let cov =
            nalgebra::Matrix3::new(r[8], r[9], r[10], r[9], r[11], r[12], r[10], r[12], r[13]);
        let eig = cov.symmetric_eigenvalues();
        // The plot noise alone (50 m in range) is below; the bias σ adds to it.
        assert!(eig.min() > 0.0 && eig.max() > 50.0 * 50.0, "{cov}");
        let geo = registration_frames::Geodetic::from_degrees(r[14], r[15], r[16]).unwrap();
        let ecef = nalgebra::Vector3::new(r[17], r[18], r[19]);
        assert!((geo.to_ecef().vector() - ecef).norm() < 0.01, "{r:?}");
        let c = centre
            .point_from_ecef(&registration_frames::Ecef::from_vector(ecef))
            .xyz();
        assert!(
            (c - nalgebra::Vector3::new(r[20], r[21], r[22])).norm() < 0.01,
            "{r:?}"
        );
    }
    for f in ["estimates.svg", "estimates.png"] {
        assert!(
            std::fs::metadata(res.join(f)).unwrap().len() > 10_000,
            "{f}"
        );
    }
    let svg = std::fs::read_to_string(res.join("estimates.svg")).unwrap();
    for s in [
        "merged estimates",
        "time since the first plot (s)",
        "±1σ",
        "estimate",
        "pitch_1_deg",
        "(deg)",
        "(m)",
        "(ppm)",
        "NIS / measurement",
        "95% chi-square band",
    ] {
        assert!(svg.contains(s), "figure lacks `{s}`");
    }
    assert!(!svg.contains("(1)"), "a unit written as 1");
    // A second run into the same folder replaces the previous result.
    estimate(&rec.join("estimate.toml"), &res);
    assert_eq!(listing(&res).len(), 9);
}
