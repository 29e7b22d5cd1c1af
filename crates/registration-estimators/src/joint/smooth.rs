//! The targets' trajectories at fixed biases: a constant-velocity Kalman filter per track and
//! its Rauch–Tung–Striebel smoother, on the exact measurement model.

use super::{
    JointSmoother, TimedPlot, linearise_plot, plot_covariance, rectified_in_centre, to_centre,
};
use crate::exact::StateMap;
use crate::{FilterError, TrueBiases};
use nalgebra::{Matrix3, Matrix6, SMatrix, Vector3, Vector6};

/// What the filter kept of one plot for the smoother.
#[derive(Debug, Clone, Copy)]
struct Kept {
    /// Filtered state (position, velocity) and covariance after the plot.
    x: Vector6<f64>,
    p: Matrix6<f64>,
    /// The next plot of the same track.
    next: Option<Next>,
}

/// The next plot of a track, as the smoother needs it.
#[derive(Debug, Clone, Copy)]
struct Next {
    /// Its index.
    index: usize,
    /// The state and covariance predicted to it.
    x: Vector6<f64>,
    p: Matrix6<f64>,
    /// The transition to it.
    f: Matrix6<f64>,
}

/// The constant-velocity transition over `dt` and its white-noise-acceleration covariance.
fn transition(dt: f64, q: &[f64; 3]) -> (Matrix6<f64>, Matrix6<f64>) {
    let mut f = Matrix6::identity();
    let mut qm = Matrix6::zeros();
    for a in 0..3 {
        f[(a, a + 3)] = dt;
        qm[(a, a)] = q[a] * dt.powi(3) / 3.0;
        qm[(a, a + 3)] = q[a] * dt * dt / 2.0;
        qm[(a + 3, a)] = q[a] * dt * dt / 2.0;
        qm[(a + 3, a + 3)] = q[a] * dt;
    }
    (f, qm)
}

/// What [`smoothed_targets`] found.
#[derive(Debug, Clone)]
pub(super) struct Smoothed {
    /// Every plot's smoothed target position and velocity.
    pub(super) targets: Vec<Vector6<f64>>,
    /// Σ NIS of the per-track filters' updates (every plot but each track's first).
    pub(super) misfit: f64,
    /// Those updates.
    pub(super) updates: usize,
}

/// Every plot's target position and velocity (centre ENU, m and m/s, at the plot's stamped
/// time), smoothed over its
/// track at the biases `biases` (the estimator `est`'s centre, settings and model) and the clocks' offsets `clock` (s, per radar; the joint
/// filter's model of a clock offset, see [`super`]): each update linearised at `along[i]` if given (e.g. the previous smoothing), else
/// iterated at the running estimate ([`super::JointSettings::iterations`]). Plots must be in time
/// order per track.
pub(super) fn smoothed_targets(
    est: &JointSmoother,
    plots: &[TimedPlot<'_>],
    biases: &[TrueBiases],
    clock: &[f64],
    along: Option<&[Vector6<f64>]>,
    map: &StateMap,
) -> Result<Smoothed, FilterError> {
    let (centre, settings, states) = (&est.centre, &est.settings, est.model.len());
    let (mut misfit, mut updates) = (0.0, 0usize);
    let mut kept: Vec<Kept> = Vec::with_capacity(plots.len());
    // Per track: its id, its last plot's index and time.
    let mut last: Vec<(u32, usize, f64)> = Vec::new();
    for (i, plot) in plots.iter().enumerate() {
        let b = biases.get(plot.radar).copied().unwrap_or_default();
        let delta = clock.get(plot.radar).copied().unwrap_or(0.0);
        let site_velocity = to_centre(centre, plot.observation.site) * plot.site_velocity_mps;
        let Some(slot) = last.iter().position(|t| t.0 == plot.track) else {
            let (position, rot, jac) = rectified_in_centre(centre, plot, &b);
            let pp = plot_covariance(&(rot * jac.measurement), &plot.observation);
            // p = g(m; b) − v_s δ + δ v, the velocity v zero-mean.
            let mut p = Matrix6::zeros();
            let v = settings.velocity_sigma_mps.powi(2);
            p.fixed_view_mut::<3, 3>(0, 0)
                .copy_from(&(pp + Matrix3::identity() * (delta * delta * v)));
            for a in 0..3 {
                p[(a + 3, a + 3)] = v;
                p[(a, a + 3)] = delta * v;
                p[(a + 3, a)] = delta * v;
            }
            let mut x = Vector6::zeros();
            x.fixed_rows_mut::<3>(0)
                .copy_from(&(position - site_velocity * delta));
            kept.push(Kept { x, p, next: None });
            last.push((plot.track, i, plot.time_s));
            continue;
        };
        let (_, j, t0) = last[slot];
        let dt = plot.time_s - t0;
        if dt < 0.0 {
            return Err(FilterError::InvalidObservation(format!(
                "track {}: plot at {} s before its last at {} s; plots must be in time order",
                plot.track, plot.time_s, t0
            )));
        }
        let (f, q) = transition(dt, &settings.process_noise);
        let prior = f * kept[j].x;
        let pp = f * kept[j].p * f.transpose() + q;
        kept[j].next = Some(Next {
            index: i,
            x: prior,
            p: pp,
            f,
        });
        let fixed = along.and_then(|a| a.get(i));
        let iterations = if fixed.is_some() {
            1
        } else {
            settings.iterations
        };
        let mut x = prior;
        let mut gain = SMatrix::<f64, 6, 3>::zeros();
        let mut h = SMatrix::<f64, 3, 6>::zeros();
        let mut nis = 0.0;
        for _ in 0..iterations {
            // The point: the fixed one, or the iterate.
            let point = fixed.copied().unwrap_or(x);
            let relative = point.fixed_rows::<3>(3) - site_velocity;
            let u = point.fixed_rows::<3>(0) - relative * delta;
            let t = linearise_plot(centre, plot, biases, &u, map, states)?;
            h.fixed_view_mut::<3, 3>(0, 0).copy_from(&t.f);
            h.fixed_view_mut::<3, 3>(0, 3)
                .copy_from(&(t.f.fixed_view::<3, 3>(0, 0) * -delta));
            let r = Vector3::new(t.r[0], t.r[1], t.r[2]);
            let y = r - h * (prior - point);
            let s = h * pp * h.transpose() + Matrix3::identity();
            let chol = s.cholesky().ok_or(FilterError::NotPositiveDefinite {
                which: "a track's innovation covariance",
                update: i + 1,
            })?;
            let s_inv = chol.inverse();
            nis = (y.transpose() * s_inv * y)[(0, 0)];
            gain = pp * h.transpose() * s_inv;
            let next = prior + gain * y;
            let moved = (next - x).fixed_rows::<3>(0).norm();
            x = next;
            if moved < 1e-6 {
                break;
            }
        }
        misfit += nis;
        updates += 1;
        let ikh = Matrix6::identity() - gain * h;
        let p = ikh * pp * ikh.transpose() + gain * gain.transpose();
        kept.push(Kept {
            x,
            p: (p + p.transpose()) * 0.5,
            next: None,
        });
        last[slot] = (plot.track, i, plot.time_s);
    }
    // Rauch–Tung–Striebel, backwards: each plot's smoothed state from its track's next one.
    let mut smoothed: Vec<Vector6<f64>> = kept.iter().map(|k| k.x).collect();
    for i in (0..kept.len()).rev() {
        if let Some(next) = kept[i].next {
            let c = kept[i].p
                * next.f.transpose()
                * next
                    .p
                    .try_inverse()
                    .ok_or(FilterError::NotPositiveDefinite {
                        which: "a track's predicted covariance",
                        update: next.index + 1,
                    })?;
            smoothed[i] = kept[i].x + c * (smoothed[next.index] - next.x);
        }
    }
    Ok(Smoothed {
        targets: smoothed,
        misfit,
        updates,
    })
}
