//! Batch maximum likelihood and MAP on the exact model, judged against the truth and the
//! Cramér–Rao bound.

mod common;

use common::{Source, epochs_of, paper, scenario};
use registration_estimators::{
    AnyBatch, BatchEstimator, BiasModel, Component, Epoch, EpochSlice, Estimator, FilterError,
    FisherInformation, MaximumLikelihood, Method, Solution, WarmStart,
};
use registration_frames::Ecef;
use registration_sim::{Scenario, Study};
use statrs::distribution::{ChiSquared, ContinuousCDF};

/// Per run: the estimate and the CRLB's diagonal.
struct Outcome {
    solution: Solution,
    crlb: Vec<f64>,
}

fn run_all(
    study: &Study,
    model: &BiasModel,
    estimator: &MaximumLikelihood,
    start_at_truth: bool,
) -> Vec<Outcome> {
    run_any(
        study,
        model,
        &AnyBatch::Ml(estimator.clone()),
        start_at_truth,
    )
}

fn run_any(
    study: &Study,
    model: &BiasModel,
    estimator: &AnyBatch,
    start_at_truth: bool,
) -> Vec<Outcome> {
    let truth = model.true_state(study.truth());
    let radars = study.radars().len();
    (0..study.scenario().runs)
        .map(|run| {
            let mut src = Source {
                study,
                records: study.recording(run).unwrap(),
            };
            let mut fisher = FisherInformation::new(model, radars).unwrap();
            epochs_of(study, &src.records, |e, t| {
                fisher.add(e, &truth, t).unwrap()
            });
            let crlb = fisher.crlb().expect("the model is observable");
            let start = WarmStart {
                state: if start_at_truth {
                    truth.clone()
                } else {
                    vec![]
                },
                targets: vec![],
            };
            let solution = match estimator {
                AnyBatch::Ml(m) => m.estimate_from(&mut src, &start, &mut |_| {}).map(|s| s.0),
                other => other.estimate(&mut src, &mut |_| {}),
            }
            .unwrap_or_else(|e| panic!("run {run}: {e}"));
            Outcome {
                solution,
                crlb: crlb.diagonal().iter().copied().collect(),
            }
        })
        .collect()
}

/// RMSE over runs divided by the root mean CRLB, per component.
fn efficiency(outcomes: &[Outcome], truth: &[f64]) -> Vec<f64> {
    efficiency_and_runs(outcomes, truth)
        .into_iter()
        .map(|(r, _)| r)
        .collect()
}

/// Per component, RMSE/√CRLB (`√(Σe²/ΣCRLB)`) and the effective number of runs
/// `(ΣCRLB)²/ΣCRLB²`: the runs' bounds differ, and `Σe²/ΣCRLB` of an efficient, Gaussian
/// estimator is then a weighted sum of χ²₁ whose spread is that of `χ²_d/d` with `d` the
/// effective number (Satterthwaite), not the count of runs.
fn efficiency_and_runs(outcomes: &[Outcome], truth: &[f64]) -> Vec<(f64, f64)> {
    (0..truth.len())
        .map(|k| {
            let sq: f64 = outcomes
                .iter()
                .map(|o| (o.solution.state[k] - truth[k]).powi(2))
                .sum();
            let b: f64 = outcomes.iter().map(|o| o.crlb[k]).sum();
            let b2: f64 = outcomes.iter().map(|o| o.crlb[k].powi(2)).sum();
            ((sq / b).sqrt(), b * b / b2)
        })
        .collect()
}

/// The 99% band of `sqrt(χ²_d / d)`: RMSE/√CRLB of an efficient, Gaussian estimator over `d`
/// (effective) runs.
fn ratio_band(d: f64) -> (f64, f64) {
    let chi = ChiSquared::new(d).unwrap();
    let q = |p: f64| (chi.inverse_cdf(p) / d).sqrt();
    (q(0.005), q(0.995))
}

fn set_noise(sc: &mut Scenario, range_m: f64, angle: f64) {
    for s in sc.ships.iter_mut() {
        s.radar.sigma_range_m = range_m;
        s.radar.sigma_azimuth = angle;
        s.radar.sigma_elevation = angle;
    }
}

#[test]
fn ml_recovers_noise_free_offsets_from_zero() {
    // Offsets and gains only (no attitude biases), nearly noise-free plots.
    let mut sc = paper();
    sc.runs = 1;
    set_noise(&mut sc, 1e-3, 1e-7);
    for s in sc.ships.iter_mut() {
        s.radar.yaw_deg = 0.0;
        s.radar.pitch_deg = 0.0;
        s.radar.roll_deg = 0.0;
    }
    let study = Study::new(sc).unwrap();
    let model = BiasModel::obem_for(2);
    let truth = model.true_state(study.truth());
    let o = run_all(&study, &model, &MaximumLikelihood::ml(&model, 2), false);
    for (k, c) in model.components().iter().enumerate() {
        let err = o[0].solution.state[k] - truth[k];
        let sd = o[0].crlb[k].sqrt();
        assert!(
            err.abs() < 5.0 * sd,
            "{}: error {err:e}, CRLB sd {sd:e}",
            c.key()
        );
        assert!(
            sd < 1e-4 * c.prior_sigma(&Default::default()),
            "{}",
            c.key()
        );
    }
}

#[test]
fn merged_truth_is_the_exact_models_fixed_point() {
    // Almost noise-free plots started at the stated truth: with the exact merged parametrisation
    // the estimate stays there to within its (tiny) σ, NEES in its χ² band.
    let mut sc = scenario("paper-2013-arcmin.toml");
    sc.runs = 20;
    set_noise(&mut sc, 1e-3, 1e-6);
    let study = Study::new(sc).unwrap();
    let model = BiasModel::merged_for(2);
    let o = run_all(&study, &model, &MaximumLikelihood::ml(&model, 2), true);
    let nees: f64 = o.iter().map(|o| o.solution.nees(study.truth())).sum();
    let chi = ChiSquared::new((12 * o.len()) as f64).unwrap();
    assert!(
        nees > chi.inverse_cdf(0.005) && nees < chi.inverse_cdf(0.995),
        "NEES {nees} over {} runs",
        o.len()
    );
    // The first-order truth (Δθ − Δφ, Δη, Δψ) is far outside: 0.035° is many σ here.
    let naive: Vec<f64> = model
        .components()
        .iter()
        .map(|c| c.true_value(study.truth()))
        .collect();
    let worst = o
        .iter()
        .map(|o| registration_estimators::nees(&o.solution.state, &o.solution.covariance, &naive))
        .fold(0.0, f64::max);
    assert!(worst > 1e6, "{worst}");
}

#[test]
fn ml_reaches_the_crlb_on_the_offsets_at_arcminute_noise() {
    let mut sc = scenario("paper-2013-arcmin.toml");
    sc.runs = 100;
    let study = Study::new(sc).unwrap();
    let model = BiasModel::merged_for(2);
    let truth = model.true_state(study.truth());
    let o = run_all(&study, &model, &MaximumLikelihood::ml(&model, 2), false);
    assert_eq!(o.len(), 100, "ML converges on every run");
    // Every merged component, angles in the merged chart (rotation vector).
    assert_within_the_band(&model, &o, &truth, "runs");
}

/// Every component's RMSE/√CRLB within the 99% band of an efficient estimator over the
/// outcomes' effective number (`what`: runs or draws).
fn assert_within_the_band(model: &BiasModel, o: &[Outcome], truth: &[f64], what: &str) {
    for (c, (r, d)) in model.components().iter().zip(efficiency_and_runs(o, truth)) {
        let (lo, hi) = ratio_band(d);
        eprintln!(
            "{:26} RMSE/sqrt(CRLB) {r:.3}, band [{lo:.3}, {hi:.3}] ({d:.0} {what})",
            c.key()
        );
        assert!(r > lo && r < hi, "{}: {r} not in [{lo}, {hi}]", c.key());
    }
}

#[test]
fn ml_reaches_the_crlb_on_the_least_determined_geometry() {
    // A study's RMSE/√CRLB is decided by the runs with the largest bounds (radar 2's range offset
    // and gain, where its target keeps to a narrow band of ranges, have bounds tens of times the
    // median) and, in each, by one noise draw. Here the run of the first 100 whose range offset 2
    // is the least determined, its truth kept and its plots' noise drawn 100 times afresh: ML's
    // errors over the draws against that geometry's bound, every merged component.
    let mut sc = scenario("paper-2013-arcmin.toml");
    sc.runs = 100;
    let study = Study::new(sc).unwrap();
    let model = BiasModel::merged_for(2);
    let truth = model.true_state(study.truth());
    let crlb = |epochs: &[Epoch<'_>], targets: &[Ecef]| {
        let fisher = FisherInformation::of_epochs(&model, 2, epochs, &truth, targets).unwrap();
        let c = fisher.crlb().expect("the model is observable");
        c.diagonal().iter().copied().collect::<Vec<f64>>()
    };
    let ro2 = model
        .components()
        .iter()
        .position(|c| c.key() == "range_offset_2_m")
        .unwrap();
    let bounds: Vec<f64> = (0..100)
        .map(|run| study.with_epochs(run, |e, t| crlb(e, t)[ro2]).unwrap())
        .collect();
    let worst = (0..100)
        .max_by(|&a, &b| bounds[a].total_cmp(&bounds[b]))
        .unwrap();
    let median = {
        let mut b = bounds.clone();
        b.sort_by(f64::total_cmp);
        b[50]
    };
    eprintln!(
        "run {worst}: √CRLB of range offset 2 {:.1} m, {:.1} times the median",
        bounds[worst].sqrt(),
        (bounds[worst] / median).sqrt()
    );
    let ml = MaximumLikelihood::ml(&model, 2);
    let o: Vec<Outcome> = (0..100)
        .map(|draw| {
            study
                .with_redrawn_epochs(worst, draw, |e, t| Outcome {
                    solution: ml
                        .estimate(&mut EpochSlice(e), &mut |_| {})
                        .unwrap_or_else(|err| panic!("draw {draw}: {err}")),
                    crlb: crlb(e, t),
                })
                .unwrap()
        })
        .collect();
    assert_within_the_band(&model, &o, &truth, "draws");
}

fn model_of(keys: &[&str]) -> BiasModel {
    BiasModel::custom(
        "custom",
        keys.iter()
            .map(|k| Component::from_key(k).unwrap())
            .collect(),
    )
    .unwrap()
}

/// z-scores of the checked quantities of each run: every component, or (with `differences`)
/// components 0 and 3 and the differences 1−4, 2−5.
fn z_scores(o: &[Outcome], truth: &[f64], differences: bool) -> Vec<f64> {
    let mut out = Vec::new();
    for o in o {
        let x = &o.solution.state;
        let p = &o.solution.covariance;
        let z = |k: usize| (x[k] - truth[k]) / p[(k, k)].sqrt();
        if differences {
            let d = |a: usize, b: usize| {
                ((x[a] - x[b]) - (truth[a] - truth[b]))
                    / (p[(a, a)] + p[(b, b)] - 2.0 * p[(a, b)]).sqrt()
            };
            out.extend([z(0), z(3), d(1, 4), d(2, 5)]);
        } else {
            out.extend((0..x.len()).map(z));
        }
    }
    out
}

fn within_and_mean_square(z: &[f64]) -> (f64, f64) {
    let within = z.iter().filter(|z| z.abs() <= 3.0).count() as f64 / z.len() as f64;
    (
        within,
        z.iter().map(|z| z * z).sum::<f64>() / z.len() as f64,
    )
}

#[test]
fn map_is_consistent_and_efficient_on_the_offsets() {
    // Issue 11's test of the default: the paper scenario with range gain and attitude zero, the
    // six offsets as the model, 20 recordings.
    let mut sc = paper();
    sc.runs = 20;
    for s in sc.ships.iter_mut() {
        s.radar.range_gain = 0.0;
        s.radar.yaw_deg = 0.0;
        s.radar.pitch_deg = 0.0;
        s.radar.roll_deg = 0.0;
    }
    let study = Study::new(sc).unwrap();
    let model = model_of(&[
        "range_offset_1_m",
        "azimuth_minus_yaw_1_deg",
        "elevation_1_deg",
        "range_offset_2_m",
        "azimuth_minus_yaw_2_deg",
        "elevation_2_deg",
    ]);
    let truth = model.true_state(study.truth());
    let prior = study.scenario().estimator.prior();
    for method in [
        Method::Kalman(registration_estimators::Linearisation::Iterated),
        Method::Map,
    ] {
        let o = run_any(&study, &model, &method.batch(&model, &prior, 2), false);
        let (within, z2) = within_and_mean_square(&z_scores(&o, &truth, false));
        let ratio = efficiency(&o, &truth);
        eprintln!("{method:?} within 3σ {within:.3}, mean z² {z2:.3}, RMSE/√CRLB {ratio:.3?}");
        assert!(within >= 0.97, "{within}");
        assert!((0.5..=2.0).contains(&z2), "{z2}");
        for k in [0, 3] {
            assert!(ratio[k] <= 1.25, "range offset {k}: {}", ratio[k]);
        }
    }
}

#[test]
fn map_is_consistent_on_precise_attitude() {
    // Issue 11's second test of the default: attitude biases only (yaw 2°, pitch 1°, roll 1°),
    // angle noise 0.05°, azimuth−yaw, pitch and roll of both platforms; azimuth−yaw and the
    // platforms' pitch and roll differences are checked (their sum is the weakly determined
    // rotation about the baseline).
    let mut sc = paper();
    sc.runs = 20;
    for s in sc.ships.iter_mut() {
        let r = &mut s.radar;
        r.range_offset_m = 0.0;
        r.range_gain = 0.0;
        r.azimuth_offset_deg = 0.0;
        r.elevation_offset_deg = 0.0;
        r.sigma_azimuth = 0.05;
        r.sigma_elevation = 0.05;
    }
    let study = Study::new(sc).unwrap();
    let model = model_of(&[
        "azimuth_minus_yaw_1_deg",
        "pitch_1_deg",
        "roll_1_deg",
        "azimuth_minus_yaw_2_deg",
        "pitch_2_deg",
        "roll_2_deg",
    ]);
    let truth = model.true_state(study.truth());
    let prior = study.scenario().estimator.prior();
    // (The two-pass Kalman estimate fails this: 96.3% within 3σ, mean z² 2.49.)
    for method in [Method::Map, Method::Ml] {
        let o = run_any(&study, &model, &method.batch(&model, &prior, 2), false);
        let (within, z2) = within_and_mean_square(&z_scores(&o, &truth, true));
        eprintln!("{method:?}: within 3σ {within:.3}, mean z² {z2:.3}");
        assert!(within >= 0.95, "{within}");
        assert!(z2 <= 2.0, "{z2}");
    }
}

#[test]
fn ml_on_three_radars() {
    let mut sc = scenario("three-ships.toml");
    sc.runs = 2;
    let study = Study::new(sc).unwrap();
    let model = BiasModel::merged_for(3);
    let truth = model.true_state(study.truth());
    let prior = study.scenario().estimator.prior();
    for o in run_all(
        &study,
        &model,
        &MaximumLikelihood::map(&model, &prior, 3),
        false,
    ) {
        let z: Vec<f64> = (0..model.len())
            .map(|k| (o.solution.state[k] - truth[k]) / o.solution.covariance[(k, k)].sqrt())
            .collect();
        eprintln!("z {z:.2?}");
        let (within, z2) = within_and_mean_square(&z);
        assert!(within >= 17.0 / 18.0 && z2 < 3.0, "{z:?}");
    }
}

#[test]
fn ml_refuses_what_the_data_cannot_determine() {
    let mut sc = paper();
    sc.runs = 1;
    sc.scans = 30;
    let study = Study::new(sc).unwrap();
    let mut src = Source {
        study: &study,
        records: study.recording(0).unwrap(),
    };
    // AAM: azimuth and yaw only as their difference (Proposition 1).
    let e = MaximumLikelihood::ml(&BiasModel::aam(), 2)
        .estimate(&mut src, &mut |_| {})
        .unwrap_err();
    assert!(matches!(e, FilterError::NotObservable(_)), "{e}");
    assert!(e.to_string().contains("use MAP"), "{e}");
    // MAP is defined, and keeps the unobservable sum at its prior.
    let prior = study.scenario().estimator.prior();
    let s = MaximumLikelihood::map(&BiasModel::aam(), &prior, 2)
        .estimate(&mut src, &mut |_| {})
        .unwrap();
    let (az, yaw) = (2, 8);
    let p = &s.covariance;
    let sum_var = p[(az, az)] + p[(yaw, yaw)] + 2.0 * p[(az, yaw)];
    let prior_var = 2.0 * prior.angle_rad.powi(2);
    assert!(
        (sum_var / prior_var - 1.0).abs() < 0.01,
        "{sum_var} vs {prior_var}"
    );
    // A model naming a radar the data lack.
    let e = MaximumLikelihood::ml(&BiasModel::obem_for(3), 2)
        .estimate(&mut src, &mut |_| {})
        .unwrap_err();
    assert!(matches!(e, FilterError::UnknownRadar { .. }), "{e}");
}
