//! The paper linearises at the noisy measurements and around zero bias. At 0.5° noise the first
//! biases the merged model (fixed by linearising at the fused, rectified plots); with precise plots
//! or very long recordings the second shows (fixed by relinearising the exact model at the
//! estimate, in two passes).

mod common;

use common::{filter_on, paper, two_pass, z_scores as final_z};
use registration_estimators::{BiasModel, Linearisation};
use registration_sim::{Scenario, Study};

fn z_scores(lin: Linearisation, seeds: std::ops::RangeInclusive<u64>) -> (Vec<f64>, Vec<f64>) {
    z_scores_of(&paper(), BiasModel::merged(), lin, seeds)
}

/// RMS and worst |error|/σ per component of the final estimates over `seeds` (run 0 of each);
/// `Linearisation::At(_)` asks for the two-pass estimate.
fn z_scores_of(
    sc: &Scenario,
    model: BiasModel,
    lin: Linearisation,
    seeds: std::ops::RangeInclusive<u64>,
) -> (Vec<f64>, Vec<f64>) {
    let n = seeds.clone().count() as f64;
    let two = matches!(lin, Linearisation::At(_));
    let (mut rms, mut worst) = (vec![0.0; model.len()], vec![0.0f64; model.len()]);
    for seed in seeds {
        let study = Study::new(Scenario { seed, ..sc.clone() }).unwrap();
        let records = study.recording(0).unwrap();
        assert!(records.iter().all(|r| r.complete()));
        let f = if two {
            // Pass 1 relinearises as it goes; pass 2 at pass 1's final estimate.
            two_pass(&study, &records, &model)
        } else {
            filter_on(&study, &records, &model, lin.clone())
        };
        for (i, z) in final_z(&study, &f).into_iter().enumerate() {
            rms[i] += z * z / n;
            worst[i] = worst[i].max(z.abs());
        }
    }
    (rms.iter().map(|x| x.sqrt()).collect(), worst)
}

#[test]
fn fused_linearisation_makes_the_merged_model_consistent() {
    let (rms_measured, _) = z_scores(Linearisation::Measured, 1..=20);
    let (rms_fused, worst_fused) = z_scores(Linearisation::Fused, 1..=20);
    let max = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(*x));
    eprintln!(
        "rms z measured {rms_measured:.2?}\nrms z fused    {rms_fused:.2?}\nworst fused    {worst_fused:.2?}"
    );
    // Linearised at the measurements: errors of about 2σ on average for some states (seen: range
    // gains, azimuth minus yaw, pitch 1).
    assert!(max(&rms_measured) > 1.7, "measured: {rms_measured:?}");
    // Linearised at the fused plots: every state consistent over 20 seeds.
    assert!(max(&rms_fused) < 1.4, "fused rms z: {rms_fused:?}");
    assert!(max(&worst_fused) < 3.5, "fused worst |z|: {worst_fused:?}");
}

#[test]
fn precise_plots_need_the_iterated_linearisation() {
    // With precise plots (5 m, 0.01°) the first-order expansion around zero bias (2°, 1%, 300 m)
    // leaves errors of many σ (seen: up to 15σ). Relinearising at the running estimate in one
    // pass leaves up to 7σ (early updates were linearised far from the truth); a second pass
    // linearised at the first pass's estimate is consistent (seen: worst 2.3σ, rms ≈ 1).
    // (The same shows on very long recordings, where σ becomes as small.) OBEM, pitch = roll = 0.
    let mut sc = paper();
    for s in sc.ships.iter_mut() {
        (s.radar.pitch_deg, s.radar.roll_deg) = (0.0, 0.0);
        (
            s.radar.sigma_range_m,
            s.radar.sigma_azimuth,
            s.radar.sigma_elevation,
        ) = (5.0, 0.01, 0.01);
    }
    let (_, worst_fused) = z_scores_of(&sc, BiasModel::obem(), Linearisation::Fused, 1..=10);
    let (_, worst_single) = z_scores_of(&sc, BiasModel::obem(), Linearisation::Iterated, 1..=10);
    let two_pass = Linearisation::At(Default::default());
    let (rms_iter, worst_iter) = z_scores_of(&sc, BiasModel::obem(), two_pass, 1..=10);
    eprintln!("worst single-pass iterated {worst_single:.2?}");
    eprintln!(
        "worst fused {worst_fused:.2?}\nworst iterated {worst_iter:.2?}\nrms iterated {rms_iter:.2?}"
    );
    let max = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(*x));
    assert!(max(&worst_fused) > 5.0, "fused: {worst_fused:?}");
    assert!(max(&worst_iter) < 3.5, "iterated: {worst_iter:?}");
    assert!(max(&rms_iter) < 1.4, "iterated: {rms_iter:?}");
}
