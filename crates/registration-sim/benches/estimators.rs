//! One 200-scan run of each estimator of `compare-estimators` on a recording of the paper's
//! scenario (run 0 of `scenarios/paper-2013.toml` and of its arc-minute reading).

use criterion::{Criterion, criterion_group, criterion_main};
use registration_estimators::{BatchEstimator, Epoch, EpochSlice, FilterError};
use registration_sim::compare::Contender;
use registration_sim::{Scenario, Study};
use std::hint::black_box;

fn bench_runs(c: &mut Criterion) {
    for file in ["paper-2013.toml", "paper-2013-arcmin.toml"] {
        let path = format!("{}/../../scenarios/{file}", env!("CARGO_MANIFEST_DIR"));
        let study = Study::new(Scenario::load(std::path::Path::new(&path)).unwrap()).unwrap();
        let prior = study.scenario().estimator.prior();
        let records = study.recording(0).unwrap();
        let sites: Vec<_> = records.iter().map(|r| r.sites()).collect();
        let sightings: Vec<_> = records
            .iter()
            .zip(&sites)
            .map(|(r, s)| r.sightings(0, s, study.radars()))
            .collect();
        let epochs: Vec<Epoch<'_>> = records
            .iter()
            .zip(&sightings)
            .filter(|(_, s)| s.len() >= 2)
            .map(|(r, s)| Epoch {
                track: 0,
                time_s: r.scan as f64,
                sightings: s,
            })
            .collect();
        let mut group = c.benchmark_group(format!("run_{}", study.scenario().name));
        group.sample_size(20);
        for contender in Contender::standard(2) {
            let run = |epochs: &[Epoch<'_>]| -> Result<Vec<f64>, FilterError> {
                let batch = contender.batch(&prior, 2);
                Ok(batch.estimate(&mut EpochSlice(epochs), &mut |_| {})?.state)
            };
            // Estimators that do not converge on this recording are not timed.
            if let Err(e) = run(&epochs) {
                eprintln!(
                    "{}: {} not timed: {e}",
                    study.scenario().name,
                    contender.name
                );
                continue;
            }
            group.bench_function(&contender.name, |b| {
                b.iter(|| black_box(run(black_box(&epochs)).unwrap()))
            });
        }
        group.finish();
    }
}

criterion_group!(benches, bench_runs);
criterion_main!(benches);
