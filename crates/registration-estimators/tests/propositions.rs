//! Proposition 1 (observability) on random geometry, and recovery of small biases.

mod common;

use common::*;
use rand::SeedableRng;
use registration_estimators::*;
use registration_sensor::{AttitudeBiases, MeasurementNoise, OffsetBiases};

fn noise() -> MeasurementNoise {
    MeasurementNoise::from_degrees(50.0, 0.5, 0.5).unwrap()
}

#[test]
fn proposition_1_aam_gramian_has_exactly_two_null_directions() {
    let (o, a) = paper_biases();
    for seed in 0..40 {
        let scene = random_scene(seed, 30, o, a, noise());
        for weighted in [false, true] {
            let mut g = Gramian::new(&BiasModel::aam(), weighted);
            for b in scene.pairs::<rand_pcg::Pcg64Mcg>(None) {
                g.add(&b).unwrap();
            }
            let rep = g.report().unwrap();
            assert_eq!(
                rep.rank, 12,
                "seed {seed}: eigenvalues {:?}",
                rep.eigenvalues
            );
            let labels: Vec<&str> = rep.null_space.iter().map(|d| d.label.as_str()).collect();
            assert_eq!(labels, ["Δθ1 + Δφ1", "Δθ2 + Δφ2"], "seed {seed}");
            // And the third-smallest eigenvalue is clearly away from the tolerance.
            assert!(
                rep.eigenvalues[2] > 1e3 * RANK_TOLERANCE * rep.eigenvalues[13],
                "seed {seed}"
            );
        }
    }
}

#[test]
fn proposition_1_merged_and_obem_positive_definite_from_four_positions() {
    let (o, a) = paper_biases();
    for seed in 100..140 {
        let scene = random_scene(seed, 12, o, a, noise());
        let pairs = scene.pairs::<rand_pcg::Pcg64Mcg>(None);
        for model in [BiasModel::merged(), BiasModel::obem()] {
            let mut g = Gramian::new(&model, false).tracking_rank();
            for (k, b) in pairs.iter().enumerate() {
                g.add(b).unwrap();
                let rep = g.report().unwrap();
                if k + 1 >= 4 {
                    assert!(
                        rep.is_full_rank(),
                        "seed {seed}, {}: rank {} after {} pairs",
                        model.name(),
                        rep.rank,
                        k + 1
                    );
                    assert!(rep.null_space.is_empty());
                    assert!(rep.condition_number.is_finite());
                }
            }
            let first = g.report().unwrap().first_full_rank_at.unwrap();
            // 3 equations per pair: 12 states need 4 pairs, 8 states need 3.
            let expected = if model.len() == 12 { 4 } else { 3 };
            assert_eq!(first, expected, "seed {seed}, {}", model.name());
        }
    }
}

#[test]
fn proposition_1_aam_filter_converges_on_azimuth_minus_yaw_only() {
    let (o, a) = paper_biases();
    let scene = random_scene(7, 200, o, a, noise());
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(11);
    let mut f = RegistrationFilter::<14>::new(&BiasModel::aam(), &PriorSigmas::default()).unwrap();
    for b in scene.pairs(Some(&mut rng)) {
        f.update(&b).unwrap();
    }
    let truth = scene.truth();
    let est = f.estimates();
    let az = Component::new(ComponentKind::Azimuth, 0);
    let yaw = Component::new(ComponentKind::Yaw, 0);
    let theta = f.get(az).unwrap();
    let phi = f.get(yaw).unwrap();
    let d_err = ((theta - phi) - (az.true_value(&truth) - yaw.true_value(&truth))).to_degrees();
    let theta_err = (theta - az.true_value(&truth)).to_degrees();
    assert!(d_err.abs() < 0.1, "Δθ1 − Δφ1 error {d_err}°");
    // The split follows the prior (equal σ, zero mean): Δθ̂1 ≈ −Δφ̂1 ≈ (Δθ1 − Δφ1)/2 = 0, 2° off.
    assert!(theta_err.abs() > 1.5, "Δθ1 error only {theta_err}°");
    assert!(
        (theta + phi).abs().to_degrees() < 0.05,
        "θ̂ + φ̂ = {}°",
        (theta + phi).to_degrees()
    );
    let sigma_theta = est[2].sigma;
    assert!(
        sigma_theta > 2.0,
        "σ(Δθ1) = {sigma_theta}° should stay near 3°/√2"
    );
}

fn small_biases() -> ([OffsetBiases; 2], [AttitudeBiases; 2]) {
    (
        [
            OffsetBiases::from_degrees(50.0, 5e-4, 0.05, -0.04).unwrap(),
            OffsetBiases::from_degrees(-40.0, -4e-4, -0.035, 0.05).unwrap(),
        ],
        [
            AttitudeBiases::from_degrees(0.025, 0.05, -0.05).unwrap(),
            AttitudeBiases::from_degrees(-0.05, -0.03, 0.04).unwrap(),
        ],
    )
}

fn assert_recovers<const N: usize>(model: BiasModel, scene: &Scene, pitch_roll_tolerance: f64) {
    let mut f = RegistrationFilter::<N>::new(&model, &PriorSigmas::default()).unwrap();
    for b in scene.pairs::<rand_pcg::Pcg64Mcg>(None) {
        f.update(&b).unwrap();
    }
    let truth = scene.truth();
    for (i, c) in f.components().iter().enumerate() {
        let t = c.true_value(&truth);
        let e = f.value(i);
        // Pitch and roll of the merged model: see the note on `noise_free_small_biases...`.
        let tolerance = if matches!(c.kind, ComponentKind::Pitch | ComponentKind::Roll) {
            pitch_roll_tolerance
        } else {
            0.01
        };
        assert!(
            (e - t).abs() <= tolerance * t.abs(),
            "{}: {} {}: estimate {e}, truth {t}",
            model.name(),
            c.symbol(),
            c.key()
        );
    }
}

/// OBEM recovers every state within 1%. The merged model recovers every state within 1% when the
/// baseline turns (radar 2 sails around radar 1); with a fixed baseline its pitch and roll only
/// within 25% (seen: up to 12%): a common rotation of both platforms about a fixed baseline is
/// unobservable to first order (see `proposition_1_rotation_about_the_baseline...`), so the
/// second-order model error is amplified along it, and the error scales like the bias.
#[test]
fn noise_free_small_biases_are_recovered_within_one_percent() {
    let (o, a) = small_biases();
    // OBEM's model assumes no pitch or roll.
    let yaw_only = a.map(|x| AttitudeBiases::new(x.yaw_rad(), 0.0, 0.0).unwrap());
    let noise = MeasurementNoise::from_degrees(1.0, 0.001, 0.001).unwrap();
    for seed in [1, 2, 3] {
        let scene = random_scene(seed, 200, o, yaw_only, noise);
        assert_recovers::<8>(BiasModel::obem(), &scene, 0.01);
        let scene = random_scene(seed, 200, o, a, noise);
        assert_recovers::<12>(BiasModel::merged(), &scene, 0.25);
        let scene = turning_baseline_scene(seed, 200, o, a, noise);
        assert_recovers::<12>(BiasModel::merged(), &scene, 0.01);
    }
}

#[test]
fn first_order_model_error_is_second_order_in_the_biases() {
    let (o, a) = paper_biases();
    let truth_scaled = |s: f64| {
        let o = o.map(|x| {
            OffsetBiases::new(
                x.range_m() * s,
                x.range_gain() * s,
                x.azimuth_rad() * s,
                x.elevation_rad() * s,
            )
            .unwrap()
        });
        let a = a.map(|x| x.scaled(s));
        random_scene(5, 20, o, a, noise())
    };
    let residual = |s: f64| {
        let scene = truth_scaled(s);
        let truth = scene.truth();
        let beta: Vec<f64> = BiasModel::aam().true_state(&truth);
        let beta = nalgebra::SVector::<f64, 14>::from_column_slice(&beta);
        scene
            .pairs::<rand_pcg::Pcg64Mcg>(None)
            .iter()
            .map(|b| (b.z - b.columns * beta).norm())
            .fold(0.0, f64::max)
    };
    let (r1, r2, r3) = (residual(1.0), residual(0.5), residual(0.25));
    assert!(r1 / r2 > 3.5 && r2 / r3 > 3.5, "residuals {r1} {r2} {r3}");
}

/// With exact positions (no bias, no noise), a common rotation of both platforms about the
/// baseline changes no measurement to first order: `Z` changes by `ω × (T_1X_1 − T_2X_2) = ω × b`,
/// zero for `ω ∥ b`. The merged model (yaw is in its merged azimuth) then has one null direction,
/// and AAM a third one. With biased measurements the direction is "observable" only through the
/// errors in `X_i`, so its estimates follow the model error, not the data.
#[test]
fn proposition_1_rotation_about_the_baseline_is_unobservable_with_exact_positions() {
    let zero_o = [OffsetBiases::default(); 2];
    let zero_a = [AttitudeBiases::default(); 2];
    for seed in 200..220 {
        let scene = random_scene(seed, 30, zero_o, zero_a, noise());
        let b = scene.sites[1].origin_ecef().vector() - scene.sites[0].origin_ecef().vector();
        let b = b / b.norm();
        let w = [0, 1].map(|i| scene.sites[i].enu_to_ecef_rotation().transpose() * b);
        // [Δr1, k1, Δθ1−Δφ1, Δε1, Δr2, k2, Δθ2−Δφ2, Δε2, Δη1, Δψ1, Δη2, Δψ2]; ω = (Δη, −Δψ, −Δφ).
        let predicted = [
            0.0, 0.0, w[0].z, 0.0, 0.0, 0.0, w[1].z, 0.0, w[0].x, -w[0].y, w[1].x, -w[1].y,
        ];
        let pairs = scene.pairs::<rand_pcg::Pcg64Mcg>(None);
        let mut g = Gramian::new(&BiasModel::merged(), false);
        let mut g_aam = Gramian::new(&BiasModel::aam(), false);
        for p in &pairs {
            g.add(p).unwrap();
            g_aam.add(p).unwrap();
        }
        let rep = g.report().unwrap();
        assert_eq!(rep.rank, 11, "seed {seed}: {:?}", rep.eigenvalues);
        let mut v = [0.0; 12];
        for (c, x) in &rep.null_space[0].coefficients {
            let i = BiasModel::merged()
                .components()
                .iter()
                .position(|k| k == c)
                .unwrap();
            v[i] = *x;
        }
        let dot: f64 = v.iter().zip(&predicted).map(|(a, b)| a * b).sum();
        let norms = v.iter().map(|x| x * x).sum::<f64>().sqrt()
            * predicted.iter().map(|x| x * x).sum::<f64>().sqrt();
        assert!(
            (dot / norms).abs() > 0.999_999,
            "seed {seed}: cosine {}",
            dot / norms
        );
        assert_eq!(g_aam.report().unwrap().rank, 11, "seed {seed}");
    }
    // With the paper's 2° biases in the measurements the same direction looks observable, but only
    // weakly: the smallest scaled eigenvalue is far below the next one (seen: 134 times).
    let (o, a) = paper_biases();
    let scene = random_scene(200, 30, o, a, noise());
    let mut g = Gramian::new(&BiasModel::merged(), false);
    for p in scene.pairs::<rand_pcg::Pcg64Mcg>(None) {
        g.add(&p).unwrap();
    }
    let e = g.report().unwrap().eigenvalues;
    assert!(e[0] < 0.05 * e[1], "eigenvalues {e:?}");
}
