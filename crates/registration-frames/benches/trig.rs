//! The crate's sine, cosine and arctangent ([`registration_frames::trig`]) against the
//! platform's, for one value and for four in SIMD lanes.

use criterion::{Criterion, criterion_group, criterion_main};
use registration_frames::lanes::{F64x4, LANES, Real};
use std::hint::black_box;

fn trig(c: &mut Criterion) {
    // Angles and points of every quadrant, 64 of them, cycled.
    let x: Vec<f64> = (0..64).map(|i| -3.1 + 6.2 * i as f64 / 63.0).collect();
    let y: Vec<f64> = (0..64).map(|i| 2.0e4 * (i as f64 * 0.7).sin()).collect();
    let quads = |v: &[f64]| -> Vec<F64x4> {
        v.chunks_exact(LANES)
            .map(|q| F64x4(std::array::from_fn(|l| q[l])))
            .collect()
    };
    let (xq, yq) = (quads(&x), quads(&y));
    let mut i = 0usize;
    c.bench_function("sin_cos_platform", |b| {
        b.iter(|| {
            i = (i + 1) & 63;
            black_box(black_box(x[i]).sin_cos())
        })
    });
    c.bench_function("sin_cos_real_f64", |b| {
        b.iter(|| {
            i = (i + 1) & 63;
            black_box(Real::sin_cos(black_box(x[i])))
        })
    });
    // Four values a call: divide the time by four for a value's.
    c.bench_function("sin_cos_lanes_4_values", |b| {
        b.iter(|| {
            i = (i + 1) & 15;
            black_box(black_box(xq[i]).sin_cos())
        })
    });
    c.bench_function("atan2_platform", |b| {
        b.iter(|| {
            i = (i + 1) & 63;
            black_box(black_box(y[i]).atan2(black_box(x[i])))
        })
    });
    c.bench_function("atan2_real_f64", |b| {
        b.iter(|| {
            i = (i + 1) & 63;
            black_box(Real::atan2(black_box(y[i]), black_box(x[i])))
        })
    });
    c.bench_function("atan2_lanes_4_values", |b| {
        b.iter(|| {
            i = (i + 1) & 15;
            black_box(black_box(yq[i]).atan2(black_box(xq[i])))
        })
    });
}

criterion_group!(benches, trig);
criterion_main!(benches);
