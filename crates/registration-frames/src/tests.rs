//! Unit tests of the crate's frames and conversions.

use super::*;

proptest::proptest! {
    /// Frame for frame the bits of [`EnuFrame::at`], from pole to pole and −180° to 180°.
    #[test]
    fn enu_frames_in_lanes_are_the_scalar_frames(
        pts in proptest::array::uniform4((-90.0f64..=90.0, -180.0f64..=180.0, -1e4f64..4e7)),
    ) {
        let origins = pts.map(|(lat, lon, h)| Geodetic::from_degrees(lat, lon, h).unwrap());
        for (g, f) in origins.iter().zip(EnuFrame::at_lanes(&origins)) {
            let want = EnuFrame::at(*g);
            let bits = |m: &[f64]| m.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            proptest::prop_assert_eq!(
                bits(f.origin_ecef().vector().as_slice()),
                bits(want.origin_ecef().vector().as_slice())
            );
            proptest::prop_assert_eq!(
                bits(f.enu_to_ecef_rotation().as_slice()),
                bits(want.enu_to_ecef_rotation().as_slice())
            );
            proptest::prop_assert_eq!(f.origin(), want.origin());
        }
    }
}

#[test]
fn wraps() {
    assert_eq!(wrap_pi(PI), PI);
    assert_eq!(wrap_pi(-PI), PI);
    assert!((wrap_pi(3.0 * PI) - PI).abs() < 1e-15);
    assert!((wrap_pi((359f64 - 1.0).to_radians()) - (-2f64).to_radians()).abs() < 1e-14);
    assert_eq!(wrap_two_pi(-1e-300), 0.0);
    assert!((wrap_two_pi(-FRAC_PI_2) - 1.5 * PI).abs() < 1e-15);
    assert_eq!(wrap_two_pi(-TAU).to_bits(), (-0.0f64).to_bits());
}

/// `wrap_two_pi` as defined: `rem_euclid`, and 0 where that rounds up to `TAU`.
fn wrap_two_pi_by_definition(a: f64) -> f64 {
    let w = a.rem_euclid(TAU);
    if w >= TAU { 0.0 } else { w }
}

proptest::proptest! {
    /// The fast paths are `rem_euclid` bit for bit, within a turn of zero and beyond.
    #[test]
    fn wrap_two_pi_is_rem_euclid_bit_for_bit(
        a in proptest::prop_oneof![
            -TAU..TAU,
            -1e-300f64..1e-300,
            (-TAU - 1e-12)..(-TAU + 1e-12),
            -1e4f64..1e4,
        ],
    ) {
        proptest::prop_assert_eq!(wrap_two_pi(a).to_bits(), wrap_two_pi_by_definition(a).to_bits());
    }
}

#[test]
fn wrap_two_pi_at_the_edges_is_rem_euclid() {
    let next_up = |x: f64| {
        f64::from_bits(if x >= 0.0 {
            x.to_bits() + 1
        } else {
            x.to_bits() - 1
        })
    };
    let next_down = |x: f64| {
        f64::from_bits(if x > 0.0 {
            x.to_bits() - 1
        } else {
            x.to_bits() + 1
        })
    };
    for a in [
        -TAU,
        next_up(-TAU),
        next_down(-TAU),
        -PI,
        -f64::MIN_POSITIVE,
        -5e-324,
        -0.0,
        0.0,
        next_down(TAU),
        TAU,
        2.0 * TAU,
        -2.0 * TAU,
        -1e300,
        1e300,
    ] {
        assert_eq!(
            wrap_two_pi(a).to_bits(),
            wrap_two_pi_by_definition(a).to_bits(),
            "{a:e}"
        );
    }
}

#[test]
fn longitude_normalised_and_kept() {
    let g = Geodetic::from_degrees(10.0, -180.0, 0.0).unwrap();
    assert_eq!(g.lon_deg(), 180.0);
    let g = Geodetic::from_degrees(10.0, 540.0, 0.0).unwrap();
    assert_eq!(g.lon_deg(), 180.0);
    let g = Geodetic::from_degrees(10.0, 116.0, 0.0).unwrap();
    assert_eq!(g.lon_rad(), 116f64.to_radians());
    let g = Geodetic::from_degrees(10.0, 370.0, 0.0).unwrap();
    assert!((g.lon_deg() - 10.0).abs() < 1e-12);
}

#[test]
fn bad_geodetic_refused() {
    assert!(matches!(
        Geodetic::from_degrees(95.0, 0.0, 0.0),
        Err(FrameError::LatitudeOutOfRange { .. })
    ));
    assert!(matches!(
        Geodetic::from_degrees(f64::NAN, 0.0, 0.0),
        Err(FrameError::NonFinite {
            field: "latitude",
            ..
        })
    ));
    assert!(matches!(
        Geodetic::from_radians(0.0, 0.0, f64::INFINITY),
        Err(FrameError::NonFinite {
            field: "height",
            ..
        })
    ));
    assert!(matches!(
        Ecef::new(1.0, 2.0, 3.0).unwrap().to_geodetic(),
        Err(FrameError::NearEarthCentre { .. })
    ));
    assert!(Ecef::new(f64::NAN, 0.0, 0.0).is_err());
}

#[test]
fn pole_has_zero_longitude_and_exact_height() {
    let g = Ecef::new(0.0, 0.0, wgs84::B_M + 1234.5)
        .unwrap()
        .to_geodetic()
        .unwrap();
    assert_eq!(g.lat_rad(), FRAC_PI_2);
    assert_eq!(g.lon_rad(), 0.0);
    assert!((g.height_m() - 1234.5).abs() < 1e-6);
    let g = Ecef::new(0.0, 0.0, -wgs84::B_M)
        .unwrap()
        .to_geodetic()
        .unwrap();
    assert_eq!(g.lat_rad(), -FRAC_PI_2);
    assert!(g.height_m().abs() < 1e-6);
}

#[test]
fn far_points_whose_squares_overflow_keep_their_latitude() {
    for (x, z, lat_deg) in [
        (1e200, 0.0, 0.0),
        (1e200, 1e200, 45.0),
        (0.0, -1e300, -90.0),
    ] {
        let g = Ecef::new(x, 0.0, z).unwrap().to_geodetic().unwrap();
        assert!(
            (g.lat_deg() - lat_deg).abs() < 1e-9,
            "{x} {z}: {}",
            g.lat_deg()
        );
        assert!(g.height_m().is_finite() && g.height_m() > 0.5 * x.hypot(z));
    }
}

#[test]
fn negative_zero_y_gives_plus_180() {
    let g = Ecef::new(-wgs84::A_M, -0.0, 0.0)
        .unwrap()
        .to_geodetic()
        .unwrap();
    assert_eq!(g.lon_deg(), 180.0);
}
