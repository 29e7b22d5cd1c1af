//! Property tests: round trips, rotation properties, frame changes, polar Jacobian.

use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;
use registration_frames::{EnuFrame, Geodetic, Polar, polar_jacobian, polar_to_cartesian};

fn geodetic() -> impl Strategy<Value = Geodetic> {
    (
        -90.0f64..=90.0,
        -180.0f64..=180.0,
        -11_000.0f64..40_000_000.0,
    )
        .prop_map(|(lat, lon, h)| Geodetic::from_degrees(lat, lon, h).unwrap())
}

fn surface() -> impl Strategy<Value = Geodetic> {
    (-90.0f64..=90.0, -180.0f64..=180.0, -500.0f64..10_000.0)
        .prop_map(|(lat, lon, h)| Geodetic::from_degrees(lat, lon, h).unwrap())
}

fn lon_diff_deg(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(360.0);
    d.min(360.0 - d)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn geodetic_ecef_round_trip(g in geodetic()) {
        let back = g.to_ecef().to_geodetic().unwrap();
        prop_assert!((back.lat_deg() - g.lat_deg()).abs() < 1e-11, "lat {} vs {}", back.lat_deg(), g.lat_deg());
        if g.lat_deg().abs() < 90.0 - 1e-9 {
            prop_assert!(lon_diff_deg(back.lon_deg(), g.lon_deg()) < 1e-11);
        }
        prop_assert!((back.height_m() - g.height_m()).abs() < 1e-6, "h {} vs {}", back.height_m(), g.height_m());
        let e = back.to_ecef().vector() - g.to_ecef().vector();
        prop_assert!(e.norm() < 1e-6);
    }

    #[test]
    fn rotation_is_proper_orthonormal(g in geodetic()) {
        let t = g.enu_to_ecef_rotation();
        prop_assert!((t.transpose() * t - Matrix3::identity()).abs().max() < 1e-15);
        prop_assert!((t.determinant() - 1.0).abs() < 1e-14);
    }

    #[test]
    fn enu_round_trips(o in surface(), e in -1e6f64..1e6, n in -1e6f64..1e6, u in -1e4f64..1e5) {
        let f = EnuFrame::at(o);
        prop_assert!(f.point_from_geodetic(&o).xyz().norm() < 1e-6);
        let p = f.point(Vector3::new(e, n, u));
        let back = f.point_from_geodetic(&p.to_geodetic().unwrap());
        prop_assert!((back.xyz() - p.xyz()).norm() < 1e-6);
        let back = f.point_from_ecef(&p.to_ecef());
        prop_assert!((back.xyz() - p.xyz()).norm() < 1e-6);
    }

    #[test]
    fn enu_to_enu_equals_path_through_ecef(a in surface(), b in surface(), x in prop::array::uniform3(-1e6f64..1e6)) {
        let fa = EnuFrame::at(a);
        let fb = EnuFrame::at(b);
        let p = fa.point(Vector3::from(x));
        let via_ecef = fb.point_from_ecef(&p.to_ecef());
        let via_map = fa.transform_to(&fb).apply(&p);
        prop_assert!((via_map.xyz() - via_ecef.xyz()).norm() < 1e-6);
        prop_assert!((p.in_frame(&fb).xyz() - via_ecef.xyz()).norm() < 1e-9);
        let v = fa.vector(Vector3::from(x));
        let back = v.in_frame(&fb).in_frame(&fa);
        prop_assert!((back.xyz() - v.xyz()).norm() < 1e-6);
        prop_assert!((v.in_frame(&fb).xyz().norm() - v.xyz().norm()).abs() < 1e-6);
    }

    #[test]
    fn polar_round_trip(r in 1.0f64..1e6, az in 0.0f64..360.0, el in -89.9f64..89.9) {
        let p = Polar::from_degrees(r, az, el).unwrap();
        let q = Polar::from_cartesian(&p.to_cartesian());
        prop_assert!((q.range_m() - r).abs() < 1e-9 * r);
        let daz = (q.azimuth_deg() - az).rem_euclid(360.0);
        prop_assert!(daz.min(360.0 - daz) < 1e-9);
        prop_assert!((q.elevation_deg() - el).abs() < 1e-9);
        prop_assert!((0.0..360.0).contains(&q.azimuth_deg()));
    }

    #[test]
    fn polar_jacobian_matches_central_differences(r in 1.0f64..1e6, az in -7.0f64..7.0, el in -1.5f64..1.5) {
        let j = polar_jacobian(r, az, el);
        let hs = [1e-3 * r.max(1.0), 1e-6, 1e-6];
        let x = [r, az, el];
        for col in 0..3 {
            let mut plus = x;
            let mut minus = x;
            plus[col] += hs[col];
            minus[col] -= hs[col];
            let fd = (polar_to_cartesian(plus[0], plus[1], plus[2]) - polar_to_cartesian(minus[0], minus[1], minus[2])) / (2.0 * hs[col]);
            let err = (fd - j.column(col)).norm();
            prop_assert!(err <= 1e-6 * (1.0 + j.column(col).norm()), "column {col}: err {err}");
        }
    }
}
