//! One run of a comparison: its recording, the bound at each checkpoint, and every contender's
//! estimates against the truth.

use super::{Approach, Contender, RunSums, Sums};
use crate::{ScanRecord, SimError, Study};
use registration_estimators::{
    BatchEstimator, BiasFilter, BiasModel, Component, ComponentKind, Epoch, EpochSlice, Estimator,
    FilterError, FisherInformation, MaximumLikelihood, RecursiveEstimator, UnscentedFilter,
    WarmStart, biases_of,
};
use registration_frames::EnuFrame;
use registration_sensor::{merged_equivalent, rectify};
use std::time::Instant;

/// The merged-model view of an estimate: per merged component, its value (m, 1, rad) and true
/// value, if the contender's model gives it.
fn merged_view(
    model: &BiasModel,
    state: &[f64],
    own_truth: &[f64],
    merged: &[Component],
    merged_truth: &[f64],
    radars: usize,
) -> Vec<Option<(f64, f64)>> {
    let physical = biases_of(model.components(), state, radars).ok();
    merged
        .iter()
        .zip(merged_truth)
        .map(|(c, t)| {
            if let Some(i) = model.position(*c) {
                return Some((state[i], own_truth[i]));
            }
            let has = |k| model.position(Component::new(k, c.radar)).is_some();
            let separate = has(ComponentKind::Azimuth)
                && has(ComponentKind::Yaw)
                && has(ComponentKind::Pitch)
                && has(ComponentKind::Roll);
            let b = physical.as_ref()?.get(c.radar)?;
            if !separate {
                return None;
            }
            let m = merged_equivalent(b.offset.azimuth_rad(), &b.attitude);
            let v = match c.kind {
                ComponentKind::AzimuthMinusYaw => m.azimuth_minus_yaw_rad,
                ComponentKind::Pitch => m.pitch_rad,
                ComponentKind::Roll => m.roll_rad,
                _ => return None,
            };
            Some((v, *t))
        })
        .collect()
}

pub(super) fn one_run(
    study: &Study,
    contenders: &[Contender],
    merged: &BiasModel,
    checkpoints: &[usize],
    run: usize,
) -> Result<RunSums, SimError> {
    let sc = study.scenario();
    let radars = study.radars().len();
    let records = study.recording(run)?;
    let sites: Vec<Vec<EnuFrame>> = records.iter().map(|r| r.sites()).collect();
    let ferr = |source| filter_error(run, sc.scans, source);
    let sightings: Vec<Vec<crate::Sightings<'_>>> = records
        .iter()
        .zip(&sites)
        .map(|(r, s)| {
            (0..r.measurements.len())
                .map(|t| r.sightings(t, s, study.radars()))
                .collect()
        })
        .collect();
    let mut epochs = Vec::new();
    let mut upto = Vec::with_capacity(records.len());
    let mut targets = Vec::new();
    for ((r, per_track), site) in records.iter().zip(&sightings).zip(&sites) {
        for (t, s) in per_track.iter().enumerate() {
            if s.len() >= 2 {
                epochs.push(Epoch {
                    track: t as u32,
                    time_s: r.scan as f64 * sc.period_s,
                    sightings: s,
                });
                targets.push(site[0].point(r.target_enu_m[t][0]).to_ecef());
            }
        }
        upto.push(epochs.len());
    }
    // The bound, checkpoint by checkpoint.
    let merged_truth = merged.true_state(study.truth());
    let prior = sc.estimator.prior();
    let n = merged.len();
    let mut fisher = FisherInformation::new(merged, radars).map_err(ferr)?;
    let mut crlb = Vec::with_capacity(checkpoints.len());
    let mut bayes = Vec::with_capacity(checkpoints.len());
    let mut done = 0;
    for &k in checkpoints {
        while done < upto[k] {
            fisher
                .add(&epochs[done], &merged_truth, &targets[done])
                .map_err(ferr)?;
            done += 1;
        }
        crlb.push(
            fisher
                .crlb()
                .map_or(vec![f64::NAN; n], |c| (0..n).map(|i| c[(i, i)]).collect()),
        );
        let b = fisher.bayesian_bound(&prior).map_err(ferr)?;
        bayes.push((0..n).map(|i| b[(i, i)]).collect());
    }
    let mut out = Vec::with_capacity(contenders.len());
    let fin = checkpoints.len().saturating_sub(1);
    for c in contenders {
        let mut sums = contender_run(
            study,
            c,
            merged,
            &merged_truth,
            checkpoints,
            &epochs,
            &upto,
            &records,
            run,
        )?;
        if let Some(bound) = crlb.get(fin) {
            for (k, &b) in bound.iter().enumerate() {
                if sums.count[fin][k] == 1 && b.is_finite() && b > 0.0 {
                    let e2 = sums.sq[fin][k];
                    sums.efficiency[k].push(e2, b);
                }
            }
        }
        out.push(sums);
    }
    // A CRLB still singular at a checkpoint is NaN there, and so is its mean over runs.
    Ok(RunSums {
        contenders: out,
        crlb,
        bayes,
    })
}

#[allow(clippy::too_many_arguments)]
fn contender_run(
    study: &Study,
    c: &Contender,
    merged: &BiasModel,
    merged_truth: &[f64],
    checkpoints: &[usize],
    epochs: &[Epoch<'_>],
    upto: &[usize],
    records: &[ScanRecord],
    run: usize,
) -> Result<Sums, SimError> {
    let sc = study.scenario();
    let radars = study.radars().len();
    let prior = sc.estimator.prior();
    let own_truth = c.model.true_state(study.truth());
    let mut sums = Sums::new(checkpoints.len(), merged.len());
    let mut record = |i: usize, e: &dyn Estimator| {
        let view = merged_view(
            &c.model,
            e.state(),
            &own_truth,
            merged.components(),
            merged_truth,
            radars,
        );
        for (k, v) in view.iter().enumerate() {
            if let Some((x, t)) = v {
                sums.sq[i][k] += (x - t).powi(2);
                sums.count[i][k] += 1;
            }
        }
        let nees = e.nees(study.truth());
        if nees.is_finite() {
            sums.nees[i] += nees;
            sums.nees_runs[i] += 1;
        }
    };
    let mut last: Option<Vec<f64>> = None;
    let start = Instant::now();
    let mut seconds = 0.0;
    match &c.approach {
        Approach::Kalman(_) | Approach::Unscented(_) => {
            let mut f: Box<dyn RecursiveEstimator> = match &c.approach {
                Approach::Kalman(l) => Box::new(
                    BiasFilter::new(&c.model, &prior, l.clone(), radars)
                        .map_err(|e| filter_error(run, 0, e))?,
                ),
                Approach::Unscented(o) => Box::new(
                    UnscentedFilter::new(&c.model, &prior, *o, radars)
                        .map_err(|e| filter_error(run, 0, e))?,
                ),
                _ => unreachable!("matched above"),
            };
            let mut done = 0;
            for (i, &k) in checkpoints.iter().enumerate() {
                while done < upto[k] {
                    f.update(&epochs[done])
                        .map_err(|e| filter_error(run, records[k].scan, e))?;
                    done += 1;
                }
                record(i, f.as_ref());
            }
            seconds = start.elapsed().as_secs_f64();
            last = Some(f.state().to_vec());
        }
        Approach::KalmanIterated | Approach::Likelihood { .. } => {
            let mut warm = WarmStart::default();
            for (i, &k) in checkpoints.iter().enumerate() {
                let prefix = &epochs[..upto[k]];
                let mut src = EpochSlice(prefix);
                let t0 = Instant::now();
                let result = match &c.approach {
                    Approach::KalmanIterated => {
                        c.batch(&prior, radars).estimate(&mut src, &mut |_| {})
                    }
                    Approach::Likelihood { map } => {
                        let m = if *map {
                            MaximumLikelihood::map(&c.model, &prior, radars)
                        } else {
                            MaximumLikelihood::ml(&c.model, radars)
                        };
                        // From the previous checkpoint's solution, else from the Kalman start.
                        let r = m.estimate_from(&mut src, &warm, &mut |_| {}).or_else(|_| {
                            m.estimate_from(&mut src, &WarmStart::default(), &mut |_| {})
                        });
                        r.map(|(s, w)| {
                            warm = w;
                            s
                        })
                    }
                    _ => unreachable!("matched above"),
                };
                if i + 1 == checkpoints.len() {
                    seconds = t0.elapsed().as_secs_f64();
                }
                if let Ok(s) = result {
                    record(i, &s);
                    if i + 1 == checkpoints.len() {
                        last = Some(s.state.clone());
                    }
                }
            }
        }
    }
    sums.seconds = seconds;
    // Radar 1's plots of every scan, rectified with the final estimate on the exact model.
    if let Some(state) = last
        && let Ok(b) = biases_of(c.model.components(), &state, radars)
    {
        let mut s = [0.0; 3];
        let mut k = 0;
        for rec in records {
            for (t, row) in rec.measurements.iter().enumerate() {
                if let Some(Some(m)) = row.first() {
                    let x = rectify(m, &b[0].offset, &b[0].attitude) - rec.target_enu_m[t][0];
                    for (a, v) in s.iter_mut().zip(x.iter()) {
                        *a += v * v;
                    }
                    k += 1;
                }
            }
        }
        if k > 0 {
            sums.rectified = s.map(|v| v / k as f64);
            sums.rectified_runs = 1;
        }
    }
    Ok(sums)
}

fn filter_error(run: usize, scan: usize, source: FilterError) -> SimError {
    SimError::Filter { run, scan, source }
}
