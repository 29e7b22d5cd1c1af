//! The Kalman filter against batch least squares, its two covariance forms, and its errors.

mod common;

use common::*;
use nalgebra::{DMatrix, DVector, SMatrix, SVector};
use rand::SeedableRng;
use registration_estimators::*;
use registration_sensor::MeasurementNoise;

#[test]
fn filter_equals_batch_information_solution() {
    let (o, a) = paper_biases();
    let scene = random_scene(
        3,
        50,
        o,
        a,
        MeasurementNoise::from_degrees(50.0, 0.5, 0.5).unwrap(),
    );
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(5);
    let pairs = scene.pairs(Some(&mut rng));
    let model = BiasModel::merged();
    let prior = PriorSigmas::default();
    let mut f = RegistrationFilter::<12>::new(&model, &prior).unwrap();
    let mut info = DMatrix::<f64>::zeros(12, 12);
    let mut rhs = DVector::<f64>::zeros(12);
    for (i, c) in model.components().iter().enumerate() {
        info[(i, i)] = 1.0 / c.prior_sigma(&prior).powi(2);
    }
    for b in &pairs {
        f.update(b).unwrap();
        let h = f.h(b);
        let h = DMatrix::from_column_slice(3, 12, h.as_slice());
        let rinv = DMatrix::from_column_slice(3, 3, b.r.try_inverse().unwrap().as_slice());
        info += h.transpose() * &rinv * &h;
        rhs += h.transpose() * &rinv * DVector::from_column_slice(b.z.as_slice());
    }
    let cov = info.clone().try_inverse().unwrap();
    let x = &cov * rhs;
    for i in 0..12 {
        let s = cov[(i, i)].sqrt();
        assert!(
            (f.value(i) - x[i]).abs() < 1e-6 * s,
            "state {i}: {} vs {}",
            f.value(i),
            x[i]
        );
        let p = f.filter().covariance()[(i, i)];
        assert!(
            (p - cov[(i, i)]).abs() < 1e-6 * cov[(i, i)],
            "variance {i}: {p} vs {}",
            cov[(i, i)]
        );
    }
}

#[test]
fn joseph_forms_agree() {
    let (o, a) = paper_biases();
    let scene = random_scene(
        9,
        200,
        o,
        a,
        MeasurementNoise::from_degrees(50.0, 0.5, 0.5).unwrap(),
    );
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(1);
    let pairs = scene.pairs(Some(&mut rng));
    let mut f1 = RegistrationFilter::<14>::new(&BiasModel::aam(), &PriorSigmas::default())
        .unwrap()
        .with_covariance_update(CovarianceUpdate::Joseph);
    let mut f2 = RegistrationFilter::<14>::new(&BiasModel::aam(), &PriorSigmas::default()).unwrap();
    for b in &pairs {
        f1.update(b).unwrap();
        f2.update(b).unwrap();
    }
    for i in 0..14 {
        let s = f1.filter().covariance()[(i, i)].sqrt();
        assert!((f1.value(i) - f2.value(i)).abs() < 1e-6 * s);
        for j in 0..14 {
            let (p, q) = (
                f1.filter().covariance()[(i, j)],
                f2.filter().covariance()[(i, j)],
            );
            let scale =
                (f1.filter().covariance()[(i, i)] * f1.filter().covariance()[(j, j)]).sqrt();
            assert!((p - q).abs() < 1e-6 * scale, "P[{i},{j}]: {p} vs {q}");
        }
    }
}

#[test]
fn nis_and_nees_are_chi_square_on_average() {
    // With a model that matches the data (OBEM, no pitch or roll) and small biases, NIS averages 3.
    let (o, _) = paper_biases();
    let a = [registration_sensor::AttitudeBiases::from_degrees(2.0, 0.0, 0.0).unwrap(); 2];
    let (mut nis, mut n, mut nees) = (0.0, 0, 0.0);
    for seed in 0..20 {
        let scene = random_scene(
            seed,
            100,
            o.map(|x| {
                registration_sensor::OffsetBiases::new(
                    x.range_m() * 0.1,
                    x.range_gain() * 0.1,
                    x.azimuth_rad() * 0.1,
                    x.elevation_rad() * 0.1,
                )
                .unwrap()
            }),
            a.map(|x| x.scaled(0.1)),
            MeasurementNoise::from_degrees(20.0, 0.05, 0.05).unwrap(),
        );
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed + 1000);
        let mut f =
            RegistrationFilter::<8>::new(&BiasModel::obem(), &PriorSigmas::default()).unwrap();
        for (k, b) in scene.pairs(Some(&mut rng)).iter().enumerate() {
            let info = f.update(b).unwrap();
            // The first updates see a prior far wider than the true biases: NIS well below 3.
            if k >= 20 {
                nis += info.nis;
                n += 1;
            }
        }
        nees += f.nees(&scene.truth());
    }
    let nis = nis / n as f64;
    let nees = nees / 20.0;
    assert!((nis - 3.0).abs() < 0.2, "average NIS {nis}");
    assert!(
        (4.0..13.0).contains(&nees),
        "average NEES {nees} (8 states)"
    );
}

#[test]
fn errors_are_typed() {
    let bad = SMatrix::<f64, 2, 2>::new(1.0, 2.0, 2.0, 1.0);
    assert!(matches!(
        KalmanFilter::new(SVector::zeros(), bad),
        Err(FilterError::NotPositiveDefinite { .. })
    ));
    assert!(matches!(
        RegistrationFilter::<8>::new(&BiasModel::aam(), &PriorSigmas::default()),
        Err(FilterError::DimensionMismatch { .. })
    ));
    let prior = PriorSigmas {
        range_m: -1.0,
        ..PriorSigmas::default()
    };
    assert!(matches!(
        RegistrationFilter::<8>::new(&BiasModel::obem(), &prior),
        Err(FilterError::InvalidPrior { .. })
    ));
    let c = Component::new(ComponentKind::Roll, 0);
    assert!(matches!(
        BiasModel::custom("x", vec![c, c]),
        Err(FilterError::InvalidModel(_))
    ));
    assert!(BiasModel::custom("x", vec![]).is_err());
    // A singular innovation covariance (no noise, H = 0) is an error, not a panic.
    let mut f = KalmanFilter::<1>::new(SVector::zeros(), SMatrix::identity()).unwrap();
    let r = f.update(
        &nalgebra::Vector3::zeros(),
        &SMatrix::zeros(),
        &nalgebra::Matrix3::zeros(),
    );
    assert!(matches!(
        r,
        Err(FilterError::NotPositiveDefinite {
            which: "innovation",
            ..
        })
    ));
}

#[test]
fn non_finite_update_inputs_are_refused_and_leave_the_filter_unchanged() {
    use nalgebra::{Matrix3, Vector3};
    let p0 = SMatrix::<f64, 2, 2>::new(4.0, 1.0, 1.0, 9.0);
    let mut f = KalmanFilter::<2>::new(SVector::from([1.0, -2.0]), p0).unwrap();
    let z = Vector3::new(1.0, 2.0, 3.0);
    let h = SMatrix::<f64, 3, 2>::new(1.0, 0.0, 0.0, 1.0, 1.0, 1.0);
    let r = Matrix3::identity();
    f.update(&z, &h, &r).unwrap();
    let before = f.clone();
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let mut bz = z;
        bz[1] = bad;
        let mut bh = h;
        bh[(2, 0)] = bad;
        let mut br = r;
        br[(1, 1)] = bad;
        for (what, result) in [
            ("z", f.update(&bz, &h, &r)),
            ("H", f.update(&z, &bh, &r)),
            ("R", f.update(&z, &h, &br)),
        ] {
            assert_eq!(
                result,
                Err(FilterError::NonFiniteInput { what, update: 1 }),
                "{what} = {bad}"
            );
            assert_eq!(f, before, "{what} = {bad} changed the filter");
        }
    }
    let message = FilterError::NonFiniteInput {
        what: "R",
        update: 7,
    }
    .to_string();
    assert!(message.contains("R of update 7 is not finite"), "{message}");
    // Finite inputs still update.
    f.update(&z, &h, &r).unwrap();
    assert_eq!(f.updates(), 2);
}

#[test]
fn lost_positive_definiteness_leaves_the_state_unchanged() {
    use nalgebra::{Matrix3, Vector3};
    // A nearly singular prior and an almost noise-free measurement of x1 − x2: the updated
    // covariance loses positive definiteness to round-off.
    let p0 = SMatrix::<f64, 2, 2>::new(1.0, 1.0 - 1e-6, 1.0 - 1e-6, 1.0);
    let mut f = KalmanFilter::<2>::new(SVector::from([1.0, 2.0]), p0).unwrap();
    let before = f.clone();
    let h = SMatrix::<f64, 3, 2>::new(1.0, -1.0, 0.0, 0.0, 0.0, 0.0);
    let r = Matrix3::from_diagonal(&Vector3::new(1e-40, 1.0, 1.0));
    let result = f.update(&Vector3::new(5.0, 0.0, 0.0), &h, &r);
    assert_eq!(
        result,
        Err(FilterError::NotPositiveDefinite {
            which: "state",
            update: 0
        })
    );
    assert_eq!(f, before, "a refused update moved the state");
}

#[test]
fn fixed_size_filter_of_a_custom_model_and_component_keys() {
    let (o, a) = paper_biases();
    let scene = random_scene(
        4,
        30,
        o,
        a,
        MeasurementNoise::from_degrees(50.0, 0.5, 0.5).unwrap(),
    );
    let pairs = scene.pairs::<rand_pcg::Pcg64Mcg>(None);
    let roll_only = BiasModel::custom(
        "roll",
        vec![
            Component::new(ComponentKind::Roll, 0),
            Component::new(ComponentKind::Roll, 1),
        ],
    )
    .unwrap();
    let mut f = RegistrationFilter::<2>::new(&roll_only, &PriorSigmas::default()).unwrap();
    for b in &pairs {
        f.update(b).unwrap();
    }
    assert_eq!(f.components(), roll_only.components());
    assert_eq!(f.filter().updates(), 30);
    assert!(RegistrationFilter::<2>::new(&BiasModel::obem(), &PriorSigmas::default()).is_err());
    assert_eq!(
        Component::from_key("azimuth_minus_yaw_2_deg"),
        Some(Component::new(ComponentKind::AzimuthMinusYaw, 1))
    );
    assert_eq!(
        Component::from_key("range_offset_1"),
        Some(Component::new(ComponentKind::RangeOffset, 0))
    );
}

#[test]
fn blocks_at_the_estimate_are_the_exact_model_linearised_there() {
    use registration_sensor::{AttitudeBiases, OffsetBiases};
    let (o, a) = paper_biases();
    let scene = random_scene(
        8,
        10,
        o,
        a,
        MeasurementNoise::from_degrees(50.0, 0.5, 0.5).unwrap(),
    );
    let zero = [TrueBiases::default(); 2];
    let b = [
        TrueBiases {
            offset: OffsetBiases::from_degrees(250.0, 0.008, 1.5, 2.5).unwrap(),
            attitude: AttitudeBiases::from_degrees(1.0, 0.5, 1.5).unwrap(),
        },
        TrueBiases {
            offset: OffsetBiases::from_degrees(320.0, 0.012, 2.5, 1.5).unwrap(),
            attitude: AttitudeBiases::from_degrees(2.5, 1.5, 0.5).unwrap(),
        },
    ];
    let full = |b: &[TrueBiases; 2]| {
        let mut v = nalgebra::SVector::<f64, 14>::zeros();
        for i in 0..2 {
            for k in 0..4 {
                v[4 * i + k] = b[i].offset.to_array()[k];
            }
            for k in 0..3 {
                v[8 + 3 * i + k] = b[i].attitude.to_array()[k];
            }
        }
        v
    };
    let from_full = |v: &nalgebra::SVector<f64, 14>| {
        [0, 1].map(|i| TrueBiases {
            offset: OffsetBiases::new(v[4 * i], v[4 * i + 1], v[4 * i + 2], v[4 * i + 3]).unwrap(),
            attitude: AttitudeBiases::new(v[8 + 3 * i], v[9 + 3 * i], v[10 + 3 * i]).unwrap(),
        })
    };
    for (k, x1) in scene.targets.iter().enumerate() {
        let _ = k;
        let target = scene.sites[0].point(*x1);
        let m = [0, 1].map(|i| {
            scene.radars[i]
                .measure_exact(&target.in_frame(&scene.sites[i]).xyz())
                .unwrap()
        });
        let o = [0, 1].map(|i| RadarObservation {
            measurement: m[i],
            site: &scene.sites[i],
            noise: scene.radars[i].noise,
        });
        // At zero bias: the paper's blocks.
        let (p, q) = (
            PairBlocks::at_estimate(&o[0], &o[1], &zero),
            PairBlocks::new(&o[0], &o[1]),
        );
        assert!(
            (p.z - q.z).norm() < 1e-6
                && (p.columns - q.columns).abs().max() < 1e-6
                && (p.r - q.r).abs().max() < 1e-6 * q.r.abs().max()
        );
        // Elsewhere: F(b) = H̃ b − Z̃ and its central differences equal H̃.
        let f = |b: &[TrueBiases; 2]| {
            let blk = PairBlocks::at_estimate(&o[0], &o[1], b);
            blk.columns * full(b) - blk.z
        };
        let blk = PairBlocks::at_estimate(&o[0], &o[1], &b);
        let steps = [
            1.0, 1e-6, 1e-7, 1e-7, 1.0, 1e-6, 1e-7, 1e-7, 1e-7, 1e-7, 1e-7, 1e-7, 1e-7, 1e-7,
        ];
        for j in 0..14 {
            let mut up = full(&b);
            let mut down = full(&b);
            up[j] += steps[j];
            down[j] -= steps[j];
            let fd = (f(&from_full(&up)) - f(&from_full(&down))) / (2.0 * steps[j]);
            let err = (fd - blk.columns.column(j)).norm();
            assert!(
                err <= 1e-5 * blk.columns.column(j).norm().max(1.0),
                "column {j}: {err}"
            );
        }
        // And the exact model holds at the truth: F(β) is zero for noise-free plots.
        assert!(
            f(&scene.truth()).norm() < 1e-6,
            "F(truth) = {}",
            f(&scene.truth()).norm()
        );
    }
}
