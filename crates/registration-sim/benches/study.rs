//! The paper's full study: 100 runs × 200 scans, both filters, every metric.

use criterion::{Criterion, criterion_group, criterion_main};
use registration_sim::{Scenario, Study};
use std::hint::black_box;

fn study(c: &mut Criterion) {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/paper-2013.toml"
    );
    let study = Study::new(Scenario::load(std::path::Path::new(path)).unwrap()).unwrap();
    let mut g = c.benchmark_group("paper_study");
    g.sample_size(10);
    g.bench_function("100_runs_x_200_scans", |b| {
        b.iter(|| black_box(study.run(&|_| {}).unwrap()))
    });
    g.finish();
}

criterion_group!(benches, study);
criterion_main!(benches);
