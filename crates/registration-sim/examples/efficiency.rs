//! An estimator's errors over the runs of a scenario against its own covariance and against the
//! Cramér–Rao bound of each run, per merged component:
//!
//! ```sh
//! cargo run --release -p registration-sim --example efficiency -- scenarios/paper-2013-arcmin.toml 500 ml
//! cargo run --release -p registration-sim --example efficiency -- scenarios/paper-2013-arcmin.toml 500 ml 20
//! ```
//!
//! `RUNS` is a count (runs 0..RUNS) or a range `A..B`. With a fourth argument `DRAWS`, each run's
//! geometry (its truth) is kept and its plots' noise drawn `DRAWS` times afresh
//! ([`Study::with_redrawn_epochs`]); every sum below is then over the runs and draws, so
//! `Σe²/ΣCRLB` is `Σ_g MSE_g / Σ_g CRLB_g` over the geometries, free of the luck of one draw in the
//! runs with the largest bounds (standard errors treat the draws as independent runs).
//!
//! Printed per component: the mean error over the RMSE (a bias shows here); the mean over runs
//! of `e²/σ²` with the estimator's own σ; and, as `compare-estimators` reports them
//! ([`registration_sim::compare::Efficiency`]), the mean of `e²/CRLB` with each run's bound (≈ 1
//! for an efficient estimator, run by run) and the ratio `Σe²/ΣCRLB` (RMSE² over the mean bound,
//! the square of the report's RMSE/√CRLB), each with its Monte Carlo standard error, and the
//! effective number of runs `(ΣCRLB)²/ΣCRLB²`: when a few runs have bounds many times the mean
//! they decide that ratio. Runs where the estimator fails are left out (counted).
//!
//! Then, per component, how much of its error is a second-order function of the pitch and roll
//! errors (a least-squares fit of the errors on 1, the pitch and roll errors of every platform
//! and all their products): the share of the error's variance that the linear terms explain,
//! that all of them explain, and the mean and RMS of the quadratic part. A first-order bound
//! cannot see that part: where pitch and roll are known only to tenths of a degree, it can
//! exceed the bound of a well-determined component.

use nalgebra::{DMatrix, DVector};
use registration_estimators::{
    BatchEstimator, BiasModel, ComponentKind, Epoch, EpochSlice, FilterError, FisherInformation,
};
use registration_frames::Ecef;
use registration_sim::compare::{Contender, EfficiencySums};
use registration_sim::{Scenario, Study};

/// Per component, sums over runs.
#[derive(Default, Clone)]
struct Sums {
    error: f64,
    squared: f64,
    z2_own: f64,
    bound: EfficiencySums,
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (path, runs, name, draws) = match args.as_slice() {
        [p, r, n] => (p, r, n, None),
        [p, r, n, d] => (p, r, n, Some(d)),
        _ => {
            eprintln!(
                "usage: efficiency SCENARIO RUNS|A..B ESTIMATOR [DRAWS] (estimators: kf-merged, ukf-merged, map, ml, ...)"
            );
            std::process::exit(2)
        }
    };
    let fail = |e: &dyn std::fmt::Display| -> ! {
        eprintln!("{e}");
        std::process::exit(2)
    };
    // `N` for runs 0..N, or `A..B`.
    let runs: std::ops::Range<usize> = match runs.split_once("..") {
        Some((a, b)) => {
            a.parse().unwrap_or_else(|e| fail(&e))..b.parse().unwrap_or_else(|e| fail(&e))
        }
        None => 0..runs.parse().unwrap_or_else(|e| fail(&e)),
    };
    if runs.is_empty() {
        fail(&"RUNS is empty: give N (runs 0..N) or A..B with A < B");
    }
    let draws: Option<u64> = draws.map(|d| match d.parse() {
        Ok(d) if d > 0 => d,
        _ => fail(&format!("DRAWS must be a positive integer, not `{d}`")),
    });
    let scenario = Scenario::load(std::path::Path::new(path)).unwrap_or_else(|e| fail(&e));
    let study = Study::new(scenario).unwrap_or_else(|e| fail(&e));
    let radars = study.radars().len();
    let merged = BiasModel::merged_for(radars);
    let Some(contender) = Contender::standard(radars)
        .into_iter()
        .find(|c| &c.name == name)
    else {
        fail(&format!("no estimator `{name}`"))
    };
    if contender.model != merged {
        fail(&format!(
            "`{name}` does not estimate the merged model's components"
        ));
    }
    let truth = merged.true_state(study.truth());
    let prior = study.scenario().estimator.prior();
    let n = truth.len();
    let mut sums = vec![Sums::default(); n];
    let (mut used, mut failed) = (0usize, 0usize);
    let mut errors: Vec<Vec<f64>> = Vec::new();
    let solve = |epochs: &[Epoch<'_>], targets: &[Ecef]| {
        let fisher = FisherInformation::of_epochs(&merged, radars, epochs, &truth, targets)?;
        let batch = contender.batch(&prior, radars);
        let solution = batch.estimate(&mut EpochSlice(epochs), &mut |_| {});
        Ok::<_, FilterError>(fisher.crlb().zip(solution.ok()))
    };
    let per_run: Vec<Option<u64>> = match draws {
        None => vec![None],
        Some(d) => (0..d).map(Some).collect(),
    };
    let cases = runs
        .clone()
        .flat_map(|run| per_run.iter().map(move |&draw| (run, draw)));
    for (run, draw) in cases {
        let solved = match draw {
            None => study.with_epochs(run, solve),
            Some(draw) => study.with_redrawn_epochs(run, draw, solve),
        }
        .unwrap_or_else(|e| fail(&e))
        .unwrap_or_else(|e| fail(&e));
        let Some((crlb, solution)) = solved else {
            failed += 1;
            continue;
        };
        used += 1;
        errors.push((0..n).map(|k| solution.state[k] - truth[k]).collect());
        for (k, s) in sums.iter_mut().enumerate() {
            let e = solution.state[k] - truth[k];
            let b = crlb[(k, k)];
            s.error += e;
            s.squared += e * e;
            s.z2_own += e * e / solution.covariance[(k, k)];
            s.bound.push(e * e, b);
        }
    }
    let u = used as f64;
    match draws {
        None => println!(
            "{name} on {}: {used} runs ({failed} failed)",
            study.scenario().name
        ),
        Some(d) => println!(
            "{name} on {}: {} geometries (runs {runs:?}) × {d} noise draws, {used} solved ({failed} failed)",
            study.scenario().name,
            runs.len()
        ),
    }
    println!(
        "{:26} {:>10} {:>9} {:>16} {:>16} {:>9}",
        "component", "mean/RMSE", "e²/σ²", "e²/CRLB ± se", "Σe²/ΣCRLB ± se", "eff. runs"
    );
    for (c, s) in merged.components().iter().zip(&sums) {
        let rmse = (s.squared / u).sqrt();
        let Some(f) = s.bound.efficiency() else {
            continue;
        };
        println!(
            "{:26} {:>+10.3} {:>9.3} {:>9.3} ± {:.3} {:>9.3} ± {:.3} {:>9.0}",
            c.key(),
            s.error / u / rmse,
            s.z2_own / u,
            f.run_by_run,
            f.run_by_run_se,
            f.pooled,
            f.pooled_se,
            f.effective_runs,
        );
    }
    second_order(&merged, &errors);
}

/// The second-order part of each component's error: see the crate docs above.
fn second_order(merged: &BiasModel, errors: &[Vec<f64>]) {
    let attitude: Vec<usize> = merged
        .components()
        .iter()
        .enumerate()
        .filter(|(_, c)| matches!(c.kind, ComponentKind::Pitch | ComponentKind::Roll))
        .map(|(k, _)| k)
        .collect();
    let a = attitude.len();
    let products: Vec<(usize, usize)> = (0..a)
        .flat_map(|i| (i..a).map(move |j| (i, j)))
        .map(|(i, j)| (attitude[i], attitude[j]))
        .collect();
    let columns = 1 + a + products.len();
    let runs = errors.len();
    if runs <= columns {
        println!("(too few runs for the second-order fit: {runs} ≤ {columns})");
        return;
    }
    let x = DMatrix::from_fn(runs, columns, |r, c| {
        let e = &errors[r];
        match c {
            0 => 1.0,
            c if c <= a => e[attitude[c - 1]],
            c => {
                let (i, j) = products[c - 1 - a];
                e[i] * e[j]
            }
        }
    });
    let linear = x.columns(0, 1 + a).into_owned();
    println!();
    println!(
        "second-order part of the errors (fit on 1, {a} pitch/roll errors and their {} products):",
        products.len()
    );
    println!(
        "{:26} {:>10} {:>10} {:>16} {:>15}",
        "component", "R² linear", "R² all", "quad. part mean", "quad. part RMS"
    );
    let fit = |m: &DMatrix<f64>, y: &DVector<f64>| -> Option<DVector<f64>> {
        m.clone().svd(true, true).solve(y, 1e-12).ok()
    };
    for (k, c) in merged.components().iter().enumerate() {
        if attitude.contains(&k) {
            continue;
        }
        let y = DVector::from_fn(runs, |r, _| errors[r][k]);
        let mean = y.mean();
        let total: f64 = y.iter().map(|v| (v - mean).powi(2)).sum();
        let (Some(bl), Some(ba)) = (fit(&linear, &y), fit(&x, &y)) else {
            continue;
        };
        let r2 = |m: &DMatrix<f64>, b: &DVector<f64>| 1.0 - (&y - m * b).norm_squared() / total;
        let quadratic = x.columns(1 + a, products.len()) * ba.rows(1 + a, products.len());
        let unit = c.unit();
        println!(
            "{:26} {:>10.3} {:>10.3} {:>16.3e} {:>15.3e}",
            c.key(),
            r2(&linear, &bl),
            r2(&x, &ba),
            unit.display(quadratic.mean()),
            unit.display((quadratic.norm_squared() / runs as f64).sqrt()),
        );
    }
}
