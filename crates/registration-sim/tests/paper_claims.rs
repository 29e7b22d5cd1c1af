//! The paper's claims 1–4 (MODEL.md) on its own scenario, with a reduced number of runs.

use registration_sim::{Metric, Scenario, Study};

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
        let v = |m: Metric| acc.value(m, last);
        use Metric::*;
        // 1. OBEM's elevation-bias RMSE below AAM's, by a clear factor.
        for (o, a) in [
            (ElevationObem1, ElevationAam1),
            (ElevationObem2, ElevationAam2),
        ] {
            assert!(
                v(o) < 0.75 * v(a),
                "seed {seed}: {} {} vs {} {}",
                o.name(),
                v(o),
                a.name(),
                v(a)
            );
        }
        // 2. The RMSE of azimuth minus yaw below 0.5°.
        for m in [AzYawAam1, AzYawAam2, AzYawObem1, AzYawObem2] {
            assert!(v(m) < 0.5, "seed {seed}: {} = {}°", m.name(), v(m));
        }
        // 3. AAM's pitch and roll deviate significantly: RMSE at least half of the 1° truth.
        for m in [PitchAam1, PitchAam2, RollAam1, RollAam2] {
            assert!(v(m) > 0.5, "seed {seed}: {} = {}°", m.name(), v(m));
        }
        // 4. OBEM rectifies radar 1 better than AAM on every axis, averaged over the second half.
        let mean_half = |m: Metric| {
            let c = acc.curve(m);
            let h = &c[c.len() / 2..];
            h.iter().sum::<f64>() / h.len() as f64
        };
        for (o, a) in [(ObemX, AamX), (ObemY, AamY), (ObemZ, AamZ)] {
            assert!(
                mean_half(o) < mean_half(a),
                "seed {seed}: {} {} vs {} {}",
                o.name(),
                mean_half(o),
                a.name(),
                mean_half(a)
            );
        }
    }
}
