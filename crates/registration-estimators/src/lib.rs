//! Bias estimators for multi-radar registration (Wang et al. 2013, sections 2.3–2.5).
//!
//! # The registration equation (eqs 14–18)
//!
//! Two radars on moving platforms measure the same target at the same time. With `X_is` the ECEF
//! position of radar `i`, `T_i` its ENU → ECEF rotation and `X_i` the Cartesian coordinates of its
//! raw measurement (see `registration-sensor`), the first-order model gives
//!
//! ```text
//! Z = X_2s − X_1s + T_2X_2 − T_1X_1
//!   = T_1A_1β_1 − T_2A_2β_2 + D_1a_1 − D_2a_2 + (T_1C_1w_1 − T_2C_2w_2),
//! R = T_1C_1Σ_1C_1ᵀT_1ᵀ + T_2C_2Σ_2C_2ᵀT_2ᵀ.
//! ```
//!
//! [`PairBlocks::new`] builds `Z`, `R` and the fourteen columns `[T_1A_1, −T_2A_2, D_1, −D_2]`
//! for one synchronous pair.
//!
//! # Any number of radars
//!
//! With `k ≥ 2` radars seeing one target at one epoch ([`Epoch`]: the target's track id and one
//! [`Sighting`] per radar), every radar is differenced against the first, which eliminates the
//! target position exactly; the reference's noise is shared by every difference, so `R` has
//! off-diagonal blocks ([`Observation`], module docs there). For two radars this is the paper's
//! `Z`, `H`, `R`. Observations of different tracks are independent epochs.
//!
//! # Components, defined once
//!
//! A component is a kind and a radar ([`Component`]). Each kind's key (`<kind>_<radar>_<unit>`,
//! radars numbered from 1), symbol, unit, Jacobian column, true value and correction are in one
//! table ([`KindSpec`]); a model's columns follow from the radars it names, and a model with two
//! components on one bias of one radar, or naming a radar the data lack, is refused.
//!
//! # Estimators
//!
//! [`Estimator`] is what every estimator reports (state, covariance, estimates with 1σ, NEES,
//! corrections); [`RecursiveEstimator`] is updated epoch by epoch ([`BiasFilter`], the Kalman
//! filter on any model with a run-time state size); [`BatchEstimator`] sees a whole recording
//! through an [`EpochSource`] that it may replay ([`KalmanBatch`]: one pass, or two with the
//! iterated linearisation).
//!
//! On the exact model (no first-order truncation; see each module):
//!
//! * [`MaximumLikelihood`]: batch maximum likelihood or MAP, each epoch's target position a
//!   nuisance eliminated by its Schur complement, Gauss–Newton on the profile likelihood; its
//!   covariance is the inverse Fisher information at the solution. MAP is the command line's
//!   default ([`Method`]).
//! * [`UnscentedFilter`]: the UKF and the square-root UKF with the measurement noise in the
//!   augmented state and the differences of the rectified plots observed as zero; with
//!   [`PlotModel::AttitudeConversion`] the ABCM-SRUKF baseline of Chen et al. (2012).
//! * [`FisherInformation`]: the Cramér–Rao bound of any model's components (targets as
//!   nuisance) and its Bayesian form with the prior.
//! * [`estimate_gated`]: any estimator with an outlier gate on each epoch's exact-model misfit
//!   ([`MisfitModel`], χ² with `3(k − 1)` degrees of freedom at the truth), robust to an outlier
//!   among the first updates (module docs in `gate.rs`).
//!
//! The merged model's angles are stated exactly: with pitch and roll, its `Δθ−Δφ`, pitch and roll
//! are the rotation vector of the platform's bias rotation ([`merged_chart`],
//! `registration_sensor::AttitudeBiases::merged`, whose docs say why this chart), and its truth
//! is the rotation-equivalent triple of `registration_sensor::merged_equivalent`
//! ([`BiasModel::true_state`]).
//!
//! # Bias models are layouts
//!
//! A model is a list of named [`Component`]s; each names the column it uses and how its true value
//! follows from the physical biases. For two radars:
//!
//! * **AAM** (14 states, eq 20): `[Δr1, k1, Δθ1, Δε1, Δr2, k2, Δθ2, Δε2, Δφ1, Δη1, Δψ1, Δφ2, Δη2, Δψ2]`;
//! * **OBEM** (8 states, eqs 46–49): `[Δr1, k1, Δθ1−Δφ1, Δε1, Δr2, k2, Δθ2−Δφ2, Δε2]`, `H = [T_1A_1, −T_2A_2]`;
//! * **merged** (12 states): OBEM plus the pitch and roll of both platforms;
//!
//! and any other model (roll only, offsets only, ...) is another list ([`BiasModel::custom`]).
//!
//! # The filter
//!
//! The biases are constant (`β(k+1) = β(k)`, eqs 20, 49): a linear Kalman filter with no
//! prediction step ([`KalmanFilter`], [`RegistrationFilter`]). The covariance update is the Joseph
//! form `P⁺ = (I−KH)P(I−KH)ᵀ + KRKᵀ`, valid for any gain and so insensitive to round-off in `K`
//! ([`CovarianceUpdate`] chooses how it is evaluated); it is symmetrised and checked positive
//! definite by a Cholesky factorisation after every update ([`FilterError::NotPositiveDefinite`]).
//! The paper gives no prior; [`PriorSigmas::default`] is this project's (1σ 500 m, 0.02, 3°).
//!
//! # Observability (Proposition 1, eqs 21–23)
//!
//! For a constant state the observability Gramian is `M = Σ_k H_kᵀH_k` (optionally weighted as the
//! Fisher information `Σ H_kᵀR_k⁻¹H_k`). [`Gramian`] accumulates it and [`Gramian::report`]
//! gives its eigenvalues, numerical rank, condition number and null space in terms of component
//! names. For AAM the null space is spanned by `Δθ1 + Δφ1` and `Δθ2 + Δφ2`: because
//! `T_iA_i(:,3) = −D_i(:,1)` (eq 27), azimuth and yaw biases only enter as `Δθ_i − Δφ_i`.
//!
//! Beyond the paper: a common rotation `ω` of both platforms changes `Z` by `ω × b`, `b` the
//! baseline, so a rotation about the baseline is unobservable to first order when `H` is built
//! from exact positions and the baseline keeps its direction. The merged model's Gramian is then
//! singular (and AAM's has a third null direction); with real plots it is positive definite only
//! through the errors in the measured positions and the baseline's turning, so its pitch and roll
//! are weakly determined.
//!
//! # Example
//!
//! ```
//! use registration_estimators::{BiasModel, Gramian, PairBlocks, PriorSigmas, RadarObservation, RegistrationFilter};
//! use registration_frames::{EnuFrame, Geodetic};
//! use registration_sensor::{AttitudeBiases, MeasurementNoise, OffsetBiases, Radar};
//!
//! let sites = [
//!     EnuFrame::at(Geodetic::from_degrees(40.0, 116.0, 10.0)?),
//!     EnuFrame::at(Geodetic::from_degrees(40.75, 115.34, 10.0)?),
//! ];
//! let noise = MeasurementNoise::from_degrees(50.0, 0.5, 0.5).unwrap();
//! let radar = Radar {
//!     offset: OffsetBiases::from_degrees(300.0, 0.01, 2.0, 2.0).unwrap(),
//!     attitude: AttitudeBiases::from_degrees(2.0, 0.0, 0.0).unwrap(),
//!     noise,
//! };
//! let mut obem = RegistrationFilter::<8>::new(&BiasModel::obem(), &PriorSigmas::default()).unwrap();
//! let mut gramian = Gramian::new(&BiasModel::aam(), true);
//! for k in 0..50 {
//!     // One target seen by both radars (noise-free here).
//!     let target = sites[0].point([60e3 - 850.0 * k as f64, 30e3, 5e3].into());
//!     let obs = [0, 1].map(|i| RadarObservation {
//!         measurement: radar.measure_exact(&target.in_frame(&sites[i]).xyz()).unwrap(),
//!         site: &sites[i],
//!         noise,
//!     });
//!     let blocks = PairBlocks::new(&obs[0], &obs[1]);
//!     obem.update(&blocks).unwrap();
//!     gramian.add(&blocks).unwrap();
//! }
//! for e in obem.estimates() {
//!     println!("{:10} {:>12.4} ± {:.4}", e.component.symbol(), e.value, e.sigma);
//! }
//! let report = gramian.report().unwrap();
//! let nulls: Vec<_> = report.null_space.iter().map(|d| d.label.as_str()).collect();
//! assert_eq!(nulls, ["Δθ1 + Δφ1", "Δθ2 + Δφ2"]);
//! # Ok::<(), registration_frames::FrameError>(())
//! ```
//!
//! # Units
//!
//! Inside: metres and radians. [`Estimate`] reports each component in its display unit (metres,
//! dimensionless, or degrees).

mod bound;
mod component;
mod correct;
mod dynamic;
mod estimator;
mod exact;
mod filter;
mod gate;
mod joint;
mod lane_filter;
pub mod lanes;
mod method;
mod ml;
mod model;
mod observability;
mod observation;
mod registration;
mod unscented;

pub use bound::FisherInformation;
pub use component::{
    Component, ComponentKind, Corrections, KindSpec, PHYSICAL_PER_RADAR, Physical, TrueBiases,
    Unit, biases_of, clock_offset_key, clock_offset_radar, corrections_of, merged_chart,
    physical_key,
};
pub use correct::Correction;
pub use dynamic::{BiasFilter, DynKalmanFilter, Update, nees};
pub use estimator::{
    BatchEstimator, EpochSlice, EpochSource, Estimator, KalmanBatch, RecursiveEstimator, Solution,
    Step,
};
pub use filter::{CovarianceUpdate, Estimate, KalmanFilter, RegistrationFilter, UpdateInfo};
pub use gate::{
    DEFAULT_GATE_PROBABILITY, GateDecision, Gated, MAX_GATE_PROBABILITY, MAX_GATE_ROUNDS, Misfit,
    MisfitModel, OutlierGate, Rejection, WithoutEpochs, estimate_gated,
};
pub use joint::{
    JointFilter, JointForm, JointSettings, JointSmoother, JointSolution, JointUpdate, PlotSource,
    Progress, TimedPlot, TrackFits, TrackSizes,
};
pub use method::{AnyBatch, Method};
pub use ml::{GaussNewton, MaximumLikelihood, WarmStart};
pub use model::{BiasModel, PriorSigmas};
pub use observability::{
    Gramian, NULL_COEFFICIENT_TOLERANCE, NullDirection, ObservabilityReport, RANK_TOLERANCE,
};
pub use observation::{Epoch, Linearisation, Observation, RadarBlock, Sighting, fused_points};
pub use registration::{FULL_COLUMNS, PairBlocks, RadarObservation};
pub use unscented::{
    Kappa, NoiseCentre, PlotModel, SigmaScaling, UnscentedBatch, UnscentedFilter, UnscentedForm,
    UnscentedOptions,
};

/// Errors of this crate.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FilterError {
    /// The state covariance (or the innovation covariance) lost positive definiteness.
    #[error("{which} covariance is not positive definite after update {update}")]
    NotPositiveDefinite {
        /// `"state"` or `"innovation"`.
        which: &'static str,
        /// Number of updates done before the failure.
        update: usize,
    },
    /// A measurement `z`, its matrix `H` or its covariance `R` given to [`KalmanFilter::update`]
    /// holds a NaN or an infinity; the filter is left unchanged.
    #[error("{what} of update {update} is not finite")]
    NonFiniteInput {
        /// `"z"`, `"H"` or `"R"` (or `"x0"`, a prior mean): the first non-finite input, in
        /// that order.
        what: &'static str,
        /// Number of updates done before the refused one.
        update: usize,
    },
    /// A model's size does not match the filter's state dimension.
    #[error("model '{model}' has {components} components, the filter has {states} states")]
    DimensionMismatch {
        /// The model's name.
        model: String,
        /// Its number of components.
        components: usize,
        /// The filter's dimension.
        states: usize,
    },
    /// A model lists the same component twice, or none.
    #[error("invalid model: {0}")]
    InvalidModel(String),
    /// A prior standard deviation that is not finite and positive.
    #[error("prior sigma of {component} must be finite and > 0, got {value}")]
    InvalidPrior {
        /// The component's name.
        component: String,
        /// The value given.
        value: f64,
    },
    /// An estimate left the domain of the sensor model (e.g. a range gain ≤ −1), so the exact
    /// model cannot be evaluated there and plots cannot be rectified with it.
    #[error("radar {radar}: the estimate is outside the sensor model: {message}")]
    OutsideModel {
        /// Radar number, from 1.
        radar: usize,
        /// What the sensor model refused.
        message: String,
    },
    /// A model component or a plot names a radar the data do not have.
    #[error("{component} names a radar beyond the data's {radars} radars")]
    UnknownRadar {
        /// The component's key (or the plot).
        component: String,
        /// Number of radars of the data.
        radars: usize,
    },
    /// An epoch that cannot be used (fewer than two radars, a radar twice, sizes that differ).
    #[error("invalid observation: {0}")]
    InvalidObservation(String),
    /// A measurement covariance `R` that cannot weight the Fisher information `Σ HᵀR⁻¹H`
    /// ([`Gramian::add`] on a weighted Gramian); the pair is not added.
    #[error("measurement covariance R of pair {pair} is {problem}; a weighted Gramian needs R⁻¹")]
    InvalidMeasurementCovariance {
        /// What is wrong with `R`: `"not finite"`, `"singular"` (a zero eigenvalue, e.g. both
        /// radars noise-free) or `"not positive definite"` (a negative eigenvalue).
        problem: &'static str,
        /// Number of pairs accumulated before the refused one.
        pair: usize,
    },
    /// The data do not determine the model (singular Fisher information): maximum likelihood
    /// is undefined there.
    #[error("not observable: {0}")]
    NotObservable(String),
    /// Gauss–Newton did not converge.
    #[error(
        "Gauss-Newton did not converge after {iterations} iterations (last step {step_sigmas:.3e} sigma)"
    )]
    NotConverged {
        /// Iterations made.
        iterations: usize,
        /// The last step's largest component, in standard deviations.
        step_sigmas: f64,
    },
    /// The eigen-decomposition of the Gramian failed to converge.
    #[error("eigen-decomposition failed: {0}")]
    Eigen(String),
}
