//! Unit tests of the sensor model.

use super::*;
use registration_frames::polar_to_cartesian;

#[test]
fn bad_inputs_are_typed_errors() {
    assert!(matches!(
        Measurement::new(f64::NAN, 0.0, 0.0),
        Err(SensorError::NonFinite { field: "range", .. })
    ));
    assert!(matches!(
        Measurement::new(-1.0, 0.0, 0.0),
        Err(SensorError::NegativeRange { .. })
    ));
    assert!(matches!(
        Measurement::from_degrees(1.0, 0.0, 90.5),
        Err(SensorError::ElevationOutOfRange { .. })
    ));
    assert!(matches!(
        MeasurementNoise::new(1.0, -0.1, 0.0),
        Err(SensorError::NegativeSigma {
            field: "azimuth sigma",
            ..
        })
    ));
    assert!(matches!(
        OffsetBiases::new(0.0, -1.0, 0.0, 0.0),
        Err(SensorError::RangeGainOutOfRange { .. })
    ));
    assert!(AttitudeBiases::new(0.0, f64::INFINITY, 0.0).is_err());
    assert!(OffsetBiases::new(f64::NAN, 0.0, 0.0, 0.0).is_err());
}

#[test]
fn negative_forward_range_is_an_error_not_zero() {
    // A range offset of −500 m on a target 100 m away.
    let radar = Radar {
        offset: OffsetBiases::new(-500.0, 0.0, 0.0, 0.0).unwrap(),
        ..Radar::default()
    };
    let target = polar_to_cartesian(100.0, 0.3, 0.1);
    let e = radar.measure_exact(&target).unwrap_err();
    let SensorError::NegativeMeasuredRange {
        range_m,
        true_range_m,
    } = e
    else {
        panic!("{e:?}");
    };
    assert!((range_m + 400.0).abs() < 1e-9 && (true_range_m - 100.0).abs() < 1e-9);
    assert!(e.to_string().contains("-400"), "{e}");
    // Range noise alone can do it for a target within a few σ of the radar.
    let unbiased = Radar::default();
    assert!(matches!(
        unbiased.measure_with_errors(&target, [-150.0, 0.0, 0.0]),
        Err(SensorError::NegativeMeasuredRange { .. })
    ));
    // Zero is a valid range; a NaN target is reported as such, not as range 0.
    let m = unbiased.measure_exact(&Vector3::zeros()).unwrap();
    assert_eq!(m.range_m(), 0.0);
    assert!(matches!(
        unbiased.measure_exact(&Vector3::new(f64::NAN, 1.0, 1.0)),
        Err(SensorError::NonFinite { field: "range", .. })
    ));
}

#[test]
fn rectification_keeps_a_negative_corrected_range() {
    // Δr larger than the measured range: ρ = (100 − 300)/1 = −200, not clamped to 0.
    let m = Measurement::new(100.0, 0.3, 0.1).unwrap();
    let o = OffsetBiases::new(300.0, 0.0, 0.0, 0.0).unwrap();
    let a = AttitudeBiases::default();
    let expected = -polar_to_cartesian(200.0, 0.3, 0.1);
    assert!((rectify(&m, &o, &a) - expected).norm() < 1e-9);
    assert!((rectify_with_jacobian(&m, &o, &a).x - expected).norm() < 1e-9);
    assert!((rectify_merged(&m, 300.0, 0.0, 0.0, 0.0, None) - expected).norm() < 1e-9);
}

#[test]
fn other_frame_errors_keep_their_cause() {
    let e = SensorError::from(FrameError::NearEarthCentre { distance_m: 12.5 });
    assert_eq!(
        e,
        SensorError::Frame(FrameError::NearEarthCentre { distance_m: 12.5 })
    );
    let message = e.to_string();
    assert!(
        message.contains("12.5 m from the Earth's centre"),
        "{message}"
    );
    assert!(!message.contains("NaN"), "{message}");
    let source = std::error::Error::source(&e).expect("the frame error is the source");
    assert!(source.to_string().contains("Earth's centre"));
    let e = SensorError::from(FrameError::LatitudeOutOfRange { lat_deg: 95.0 });
    assert!(e.to_string().contains("latitude"), "{e}");
    // The shared input checks still map to this crate's own variants.
    assert_eq!(
        SensorError::from(FrameError::NegativeRange { range_m: -1.0 }),
        SensorError::NegativeRange { range_m: -1.0 }
    );
}

#[test]
fn single_rotations_have_the_papers_signs() {
    let d = 0.1f64;
    let t = AttitudeBiases::new(d, 0.0, 0.0).unwrap().platform_to_enu();
    assert!((t[(0, 1)] - d.sin()).abs() < 1e-15 && (t[(1, 0)] + d.sin()).abs() < 1e-15);
    let t = AttitudeBiases::new(0.0, d, 0.0).unwrap().platform_to_enu();
    assert!((t[(1, 2)] + d.sin()).abs() < 1e-15 && (t[(2, 1)] - d.sin()).abs() < 1e-15);
    let t = AttitudeBiases::new(0.0, 0.0, d).unwrap().platform_to_enu();
    assert!((t[(0, 2)] + d.sin()).abs() < 1e-15 && (t[(2, 0)] - d.sin()).abs() < 1e-15);
}

#[test]
fn merged_equivalent_rectifies_as_the_full_model() {
    let deg = |d: f64| d.to_radians();
    // The attitude: yaw 2°, pitch 1°, roll 1°, no azimuth offset. First order
    // (−2°, 1°, 1°); the rotation vector's components differ at second order.
    let a = AttitudeBiases::from_degrees(2.0, 1.0, 1.0).unwrap();
    let m = merged_equivalent(0.0, &a);
    let got = [m.azimuth_minus_yaw_rad, m.pitch_rad, m.roll_rad].map(f64::to_degrees);
    for (g, first) in got.iter().zip([-2.0, 1.0, 1.0]) {
        assert!(
            (g - first).abs() < 0.02 && (g - first).abs() > 1e-4,
            "{got:?}"
        );
    }
    // The merged rotation is the full model's rotation.
    let merged = AttitudeBiases::merged(m.azimuth_minus_yaw_rad, m.pitch_rad, m.roll_rad).unwrap();
    assert!((merged.platform_to_enu() - a.platform_to_enu()).norm() < 1e-15);
    // Any plot is rectified to the same point by both parametrisations.
    for (az, yaw, pitch, roll) in [
        (2.0, 2.0, 1.0, 1.0),
        (-3.0, 5.0, -4.0, 2.5),
        (0.7, 0.0, 0.0, -8.0),
    ] {
        let o = OffsetBiases::new(120.0, 0.004, deg(az), deg(1.5)).unwrap();
        let a = AttitudeBiases::from_degrees(yaw, pitch, roll).unwrap();
        let e = merged_equivalent(o.azimuth_rad(), &a);
        for (r, t, el) in [(5e4, 10.0, 3.0), (1.2e5, 200.0, 0.5), (3e4, 300.0, 20.0)] {
            let p = Measurement::from_degrees(r, t, el).unwrap();
            let full = rectify(&p, &o, &a);
            let merged = rectify_merged(
                &p,
                o.range_m(),
                o.range_gain(),
                e.azimuth_minus_yaw_rad,
                o.elevation_rad(),
                Some((e.pitch_rad, e.roll_rad)),
            );
            assert!((full - merged).norm() < 1e-9 * r, "{full} vs {merged}");
        }
    }
    // An azimuth offset and a yaw alone turn about the vertical only: exactly Δθ − Δφ, no tilt.
    let a = AttitudeBiases::from_degrees(3.0, 0.0, 0.0).unwrap();
    let e = merged_equivalent(deg(1.25), &a);
    assert!((e.azimuth_minus_yaw_rad - deg(1.25 - 3.0)).abs() < 1e-16);
    assert!(e.pitch_rad == 0.0 && e.roll_rad == 0.0, "{e:?}");
}

#[test]
fn north_crossing_azimuth_is_wrapped() {
    let radar = Radar {
        offset: OffsetBiases::from_degrees(0.0, 0.0, 2.0, 0.0).unwrap(),
        ..Radar::default()
    };
    // True azimuth 359°: measured 1°, not 361°.
    let target = polar_to_cartesian(1e4, 359f64.to_radians(), 0.0);
    let m = radar.measure_exact(&target).unwrap();
    assert!((m.azimuth_deg() - 1.0).abs() < 1e-9);
    assert!((m.azimuth_residual_rad(359f64.to_radians()).to_degrees() - 2.0).abs() < 1e-9);
}

proptest::proptest! {
    /// Four plots' offsets removed in lanes are, lane for lane, the bits of `rectify_offsets`.
    #[test]
    fn offsets_removed_in_lanes_are_the_scalar_ones(
        plots in proptest::array::uniform4((1.0f64..4e5, 0.0f64..std::f64::consts::TAU, -0.2f64..1.5)),
        offsets in proptest::array::uniform4((-500.0f64..500.0, -0.05f64..0.05, -0.1f64..0.1, -0.1f64..0.1)),
    ) {
        use registration_frames::lanes::F64x4;
        let lanes = rectify_offsets_lanes(
            [
                F64x4(plots.map(|p| p.0)),
                F64x4(plots.map(|p| p.1)),
                F64x4(plots.map(|p| p.2)),
            ],
            [
                F64x4(offsets.map(|o| o.0)),
                F64x4(offsets.map(|o| o.1)),
                F64x4(offsets.map(|o| o.2)),
                F64x4(offsets.map(|o| o.3)),
            ],
        );
        for l in 0..4 {
            let (r, a, e) = plots[l];
            let (dr, k, da, de) = offsets[l];
            let m = Measurement::new(r, a, e).unwrap();
            let o = OffsetBiases::new(dr, k, da, de).unwrap();
            let x = rectify_offsets(&m, &o);
            for i in 0..3 {
                proptest::prop_assert_eq!(lanes[i].0[l].to_bits(), x[i].to_bits());
            }
        }
    }
}

proptest::proptest! {
    /// Four plots' first-order blocks in ECEF in lanes are, lane for lane, the bits of
    /// `FirstOrder::at(m)` rotated by nalgebra's products (signed zeros included), and so is
    /// the `f64` form.
    #[test]
    fn first_order_blocks_in_lanes_are_the_scalar_ones(
        plots in proptest::array::uniform4((
            proptest::prop_oneof![proptest::strategy::Just(0.0), 1.0f64..4e5],
            proptest::prop_oneof![proptest::strategy::Just(0.0), 0.0f64..std::f64::consts::TAU],
            proptest::prop_oneof![proptest::strategy::Just(0.0), -1.5f64..1.5],
        )),
        sites in proptest::array::uniform4((-1.5f64..1.5, -3.2f64..3.2)),
    ) {
        use registration_frames::lanes::F64x4;
        use registration_frames::{EnuFrame, Geodetic};
        let frames = sites.map(|(lat, lon)| {
            EnuFrame::at(Geodetic::from_radians(lat, lon, 10.0).unwrap()).enu_to_ecef_rotation()
        });
        let t: Rows3<F64x4> =
            std::array::from_fn(|i| std::array::from_fn(|k| F64x4(frames.map(|f| f[(i, k)]))));
        let lanes = first_order_ecef_lanes(
            F64x4(plots.map(|p| p.0)),
            F64x4(plots.map(|p| p.1)),
            F64x4(plots.map(|p| p.2)),
            &t,
        );
        for l in 0..4 {
            let (r, a, e) = plots[l];
            let m = Measurement::new(r, a, e).unwrap();
            // nalgebra's products of the local blocks, as `in_ecef` had them.
            let (f, t) = (FirstOrder::at(&m), frames[l]);
            let want = FirstOrderEcef { tx: t * f.x, ta: t * f.a, tc: t * f.c, d: t * f.m };
            let tl = rows_of(&frames[l]);
            let one = first_order_ecef_lanes(m.range_m(), m.azimuth_rad(), m.elevation_rad(), &tl);
            let bits = |v: f64| v.to_bits();
            for i in 0..3 {
                proptest::prop_assert_eq!(bits(lanes.tx[i].0[l]), bits(want.tx[i]));
                proptest::prop_assert_eq!(bits(one.tx[i]), bits(want.tx[i]));
                for k in 0..4 {
                    proptest::prop_assert_eq!(bits(lanes.ta[k][i].0[l]), bits(want.ta[(i, k)]));
                    proptest::prop_assert_eq!(bits(one.ta[k][i]), bits(want.ta[(i, k)]));
                }
                for k in 0..3 {
                    proptest::prop_assert_eq!(bits(lanes.tc[k][i].0[l]), bits(want.tc[(i, k)]));
                    proptest::prop_assert_eq!(bits(lanes.d[k][i].0[l]), bits(want.d[(i, k)]));
                    proptest::prop_assert_eq!(bits(one.tc[k][i]), bits(want.tc[(i, k)]));
                    proptest::prop_assert_eq!(bits(one.d[k][i]), bits(want.d[(i, k)]));
                }
            }
        }
    }
}

proptest::proptest! {
    /// Four plots measured in lanes are, lane for lane, the plots (or errors) of the scalar
    /// forward model, and that model is the formula of the module docs with nalgebra's norm:
    /// beyond the zenith and negative ranges included.
    #[test]
    fn plots_measured_in_lanes_are_the_scalar_ones(
        targets in proptest::array::uniform4((-2e5f64..2e5, -2e5f64..2e5, -1e3f64..3e4)),
        errors in proptest::array::uniform4((-150.0f64..150.0, -0.02f64..0.02, -0.02f64..0.02)),
        bias in (-500.0f64..500.0, -0.05f64..0.05, -0.1f64..0.1, -0.1f64..1.6),
        attitude in (-0.05f64..0.05, -0.05f64..0.05, -0.05f64..0.05),
        near in proptest::array::uniform4(proptest::bool::ANY),
    ) {
        let radar = Radar {
            offset: OffsetBiases::new(bias.0, bias.1, bias.2, bias.3).unwrap(),
            attitude: AttitudeBiases::new(attitude.0, attitude.1, attitude.2).unwrap(),
            ..Radar::default()
        };
        // Some targets within a range offset of the radar (negative measured ranges).
        let at: [Vector3<f64>; 4] = std::array::from_fn(|l| {
            let (x, y, z) = targets[l];
            let v = Vector3::new(x, y, z);
            if near[l] { v * (100.0 / v.norm()) } else { v }
        });
        let e: [[f64; 3]; 4] = errors.map(|(a, b, c)| [a, b, c]);
        let rot = radar.attitude.platform_to_enu();
        let lanes = radar.measure_rotated_lanes(&rot, &at, &e);
        for l in 0..4 {
            let xp = rot.tr_mul(&at[l]);
            proptest::prop_assert_eq!(&lanes[l], &radar.measure_in_platform(&xp, e[l]));
            // The formula, with nalgebra's norm and the frames' hypot and atan2.
            let o = &radar.offset;
            let rt = xp.norm();
            let el = Real::atan2(xp.z, registration_frames::hypot(xp.x, xp.y)) + o.elevation_rad + e[l][2];
            let range = (1.0 + o.range_gain) * rt + o.range_m + e[l][0];
            let az = Real::atan2(xp.x, xp.y) + o.azimuth_rad + e[l][1];
            match &lanes[l] {
                Ok(m) => {
                    let want = Measurement::new(range, az, el).unwrap();
                    proptest::prop_assert_eq!(m.range_m().to_bits(), want.range_m().to_bits());
                    proptest::prop_assert_eq!(m.azimuth_rad().to_bits(), want.azimuth_rad().to_bits());
                    proptest::prop_assert_eq!(m.elevation_rad().to_bits(), want.elevation_rad().to_bits());
                }
                Err(SensorError::ElevationOutOfRange { .. }) => {
                    proptest::prop_assert!(el.abs() > std::f64::consts::FRAC_PI_2)
                }
                Err(SensorError::NegativeMeasuredRange { range_m, .. }) => {
                    proptest::prop_assert_eq!(range_m.to_bits(), range.to_bits());
                    proptest::prop_assert!(range < 0.0);
                }
                Err(other) => proptest::prop_assert!(false, "{other:?}"),
            }
        }
    }
}
