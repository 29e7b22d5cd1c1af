//! The comparison of estimators with the bound: shapes, sanity against the truth, determinism.

mod common;

use common::scenario;
use registration_sim::Study;
use registration_sim::compare::{Contender, checkpoints, compare};

#[test]
fn checkpoints_end_at_the_last_scan() {
    assert_eq!(checkpoints(200).len(), 20);
    assert_eq!(checkpoints(200)[0], 9);
    assert_eq!(*checkpoints(200).last().unwrap(), 199);
    assert_eq!(checkpoints(7), (0..7).collect::<Vec<_>>());
    assert_eq!(*checkpoints(45).last().unwrap(), 44);
}

#[test]
fn every_estimator_against_the_bound() {
    let mut sc = scenario("paper-2013-arcmin.toml");
    sc.runs = 4;
    let study = Study::new(sc).unwrap();
    let contenders = Contender::standard(2);
    let pool = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
    };
    let a = pool(1).install(|| compare(&study, &contenders).unwrap());
    let b = pool(2).install(|| compare(&study, &contenders).unwrap());
    let fin = a.checkpoints.len() - 1;
    assert_eq!(a.contenders.len(), 9);
    for (x, y) in a.contenders.iter().zip(&b.contenders) {
        // The same numbers whatever the number of threads (timings aside).
        assert_eq!(x.rmse, y.rmse, "{}", x.name);
        assert_eq!(x.mean_nees, y.mean_nees, "{}", x.name);
        assert_eq!(x.rectified_radar1_m, y.rectified_radar1_m, "{}", x.name);
    }
    let bits = |v: &Vec<Vec<f64>>| -> Vec<Vec<u64>> {
        v.iter()
            .map(|r| r.iter().map(|x| x.to_bits()).collect())
            .collect()
    };
    assert_eq!(bits(&a.crlb_sd), bits(&b.crlb_sd));
    assert_eq!(bits(&a.bayes_sd), bits(&b.bayes_sd));
    // The bound is finite at the end, and the Bayesian bound is below the CRLB.
    for k in 0..a.components.len() {
        let (c, bb) = (a.crlb_sd[fin][k], a.bayes_sd[fin][k]);
        assert!(c.is_finite() && bb <= c * (1.0 + 1e-12), "{k}: {bb} vs {c}");
    }
    let by = |n: &str| a.contenders.iter().find(|e| e.name == n).unwrap();
    // OBEM has no pitch and roll; the merged estimators have every component.
    let obem = by("kf-obem");
    assert_eq!(obem.rmse[fin].iter().filter(|v| v.is_some()).count(), 8);
    for name in ["kf-aam", "ml", "map", "srukf-merged", "abcm-srukf"] {
        assert!(by(name).rmse[fin].iter().all(|v| v.is_some()), "{name}");
        assert_eq!(by(name).runs_used[fin], 4, "{name}");
    }
    // ML and MAP at arc-minute noise: range offsets near the bound (4 runs: loose).
    for name in ["ml", "map"] {
        for k in [0, 4] {
            let r = by(name).rmse[fin][k].unwrap() / a.crlb_sd[fin][k];
            assert!(r < 2.5, "{name} component {k}: RMSE/√CRLB {r}");
        }
    }
}
