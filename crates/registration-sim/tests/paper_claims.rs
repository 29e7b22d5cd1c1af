//! The paper's claims 1–4 (docs/model.md) on its own scenario, with a reduced number of runs.

use registration_sim::{Scenario, Study};

fn paper() -> Scenario {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/paper-2013.toml"
    );
    Scenario::load(std::path::Path::new(path)).unwrap()
}

#[test]
fn claims_1_to_4_hold_with_thirty_runs_for_three_seeds() {
    for seed in [1, 2, 3] {
        let sc = Scenario {
            runs: 30,
            seed,
            ..paper()
        };
        let acc = Study::new(sc).unwrap().run(&|_| {}).unwrap();
        let last = acc.scans() - 1;
        let v = |m: &str| {
            acc.value(m, last)
                .unwrap_or_else(|| panic!("no metric {m}"))
        };
        // 1. OBEM's elevation-bias RMSE below AAM's, by a clear factor.
        for (o, a) in [
            ("obem_elevation_1_deg", "aam_elevation_1_deg"),
            ("obem_elevation_2_deg", "aam_elevation_2_deg"),
        ] {
            assert!(
                v(o) < 0.75 * v(a),
                "seed {seed}: {o} {} vs {a} {}",
                v(o),
                v(a)
            );
        }
        // 2. The RMSE of azimuth minus yaw below 0.5°.
        for m in [
            "aam_azimuth_minus_yaw_1_deg",
            "aam_azimuth_minus_yaw_2_deg",
            "obem_azimuth_minus_yaw_1_deg",
            "obem_azimuth_minus_yaw_2_deg",
        ] {
            assert!(v(m) < 0.5, "seed {seed}: {m} = {}°", v(m));
        }
        // 3. AAM's pitch and roll deviate significantly: RMSE at least half of the 1° truth.
        for m in [
            "aam_pitch_1_deg",
            "aam_pitch_2_deg",
            "aam_roll_1_deg",
            "aam_roll_2_deg",
        ] {
            assert!(v(m) > 0.5, "seed {seed}: {m} = {}°", v(m));
        }
        // 4. OBEM rectifies radar 1 better than AAM on every axis, averaged over the second half.
        let mean_half = |m: &str| {
            let c = acc.curve(m).unwrap_or_else(|| panic!("no metric {m}"));
            let h = &c[c.len() / 2..];
            h.iter().sum::<f64>() / h.len() as f64
        };
        for axis in ["east", "north", "up"] {
            let (o, a) = (
                format!("obem_rectified_1_{axis}_m"),
                format!("aam_rectified_1_{axis}_m"),
            );
            assert!(
                mean_half(&o) < mean_half(&a),
                "seed {seed}: {o} {} vs {a} {}",
                mean_half(&o),
                mean_half(&a)
            );
        }
    }
}
