//! The unscented filters against the truth: convergence on noise-free plots, the two forms
//! against each other, NEES over Monte Carlo runs, three radars, a long run of the square-root
//! form, the ABCM baseline, and refused input.

mod common;

use common::*;
use registration_estimators::*;
use registration_sensor::{AttitudeBiases, MeasurementNoise};
use statrs::distribution::{ChiSquared, ContinuousCDF};

fn paper_noise() -> MeasurementNoise {
    MeasurementNoise::from_degrees(50.0, 0.5, 0.5).unwrap()
}

fn precise_noise() -> MeasurementNoise {
    MeasurementNoise::from_degrees(50.0, 0.05, 0.05).unwrap()
}

fn options(form: UnscentedForm) -> UnscentedOptions {
    UnscentedOptions {
        form,
        ..UnscentedOptions::default()
    }
}

fn filter(model: &BiasModel, opts: UnscentedOptions, radars: usize) -> UnscentedFilter {
    UnscentedFilter::new(model, &PriorSigmas::default(), opts, radars).unwrap()
}

/// Runs `f` over every target of `scene` (noisy plots when `seed` is given).
fn run(mut f: UnscentedFilter, scene: &Scene, seed: Option<u64>) -> UnscentedFilter {
    let plots = scene.plots(seed);
    scene.epochs(&plots, |e| {
        f.update(e).unwrap();
    });
    f
}

/// The paper's biases with level platforms (yaw 0, so that the merged model's state is the
/// physical biases), seen by two radars whose baseline turns through 120°: the common rotation of
/// both platforms about a fixed baseline is unobservable to first order (crate docs), and a
/// turning baseline makes every merged component observable.
fn turning(seed: u64, n: usize, noise: MeasurementNoise) -> Scene {
    let (o, a) = paper_biases_level();
    turning_baseline_scene(seed, n, o, a, noise)
}

#[test]
fn both_forms_converge_to_the_truth_on_noise_free_plots() {
    let model = BiasModel::merged();
    let prior = model.prior_variances(&PriorSigmas::default()).unwrap();
    let scene = turning(7, 200, precise_noise());
    let truth = model.true_state(&scene.truth());
    for form in [UnscentedForm::Ukf, UnscentedForm::SquareRoot] {
        let f = run(filter(&model, options(form), 2), &scene, None);
        for (i, c) in model.components().iter().enumerate() {
            let sd = f.covariance()[(i, i)].sqrt();
            let err = f.state()[i] - truth[i];
            // Learnt from the data, not left at the prior ...
            assert!(sd < 0.1 * prior[i].sqrt(), "{form:?} {}: σ {sd}", c.key());
            // ... and, with no noise in the plots, within the filter's own 1σ of the truth.
            assert!(err.abs() < sd, "{form:?} {}: error {err}, σ {sd}", c.key());
        }
    }
}

/// `a` and `b` agree within `rel` of the 1σ (state) and of `√(P_ii P_jj)` (covariance).
fn assert_same(a: &UnscentedFilter, b: &UnscentedFilter, rel: f64, what: &str) {
    let (p, q) = (a.covariance(), b.covariance());
    let n = a.state().len();
    for i in 0..n {
        let sd = p[(i, i)].sqrt();
        let d = (a.state()[i] - b.state()[i]).abs() / sd;
        assert!(d < rel, "{what}: state {i} differs by {d:e} σ");
        for j in 0..n {
            let d = (p[(i, j)] - q[(i, j)]).abs() / (p[(i, i)] * p[(j, j)]).sqrt();
            assert!(d < rel, "{what}: P[{i},{j}] differs by {d:e}");
        }
    }
}

#[test]
fn ukf_and_srukf_agree_on_noisy_data() {
    let model = BiasModel::merged();
    let scene = turning(3, 200, paper_noise());
    // The default (no rank-one term), a positive β − α² (an update of S_y) and a negative one
    // (a downdate).
    for scaling in [
        SigmaScaling::default(),
        SigmaScaling {
            alpha: 0.5,
            beta: 2.0,
            kappa: Kappa::Fixed(0.0),
        },
        SigmaScaling {
            alpha: 1.0,
            beta: 0.0,
            kappa: Kappa::Fixed(0.0),
        },
    ] {
        let opts = |form| UnscentedOptions {
            form,
            scaling,
            ..UnscentedOptions::default()
        };
        let ukf = run(
            filter(&model, opts(UnscentedForm::Ukf), 2),
            &scene,
            Some(11),
        );
        let sr = run(
            filter(&model, opts(UnscentedForm::SquareRoot), 2),
            &scene,
            Some(11),
        );
        assert_eq!((ukf.updates(), sr.updates()), (200, 200));
        assert_same(&ukf, &sr, 1e-8, &format!("{scaling:?}"));
    }
}

/// The 99% two-sided band of the mean of `runs` χ² values of `dof` degrees of freedom each.
fn band(dof: usize, runs: usize) -> (f64, f64) {
    let c = ChiSquared::new((dof * runs) as f64).unwrap();
    (
        c.inverse_cdf(0.005) / runs as f64,
        c.inverse_cdf(0.995) / runs as f64,
    )
}

#[test]
fn nees_over_monte_carlo_runs_is_within_the_chi2_band() {
    let model = BiasModel::merged();
    let runs = 50;
    let (lo, hi) = band(model.len(), runs);
    for (label, noise) in [("0.5°", paper_noise()), ("0.05°", precise_noise())] {
        let mut nees = 0.0;
        let mut iterated = 0.0;
        for seed in 0..runs as u64 {
            let scene = turning(seed, 200, noise);
            let truth = scene.truth();
            let f = run(
                filter(&model, UnscentedOptions::default(), 2),
                &scene,
                Some(1000 + seed),
            );
            nees += f.nees(&truth) / runs as f64;
            // The project's Kalman filter on the same plots, for comparison.
            let mut k =
                BiasFilter::new(&model, &PriorSigmas::default(), Linearisation::Iterated, 2)
                    .unwrap();
            scene.epochs(&scene.plots(Some(1000 + seed)), |e| {
                k.update(e).unwrap();
            });
            iterated += k.nees(&truth) / runs as f64;
        }
        println!(
            "{label}: mean NEES SRUKF {nees:.2}, Kalman (iterated) {iterated:.2}, 99% band \
             [{lo:.2}, {hi:.2}]"
        );
        assert!((lo..=hi).contains(&nees), "{label}: mean NEES {nees}");
    }
}

#[test]
fn three_radars_are_consistent() {
    let model = BiasModel::merged_for(3);
    let runs = 20;
    let (lo, hi) = band(model.len(), runs);
    let mut nees = 0.0;
    for seed in 0..runs as u64 {
        let mut s = many(
            500 + seed,
            3,
            150,
            MeasurementNoise::from_degrees(30.0, 0.2, 0.2).unwrap(),
        );
        // Level platforms: the merged state is then the physical biases.
        for r in &mut s.radars {
            let a = r.attitude;
            r.attitude = AttitudeBiases::new(0.0, a.pitch_rad(), a.roll_rad()).unwrap();
        }
        let plots = s.plots(Some(seed));
        let mut f = filter(&model, UnscentedOptions::default(), 3);
        s.epochs(&plots, &[0, 1, 2], |e| {
            assert_eq!(f.update(e).unwrap().rows, 6);
        });
        nees += f.nees(&s.truth()) / runs as f64;
    }
    println!("three radars, 18 states: mean NEES {nees:.2}, 99% band [{lo:.2}, {hi:.2}]");
    assert!((lo..=hi).contains(&nees), "mean NEES {nees}");
}

#[test]
fn square_root_factor_stays_valid_over_a_long_run() {
    let model = BiasModel::merged();
    let scene = turning(5, 2000, paper_noise());
    let plots = scene.plots(Some(8));
    let mut f = filter(&model, options(UnscentedForm::SquareRoot), 2);
    scene.epochs(&plots, |e| {
        let u = f.update(e).unwrap();
        assert!(u.nis.is_finite() && u.nis >= 0.0);
        let s = f.factor();
        for i in 0..model.len() {
            assert!(s[(i, i)] > 0.0 && s[(i, i)].is_finite(), "S[{i},{i}]");
            for j in 0..model.len() {
                assert!(s[(i, j)].is_finite());
                if j > i {
                    assert_eq!(s[(i, j)], 0.0, "S is lower triangular");
                }
            }
        }
    });
    assert_eq!(f.updates(), 2000);
    // Consistent at the end: NEES within χ²(12)'s 99.9% quantile.
    let nees = f.nees(&scene.truth());
    let q = ChiSquared::new(model.len() as f64)
        .unwrap()
        .inverse_cdf(0.999);
    assert!(
        nees < q,
        "NEES {nees} after 2000 epochs (99.9% quantile {q})"
    );
}

#[test]
fn abcm_estimates_offsets_and_the_azimuth_minus_yaw_only() {
    let (o, a) = paper_biases();
    let scene = turning_baseline_scene(2, 200, o, a, paper_noise());
    let plots = scene.plots(Some(21));
    let mut f = UnscentedFilter::abcm(&PriorSigmas::default(), 2).unwrap();
    assert_eq!(f.model().len(), 14);
    assert_eq!(f.options().plots, PlotModel::AttitudeConversion);
    scene.epochs(&plots, |e| {
        f.update(e).unwrap();
    });
    let model = f.model().clone();
    let prior = model.prior_variances(&PriorSigmas::default()).unwrap();
    let truth = model.true_state(&scene.truth());
    let p = f.covariance();
    use ComponentKind as K;
    for (i, c) in model.components().iter().enumerate() {
        if matches!(c.kind, K::RangeOffset | K::RangeGain | K::Elevation) {
            let sd = p[(i, i)].sqrt();
            assert!(sd < 0.25 * prior[i].sqrt(), "{}: σ {sd}", c.key());
            let err = f.state()[i] - truth[i];
            assert!(err.abs() < 3.0 * sd, "{}: error {err}, σ {sd}", c.key());
        }
    }
    let s0 = PriorSigmas::default().angle_rad;
    for r in 0..2 {
        let az = model.position(Component::new(K::Azimuth, r)).unwrap();
        let yaw = model.position(Component::new(K::Yaw, r)).unwrap();
        let var_diff = p[(az, az)] + p[(yaw, yaw)] - 2.0 * p[(az, yaw)];
        let var_sum = p[(az, az)] + p[(yaw, yaw)] + 2.0 * p[(az, yaw)];
        let diff = f.state()[az] - f.state()[yaw];
        let true_diff = truth[az] - truth[yaw];
        // Δθ − Δφ is estimated ...
        assert!(
            var_diff.sqrt() < 0.1 * s0,
            "radar {r}: σ(Δθ−Δφ) {}",
            var_diff.sqrt()
        );
        assert!((diff - true_diff).abs() < 3.0 * var_diff.sqrt());
        // ... Δθ + Δφ keeps its prior variance 2σ₀², so each alone stays near σ₀/√2.
        assert!(var_sum.sqrt() > 0.9 * 2f64.sqrt() * s0, "radar {r}");
        for i in [az, yaw] {
            assert!(
                p[(i, i)].sqrt() > 0.65 * s0,
                "radar {r}: σ {}",
                p[(i, i)].sqrt()
            );
        }
    }
}

#[test]
fn batch_wrapper_is_one_pass_of_the_filter() {
    let model = BiasModel::merged();
    let scene = turning(4, 60, paper_noise());
    let plots = scene.plots(Some(2));
    let sites: Vec<_> = (0..plots.len()).map(|k| scene.sites_at(k)).collect();
    let sightings: Vec<[Sighting<'_>; 2]> = plots
        .iter()
        .zip(&sites)
        .map(|(row, s)| {
            [0, 1].map(|i| Sighting {
                radar: i,
                observation: RadarObservation {
                    measurement: row[i],
                    site: &s[i],
                    noise: scene.radars[i].noise,
                },
            })
        })
        .collect();
    let epochs: Vec<Epoch<'_>> = sightings
        .iter()
        .enumerate()
        .map(|(k, s)| Epoch {
            track: 0,
            time_s: k as f64,
            sightings: s,
        })
        .collect();
    let batch = UnscentedBatch {
        model: model.clone(),
        prior: PriorSigmas::default(),
        options: UnscentedOptions::default(),
        radars: 2,
    };
    let mut steps = 0;
    let mut nis = 0.0;
    let solution = batch
        .estimate(&mut EpochSlice(&epochs), &mut |step| {
            assert_eq!((step.pass, step.passes), (1, 1));
            steps += 1;
            nis += step.update.nis;
            assert_eq!(step.estimator.model(), &model);
        })
        .unwrap();
    let f = run(
        filter(&model, UnscentedOptions::default(), 2),
        &scene,
        Some(2),
    );
    assert_eq!((steps, solution.updates, solution.passes), (60, 60, 1));
    assert_eq!(solution.state, f.state());
    assert_eq!(&solution.covariance, f.covariance());
    assert!((solution.mean_nis - nis / 60.0).abs() < 1e-12 * nis);
    assert!((solution.mean_nis_per_row * 3.0 - solution.mean_nis).abs() < 1e-12 * nis);
}

#[test]
fn bad_input_is_refused_and_leaves_the_filter_unchanged() {
    let model = BiasModel::merged();
    let s = many(2, 3, 2, paper_noise());
    let plots = s.plots(None);
    let mut f = filter(&model, UnscentedOptions::default(), 2);
    s.epochs(&plots, &[0, 1], |e| {
        f.update(e).unwrap();
    });
    let before = f.clone();
    // One sighting, a radar twice: invalid epochs.
    for order in [&[0][..], &[1, 1]] {
        s.epochs(&plots, order, |e| {
            assert!(matches!(
                f.update(e),
                Err(FilterError::InvalidObservation(_))
            ));
        });
    }
    // Plots of radar 3 for a filter of two radars.
    s.epochs(&plots, &[0, 2], |e| {
        assert!(matches!(f.update(e), Err(FilterError::UnknownRadar { .. })));
    });
    assert_eq!(f, before);
    // A model naming radar 3 with data of two radars; a scaling with α²(L + κ) ≤ 0.
    assert!(matches!(
        UnscentedFilter::new(
            &BiasModel::merged_for(3),
            &PriorSigmas::default(),
            UnscentedOptions::default(),
            2
        ),
        Err(FilterError::UnknownRadar { radars: 2, .. })
    ));
    let bad = UnscentedOptions {
        scaling: SigmaScaling {
            alpha: 1.0,
            beta: 1.0,
            kappa: Kappa::Fixed(-100.0),
        },
        ..UnscentedOptions::default()
    };
    assert!(matches!(
        UnscentedFilter::new(&model, &PriorSigmas::default(), bad, 2),
        Err(FilterError::InvalidModel(_))
    ));
    // A prior so wide in the range gain that a sigma point reaches k ≤ −1 (γσ = √3 > 1).
    let wide = PriorSigmas {
        range_gain: 1.0,
        ..PriorSigmas::default()
    };
    for form in [UnscentedForm::Ukf, UnscentedForm::SquareRoot] {
        let mut g = UnscentedFilter::new(&model, &wide, options(form), 2).unwrap();
        let start = g.clone();
        s.epochs(&plots, &[0, 1], |e| {
            assert!(matches!(
                g.update(e),
                Err(FilterError::OutsideModel { radar: 1, .. })
            ));
        });
        assert_eq!(g, start);
    }
}
