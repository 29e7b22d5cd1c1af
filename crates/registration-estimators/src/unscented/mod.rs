//! Unscented Kalman filters of the biases with an implicit measurement, in two forms (covariance
//! and square root), on the exact sensor model or on the attitude bias conversion model (ABCM) of
//! Chen, Wang, Jia and Progri (2012).
//!
//! # The implicit measurement
//!
//! An epoch has `k ≥ 2` plots `m_i` of one target. Let `P_i(m_i − v_i; b)` be radar `i`'s plot
//! with the noise `v_i = [δr, δθ, δε]` removed and rectified at the bias state `b` (the exact
//! inverse [`registration_sensor::rectify`] at [`crate::biases_of`]`(b)`), expressed in the
//! reference radar's ENU frame (site differences taken first, so that the large ECEF coordinates
//! cancel once, exactly). At the true biases and noise every `P_i` is the target, so
//!
//! ```text
//! y(b, v) = [P_j(m_j − v_j; b) − P_0(m_0 − v_0; b)]_{j = 1 … k−1} = 0   (3(k − 1) rows)
//! ```
//!
//! is observed as exactly zero: there is no additive noise, the noise is in the state. The
//! unscented transform over the augmented `(b, v)` — `b ~ N(b̂, P)`, each `v_i ~ N(0, Σ_i)`,
//! `Σ_i = diag(σ_r², σ_θ², σ_ε²)`, independent — gives `ȳ`, `P_yy` and `P_by`, and the update is
//! `K = P_by P_yy⁻¹`, `b̂ ← b̂ + K(0 − ȳ)`, `P ← P − K P_yy Kᵀ`, NIS `ȳᵀP_yy⁻¹ȳ`. The biases are
//! constant: there is no time update.
//!
//! # Sigma points
//!
//! The augmented dimension is `L = n + 3k` (18 for the merged model of two radars, 30 for
//! three). The scaled transform puts `2L + 1` points at `x̂` and `x̂ ± γ` times each column of the
//! lower factor of the augmented covariance, `γ = √s`, `s = α²(L + κ)`, with mean weights
//! `1 − L/s` (central) and `1/(2s)` (the others). The default is α = 1, κ = 3 − L, β = 1
//! ([`SigmaScaling::default`]): `s = 3` puts the points at `±√3σ` along every axis, which
//! matches the fourth moment of each Gaussian marginal (Julier and Uhlmann's choice), keeps the
//! points within the bulk of the distribution whatever `L`, and so never evaluates the model at
//! 5σ of a 3° prior as α = 1, κ = 0 would at `L = 30`. The central mean weight is then negative
//! (`1 − L/3`), harmless for the mean, which is accumulated as `y₀ + Σ (y_i − y₀)/(2s)`.
//!
//! The covariances are taken about the central point: the usual `P_yy` about the mean, with
//! central weight `1 − L/s + 1 − α² + β`, equals `Σ_{i≥1} (y_i − y₀)(y_i − y₀)ᵀ/(2s) +
//! (β − α²)(ȳ − y₀)(ȳ − y₀)ᵀ` (and `P_by` has no such term, the central point having no state
//! deviation), a sum with positive weights plus a rank-one term. With `β = α²` (the default) that
//! term vanishes: every weight is positive, `P_yy` and the joint covariance of `(b, y)` are
//! positive semi-definite by construction, and for a model that is quadratic in each variable
//! separately the covariance of the quadratic part is `s/2` times the true one. Other
//! `(α, β, κ)` are accepted: a positive `β − α²` (e.g. the classic α = 10⁻³, β = 2) is a
//! rank-one update of the square-root factor, a negative one (e.g. α = 1, β = 0, κ = 0) a
//! rank-one downdate, which fails as [`FilterError::NotPositiveDefinite`] (`"innovation"`) when
//! `P_yy` would not be positive definite.
//!
//! A noise sigma point moves one sighting's plot only, so it costs one rectification; the
//! square root of the noise covariance is its σ.
//!
//! # Where the noise sigma points are centred ([`NoiseCentre`])
//!
//! Centred on `v = 0`, the transform takes its slopes in `b` at the measured plots, whose noise is
//! also what `y` measures: the errors-in-variables bias of [`crate::Linearisation::Measured`].
//! By default they are centred on the noise `v̂` that the epoch's fused target implies at the
//! current estimate, and the mean is moved back to the noise's prior mean 0 by the statistical
//! slope in `v` (`ȳ = ȳ(v̂) − A_v v̂`, `A_v` from the central differences of the noise points), so
//! the slopes are taken at the noise-reduced plots, as [`crate::Linearisation::Fused`] does. On
//! two fixed sites about 100 km apart with 200 random targets (the paper's biases, level
//! platforms, 0.5° noise, 50 runs) this brings the mean NEES of the merged model from 18.0 to
//! 10.6; with a turning baseline both are consistent (12.0 and 11.8).
//!
//! # Consistency, and where it fails
//!
//! With a baseline that turns (every merged component observable to first order), the mean NEES
//! over 50 runs is within its χ² band at 0.5° and 0.05° noise (`tests/unscented.rs`). With a
//! fixed baseline, the common rotation of both platforms about it is unobservable to first order
//! (crate docs) and keeps its 3° prior; the transform's mean then carries that rotation's
//! second-order effect, `½ tr(∇²y P)`, into every epoch, which the filter explains with the
//! observable components (the common azimuth first) as if it were data. The resulting error does
//! not shrink with the noise while the 1σ does: on noise-free plots of fixed-baseline scenes with
//! zero biases the final NEES is 5.9 at 0.05° and 37 at 0.005° (mean of 20 scenes; with a turning
//! baseline 0.03), and with 0.05° noise the mean NEES of 50 runs is 13.9, just above the band's
//! 13.86. On the paper's own track (parallel courses, a constant baseline) the mean NEES is about
//! 27 at 0.5° and 230 at 0.05°, where the Kalman filter relinearised at the estimate gives 30 and
//! 370. A single-pass Gaussian filter cannot tell that the same unknown rotation acts in every
//! epoch; a batch estimate or an observable geometry can.
//!
//! # Two forms ([`UnscentedForm`])
//!
//! * **UKF** carries `P`: after each update it is symmetrised and factorised by Cholesky (which
//!   is both the positive-definiteness check, [`FilterError::NotPositiveDefinite`] `"state"`, and
//!   the square root of the next sigma points).
//! * **SRUKF** carries the lower factor `S` (`P = SSᵀ`) and never factorises `P`: `S_y` is the
//!   triangular factor of the weighted deviations (a QR of their transpose; each `±` pair is
//!   rotated into its sum and difference first, which changes neither `P_yy` nor `S_y`) with the
//!   rank-one correction above, `U = K S_y = P_by S_y⁻ᵀ` comes from triangular solves, `b̂ ← b̂ − U S_y⁻¹ȳ`,
//!   and `S` is downdated by each column of `U` (`P − K P_yy Kᵀ = SSᵀ − UUᵀ`); a failed downdate
//!   is [`FilterError::NotPositiveDefinite`] `"state"`. `P = SSᵀ` is formed only to report it.
//!
//! In exact arithmetic both give the same state and covariance (both use the lower Cholesky factor
//! of the same `P`).
//!
//! # The sensor model's domain
//!
//! The noisy plot `m_i − v_i` is never rebuilt as a measurement: removing the noise is the same as
//! adding it to the offset biases (`(r − δr − Δr)/(1 + k) = (r − (Δr + δr))/(1 + k)`), and the
//! rectified point comes from the polar → Cartesian map, which needs no azimuth wrapping (sin and
//! cos) and no elevation check: a sigma point whose elevation passes ±90° continues smoothly over
//! the zenith, as the formula does, rather than being clamped (which would break the transform's
//! symmetry) or refused. A sigma point whose range gain is ≤ −1 is outside the sensor model: the
//! update is refused with [`FilterError::OutsideModel`] and the filter left unchanged (with the
//! default `s = 3`, points at `±√3σ`, this needs a gain 1σ above `1/√3 ≈ 0.58`).
//!
//! # ABCM (Chen et al. 2012), the baseline ([`PlotModel::AttitudeConversion`])
//!
//! L. Chen, G.H. Wang, S.Y. Jia, I. Progri, "Attitude Bias Conversion Model for Mobile Radar
//! Error Registration", J. Navigation 65 (2012): the attitude biases are converted into equivalent
//! measurement errors of each radar, so that the target's ENU coordinates follow from the plot
//! without the platform rotation, and the biases are estimated by an SRUKF. Implemented reading
//! (from the paper's abstract and this project's Proposition 2; the paper's own equations were not
//! available): the state is AAM's ([`BiasModel::aam_for`], 7 per radar); each plot is rectified
//! as `f((r − Δr − δr)/(1 + k), θ − δθ − Δθ − Δθ_c, ε − δε − Δε − Δε_c)` with no rotation, where
//! `Δθ_c`, `Δε_c` are [`registration_sensor::proposition2_first_order`] (measured − true, so removed
//! like the offsets) evaluated at the plot's Cartesian position with offsets and noise removed,
//! and `Δr_c = 0`; the update is the SRUKF above. Since `Δθ_c = −Δφ + …`, the azimuth offset and
//! the yaw enter only as `Δθ − Δφ` to first order (`Δθ` also moves the point at which the pitch
//! and roll terms are evaluated, a second-order effect): `Δθ − Δφ` is estimated while `Δθ + Δφ`
//! stays at its prior, and the converted errors leave a second-order model error (10–32 m for
//! targets 70–180 km away at 1° of pitch and roll; exact for a yaw alone). That is the baseline as published; the exact model
//! ([`PlotModel::Exact`]) has neither limitation.

mod batch;
pub(crate) mod factor;
mod plots;
mod sigma;
mod update;

pub use batch::UnscentedBatch;

use crate::estimator::{Estimator, RecursiveEstimator};
use crate::observation::{check_radar_known, check_sightings};
use crate::{BiasModel, Epoch, FilterError, PriorSigmas, TrueBiases, Update};
use nalgebra::{DMatrix, DVector};
use plots::Geometry;
use update::{Moments, covariance_form, square_root_form};

/// Which quantity the filter carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum UnscentedForm {
    /// The covariance `P` (factorised by Cholesky after each update).
    Ukf,
    /// Its lower Cholesky factor `S`, updated by QR and rank-one downdates.
    #[default]
    SquareRoot,
}

/// How a plot is rectified at bias values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PlotModel {
    /// The exact inverse of the sensor model ([`registration_sensor::rectify`]).
    #[default]
    Exact,
    /// Chen et al.'s attitude bias conversion: attitude biases as first-order measurement errors
    /// (Proposition 2), offsets removed, no rotation (module docs).
    AttitudeConversion,
}

/// κ of the scaled unscented transform.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kappa {
    /// `κ = 3 − L`, `L` the augmented dimension of the epoch (so that `α²(L + κ) = 3α²`).
    ThreeMinusDimension,
    /// A fixed value.
    Fixed(f64),
}

/// The parameters `(α, β, κ)` of the scaled unscented transform (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SigmaScaling {
    /// Spread `α > 0`.
    pub alpha: f64,
    /// `β`: `β − α²` weights the rank-one correction of the covariances (0 by default).
    pub beta: f64,
    /// `κ`.
    pub kappa: Kappa,
}

impl Default for SigmaScaling {
    /// α = 1, β = 1, κ = 3 − L: points at ±√3σ, all covariance weights positive.
    fn default() -> Self {
        Self {
            alpha: 1.0,
            beta: 1.0,
            kappa: Kappa::ThreeMinusDimension,
        }
    }
}

/// Where the noise sigma points are centred.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum NoiseCentre {
    /// At `v = 0`, the plots as measured: the textbook augmented transform. The slopes in `b` are
    /// then taken at the noisy plots, whose noise is also in `y`: an errors-in-variables bias,
    /// as with [`crate::Linearisation::Measured`].
    Measured,
    /// At the noise `v̂_i = m_i − h_i(X̂; b̂)` that the epoch's fused target `X̂` implies
    /// ([`crate::fused_points`] at the current estimate, with the exact model whatever the plot
    /// model), the mean moved back to the noise's prior mean by the statistical slope in `v`: the
    /// slopes in `b` are taken at the noise-reduced plots, as [`crate::Linearisation::Fused`] does
    /// for the Kalman filter.
    #[default]
    Fused,
}

/// The choices of an [`UnscentedFilter`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct UnscentedOptions {
    /// UKF or SRUKF.
    pub form: UnscentedForm,
    /// Exact model or ABCM.
    pub plots: PlotModel,
    /// Sigma-point parameters.
    pub scaling: SigmaScaling,
    /// Where the noise sigma points are centred.
    pub noise: NoiseCentre,
}

impl UnscentedOptions {
    /// The ABCM-SRUKF of Chen et al. (2012): square root, attitude bias conversion, noise sigma
    /// points at the measured plots (the textbook transform, as published).
    pub fn abcm() -> Self {
        Self {
            form: UnscentedForm::SquareRoot,
            plots: PlotModel::AttitudeConversion,
            scaling: SigmaScaling::default(),
            noise: NoiseCentre::Measured,
        }
    }
}

/// An unscented Kalman filter of the biases of any model of any number of radars (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct UnscentedFilter {
    model: BiasModel,
    options: UnscentedOptions,
    radars: usize,
    x: DVector<f64>,
    /// The lower Cholesky factor of `p`.
    s: DMatrix<f64>,
    p: DMatrix<f64>,
    updates: usize,
}

impl UnscentedFilter {
    /// A filter on `model` with zero prior mean and the prior standard deviations `prior`, for
    /// data of `radars` radars (the model may not name more).
    pub fn new(
        model: &BiasModel,
        prior: &PriorSigmas,
        options: UnscentedOptions,
        radars: usize,
    ) -> Result<Self, FilterError> {
        model.check_radars(radars)?;
        let var = DVector::from_vec(model.prior_variances(prior)?);
        // Validate the scaling once (for the smallest epoch) rather than at the first update.
        options.scaling.weights(model.len() + 6)?;
        Ok(Self {
            model: model.clone(),
            options,
            radars,
            s: DMatrix::from_diagonal(&var.map(f64::sqrt)),
            p: DMatrix::from_diagonal(&var),
            x: DVector::zeros(model.len()),
            updates: 0,
        })
    }

    /// The ABCM-SRUKF of Chen et al. (2012) for `radars` radars: AAM's 7 states per radar
    /// ([`BiasModel::aam_for`]), [`UnscentedOptions::abcm`].
    pub fn abcm(prior: &PriorSigmas, radars: usize) -> Result<Self, FilterError> {
        Self::new(
            &BiasModel::aam_for(radars),
            prior,
            UnscentedOptions::abcm(),
            radars,
        )
    }

    /// The options.
    pub fn options(&self) -> &UnscentedOptions {
        &self.options
    }
    /// Number of radars of the data.
    pub fn radars(&self) -> usize {
        self.radars
    }
    /// The lower Cholesky factor `S` of the covariance (`P = SSᵀ`): the one carried by the
    /// square-root form, the one the UKF computes after each update.
    pub fn factor(&self) -> &DMatrix<f64> {
        &self.s
    }
    /// The current estimate as bias values per radar (see [`crate::biases_of`]).
    pub fn current_biases(&self) -> Result<Vec<TrueBiases>, FilterError> {
        crate::biases_of(self.model.components(), self.x.as_slice(), self.radars)
    }
}

impl Estimator for UnscentedFilter {
    fn model(&self) -> &BiasModel {
        &self.model
    }
    fn state(&self) -> &[f64] {
        self.x.as_slice()
    }
    fn covariance(&self) -> &DMatrix<f64> {
        &self.p
    }
}

impl RecursiveEstimator for UnscentedFilter {
    /// One update. Refuses (filter unchanged) epochs of fewer than two sightings or with a radar
    /// twice ([`FilterError::InvalidObservation`]), plots of radars beyond the data's
    /// ([`FilterError::UnknownRadar`]), sigma points outside the sensor model
    /// ([`FilterError::OutsideModel`]) and covariances that lose positive definiteness.
    fn update(&mut self, epoch: &Epoch<'_>) -> Result<Update, FilterError> {
        check_sightings(epoch.sightings)?;
        for s in epoch.sightings {
            check_radar_known(s.radar, self.radars)?;
        }
        let centre = match self.options.noise {
            NoiseCentre::Measured => None,
            NoiseCentre::Fused => Some(self.current_biases()?),
        };
        let geo = Geometry::new(epoch, self.options.plots, centre.as_deref());
        let w = self
            .options
            .scaling
            .weights(self.model.len() + 3 * geo.len())?;
        let t = sigma::transform(
            &geo,
            self.model.components(),
            &self.x,
            &self.s,
            self.radars,
            &w,
        )?;
        let m = Moments::new(t, &w, &self.s);
        let update = self.updates;
        let fail = |which| FilterError::NotPositiveDefinite { which, update };
        let new = match self.options.form {
            UnscentedForm::Ukf => covariance_form(&self.x, &self.p, &m, fail)?,
            UnscentedForm::SquareRoot => square_root_form(&self.x, &self.s, &m, fail)?,
        };
        self.x = new.x;
        self.s = new.s;
        self.p = new.p;
        self.updates += 1;
        Ok(Update {
            nis: new.nis,
            rows: m.mean.len(),
        })
    }
    fn updates(&self) -> usize {
        self.updates
    }
}
