//! Comparison with reference vectors from PROJ (through pyproj) and pymap3d, made by
//! `tests/data/generate.py` (see `tests/data/README.md`).

use registration_frames::{EnuFrame, Geodetic};

fn rows(file: &str) -> Vec<Vec<f64>> {
    let path = format!("{}/tests/data/{file}", env!("CARGO_MANIFEST_DIR"));
    let mut reader = csv::Reader::from_path(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    reader
        .records()
        .map(|r| {
            r.unwrap()
                .iter()
                .map(|v| v.parse::<f64>().unwrap())
                .collect()
        })
        .collect()
}

fn lon_diff_deg(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(360.0);
    d.min(360.0 - d)
}

#[test]
fn geodetic_to_ecef_matches_proj() {
    let rows = rows("geodetic_ecef.csv");
    assert!(rows.len() >= 1000, "only {} reference rows", rows.len());
    let mut worst = 0.0f64;
    for r in &rows {
        let g = Geodetic::from_degrees(r[0], r[1], r[2]).unwrap();
        let e = g.to_ecef().vector();
        let err = (e - nalgebra::Vector3::new(r[3], r[4], r[5])).abs().max();
        worst = worst.max(err);
        assert!(err < 1e-6, "row {r:?}: ECEF off by {err} m");
    }
    eprintln!("{} rows, worst ECEF difference {worst:e} m", rows.len());
}

#[test]
fn ecef_to_geodetic_recovers_reference_inputs() {
    let rows = rows("geodetic_ecef.csv");
    let (mut worst_lat, mut worst_lon, mut worst_h) = (0.0f64, 0.0f64, 0.0f64);
    for r in &rows {
        let ecef = registration_frames::Ecef::new(r[3], r[4], r[5]).unwrap();
        let g = ecef.to_geodetic().unwrap();
        let dlat = (g.lat_deg() - r[0]).abs();
        let dh = (g.height_m() - r[2]).abs();
        assert!(dlat < 1e-11, "row {r:?}: latitude off by {dlat}°");
        assert!(dh < 1e-6, "row {r:?}: height off by {dh} m");
        // Longitude is undefined on the polar axis.
        if r[0].abs() < 90.0 {
            let dlon = lon_diff_deg(g.lon_deg(), r[1]);
            assert!(dlon < 1e-11, "row {r:?}: longitude off by {dlon}°");
            worst_lon = worst_lon.max(dlon);
        }
        assert!(g.lon_deg() > -180.0 && g.lon_deg() <= 180.0);
        worst_lat = worst_lat.max(dlat);
        worst_h = worst_h.max(dh);
    }
    eprintln!("worst: lat {worst_lat:e}°, lon {worst_lon:e}°, height {worst_h:e} m");
}

#[test]
fn geodetic_to_enu_matches_pymap3d() {
    let rows = rows("geodetic_enu.csv");
    assert!(rows.len() >= 200, "only {} reference rows", rows.len());
    let mut worst = 0.0f64;
    for r in &rows {
        let frame = EnuFrame::at(Geodetic::from_degrees(r[0], r[1], r[2]).unwrap());
        let target = Geodetic::from_degrees(r[3], r[4], r[5]).unwrap();
        let enu = frame.point_from_geodetic(&target).xyz();
        let err = (enu - nalgebra::Vector3::new(r[6], r[7], r[8])).abs().max();
        worst = worst.max(err);
        assert!(err < 1e-6, "row {r:?}: ENU off by {err} m");
        // And back.
        let back = frame.point(enu).to_geodetic().unwrap();
        assert!((back.lat_deg() - r[3]).abs() < 1e-11);
        assert!((back.height_m() - r[5]).abs() < 1e-6);
    }
    eprintln!("{} rows, worst ENU difference {worst:e} m", rows.len());
}
