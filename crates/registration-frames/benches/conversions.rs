//! Geodetic ↔ ECEF conversion speed.

use criterion::{Criterion, criterion_group, criterion_main};
use registration_frames::lanes::LANES;
use registration_frames::{Ecef, Geodetic};
use std::hint::black_box;

fn conversions(c: &mut Criterion) {
    let points: Vec<Geodetic> = (0..64)
        .map(|i| {
            let f = i as f64 / 64.0;
            Geodetic::from_degrees(-89.0 + 178.0 * f, -179.0 + 358.0 * f, -1e4 + 3e4 * f).unwrap()
        })
        .collect();
    let ecef: Vec<_> = points.iter().map(|g| g.to_ecef()).collect();
    let mut i = 0usize;
    c.bench_function("geodetic_to_ecef", |b| {
        b.iter(|| {
            i = (i + 1) & 63;
            black_box(black_box(&points[i]).to_ecef())
        })
    });
    c.bench_function("ecef_to_geodetic", |b| {
        b.iter(|| {
            i = (i + 1) & 63;
            black_box(black_box(&ecef[i]).to_geodetic())
        })
    });
    // Four points a call: divide the time by four for a point's.
    let quads: Vec<[Ecef; LANES]> = ecef
        .chunks_exact(LANES)
        .map(|q| std::array::from_fn(|l| q[l]))
        .collect();
    c.bench_function("ecef_to_geodetic_lanes_4_points", |b| {
        b.iter(|| {
            i = (i + 1) & (quads.len() - 1);
            black_box(Ecef::to_geodetic_lanes(black_box(&quads[i])))
        })
    });
}

criterion_group!(benches, conversions);
criterion_main!(benches);
