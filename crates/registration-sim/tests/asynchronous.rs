//! Batch MAP on asynchronous plots ([`JointSmoother`]) on the simulator's recordings with real
//! timing: `scenarios/async-two-ships.toml` (radar 1 every 4 s from 0 s, radar 2 every 6 s from
//! 1.7 s) and `scenarios/async-three-targets.toml` (also detection probability 0.7, three
//! targets), the merged model, 20 runs each; the targets manoeuvre (1 m/s² per axis, drawn per
//! 4 s step), which the smoother's process noise models.

mod common;

use common::scenario;
use registration_estimators::{BiasModel, JointSmoother, RadarObservation, TimedPlot, TrueBiases};
use registration_frames::EnuFrame;
use registration_sensor::Radar;
use registration_sim::{Scenario, record};

/// Per run: each component's error (display units) and z = (estimate − truth)/σ; the mean NIS.
type Runs = (Vec<Vec<(f64, f64)>>, Vec<f64>);

fn z_scores(sc: &Scenario, model: &BiasModel, runs: usize) -> Runs {
    let radars: Vec<Radar> = sc.ships.iter().map(|s| s.radar.radar().unwrap()).collect();
    let truth: Vec<TrueBiases> = radars.iter().map(TrueBiases::of).collect();
    let true_state = model.true_state(&truth);
    let centre = EnuFrame::at(sc.fusion_centre().unwrap());
    // White-noise acceleration equivalent to σ_a drawn per step T: q = σ_a² T per axis.
    let step = sc.period_s;
    let q = sc.all_targets()[0].process_noise_mps2.map(|s| s * s * step);
    let mut z = Vec::new();
    let mut nis = Vec::new();
    for run in 0..runs {
        let rec = record(sc, run).unwrap();
        let mut plots: Vec<_> = rec
            .plots
            .iter()
            .enumerate()
            .flat_map(|(i, p)| p.iter().map(move |p| (i, p, EnuFrame::at(p.site))))
            .collect();
        plots.sort_by(|a, b| a.1.time_s.total_cmp(&b.1.time_s));
        let timed: Vec<TimedPlot<'_>> = plots
            .iter()
            .map(|(i, p, site)| TimedPlot {
                radar: *i,
                time_s: p.time_s,
                track: p.track as u32,
                observation: RadarObservation {
                    measurement: p.measurement,
                    site,
                    noise: radars[*i].noise,
                },
            })
            .collect();
        let mut est = JointSmoother::new(model, &sc.estimator.prior(), radars.len(), centre);
        est.settings.process_noise = q;
        let sol = est.estimate(&timed).unwrap();
        z.push(
            true_state
                .iter()
                .enumerate()
                .map(|(k, t)| {
                    let e = sol.state[k] - t;
                    let unit = model.components()[k].unit();
                    (unit.display(e), e / sol.covariance[(k, k)].sqrt())
                })
                .collect(),
        );
        nis.push(sol.mean_nis);
    }
    (z, nis)
}

/// Issue 12's criteria: at least 97% of the estimates within 3σ, the mean z² in [0.5, 2]; the
/// mean NIS about 3.
fn assert_consistent(name: &str) {
    let sc = scenario(name);
    let model = BiasModel::merged_for(sc.ships.len());
    let (z, nis) = z_scores(&sc, &model, 20);
    let all: Vec<f64> = z.iter().flatten().map(|v| v.1 * v.1).collect();
    let within = all.iter().filter(|v| **v <= 9.0).count() as f64 / all.len() as f64;
    let mean_z2 = all.iter().sum::<f64>() / all.len() as f64;
    let mean_nis = nis.iter().sum::<f64>() / nis.len() as f64;
    let per: Vec<f64> = (0..model.len())
        .map(|k| z.iter().map(|r| r[k].1 * r[k].1).sum::<f64>() / z.len() as f64)
        .collect();
    let rmse: Vec<f64> = (0..model.len())
        .map(|k| (z.iter().map(|r| r[k].0 * r[k].0).sum::<f64>() / z.len() as f64).sqrt())
        .collect();
    eprintln!(
        "{name}: within 3σ {within:.3}, mean z² {mean_z2:.3}, NIS {mean_nis:.3}, per component {per:.2?}, RMSE {rmse:.3?}"
    );
    assert!(within >= 0.97, "{name}: only {within} within 3σ");
    assert!((0.5..=2.0).contains(&mean_z2), "{name}: mean z² {mean_z2}");
    assert!(
        (2.7..=3.3).contains(&mean_nis),
        "{name}: mean NIS {mean_nis}"
    );
}

#[test]
fn the_smoother_is_consistent_on_two_asynchronous_radars() {
    assert_consistent("async-two-ships.toml");
}

#[test]
fn the_smoother_is_consistent_with_missed_plots_and_three_targets() {
    assert_consistent("async-three-targets.toml");
}
