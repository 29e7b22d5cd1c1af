//! The joint target-and-bias filter: asynchronous plots, each at its own time.
//!
//! Radars do not scan together. Instead of pairing plots that are nearly simultaneous (and
//! leaving the target's motion between them out of every covariance), this filter carries the
//! targets in its state: each track's position and velocity in one fixed ENU frame (the fusion
//! centre's), next to the biases of the model,
//!
//! ```text
//! x = [b (n biases) | δ₂ … δ_R | p₁ v₁ | p₂ v₂ | …]   (m, 1, rad; s; m, m/s)
//! ```
//!
//! (the clock offsets `δ_k` of radars 2 to R only with [`JointSettings::clock_offsets`]; radar
//! 1's clock is the reference, the navigation's time),
//! with the cross-covariance between targets and biases kept. Every plot, in time order, is one
//! update with the exact measurement model of its radar at its own time (the sensor's forward
//! model `h`, eqs 1–8, at the radar's frame at that time; [`crate::exact`]):
//!
//! 1. **Prediction** of the plot's track from its last time `t₀` to the plot's `t`
//!    (`Δt = t − t₀ ≥ 0`): constant velocity, `p ← p + Δt v`, with white-noise acceleration of
//!    spectral density `q` per axis (`Q = q [Δt³/3, Δt²/2; Δt²/2, Δt]` per axis); the other tracks
//!    and the biases are constant, so only the track's rows and columns of `P` change.
//! 2. **Update**: the whitened residual `r = Σ^{-1/2}(m − h(x))` with the Jacobian
//!    `H = [E | F 0]` (biases; position; velocity), the iterated extended Kalman filter (Gauss–Newton
//!    on the posterior, relinearised at each iterate, at most [`JointSettings::iterations`] times,
//!    until no state moves by more than 10⁻³ of its σ), `P ← P − W Wᵀ` with `W = P Hᵀ L⁻ᵀ`
//!    (`S = L Lᵀ`). The NIS is the innovation's `rᵀS⁻¹r` at the prediction, `S = HPHᵀ + I`.
//! 3. **A new track** starts at its first plot: the position is the plot rectified with the
//!    current bias estimate, `p = g(m; b)` in the centre's frame, with the exact first-order
//!    covariance `P_pp = G_m Σ G_mᵀ + G_b P_bb G_bᵀ` and cross-covariances `P_p· = G_b P_b·`
//!    (the position depends on the biases it was rectified with); the velocity is zero with
//!    [`JointSettings::velocity_sigma_mps`] per axis, uncorrelated. This plot updates nothing
//!    else: its information is in the track's start.
//!
//! A track's six states leave the state after its last plot ([`JointFilter::end_track`]; in
//! covariance form deleting their rows and columns marginalises them exactly), so the state holds
//! the constants and the tracks in progress.
//!
//! **Forms** ([`JointForm`]): the update above is the extended one (the default); the unscented
//! forms take the transform over the plot's states instead, in covariance or square-root form
//! (module `unscented`).
//!
//! **Clock offsets.** Radar `k`'s clock runs `δ_k` ahead of true time (measured = true + bias:
//! its plot stamped `t` was made at `τ = t − δ_k`), and its site is looked up at `t`. The track
//! is carried at the stamped time `t`; the target and the site at `τ` are `p − vδ_k` and
//! `s(t) − v_s δ_k` to first order in `δ_k` (constant velocity over the offset; `v_s` the
//! site's velocity, [`TimedPlot::site_velocity_mps`]), so the plot is predicted at the target
//! `u = p − (v − v_s) δ_k` relative to the site at `t`, with Jacobians `F` in `p`, `−F δ_k` in
//! `v` and `−F (v − v_s)` in `δ_k`. A new track starts at `p = g(m; b) − v_s δ_k + δ_k v` (its
//! velocity `v` the new zero-mean state), which adds `δ_k² σ_v²` to `P_pp` and `δ_k σ_v²` to
//! `P_pv`. What separates `δ_k` from the other biases is the target's motion: a target flying
//! radially from radar `k` makes `δ_k` a range offset.

use crate::{RadarObservation, TrueBiases};
use nalgebra::{Matrix3, Vector3};
use registration_frames::EnuFrame;
use registration_sensor::{RectifyJacobian, rectify_with_jacobian};

mod batch;
mod extended;
mod filter;
mod smooth;
mod source;
mod unscented;

pub use batch::{JointSmoother, JointSolution, Progress};
pub use filter::JointFilter;
pub use smooth::TrackFits;
pub use source::{PlotSource, TrackSizes};

/// The rotation from the ENU frame `site` to the centre's.
fn to_centre(centre: &EnuFrame, site: &EnuFrame) -> Matrix3<f64> {
    centre
        .enu_to_ecef_rotation()
        .tr_mul(&site.enu_to_ecef_rotation())
}

/// `plot` rectified with its radar's biases `b`: the target in the centre's ENU frame, the
/// rotation from the radar's ENU frame at the plot's time to the centre's, and the
/// rectification's Jacobians (in the radar's frame).
fn rectified_in_centre(
    centre: &EnuFrame,
    plot: &TimedPlot<'_>,
    b: &TrueBiases,
) -> (Vector3<f64>, Matrix3<f64>, RectifyJacobian) {
    let o = &plot.observation;
    let jac = rectify_with_jacobian(&o.measurement, &b.offset, &b.attitude);
    let rot = to_centre(centre, o.site);
    let position = centre.point_from_ecef(&o.site.point(jac.x).to_ecef()).xyz();
    (position, rot, jac)
}

/// The covariance `G_m Σ G_mᵀ` of a rectified plot from its noise, `gm` its Jacobian in the
/// measurement (centre's frame).
fn plot_covariance(gm: &Matrix3<f64>, o: &RadarObservation<'_>) -> Matrix3<f64> {
    let sigma = [
        o.noise.range_m(),
        o.noise.azimuth_rad(),
        o.noise.elevation_rad(),
    ];
    let mut pp = Matrix3::zeros();
    for (c, s) in sigma.iter().enumerate() {
        let g = gm.column(c);
        pp += g * g.transpose() * (s * s);
    }
    pp
}

/// The settings of the joint filter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointSettings {
    /// A new track's velocity 1σ per axis, m/s (its velocity is unknown at its first plot).
    pub velocity_sigma_mps: f64,
    /// The targets' white-noise acceleration, spectral density per axis (east, north, up),
    /// m²/s³ (the variance of the velocity grows by `q Δt`).
    pub process_noise: [f64; 3],
    /// Most Gauss–Newton iterations of one update (1: the extended Kalman filter).
    pub iterations: usize,
    /// `Some(σ)`: estimate the clock offsets of radars 2 to R (s, radar 1 the reference) with
    /// this zero-mean prior 1σ (s); `None`: every clock keeps the navigation's time.
    pub clock_offsets: Option<f64>,
    /// The joint filter's update (the joint smoother's passes are linear and ignore it).
    pub form: JointForm,
    /// The smoother's lag in plots per track ([`JointSmoother`]; see `smooth`'s docs): each
    /// plot's target is smoothed with at least this many later plots of its track.
    pub smoothing_lag: usize,
}

impl Default for JointSettings {
    fn default() -> Self {
        Self {
            velocity_sigma_mps: 300.0,
            process_noise: [1.0, 1.0, 0.1],
            iterations: 5,
            clock_offsets: None,
            smoothing_lag: 32,
            form: JointForm::Extended,
        }
    }
}

/// How the joint filter updates with a plot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum JointForm {
    /// The iterated extended Kalman filter on the exact Jacobians (the module docs, 2).
    #[default]
    Extended,
    /// The unscented transform over the plot's states, covariance form (see `unscented`).
    Unscented,
    /// The same transform carrying the lower factor of the covariance (square root).
    SquareRootUnscented,
}

/// One plot for the joint filter: its radar, time and track.
#[derive(Debug, Clone, Copy)]
pub struct TimedPlot<'a> {
    /// The radar's index (0 for radar 1).
    pub radar: usize,
    /// The plot's time, seconds (the plots' common clock).
    pub time_s: f64,
    /// The target's track id.
    pub track: u32,
    /// The plot, its radar's frame at the plot's time and its noise.
    pub observation: RadarObservation<'a>,
    /// The radar's velocity in its ENU frame at the plot's time, m/s (used with clock offsets;
    /// zero if unknown).
    pub site_velocity_mps: Vector3<f64>,
}

/// What one plot did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointUpdate {
    /// Its normalised innovation squared (0 for a track's first plot).
    pub nis: f64,
    /// Measurement rows used: 3, or 0 for a track's first plot (it starts the track).
    pub rows: usize,
}
