//! The joint target-and-bias filter on asynchronous plots: the paper's two ships and target,
//! radar 1 every 4 s from 0 s, radar 2 every 6 s from 1.7 s (the plots are never simultaneous).

mod common;

use nalgebra::Vector3;
use rand::SeedableRng;
use registration_estimators::{
    BiasModel, JointFilter, JointForm, JointSettings, PriorSigmas, RadarObservation, TimedPlot,
    TrueBiases,
};
use registration_frames::{EnuFrame, Geodetic};
use registration_sensor::{Measurement, MeasurementNoise, Radar};

struct Plot {
    radar: usize,
    time_s: f64,
    site: EnuFrame,
    measurement: Measurement,
}

/// Both radars' plots over `span_s` in time order, each at its own time; ships at 10 m/s, the
/// target from (60, 30, 5) km at (−170, 30, 1) m/s in ship 1's initial frame.
fn asynchronous(radars: &[Radar; 2], span_s: f64, seed: u64) -> (EnuFrame, Vec<Plot>) {
    let starts = [
        EnuFrame::at(Geodetic::from_degrees(40.0, 116.0, 10.0).unwrap()),
        EnuFrame::at(Geodetic::from_degrees(40.75, 115.34, 10.0).unwrap()),
    ];
    let timing = [(4.0, 0.0), (6.0, 1.7)];
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed);
    let mut plots = Vec::new();
    for (i, (period, first)) in timing.iter().enumerate() {
        let mut t = *first;
        while t <= span_s {
            let site = EnuFrame::at(
                starts[i]
                    .point(Vector3::new(10.0 * t, 10.0 * t, 0.0))
                    .to_geodetic()
                    .unwrap(),
            );
            let target = starts[0].point(Vector3::new(60e3 - 170.0 * t, 30e3 + 30.0 * t, 5e3 + t));
            let x = target.in_frame(&site).xyz();
            plots.push(Plot {
                radar: i,
                time_s: t,
                site,
                measurement: radars[i].measure(&x, &mut rng).unwrap(),
            });
            t += period;
        }
    }
    plots.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
    (starts[0], plots)
}

/// A plot as the joint filter takes it (one track).
fn timed<'a>(p: &'a Plot, radars: &[Radar; 2]) -> TimedPlot<'a> {
    TimedPlot {
        radar: p.radar,
        time_s: p.time_s,
        track: 0,
        observation: RadarObservation {
            measurement: p.measurement,
            site: &p.site,
            noise: radars[p.radar].noise,
        },
        // Both ships at (10, 10, 0) m/s in their initial frames (about their frames at t).
        site_velocity_mps: Vector3::new(10.0, 10.0, 0.0),
    }
}

/// The joint filter over every plot, twice: the second pass linearised in the biases at the
/// first pass's estimate ([`JointFilter::linearised_at`]). Returns it and the true state.
fn two_passes(model: &BiasModel, radars: &[Radar; 2], seed: u64) -> (JointFilter, Vec<f64>) {
    let first = one_pass(model, radars, seed, None);
    let at = first.0.bias_state().to_vec();
    one_pass(model, radars, seed, Some(&at))
}

fn one_pass(
    model: &BiasModel,
    radars: &[Radar; 2],
    seed: u64,
    at: Option<&[f64]>,
) -> (JointFilter, Vec<f64>) {
    let (centre, plots) = asynchronous(radars, 1000.0, seed);
    let settings = JointSettings {
        process_noise: [0.01, 0.01, 0.001],
        ..JointSettings::default()
    };
    let mut f = JointFilter::new(model, 2, &PriorSigmas::default(), centre, settings).unwrap();
    if let Some(at) = at {
        f = f.linearised_at(at).unwrap();
    }
    for p in &plots {
        f.update(&timed(p, radars)).unwrap();
    }
    let truth: Vec<TrueBiases> = radars.iter().map(TrueBiases::of).collect();
    (f, model.true_state(&truth))
}

fn paper_radars(angle_noise_deg: f64) -> [Radar; 2] {
    let (o, a) = common::paper_biases();
    let noise = MeasurementNoise::from_degrees(50.0, angle_noise_deg, angle_noise_deg).unwrap();
    [0, 1].map(|i| Radar {
        offset: o[i],
        attitude: a[i],
        noise,
    })
}

/// The paper's offsets (300 m, 0.01, 2°, 2°), level platforms.
fn offset_radars(angle_noise_deg: f64) -> [Radar; 2] {
    let mut radars = paper_radars(angle_noise_deg);
    for r in radars.iter_mut() {
        r.attitude = Default::default();
    }
    radars
}

/// OBEM on offset biases, 20 seeds at each angle noise: at least 95% of the estimates within
/// 3σ, the mean z² within [0.5, 2] (issue 12's criteria), the mean NIS about 3.
#[test]
fn two_passes_are_consistent_on_asynchronous_plots() {
    let model = BiasModel::obem();
    for angle_noise_deg in [0.5, 0.05, 0.005] {
        let radars = offset_radars(angle_noise_deg);
        let mut z2 = Vec::new();
        let mut nis = Vec::new();
        for seed in 1..=20 {
            let (f, truth) = two_passes(&model, &radars, seed);
            let p = f.bias_covariance();
            for (i, t) in truth.iter().enumerate() {
                let z = (f.bias_state()[i] - t) / p[(i, i)].sqrt();
                z2.push(z * z);
            }
            nis.push(f.mean_nis());
            // 251 plots of radar 1, 167 of radar 2; the first starts the track.
            assert_eq!(f.updates(), 251 + 167 - 1);
        }
        assert_consistent(&format!("σ {angle_noise_deg}°"), &z2, &nis);
    }
}

/// At least 95% of the z² within 9 (3σ), their mean within [0.5, 2] (issue 12's criteria), the
/// mean NIS within [2.7, 3.3] (3 per plot); prints them, labelled `what`.
fn assert_consistent(what: &str, z2: &[f64], nis: &[f64]) {
    let within = z2.iter().filter(|z| **z <= 9.0).count() as f64 / z2.len() as f64;
    let mean_z2 = z2.iter().sum::<f64>() / z2.len() as f64;
    let mean_nis = nis.iter().sum::<f64>() / nis.len() as f64;
    eprintln!("{what}: within 3σ {within:.3}, mean z² {mean_z2:.3}, NIS {mean_nis:.3}");
    assert!(within >= 0.95, "{what}: only {within} within 3σ");
    assert!((0.5..=2.0).contains(&mean_z2), "{what}: mean z² {mean_z2}");
    assert!(
        (2.7..=3.3).contains(&mean_nis),
        "{what}: mean NIS {mean_nis}"
    );
}

/// The target's track: after the recording its position is within 3σ of the truth.
#[test]
fn the_track_follows_the_target() {
    let radars = offset_radars(0.05);
    let (f, _) = two_passes(&BiasModel::obem(), &radars, 3);
    let (p, v, cov) = f.track(0).unwrap();
    // The last plot is radar 1's at 1000 s.
    let t = 1000.0;
    let truth = Vector3::new(60e3 - 170.0 * t, 30e3 + 30.0 * t, 5e3 + t);
    for a in 0..3 {
        let z = (p[a] - truth[a]) / cov[(a, a)].sqrt();
        assert!(z.abs() < 3.0, "axis {a}: z {z}");
    }
    assert!(
        (v - Vector3::new(-170.0, 30.0, 1.0)).norm() < 5.0,
        "velocity {v}"
    );
}

#[test]
fn plots_out_of_order_are_refused() {
    let radars = paper_radars(0.5);
    let (centre, plots) = asynchronous(&radars, 20.0, 1);
    let mut f = JointFilter::new(
        &BiasModel::obem(),
        2,
        &PriorSigmas::default(),
        centre,
        JointSettings::default(),
    )
    .unwrap();
    f.update(&timed(&plots[1], &radars)).unwrap();
    let e = f.update(&timed(&plots[0], &radars)).unwrap_err();
    assert!(e.to_string().contains("time order"), "{e}");
}

/// The true target (position and velocity, centre ENU) at each plot.
fn true_targets(plots: &[Plot]) -> Vec<nalgebra::Vector6<f64>> {
    plots
        .iter()
        .map(|p| {
            let t = p.time_s;
            nalgebra::Vector6::new(
                60e3 - 170.0 * t,
                30e3 + 30.0 * t,
                5e3 + t,
                -170.0,
                30.0,
                1.0,
            )
        })
        .collect()
}

/// Radar 2's clock offset's σ from the filter linearised at the truth (biases, targets,
/// offset 0): with the biases known (a tight prior) against estimated with them.
fn clock_sigma(radars: &[Radar; 2], prior: &PriorSigmas) -> f64 {
    let model = BiasModel::obem();
    let (centre, plots) = asynchronous(radars, 1000.0, 1);
    let settings = JointSettings {
        process_noise: [0.01, 0.01, 0.001],
        clock_offsets: Some(5.0),
        ..JointSettings::default()
    };
    let truth: Vec<TrueBiases> = radars.iter().map(TrueBiases::of).collect();
    let mut at = model.true_state(&truth);
    at.push(0.0);
    let mut f = JointFilter::new(&model, 2, prior, centre, settings)
        .unwrap()
        .linearised_at(&at)
        .unwrap();
    for (p, u) in plots.iter().zip(true_targets(&plots)) {
        f.update_along(&timed(p, radars), &u).unwrap();
    }
    let n = model.len();
    f.bias_covariance()[(n, n)].sqrt()
}

/// On one straight track at constant velocity, a clock offset of radar 2 moves its view of the
/// target by the constant `−vδ`, which radar 2's offsets nearly absorb: the offset's σ with the
/// biases estimated is many times its σ with them known (issue 12: the report must say when a
/// time offset cannot be told apart from other biases). Several targets on other courses
/// separate it (`registration-sim`'s `tests/asynchronous.rs`).
#[test]
fn one_straight_track_barely_separates_a_clock_offset_from_the_offsets() {
    let mut radars = offset_radars(0.05);
    for r in radars.iter_mut() {
        r.offset = Default::default();
    }
    let known = PriorSigmas {
        range_m: 1e-3,
        range_gain: 1e-9,
        angle_rad: 1e-9,
    };
    let with_known = clock_sigma(&radars, &known);
    let with_free = clock_sigma(&radars, &PriorSigmas::default());
    eprintln!(
        "clock offset σ: {with_known:.4} s with the biases known, {with_free:.4} s estimated with them"
    );
    // One radar-2 plot alone gives about 0.4 s (60 m over 170 m/s); 167 of them about 0.03 s.
    assert!(with_known < 0.05, "{with_known}");
    assert!(
        with_free > 20.0 * with_known,
        "{with_free} against {with_known}"
    );
}

#[test]
fn bad_settings_are_refused() {
    let centre = EnuFrame::at(Geodetic::from_degrees(40.0, 116.0, 10.0).unwrap());
    for (settings, expected) in [
        (
            JointSettings {
                clock_offsets: Some(0.0),
                ..JointSettings::default()
            },
            "clock offsets' prior σ",
        ),
        (
            JointSettings {
                velocity_sigma_mps: f64::NAN,
                ..JointSettings::default()
            },
            "velocity σ",
        ),
        (
            JointSettings {
                iterations: 0,
                ..JointSettings::default()
            },
            "iteration",
        ),
    ] {
        let e = JointFilter::new(
            &BiasModel::obem(),
            2,
            &PriorSigmas::default(),
            centre,
            settings,
        )
        .unwrap_err();
        assert!(e.to_string().contains(expected), "{e}");
    }
}

/// One pass of the joint filter in `form` over the plots of `seed`, the track split in two at
/// `split_s` if given (track 0 ended there, the rest as track 1).
fn unscented_pass(
    form: JointForm,
    radars: &[Radar; 2],
    seed: u64,
    split_s: Option<f64>,
) -> (JointFilter, Vec<f64>) {
    let model = BiasModel::obem();
    let (centre, plots) = asynchronous(radars, 1000.0, seed);
    let settings = JointSettings {
        process_noise: [0.01, 0.01, 0.001],
        form,
        ..JointSettings::default()
    };
    let mut f = JointFilter::new(&model, 2, &PriorSigmas::default(), centre, settings).unwrap();
    let mut ended = false;
    for p in &plots {
        let mut t = timed(p, radars);
        if let Some(s) = split_s
            && p.time_s > s
        {
            if !ended {
                assert!(f.end_track(0).unwrap());
                assert_eq!(f.tracks_in_progress(), 0);
                ended = true;
            }
            t.track = 1;
        }
        f.update(&t).unwrap();
    }
    let truth: Vec<TrueBiases> = radars.iter().map(TrueBiases::of).collect();
    (f, model.true_state(&truth))
}

/// The unscented forms of the joint filter (one pass, OBEM on offset biases, 20 seeds): at least
/// 95% of the estimates within 3σ and the mean z² within [0.5, 2] at 0.5° and 0.05° plots; the
/// square-root form gives the covariance form's estimate (the same transform, carried as a
/// factor), also through a track's end and a new track's start.
#[test]
fn the_unscented_forms_are_consistent_on_asynchronous_plots() {
    for angle_noise_deg in [0.5, 0.05] {
        let radars = offset_radars(angle_noise_deg);
        let mut z2 = Vec::new();
        let mut nis = Vec::new();
        let mut worst = 0.0f64;
        for seed in 1..=20 {
            let split = (seed % 2 == 0).then_some(500.0);
            let (f, truth) = unscented_pass(JointForm::Unscented, &radars, seed, split);
            let (g, _) = unscented_pass(JointForm::SquareRootUnscented, &radars, seed, split);
            let (p, q) = (f.bias_covariance(), g.bias_covariance());
            for (i, t) in truth.iter().enumerate() {
                let sd = p[(i, i)].sqrt();
                let z = (f.bias_state()[i] - t) / sd;
                z2.push(z * z);
                worst = worst
                    .max(((f.bias_state()[i] - g.bias_state()[i]) / sd).abs())
                    .max((q[(i, i)].sqrt() / sd - 1.0).abs());
            }
            nis.push(f.mean_nis());
            assert!((f.mean_nis() - g.mean_nis()).abs() < 1e-6 * f.mean_nis());
        }
        eprintln!(
            "UKF, σ {angle_noise_deg}°: square root against covariance form: largest difference {worst:.1e} σ"
        );
        assert_consistent(&format!("UKF, σ {angle_noise_deg}°"), &z2, &nis);
        assert!(worst < 1e-6, "square root against covariance: {worst}");
    }
}

#[test]
fn the_unscented_forms_take_no_linearisation_point() {
    let centre = EnuFrame::at(Geodetic::from_degrees(40.0, 116.0, 10.0).unwrap());
    let settings = JointSettings {
        form: JointForm::Unscented,
        ..JointSettings::default()
    };
    let f = JointFilter::new(
        &BiasModel::obem(),
        2,
        &PriorSigmas::default(),
        centre,
        settings,
    )
    .unwrap();
    let e = f.linearised_at(&[0.0; 8]).unwrap_err();
    assert!(e.to_string().contains("extended form"), "{e}");
}
