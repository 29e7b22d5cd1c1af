//! The joint estimators on one run of the asynchronous scenarios (run 0 of
//! `scenarios/async-two-ships.toml`: 334 plots of one target; `async-three-targets.toml`: three
//! targets, 70% detections; the merged model): one pass of the joint filter in each form, the
//! joint filter's two passes (`joint-ekf`), the joint smoother (MAP) and maximum likelihood.
//! Criterion's time per iteration over the run's plot count is the cost per plot.

use criterion::{Criterion, criterion_group, criterion_main};
use registration_estimators::{JointForm, JointSmoother, TimedPlot};
use registration_sim::Scenario;
use registration_sim::asynchronous::JointSetup;
use std::hint::black_box;

fn bench_joint(c: &mut Criterion) {
    for file in ["async-two-ships.toml", "async-three-targets.toml"] {
        let path = format!("{}/../../scenarios/{file}", env!("CARGO_MANIFEST_DIR"));
        let sc = Scenario::load(std::path::Path::new(&path)).unwrap();
        let setup = JointSetup::of(&sc).unwrap();
        let plots = setup.run_plots(&sc, 0).unwrap();
        let timed: Vec<TimedPlot<'_>> = setup.timed(&plots);
        let est = &setup.smoother;
        let ml = JointSmoother {
            ml: true,
            ..est.clone()
        };
        eprintln!("{}: {} plots in run 0", sc.name, timed.len());
        let mut group = c.benchmark_group(format!("joint_{}", sc.name));
        group.sample_size(20);
        for (name, form) in [
            ("filter_pass_ekf", JointForm::Extended),
            ("filter_pass_ukf", JointForm::Unscented),
            ("filter_pass_srukf", JointForm::SquareRootUnscented),
        ] {
            group.bench_function(name, |b| {
                b.iter(|| {
                    black_box(est.filter_once(black_box(&timed), form).unwrap());
                })
            });
        }
        group.bench_function("two_pass_filter", |b| {
            b.iter(|| black_box(est.two_pass_filter(black_box(&timed)).unwrap()))
        });
        group.bench_function("smoother_map", |b| {
            b.iter(|| black_box(est.estimate(black_box(&timed)).unwrap()))
        });
        // Maximum likelihood has no solution where the plots leave a direction undetermined.
        match ml.estimate(&timed) {
            Ok(_) => {
                group.bench_function("smoother_ml", |b| {
                    b.iter(|| black_box(ml.estimate(black_box(&timed)).unwrap()))
                });
            }
            Err(e) => eprintln!("{}: smoother_ml not timed: {e}", sc.name),
        }
        group.finish();
    }
}

criterion_group!(benches, bench_joint);
criterion_main!(benches);
