//! `registration_sim::asynchronous::compare_async`: the joint estimators against the bound for
//! asynchronous data, the same numbers on one thread as on two.

mod common;

use common::{in_pool, scenario};
use registration_sim::asynchronous::{ASYNC_CONTENDERS, CHECKPOINTS, compare_async};

#[test]
fn the_joint_smoother_is_near_the_bound_and_threads_do_not_matter() {
    let mut sc = scenario("async-three-targets.toml");
    sc.runs = 6;
    let one = in_pool(1, || compare_async(&sc).unwrap());
    let two = in_pool(2, || compare_async(&sc).unwrap());
    assert_eq!(one.contenders.len(), ASYNC_CONTENDERS.len());
    assert_eq!(one.times_s.len(), CHECKPOINTS);
    assert!(one.times_s.windows(2).all(|w| w[0] < w[1]));
    assert!(!one.clock_offsets && one.contenders[0].clock_rmse[0].is_empty());
    for (a, b) in one.contenders.iter().zip(&two.contenders) {
        assert_eq!(
            (&a.rmse, &a.mean_nees, &a.runs_used),
            (&b.rmse, &b.mean_nees, &b.runs_used)
        );
    }
    assert_eq!(one.bound_sd, two.bound_sd);
    let fin = CHECKPOINTS - 1;
    let map = &one.contenders[0];
    assert_eq!(map.name, "joint-map");
    assert_eq!(map.runs_used[fin], 6);
    // Mean over the components of RMSE² / bound: about 1 for an efficient estimator (6 runs:
    // each RMSE² has about 12 degrees of freedom over the run-to-run spread).
    let n = one.components.len();
    let ratio: f64 = (0..n)
        .map(|k| (map.rmse[fin][k] / one.bound_sd[fin][k]).powi(2))
        .sum::<f64>()
        / n as f64;
    println!(
        "joint-map: mean RMSE²/bound {ratio:.3}, mean NEES {:.2}",
        map.mean_nees[fin]
    );
    assert!((0.4..=2.5).contains(&ratio), "{ratio}");
    // Its NEES over 6 runs of 12 components: the 99.9% band of χ²(72)/6 is [6.5, 19.7]
    // (Wilson–Hilferty).
    assert!(
        (6.5..=19.7).contains(&map.mean_nees[fin]),
        "{}",
        map.mean_nees[fin]
    );
}
