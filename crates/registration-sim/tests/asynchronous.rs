//! Batch MAP on asynchronous plots ([`JointSmoother`]) on the simulator's recordings with real
//! timing: `scenarios/async-two-ships.toml` (radar 1 every 4 s from 0 s, radar 2 every 6 s from
//! 1.7 s) and `scenarios/async-three-targets.toml` (also detection probability 0.7, three
//! targets), the merged model, 20 runs each; the targets manoeuvre (1 m/s² per axis, drawn per
//! 4 s step), which the smoother's process noise models.

mod common;

use common::scenario;
use registration_estimators::{BiasModel, JointSmoother, TimedPlot, TrueBiases};
use registration_frames::EnuFrame;
use registration_sensor::Radar;
use registration_sim::Scenario;
use registration_sim::asynchronous::run_plots;

/// Per run: each component's error (display units; s for the clock offsets),
/// z = (estimate − truth)/σ and bound (variance, display units²; [`JointSmoother::bound`]);
/// the mean NIS.
type Runs = (Vec<Vec<(f64, f64, f64)>>, Vec<f64>);

/// [`Runs`] of the smoother on `model`, with the clock offsets of radars 2.. estimated (prior
/// 1σ `clock_sigma_s`) if given.
fn z_scores(sc: &Scenario, model: &BiasModel, runs: usize, clock_sigma_s: Option<f64>) -> Runs {
    let radars: Vec<Radar> = sc.ships.iter().map(|s| s.radar.radar().unwrap()).collect();
    let truth: Vec<TrueBiases> = radars.iter().map(TrueBiases::of).collect();
    let mut true_state = model.true_state(&truth);
    let clocks: Vec<f64> = sc.timings().iter().map(|t| t.clock_offset_s).collect();
    if clock_sigma_s.is_some() {
        true_state.extend(clocks[1..].iter().map(|c| c - clocks[0]));
    }
    let centre = EnuFrame::at(sc.fusion_centre().unwrap());
    // White-noise acceleration equivalent to σ_a drawn per step T: q = σ_a² T per axis.
    let step = sc.period_s;
    let q = sc.all_targets()[0].process_noise_mps2.map(|s| s * s * step);
    let mut z = Vec::new();
    let mut nis = Vec::new();
    for run in 0..runs {
        let plots = run_plots(sc, run, &centre).unwrap();
        let timed: Vec<TimedPlot<'_>> = plots
            .iter()
            .map(|p| p.timed(radars[p.radar].noise))
            .collect();
        let mut est = JointSmoother::new(model, &sc.estimator.prior(), radars.len(), centre);
        est.settings.process_noise = q;
        est.settings.clock_offsets = clock_sigma_s;
        let sol = est.estimate(&timed).unwrap();
        let targets = plots.iter().map(|p| p.truth).collect();
        let bound = est.bound(&timed, &true_state, targets).unwrap();
        z.push(
            true_state
                .iter()
                .enumerate()
                .map(|(k, t)| {
                    let e = sol.state[k] - t;
                    let shown = match model.components().get(k) {
                        Some(c) => c.unit().display(e),
                        None => e,
                    };
                    let b = match model.components().get(k) {
                        Some(c) => c.unit().display(bound[(k, k)].sqrt()).powi(2),
                        None => bound[(k, k)],
                    };
                    (shown, e / sol.covariance[(k, k)].sqrt(), b)
                })
                .collect(),
        );
        nis.push(sol.mean_nis);
    }
    (z, nis)
}

/// Issue 12's criteria on the model's components: at least 97% of the estimates within 3σ, the
/// mean z² in [0.5, 2]; the mean NIS about 3. Returns the runs.
fn assert_consistent(name: &str, sc: &Scenario, clock_sigma_s: Option<f64>) -> Runs {
    let model = BiasModel::merged_for(sc.ships.len());
    let (z, nis) = z_scores(sc, &model, 20, clock_sigma_s);
    let all: Vec<f64> = z
        .iter()
        .flat_map(|r| &r[..model.len()])
        .map(|v| v.1 * v.1)
        .collect();
    let within = all.iter().filter(|v| **v <= 9.0).count() as f64 / all.len() as f64;
    let mean_z2 = all.iter().sum::<f64>() / all.len() as f64;
    let mean_nis = nis.iter().sum::<f64>() / nis.len() as f64;
    let per: Vec<f64> = (0..z[0].len())
        .map(|k| z.iter().map(|r| r[k].1 * r[k].1).sum::<f64>() / z.len() as f64)
        .collect();
    let rmse: Vec<f64> = (0..z[0].len())
        .map(|k| (z.iter().map(|r| r[k].0 * r[k].0).sum::<f64>() / z.len() as f64).sqrt())
        .collect();
    // RMSE against the root mean bound, per component.
    let efficiency: Vec<f64> = (0..z[0].len())
        .map(|k| rmse[k] / (z.iter().map(|r| r[k].2).sum::<f64>() / z.len() as f64).sqrt())
        .collect();
    let mean_ratio2 =
        efficiency[..model.len()].iter().map(|e| e * e).sum::<f64>() / model.len() as f64;
    // Per run, the smoother's own σ against its bound (σ = error / z): the bound varies up to
    // tenfold from run to run with the targets' random trajectories, which makes the RMSE over
    // 20 runs a noisy judge; the σ are compared run by run.
    let sigma_ratios: Vec<f64> = z
        .iter()
        .flat_map(|r| &r[..model.len()])
        .filter(|v| v.1 != 0.0)
        .map(|v| (v.0 / v.1).abs() / v.2.sqrt())
        .collect();
    let mean_sigma_ratio = sigma_ratios.iter().sum::<f64>() / sigma_ratios.len() as f64;
    eprintln!(
        "{name}: within 3σ {within:.3}, mean z² {mean_z2:.3}, NIS {mean_nis:.3}, per component {per:.2?}, RMSE {rmse:.3?}, RMSE/√bound {efficiency:.2?}, σ/√bound per run: mean {mean_sigma_ratio:.3}"
    );
    assert!(
        (0.9..=1.1).contains(&mean_sigma_ratio),
        "{name}: mean σ/√bound {mean_sigma_ratio}"
    );
    // The MAP estimate at its bound: the mean of RMSE²/bound over the components in the same
    // band as the mean z².
    assert!(
        (0.5..=2.0).contains(&mean_ratio2),
        "{name}: mean RMSE²/bound {mean_ratio2}"
    );
    assert!(within >= 0.97, "{name}: only {within} within 3σ");
    assert!((0.5..=2.0).contains(&mean_z2), "{name}: mean z² {mean_z2}");
    assert!(
        (2.7..=3.3).contains(&mean_nis),
        "{name}: mean NIS {mean_nis}"
    );
    (z, nis)
}

#[test]
fn the_smoother_is_consistent_on_two_asynchronous_radars() {
    let name = "async-two-ships.toml";
    assert_consistent(name, &scenario(name), None);
}

#[test]
fn the_smoother_is_consistent_with_missed_plots_and_three_targets() {
    let name = "async-three-targets.toml";
    assert_consistent(name, &scenario(name), None);
}

/// Radar 2's clock 0.8 s ahead on async-three-targets (issue 12): its offset estimated within
/// 3σ in at least 19 of 20 runs, the other biases as consistent as without an offset. (With the
/// one straight track of async-two-ships the offset is not separable from radar 2's offsets:
/// `registration-estimators`' `tests/joint.rs`.)
#[test]
fn a_clock_offset_is_estimated_with_the_biases() {
    let mut sc = scenario("async-three-targets.toml");
    sc.ships[1].radar.clock_offset_s = Some(0.8);
    let (z, _) = assert_consistent(
        "async-three-targets.toml, radar 2 at +0.8 s",
        &sc,
        Some(5.0),
    );
    let clock: Vec<(f64, f64, f64)> = z.iter().map(|r| *r.last().unwrap()).collect();
    let within = clock.iter().filter(|(_, z, _)| z.abs() <= 3.0).count();
    let rmse = (clock.iter().map(|(e, _, _)| e * e).sum::<f64>() / 20.0).sqrt();
    let bound = (clock.iter().map(|(_, _, b)| b).sum::<f64>() / 20.0).sqrt();
    eprintln!("time_offset_2_s: {within} of 20 within 3σ, RMSE {rmse:.4} s, √bound {bound:.4} s");
    assert!(
        within >= 19,
        "time_offset_2_s within 3σ in only {within} of 20 runs"
    );
}
