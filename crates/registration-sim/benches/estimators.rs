//! One 200-scan run of each estimator of `compare-estimators` on a recording of the paper's
//! scenario (run 0 of `scenarios/paper-2013.toml` and of its arc-minute reading).

use criterion::measurement::WallTime;
use criterion::{BenchmarkGroup, Criterion, criterion_group, criterion_main};
use registration_estimators::{BatchEstimator, Epoch, EpochSlice, FilterError, PriorSigmas};
use registration_sim::compare::Contender;
use registration_sim::{Scenario, Study};
use std::hint::black_box;

fn bench_runs(c: &mut Criterion) {
    for file in ["paper-2013.toml", "paper-2013-arcmin.toml"] {
        let path = format!("{}/../../scenarios/{file}", env!("CARGO_MANIFEST_DIR"));
        let study = Study::new(Scenario::load(std::path::Path::new(&path)).unwrap()).unwrap();
        let prior = study.scenario().estimator.prior();
        let mut group = c.benchmark_group(format!("run_{}", study.scenario().name));
        group.sample_size(20);
        study
            .with_epochs(0, |epochs, _| {
                for contender in Contender::standard(2) {
                    bench_one(&mut group, &study, &contender, &prior, epochs);
                }
            })
            .unwrap();
        group.finish();
    }
}

/// Times `contender` on `epochs` (not when it fails there: estimators that do not converge on
/// this recording are not timed).
fn bench_one(
    group: &mut BenchmarkGroup<'_, WallTime>,
    study: &Study,
    contender: &Contender,
    prior: &PriorSigmas,
    epochs: &[Epoch<'_>],
) {
    let run = |epochs: &[Epoch<'_>]| -> Result<Vec<f64>, FilterError> {
        let batch = contender.batch(prior, 2);
        Ok(batch.estimate(&mut EpochSlice(epochs), &mut |_| {})?.state)
    };
    if let Err(e) = run(epochs) {
        eprintln!(
            "{}: {} not timed: {e}",
            study.scenario().name,
            contender.name
        );
        return;
    }
    group.bench_function(&contender.name, |b| {
        b.iter(|| black_box(run(black_box(epochs)).unwrap()))
    });
}

criterion_group!(benches, bench_runs);
criterion_main!(benches);
