//! The square-root UKF keeps a valid Cholesky factor over many runs of the paper's scenario:
//! finite, lower triangular, positive diagonal, after every run. `SRUKF_RUNS` sets the number of
//! runs (default 20; the closing note of issue 11 reports a 10,000-run release run).

mod common;

use common::paper;
use registration_estimators::{
    BiasModel, Epoch, RecursiveEstimator, UnscentedFilter, UnscentedForm, UnscentedOptions,
};
use registration_sim::Study;

#[test]
fn srukf_factor_stays_valid_over_many_runs() {
    let runs: usize = std::env::var("SRUKF_RUNS").map_or(20, |v| v.parse().unwrap());
    let mut sc = paper();
    sc.runs = runs;
    let study = Study::new(sc).unwrap();
    let prior = study.scenario().estimator.prior();
    let model = BiasModel::merged_for(2);
    let options = UnscentedOptions {
        form: UnscentedForm::SquareRoot,
        ..UnscentedOptions::default()
    };
    let mut smallest = f64::INFINITY;
    for run in 0..runs {
        let mut f = UnscentedFilter::new(&model, &prior, options, 2).unwrap();
        for r in study.recording(run).unwrap() {
            let sites = r.sites();
            let s = r.sightings(0, &sites, study.radars());
            if s.len() < 2 {
                continue;
            }
            f.update(&Epoch {
                track: 0,
                time_s: r.scan as f64,
                sightings: &s,
            })
            .unwrap_or_else(|e| panic!("run {run}, scan {}: {e}", r.scan));
        }
        let l = f.factor();
        for i in 0..l.nrows() {
            assert!(l[(i, i)] > 0.0 && l[(i, i)].is_finite(), "run {run}: {l}");
            smallest = smallest.min(l[(i, i)]);
            for j in i + 1..l.ncols() {
                assert_eq!(l[(i, j)], 0.0, "run {run}: not lower triangular");
            }
        }
        assert!(l.iter().all(|v| v.is_finite()), "run {run}");
    }
    eprintln!("{runs} runs, smallest diagonal of the factor {smallest:e}");
}
