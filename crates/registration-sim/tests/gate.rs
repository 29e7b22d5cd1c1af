//! The outlier gate judged on simulated recordings: its statistic against its distribution at
//! the truth, and estimates with one gross outlier against those of the clean recording.

mod common;

use common::{Source, epochs_of, paper};
use registration_estimators::{
    AnyBatch, BatchEstimator, BiasModel, Estimator, FilterError, Linearisation, Method,
    MisfitModel, OutlierGate, PriorSigmas, Solution, estimate_gated,
};
use registration_sensor::Measurement;
use registration_sim::{ScanRecord, Study};
use statrs::distribution::{ChiSquared, ContinuousCDF};

fn study(runs: usize) -> Study {
    let mut sc = paper();
    sc.runs = runs;
    // OBEM is then the right model (its attitude part is only yaw).
    for s in sc.ships.iter_mut() {
        s.radar.pitch_deg = 0.0;
        s.radar.roll_deg = 0.0;
    }
    Study::new(sc).unwrap()
}

/// Radar 1's plot of scan `k` turned by 180° in azimuth.
fn turn_azimuth(records: &mut [ScanRecord], k: usize) {
    let m = records[k].measurements[0][0].as_mut().unwrap();
    *m = Measurement::new(
        m.range_m(),
        m.azimuth_rad() + std::f64::consts::PI,
        m.elevation_rad(),
    )
    .unwrap();
}

fn gated(
    study: &Study,
    records: &[ScanRecord],
    method: &Method,
    model: &BiasModel,
    gate: OutlierGate,
) -> (Solution, Vec<usize>) {
    let batch: AnyBatch = method.batch(model, &PriorSigmas::default(), 2);
    // As the CLI does: where MAP does not converge, the two-pass Kalman estimate.
    let fallback = Method::Kalman(Linearisation::Iterated).batch(model, &PriorSigmas::default(), 2);
    let mut src = Source {
        study,
        records: records.to_vec(),
    };
    let g = estimate_gated(&mut src, &gate, model, 2, |s, _| {
        let sol = match batch.estimate(s, &mut |_| {}) {
            Err(FilterError::NotConverged { .. }) => fallback.estimate(s, &mut |_| {})?,
            r => r?,
        };
        let state = sol.state.clone();
        Ok((sol, state))
    })
    .unwrap();
    assert!(g.settled, "the gate did not settle in {} rounds", g.rounds);
    (g.result, g.rejected.iter().map(|r| r.epoch).collect())
}

#[test]
fn misfits_at_the_truth_are_chi_square() {
    // AAM holds every physical bias, so its true state is the simulation's truth exactly.
    let study = study(5);
    let model = BiasModel::aam_for(2);
    let at = MisfitModel::new(&model, &model.true_state(study.truth()), 2).unwrap();
    let (mut sum, mut dof, mut epochs) = (0.0, 0usize, 0usize);
    for run in 0..5 {
        epochs_of(&study, &study.recording(run).unwrap(), |e, _| {
            let m = at.misfit(e).unwrap().expect("every epoch is predictable");
            sum += m.chi2;
            dof += m.dof;
            epochs += 1;
        });
    }
    assert_eq!(dof, 3 * epochs);
    let chi = ChiSquared::new(dof as f64).unwrap();
    assert!(
        sum > chi.inverse_cdf(0.0005) && sum < chi.inverse_cdf(0.9995),
        "Σ misfit {sum} over {dof} degrees of freedom"
    );
}

#[test]
fn one_turned_plot_is_rejected_and_the_estimate_is_the_clean_ones() {
    let study = study(1);
    let model = BiasModel::obem_for(2);
    let clean = study.recording(0).unwrap();
    // An outlier in the middle, and at the very first updates (the prior still wide).
    for (k, method) in [
        (100, Method::Map),
        (0, Method::Map),
        (0, Method::Kalman(Linearisation::Iterated)),
        (1, Method::Ukf),
    ] {
        let mut bad = clean.clone();
        turn_azimuth(&mut bad, k);
        let (reference, none) = gated(&study, &clean, &method, &model, OutlierGate::default());
        let (plain, _) = gated(&study, &bad, &method, &model, OutlierGate::off());
        let (fixed, rejected) = gated(&study, &bad, &method, &model, OutlierGate::default());
        assert!(
            rejected.contains(&k),
            "{method:?}, scan {k}: rejected {rejected:?}"
        );
        assert!(
            rejected.len() <= 1 + none.len(),
            "{rejected:?} (clean: {none:?})"
        );
        let sd: Vec<f64> = reference.estimates().iter().map(|e| e.sigma).collect();
        let z = |s: &Solution| -> Vec<f64> {
            s.estimates()
                .iter()
                .zip(reference.estimates())
                .zip(&sd)
                .map(|((a, b), sd)| (a.value - b.value) / sd)
                .collect()
        };
        let moved = z(&plain);
        let after = z(&fixed);
        println!("{method:?}, scan {k}: ungated moved {moved:.2?} σ, gated {after:.2?} σ");
        assert!(
            after.iter().all(|v| v.abs() < 0.5),
            "{method:?}, scan {k}: gated estimate {after:?} σ from the clean one"
        );
    }
}
