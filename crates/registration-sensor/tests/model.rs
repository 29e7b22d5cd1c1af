//! The measurement model against finite differences, round trips and the paper's propositions.

use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;
use registration_frames::{Geodetic, polar_to_cartesian};
use registration_sensor::*;

/// A true target position in the radar's ENU frame: range 1–400 km, any azimuth, elevation −5°…80°.
fn target() -> impl Strategy<Value = Vector3<f64>> {
    (1e3f64..4e5, 0.0f64..360.0, -5.0f64..80.0)
        .prop_map(|(r, az, el)| polar_to_cartesian(r, az.to_radians(), el.to_radians()))
}

fn offsets() -> impl Strategy<Value = OffsetBiases> {
    (-500.0f64..500.0, -0.02f64..0.02, -5.0f64..5.0, -5.0f64..5.0)
        .prop_map(|(r, k, a, e)| OffsetBiases::from_degrees(r, k, a, e).unwrap())
}

fn attitude(max_deg: f64) -> impl Strategy<Value = AttitudeBiases> {
    prop::array::uniform3(-max_deg..max_deg)
        .prop_map(|[y, p, r]| AttitudeBiases::from_degrees(y, p, r).unwrap())
}

fn rotation() -> impl Strategy<Value = Matrix3<f64>> {
    (-80.0f64..80.0, -180.0f64..180.0).prop_map(|(lat, lon)| {
        Geodetic::from_degrees(lat, lon, 0.0)
            .unwrap()
            .enu_to_ecef_rotation()
    })
}

fn radar(o: OffsetBiases, a: AttitudeBiases) -> Radar {
    Radar {
        offset: o,
        attitude: a,
        noise: MeasurementNoise::default(),
    }
}

/// Cartesian coordinates in the platform frame after removing offset biases `beta` and noise `w`.
fn platform_point(m: &Measurement, beta: [f64; 4], w: [f64; 3]) -> Vector3<f64> {
    polar_to_cartesian(
        (m.range_m() - beta[0] - w[0]) / (1.0 + beta[1]),
        m.azimuth_rad() - beta[2] - w[1],
        m.elevation_rad() - beta[3] - w[2],
    )
}

fn assert_close(
    name: &str,
    analytic: Vector3<f64>,
    fd: Vector3<f64>,
    scale: f64,
) -> Result<(), TestCaseError> {
    let err = (analytic - fd).norm();
    prop_assert!(
        err <= 1e-6 * scale.max(analytic.norm()),
        "{name}: analytic {analytic:?} vs fd {fd:?} (err {err})"
    );
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1000))]

    #[test]
    fn a_and_c_match_central_differences(x in target(), o in offsets(), a in attitude(5.0)) {
        // Biased elevations past 90° cannot be reported (up to 80° + 5° + 5° here).
        let Ok(m) = radar(o, a).measure_exact(&x) else {
            return Err(TestCaseError::reject("beyond the zenith"));
        };
        let fo = FirstOrder::at(&m);
        prop_assert!((fo.x - m.cartesian()).norm() < 1e-9 * m.range_m());
        let steps = [1.0, 1e-6, 1e-7, 1e-7];
        for (col, h) in steps.iter().enumerate() {
            let mut p = [0.0; 4];
            let mut q = [0.0; 4];
            p[col] = *h;
            q[col] = -*h;
            let fd = (platform_point(&m, p, [0.0; 3]) - platform_point(&m, q, [0.0; 3])) / (2.0 * h);
            assert_close(&format!("A column {col}"), fo.a.column(col).into(), fd, m.range_m() * 1e-6)?;
        }
        for (col, h) in [1.0, 1e-7, 1e-7].iter().enumerate() {
            let mut p = [0.0; 3];
            let mut q = [0.0; 3];
            p[col] = *h;
            q[col] = -*h;
            // Noise removal enters with the opposite sign of C.
            let fd = (platform_point(&m, [0.0; 4], q) - platform_point(&m, [0.0; 4], p)) / (2.0 * h);
            assert_close(&format!("C column {col}"), fo.c.column(col).into(), fd, m.range_m() * 1e-6)?;
        }
    }

    #[test]
    fn d_matches_central_differences(x in target(), o in offsets(), a in attitude(5.0), t in rotation()) {
        // Biased elevations past 90° cannot be reported (up to 80° + 5° + 5° here).
        let Ok(m) = radar(o, a).measure_exact(&x) else {
            return Err(TestCaseError::reject("beyond the zenith"));
        };
        let fo = FirstOrder::at(&m);
        let e = fo.in_ecef(&t);
        let h = 1e-7;
        for col in 0..3 {
            let mut p = [0.0; 3];
            let mut q = [0.0; 3];
            p[col] = h;
            q[col] = -h;
            let rot = |v: [f64; 3]| AttitudeBiases::new(v[0], v[1], v[2]).unwrap().platform_to_enu();
            let fd = t * (rot(p) - rot(q)) * fo.x / (2.0 * h);
            assert_close(&format!("D column {col}"), e.d.column(col).into(), fd, m.range_m() * 1e-6)?;
        }
        // Δ X = M(X) a, and the skew matrix is the derivative of the exact rotation.
        prop_assert!((a.skew() * fo.x - fo.m * Vector3::from(a.to_array())).norm() < 1e-9 * m.range_m());
    }

    #[test]
    fn proposition_1_azimuth_yaw_columns(x in target(), o in offsets(), a in attitude(5.0),
                                         lat in 0.0f64..80.0, south in any::<bool>(), lon in -180.0f64..180.0) {
        let lat = if south { -lat } else { lat };
        let t = Geodetic::from_degrees(lat, lon, 0.0).unwrap().enu_to_ecef_rotation();
        // Biased elevations past 90° cannot be reported (up to 80° + 5° + 5° here).
        let Ok(m) = radar(o, a).measure_exact(&x) else {
            return Err(TestCaseError::reject("beyond the zenith"));
        };
        let e = FirstOrder::at(&m).in_ecef(&t);
        let diff = (e.ta.column(2) + e.d.column(0)).norm();
        prop_assert!(diff <= 1e-12 * m.range_m(), "T A(:,3) + D(:,1) = {diff}");
    }

    #[test]
    fn forward_then_inverse_is_identity(x in target(), o in offsets(), a in attitude(5.0)) {
        // Biased elevations past 90° cannot be reported (up to 80° + 5° + 5° here).
        let Ok(m) = radar(o, a).measure_exact(&x) else {
            return Err(TestCaseError::reject("beyond the zenith"));
        };
        let back = rectify(&m, &o, &a);
        prop_assert!((back - x).norm() < 1e-6, "round trip off by {} m", (back - x).norm());
    }

    #[test]
    fn rotations_are_orthonormal(a in attitude(180.0)) {
        let t = a.platform_to_enu();
        prop_assert!((t.transpose() * t - Matrix3::identity()).abs().max() < 1e-15);
        prop_assert!((t.determinant() - 1.0).abs() < 1e-14);
    }

}

#[test]
fn proposition_2_residuals_are_second_order() {
    // 1000 random targets and attitudes; the ratio check counts how many components reached it,
    // so that a filter that skips everything cannot pass.
    let checked = std::sync::atomic::AtomicUsize::new(0);
    let mut runner = proptest::test_runner::TestRunner::new(ProptestConfig::with_cases(1000));
    runner
        .run(&(target(), attitude(1.0)), |(x, a)| {
            // Keep the first-order parts above round-off and away from zenith-like geometry.
            let rho = x.x.hypot(x.y);
            prop_assume!(rho > 0.2 * x.norm());
            // The azimuth's sensitivity to pitch and roll grows as z/ρ: keep the effective angular
            // perturbation |a|(1 + |z|/ρ) within 1 mrad, the regime a first-order model claims.
            let norm = a.to_array().iter().map(|v| v * v).sum::<f64>().sqrt();
            let effective = norm * (1.0 + x.z.abs() / rho);
            let a = if effective > 1e-3 {
                a.scaled(1e-3 / effective)
            } else {
                a
            };
            let residual = |s: f64| {
                let a = a.scaled(s);
                let exact = attitude_induced_errors_exact(&x, &a);
                let lin = proposition2_first_order(&x, &a);
                (
                    exact,
                    lin,
                    [
                        (exact.azimuth_rad - lin.azimuth_rad).abs(),
                        (exact.elevation_rad - lin.elevation_rad).abs(),
                        (exact.range_m - lin.range_m).abs(),
                    ],
                )
            };
            let (_, lin1, r1) = residual(1.0);
            let (_, _, r2) = residual(0.5);
            let firsts = [lin1.azimuth_rad.abs(), lin1.elevation_rad.abs()];
            let a2 = a.to_array().iter().map(|v| v * v).sum::<f64>();
            for k in 0..2 {
                // Only meaningful where the residual is above round-off and its second-order
                // coefficient does not nearly cancel (there the third order takes over and the ratio
                // tends to 8, passing below 4 on the way when the two orders have opposite signs).
                if r1[k] > 1e-12 && firsts[k] > 1e-9 && r1[k] > 0.05 * a2 {
                    checked.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    prop_assert!(
                        r1[k] / r2[k].max(1e-300) >= 3.5,
                        "component {k}: ratio {}",
                        r1[k] / r2[k]
                    );
                }
            }
            // The exact range error is zero (a rotation keeps the norm): second order and below.
            prop_assert!(r1[2] <= 1e-9 * x.norm());
            Ok(())
        })
        .unwrap();
    let n = checked.load(std::sync::atomic::Ordering::Relaxed);
    println!("{n} of 2000 components checked");
    // Two components per case: at least half of them must have been checked.
    assert!(
        n >= 1000,
        "only {n} of 2000 components reached the second-order check"
    );
}

#[test]
fn proposition_2_azimuth_shrinks_as_square_on_paper_geometry() {
    // The paper's study: target near (60 km, 30 km, 5 km), attitude (2°, 1°, 1°).
    let x = Vector3::new(60e3, 30e3, 5e3);
    let a = AttitudeBiases::from_degrees(2.0, 1.0, 1.0).unwrap();
    let mut previous: Option<[f64; 2]> = None;
    for s in [1.0, 0.5, 0.25, 0.125] {
        let e = attitude_induced_errors_exact(&x, &a.scaled(s));
        let l = proposition2_first_order(&x, &a.scaled(s));
        let r = [
            (e.azimuth_rad - l.azimuth_rad).abs(),
            (e.elevation_rad - l.elevation_rad).abs(),
        ];
        assert!(l.azimuth_rad.abs() > 1e3 * r[0]);
        if let Some(p) = previous {
            for k in 0..2 {
                let ratio = p[k] / r[k];
                assert!(ratio >= 3.5, "component {k}: ratio {ratio}");
            }
        }
        assert!(e.range_m.abs() < 1e-8, "range error {}", e.range_m);
        previous = Some(r);
    }
}

#[test]
fn proposition_2_range_error_is_zero_exactly() {
    let x = Vector3::new(-120e3, 45e3, 9e3);
    let a = AttitudeBiases::from_degrees(4.0, -3.0, 2.5).unwrap();
    assert!(attitude_induced_errors_exact(&x, &a).range_m.abs() < 1e-8);
}

#[test]
fn noisy_measurements_have_the_requested_spread() {
    use rand::SeedableRng;
    let radar = Radar {
        noise: MeasurementNoise::from_degrees(50.0, 0.5, 0.5).unwrap(),
        ..Radar::default()
    };
    let x = Vector3::new(60e3, 30e3, 5e3);
    let truth = radar.measure_exact(&x).unwrap();
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(7);
    let n = 20_000;
    let (mut sr, mut sa) = (0.0, 0.0);
    for _ in 0..n {
        let m = radar.measure(&x, &mut rng).unwrap();
        sr += (m.range_m() - truth.range_m()).powi(2);
        sa += m.azimuth_residual_rad(truth.azimuth_rad()).powi(2);
    }
    let sr = (sr / n as f64).sqrt();
    let sa = (sa / n as f64).sqrt().to_degrees();
    assert!((sr - 50.0).abs() < 1.5, "range sigma {sr}");
    assert!((sa - 0.5).abs() < 0.015, "azimuth sigma {sa}");
}

#[test]
fn paper_rectification_with_true_merged_values_is_first_order_close() {
    // Yaw folded into azimuth: exact for yaw-only platforms, close otherwise.
    let x = Vector3::new(60e3, 30e3, 5e3);
    let o = OffsetBiases::from_degrees(300.0, 0.01, 2.0, 2.0).unwrap();
    let a = AttitudeBiases::from_degrees(2.0, 0.0, 0.0).unwrap();
    let m = radar(o, a).measure_exact(&x).unwrap();
    let merged = (o.azimuth_rad() - a.yaw_rad()).to_degrees().to_radians();
    let back = rectify_merged(&m, 300.0, 0.01, merged, o.elevation_rad(), None);
    assert!((back - x).norm() < 1e-6);
    let a = AttitudeBiases::from_degrees(2.0, 1.0, 1.0).unwrap();
    let m = radar(o, a).measure_exact(&x).unwrap();
    let back = rectify_merged(
        &m,
        300.0,
        0.01,
        o.azimuth_rad() - a.yaw_rad(),
        o.elevation_rad(),
        Some((a.pitch_rad(), a.roll_rad())),
    );
    let without = rectify_merged(
        &m,
        300.0,
        0.01,
        o.azimuth_rad() - a.yaw_rad(),
        o.elevation_rad(),
        None,
    );
    assert!(
        (back - x).norm() < 0.02 * (without - x).norm(),
        "{} vs {}",
        (back - x).norm(),
        (without - x).norm()
    );
}

#[test]
fn ecef_forward_then_inverse_is_identity() {
    use rand::SeedableRng;
    let site =
        registration_frames::EnuFrame::at(Geodetic::from_degrees(40.0, 116.0, 10.0).unwrap());
    let target = site.point(Vector3::new(60e3, 30e3, 5e3)).to_ecef();
    let o = OffsetBiases::from_degrees(300.0, 0.01, 2.0, 2.0).unwrap();
    let a = AttitudeBiases::from_degrees(2.0, 1.0, 1.0).unwrap();
    let radar = radar(o, a); // no noise
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(1);
    let m = radar.measure_ecef(&site, &target, &mut rng).unwrap();
    let back = rectify_ecef(&site, &m, &o, &a);
    assert!((back.vector() - target.vector()).norm() < 1e-6);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(500))]

    #[test]
    fn rectify_jacobians_match_central_differences(x in target(), o in offsets(), a in attitude(5.0)) {
        let Ok(m) = radar(o, a).measure_exact(&x) else {
            return Err(TestCaseError::reject("beyond the zenith"));
        };
        let j = rectify_with_jacobian(&m, &o, &a);
        prop_assert!((j.x - rectify(&m, &o, &a)).norm() < 1e-9);
        let ob = o.to_array();
        let steps = [1.0, 1e-6, 1e-7, 1e-7];
        for (col, h) in steps.iter().enumerate() {
            let shifted = |d: f64| {
                let mut b = ob;
                b[col] += d;
                rectify(&m, &OffsetBiases::new(b[0], b[1], b[2], b[3]).unwrap(), &a)
            };
            let fd = (shifted(*h) - shifted(-*h)) / (2.0 * h);
            assert_close(&format!("offset column {col}"), j.offsets.column(col).into(), fd, m.range_m() * 1e-6)?;
        }
        let ab = a.to_array();
        for col in 0..3 {
            let shifted = |d: f64| {
                let mut b = ab;
                b[col] += d;
                rectify(&m, &o, &AttitudeBiases::new(b[0], b[1], b[2]).unwrap())
            };
            let fd = (shifted(1e-7) - shifted(-1e-7)) / 2e-7;
            assert_close(&format!("attitude column {col}"), j.attitude.column(col).into(), fd, m.range_m() * 1e-6)?;
        }
        for (col, h) in [1.0, 1e-7, 1e-7].iter().enumerate() {
            let shifted = |d: f64| {
                let mut v = [m.range_m(), m.azimuth_rad(), m.elevation_rad()];
                v[col] += d;
                // Raw polar values: the elevation may pass 90° here without harm.
                let mm = Measurement::new(v[0], v[1], v[2].clamp(-std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_2)).unwrap();
                rectify(&mm, &o, &a)
            };
            if m.elevation_rad().abs() < 1.5 {
                let fd = (shifted(*h) - shifted(-*h)) / (2.0 * h);
                assert_close(&format!("measurement column {col}"), j.measurement.column(col).into(), fd, m.range_m() * 1e-6)?;
            }
        }
    }
}
