//! The bound after every scan (`Study::bounds_per_scan`, drawn in the paper figures) against
//! the covariance of MAP started at the truth (Gauss–Newton's inverse information plus the
//! prior's at its solution, from the plots: another path to the same Fisher information),
//! and what any bound must satisfy: information only grows, the prior only helps.

mod common;

use common::{Source, paper};
use registration_estimators::{BiasModel, MaximumLikelihood, WarmStart};
use registration_sim::Study;

#[test]
fn bounds_per_scan_are_the_information_of_the_plots() {
    let mut sc = paper();
    sc.runs = 1;
    sc.scans = 200;
    // No attitude biases, so that OBEM (below) is the model of the plots.
    for s in sc.ships.iter_mut() {
        s.radar.yaw_deg = 0.0;
        s.radar.pitch_deg = 0.0;
        s.radar.roll_deg = 0.0;
    }
    let study = Study::new(sc).unwrap();
    let model = BiasModel::merged();
    let b = study.bounds_per_scan(0, &model).unwrap();
    assert_eq!(b.scans(), 200);
    let n = model.len();
    let prior: Vec<f64> = model
        .components()
        .iter()
        .map(|c| c.prior_sigma(&study.scenario().estimator.prior()))
        .collect();
    let mut first_crlb = None;
    for s in 0..b.scans() {
        let bay = b.bayesian(s);
        for k in 0..n {
            // The prior only helps; information only grows.
            assert!(
                bay[(k, k)] <= prior[k] * prior[k] * (1.0 + 1e-12),
                "scan {s}, {k}"
            );
            if s > 0 {
                assert!(
                    bay[(k, k)] <= b.bayesian(s - 1)[(k, k)] * (1.0 + 1e-9),
                    "scan {s}, {k}"
                );
            }
            if let Some(c) = b.crlb(s) {
                assert!(bay[(k, k)] <= c[(k, k)] * (1.0 + 1e-9), "scan {s}, {k}");
                if let Some(prev) = s.checked_sub(1).and_then(|p| b.crlb(p)) {
                    assert!(c[(k, k)] <= prev[(k, k)] * (1.0 + 1e-9), "scan {s}, {k}");
                }
                let one = [(model.components()[k], 1.0)];
                assert!(
                    (b.sd_of(s, false, &one) - c[(k, k)].sqrt()).abs() <= 1e-12 * c[(k, k)].sqrt()
                );
            }
        }
        if b.crlb(s).is_some() {
            first_crlb.get_or_insert(s);
        } else {
            assert!(
                first_crlb.is_none(),
                "the CRLB exists at {first_crlb:?} but not at {s}"
            );
        }
    }
    // Twelve components need a few scans of the one target's geometry.
    let first = first_crlb.expect("the merged model is observable within 200 scans");
    assert!(
        first >= 1,
        "one scan of one target cannot determine 12 components"
    );

    // MAP from the truth on run 0's plots with the offsets only (OBEM, well conditioned): its
    // covariance is the inverse of the information plus the prior's at its solution, which is
    // within the noise of the truth. (The merged model's weakest directions, pitch and roll, are
    // determined to about 0.1° even with plots 100 times more precise, and over such a change
    // the information of its azimuths moves by up to 10%: there the bound depends on where it
    // is evaluated.)
    let obem = BiasModel::obem();
    let b = study.bounds_per_scan(0, &obem).unwrap();
    let mut src = Source {
        study: &study,
        records: study.recording(0).unwrap(),
    };
    let map = MaximumLikelihood::map(&obem, &study.scenario().estimator.prior(), 2);
    let start = WarmStart {
        state: obem.true_state(study.truth()),
        targets: vec![],
    };
    let sol = map.estimate_from(&mut src, &start, &mut |_| {}).unwrap().0;
    let bound = b.bayesian(b.scans() - 1);
    for (k, c) in obem.components().iter().enumerate() {
        let r = (sol.covariance[(k, k)] / bound[(k, k)]).sqrt();
        println!("{}: MAP σ / √(Bayesian bound) = {r:.4}", c.key());
        assert!((r - 1.0).abs() < 0.02, "{}: {r}", c.key());
    }
}
