//! The paper linearises at the noisy measurements and around zero bias. At 0.5° noise the first
//! biases the merged model (fixed by linearising at the fused, rectified plots); with precise plots
//! or very long recordings the second shows (fixed by relinearising the exact model at the
//! estimate, in two passes).

use registration_estimators::{BiasModel, Linearisation, RadarObservation, RegistrationFilter};
use registration_frames::EnuFrame;
use registration_sim::{Scenario, Study};

fn paper() -> Scenario {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/paper-2013.toml"
    );
    Scenario::load(std::path::Path::new(path)).unwrap()
}

fn z_scores(lin: Linearisation, seeds: std::ops::RangeInclusive<u64>) -> (Vec<f64>, Vec<f64>) {
    z_scores_of::<12>(&paper(), BiasModel::merged(), lin, seeds)
}

/// RMS and worst |error|/σ per component of the final estimates over `seeds`.
fn z_scores_of<const N: usize>(
    sc: &Scenario,
    model: BiasModel,
    lin: Linearisation,
    seeds: std::ops::RangeInclusive<u64>,
) -> (Vec<f64>, Vec<f64>) {
    let n = seeds.clone().count() as f64;
    let two_pass = matches!(lin, Linearisation::At(_));
    let (mut rms, mut worst) = (vec![0.0; N], vec![0.0f64; N]);
    for seed in seeds {
        let study = Study::new(Scenario { seed, ..sc.clone() }).unwrap();
        let radars = *study.radars();
        let truth = model.true_state(study.truth());
        let records = study.replay(0).unwrap();
        let run = |lin: Linearisation| {
            let mut f = RegistrationFilter::<N>::new(&model, &sc.estimator.prior()).unwrap();
            for rec in &records {
                let sites = rec.ships.map(EnuFrame::at);
                let o = [0, 1].map(|i| RadarObservation {
                    measurement: rec.measurements[i],
                    site: &sites[i],
                    noise: radars[i].noise,
                });
                f.update_observations(&o[0], &o[1], lin).unwrap();
            }
            f
        };
        let f = if two_pass {
            // Pass 1 relinearises as it goes; pass 2 at pass 1's final estimate.
            let first = run(Linearisation::Iterated);
            run(Linearisation::At(first.current_biases()))
        } else {
            run(lin)
        };
        for i in 0..N {
            let z = (f.value(i) - truth[i]) / f.filter().covariance()[(i, i)].sqrt();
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
    // Linearised at the measurements: errors of about 2σ on average for some states (seen: range
    // gains, azimuth minus yaw, pitch 1).
    assert!(max(&rms_measured) > 1.7, "measured: {rms_measured:?}");
    // Linearised at the fused plots: every state consistent over 20 seeds.
    assert!(max(&rms_fused) < 1.4, "fused rms z: {rms_fused:?}");
    assert!(max(&worst_fused) < 3.5, "fused worst |z|: {worst_fused:?}");
    eprintln!(
        "rms z measured {rms_measured:.2?}\nrms z fused    {rms_fused:.2?}\nworst fused    {worst_fused:.2?}"
    );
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
    let (_, worst_fused) = z_scores_of::<8>(&sc, BiasModel::obem(), Linearisation::Fused, 1..=10);
    let (_, worst_single) =
        z_scores_of::<8>(&sc, BiasModel::obem(), Linearisation::Iterated, 1..=10);
    let two_pass = Linearisation::At(Default::default());
    let (rms_iter, worst_iter) = z_scores_of::<8>(&sc, BiasModel::obem(), two_pass, 1..=10);
    eprintln!("worst single-pass iterated {worst_single:.2?}");
    eprintln!(
        "worst fused {worst_fused:.2?}\nworst iterated {worst_iter:.2?}\nrms iterated {rms_iter:.2?}"
    );
    let max = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(*x));
    assert!(max(&worst_fused) > 5.0, "fused: {worst_fused:?}");
    assert!(max(&worst_iter) < 3.5, "iterated: {worst_iter:?}");
    assert!(max(&rms_iter) < 1.4, "iterated: {rms_iter:?}");
}
