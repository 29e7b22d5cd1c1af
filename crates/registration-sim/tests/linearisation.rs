//! The paper linearises at the noisy measurements; at 0.5° noise that biases the merged model.
//! Linearising at the fused, rectified plots removes the bias.

use registration_estimators::{BiasModel, Linearisation, RadarObservation, RegistrationFilter};
use registration_frames::EnuFrame;
use registration_sim::{Scenario, Study};

fn z_scores(lin: Linearisation, seeds: std::ops::RangeInclusive<u64>) -> (Vec<f64>, Vec<f64>) {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/paper-2013.toml"
    );
    let sc = Scenario::load(std::path::Path::new(path)).unwrap();
    let model = BiasModel::merged();
    let n = seeds.clone().count() as f64;
    let (mut rms, mut worst) = (vec![0.0; 12], vec![0.0f64; 12]);
    for seed in seeds {
        let study = Study::new(Scenario { seed, ..sc.clone() }).unwrap();
        let radars = *study.radars();
        let truth = model.true_state(study.truth());
        let mut f = RegistrationFilter::<12>::new(&model, &sc.estimator.prior()).unwrap();
        for rec in study.replay(0).unwrap() {
            let sites = rec.ships.map(EnuFrame::at);
            let o = [0, 1].map(|i| RadarObservation {
                measurement: rec.measurements[i],
                site: &sites[i],
                noise: radars[i].noise,
            });
            f.update_observations(&o[0], &o[1], lin).unwrap();
        }
        for i in 0..12 {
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
