//! One 200-scan run of one estimator of `compare-estimators` on run 0 of a scenario, for
//! profiling (the criterion bench `estimators` times the same run):
//!
//! ```sh
//! cargo build --release -p registration-sim --example one_run
//! valgrind --tool=callgrind target/release/examples/one_run scenarios/paper-2013-arcmin.toml ml
//! ```
//!
//! Prints the estimate's state.

use registration_estimators::{BatchEstimator, EpochSlice};
use registration_sim::compare::Contender;
use registration_sim::{Scenario, Study};

fn main() {
    let mut args = std::env::args().skip(1);
    let (Some(path), Some(name)) = (args.next(), args.next()) else {
        eprintln!("usage: one_run SCENARIO ESTIMATOR (kf-aam, kf-obem, ..., map, ml)");
        std::process::exit(2)
    };
    let fail = |e: &dyn std::fmt::Display| -> ! {
        eprintln!("{e}");
        std::process::exit(2)
    };
    let scenario = Scenario::load(std::path::Path::new(&path)).unwrap_or_else(|e| fail(&e));
    let study = Study::new(scenario).unwrap_or_else(|e| fail(&e));
    let radars = study.radars().len();
    let Some(contender) = Contender::standard(radars)
        .into_iter()
        .find(|c| c.name == name)
    else {
        fail(&format!("no estimator `{name}`"))
    };
    let prior = study.scenario().estimator.prior();
    let batch = contender.batch(&prior, radars);
    let done = study
        .with_epochs(0, |epochs, _| {
            batch.estimate(&mut EpochSlice(epochs), &mut |_| {})
        })
        .unwrap_or_else(|e| fail(&e));
    match done {
        Ok(s) => println!("{name}: {:?}", s.state),
        Err(e) => fail(&e),
    }
}
