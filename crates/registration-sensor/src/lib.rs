//! A biased 3-D radar on a gyro-stabilised platform (Wang et al. 2013, section 2).
//!
//! # The model
//!
//! A radar measures range `r`, azimuth `θ` (from true North, clockwise) and elevation `ε` (above the
//! horizontal) of a target. Two kinds of systematic error corrupt them:
//!
//! * **offset biases** of the radar, `β = [Δr, k_r, Δθ, Δε]`: range offset (m), range gain
//!   (dimensionless), azimuth and elevation offsets (rad);
//! * **attitude biases** of the stabilised platform, `a = [Δφ, Δη, Δψ]`: yaw, pitch and roll (rad),
//!   the error of the inertial unit that levels and points the platform.
//!
//! The sign convention is *measured = true + bias*. With the target's true position `X_ENU` in the
//! radar's local ENU frame, the platform frame sees `X_p = T_p2ENUᵀ X_ENU` (eq 6) where
//! `T_p2ENU = T_Δφ·T_Δη·T_Δψ` (eq 5) with the single rotations of eqs 2–4:
//!
//! ```text
//! T_Δψ = [[cosΔψ, 0, −sinΔψ], [0, 1, 0], [sinΔψ, 0, cosΔψ]]      (roll)
//! T_Δη = [[1, 0, 0], [0, cosΔη, −sinΔη], [0, sinΔη, cosΔη]]      (pitch)
//! T_Δφ = [[cosΔφ, sinΔφ, 0], [−sinΔφ, cosΔφ, 0], [0, 0, 1]]      (yaw)
//! ```
//!
//! and, with `(r_t, θ_t, ε_t)` the polar coordinates of `X_p` (eq 1):
//! `r = (1 + k_r) r_t + Δr + δr`, `θ = θ_t + Δθ + δθ`, `ε = ε_t + Δε + δε`, with zero-mean Gaussian
//! noise `δ` of known standard deviations ([`MeasurementNoise`]). [`Radar::measure_exact`] is this
//! forward model without noise, [`Radar::measure`] with noise, [`rectify`] its exact inverse.
//!
//! # First order (eqs 9, 10, 15–19)
//!
//! To first order `T_p2ENU ≈ I + Δ` with the skew matrix
//! `Δ = [[0, Δφ, −Δψ], [−Δφ, 0, −Δη], [Δψ, Δη, 0]]` (eq 9), and, with `X_i` the Cartesian
//! coordinates of the *measured* polar triple and `f` the polar → Cartesian map,
//! `X_p ≈ X_i + A_i β + C_i w` where
//! `A_i = −[∂f/∂r, X_i, ∂f/∂θ, ∂f/∂ε]` (the gain column is `−r ∂f/∂r = −X_i`) and
//! `C_i = [∂f/∂r, ∂f/∂θ, ∂f/∂ε]` (only `C Σ Cᵀ` is used, so its sign is immaterial). The attitude
//! term is `Δ X_i = M(X_i) a` with `M(X) = [[y, 0, −z], [−x, −z, 0], [0, y, x]]`, and in ECEF
//! `D_i = T_i M(X_i)` (eq 19 expanded). [`FirstOrder`] holds these blocks for one measurement.
//!
//! The identity `T_i A_i(:,3) = −D_i(:,1)` (eq 27) holds exactly: azimuth and yaw biases enter only
//! through `Δθ − Δφ` (Proposition 1).
//!
//! # Proposition 2
//!
//! The attitude-induced measurement errors, first order (eq 29 ff., `X` the true ENU position):
//! `Δr_c = 0`, `Δθ_c = −Δφ + (y z Δψ − x z Δη)/(x² + y²)`, `Δε_c = −(x Δψ + y Δη)/√(x² + y²)`.
//! [`proposition2_first_order`] gives them, [`attitude_induced_errors_exact`] the exact values
//! through the rotation.
//!
//! # Misprints in the paper
//!
//! * Eq 7 (the entries of `T_p2ENU`): entry (3,1) repeats entry (2,1), and entry (3,2) is labelled
//!   (2,3), which then appears twice. This crate builds `T_p2ENU` from the product of eq 5.
//! * The noise unit of the simulation, "0·5W", is garbled in the text (degrees or arc-minutes).
//!
//! # Units
//!
//! Radians and metres inside; degree constructors and accessors are named `*_deg`.

use nalgebra::{Matrix3, Matrix3x4, Vector3};
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use registration_frames::lanes::{F64x4, LANES, Real, each3, norm3};
use registration_frames::{
    Ecef, EnuFrame, FrameError, Polar, polar_jacobian, polar_jacobian_lanes,
    polar_to_cartesian_lanes, wrap_pi,
};
use std::f64::consts::FRAC_PI_2;

pub use registration_frames;

mod attitude;
mod first_order;
mod rectify;

pub use attitude::{AttitudeBiases, Rows3, mat3_mul, mat3_vec, paper_rotation_lanes, rows_of};
pub use first_order::{
    FirstOrder, FirstOrderEcef, FirstOrderEcefLanes, FirstOrderLanes, PolarError,
    attitude_induced_errors_exact, attitude_matrix, attitude_matrix_lanes, first_order_ecef_lanes,
    mul_columns, proposition2_first_order,
};
pub use rectify::{
    MergedAngles, RectifyJacobian, merged_equivalent, rectify, rectify_ecef, rectify_merged,
    rectify_offsets, rectify_offsets_lanes, rectify_with_jacobian,
};

/// Errors of this crate.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SensorError {
    /// A value that must be finite is NaN or infinite.
    #[error("{field} must be finite, got {value}")]
    NonFinite {
        /// Which input.
        field: &'static str,
        /// The value given.
        value: f64,
    },
    /// A standard deviation below zero.
    #[error("{field} must be >= 0, got {value}")]
    NegativeSigma {
        /// Which standard deviation.
        field: &'static str,
        /// The value given.
        value: f64,
    },
    /// A range below zero.
    #[error("range must be >= 0 m, got {range_m} m")]
    NegativeRange {
        /// The value given, metres.
        range_m: f64,
    },
    /// An elevation outside \[−90°, 90°\].
    #[error("elevation must be within [-90°, 90°], got {elevation_deg}°")]
    ElevationOutOfRange {
        /// The value given, degrees.
        elevation_deg: f64,
    },
    /// The forward model gave a negative range: `(1 + k_r) r_t + Δr + δr < 0` for a target at
    /// true range `r_t` (see [`Radar::measure_with_errors`]).
    #[error("the biased range of a target at {true_range_m} m would be {range_m} m (< 0); no plot")]
    NegativeMeasuredRange {
        /// The biased (and noisy) range, metres.
        range_m: f64,
        /// The target's true range from the platform, metres.
        true_range_m: f64,
    },
    /// Any other error of the frames crate, kept as it is (the input checks shared with
    /// [`Polar`] map to the variants above).
    #[error("frame error: {0}")]
    Frame(#[source] FrameError),
    /// A range gain at or below −1 (it would make ranges non-positive).
    #[error("range gain must be > -1, got {range_gain}")]
    RangeGainOutOfRange {
        /// The value given.
        range_gain: f64,
    },
}

fn finite(field: &'static str, value: f64) -> Result<f64, SensorError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(SensorError::NonFinite { field, value })
    }
}

/// Offset biases of one radar, `β = [Δr, k_r, Δθ, Δε]`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OffsetBiases {
    range_m: f64,
    range_gain: f64,
    azimuth_rad: f64,
    elevation_rad: f64,
}

impl OffsetBiases {
    /// From metres, dimensionless gain and radians. Refuses non-finite values and gains ≤ −1.
    pub fn new(
        range_m: f64,
        range_gain: f64,
        azimuth_rad: f64,
        elevation_rad: f64,
    ) -> Result<Self, SensorError> {
        finite("range offset", range_m)?;
        finite("range gain", range_gain)?;
        finite("azimuth offset", azimuth_rad)?;
        finite("elevation offset", elevation_rad)?;
        if range_gain <= -1.0 {
            return Err(SensorError::RangeGainOutOfRange { range_gain });
        }
        Ok(Self {
            range_m,
            range_gain,
            azimuth_rad,
            elevation_rad,
        })
    }
    /// From metres, dimensionless gain and degrees.
    pub fn from_degrees(
        range_m: f64,
        range_gain: f64,
        azimuth_deg: f64,
        elevation_deg: f64,
    ) -> Result<Self, SensorError> {
        Self::new(
            range_m,
            range_gain,
            azimuth_deg.to_radians(),
            elevation_deg.to_radians(),
        )
    }
    /// Range offset `Δr`, metres.
    pub fn range_m(&self) -> f64 {
        self.range_m
    }
    /// Range gain `k_r`.
    pub fn range_gain(&self) -> f64 {
        self.range_gain
    }
    /// Azimuth offset `Δθ`, radians.
    pub fn azimuth_rad(&self) -> f64 {
        self.azimuth_rad
    }
    /// Elevation offset `Δε`, radians.
    pub fn elevation_rad(&self) -> f64 {
        self.elevation_rad
    }
    /// `[Δr, k_r, Δθ, Δε]`.
    pub fn to_array(&self) -> [f64; 4] {
        [
            self.range_m,
            self.range_gain,
            self.azimuth_rad,
            self.elevation_rad,
        ]
    }
}

/// Standard deviations of the random measurement errors `δ = [δr, δθ, δε]`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MeasurementNoise {
    range_m: f64,
    azimuth_rad: f64,
    elevation_rad: f64,
}

impl MeasurementNoise {
    /// From metres and radians; refuses non-finite and negative values.
    pub fn new(range_m: f64, azimuth_rad: f64, elevation_rad: f64) -> Result<Self, SensorError> {
        for (field, v) in [
            ("range sigma", range_m),
            ("azimuth sigma", azimuth_rad),
            ("elevation sigma", elevation_rad),
        ] {
            finite(field, v)?;
            if v < 0.0 {
                return Err(SensorError::NegativeSigma { field, value: v });
            }
        }
        Ok(Self {
            range_m,
            azimuth_rad,
            elevation_rad,
        })
    }
    /// From metres and degrees.
    pub fn from_degrees(
        range_m: f64,
        azimuth_deg: f64,
        elevation_deg: f64,
    ) -> Result<Self, SensorError> {
        Self::new(
            range_m,
            azimuth_deg.to_radians(),
            elevation_deg.to_radians(),
        )
    }
    /// σ of range, metres.
    pub fn range_m(&self) -> f64 {
        self.range_m
    }
    /// σ of azimuth, radians.
    pub fn azimuth_rad(&self) -> f64 {
        self.azimuth_rad
    }
    /// σ of elevation, radians.
    pub fn elevation_rad(&self) -> f64 {
        self.elevation_rad
    }
    /// `Σ = diag(σ_r², σ_θ², σ_ε²)`.
    pub fn covariance(&self) -> Matrix3<f64> {
        Matrix3::from_diagonal(&Vector3::new(
            self.range_m * self.range_m,
            self.azimuth_rad * self.azimuth_rad,
            self.elevation_rad * self.elevation_rad,
        ))
    }
}

/// One polar measurement (plot): range (m), azimuth (rad, \[0, 2π)), elevation (rad).
///
/// A validated [`Polar`] triple: the checks and the azimuth wrapping are those of
/// `registration-frames`, reported as [`SensorError`]s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    polar: Polar,
}

impl From<FrameError> for SensorError {
    fn from(e: FrameError) -> Self {
        match e {
            FrameError::NonFinite { field, value } => SensorError::NonFinite { field, value },
            FrameError::NegativeRange { range_m } => SensorError::NegativeRange { range_m },
            FrameError::ElevationOutOfRange { elevation_deg } => {
                SensorError::ElevationOutOfRange { elevation_deg }
            }
            // Not raised by the polar checks today; any other frame error keeps its cause.
            e => SensorError::Frame(e),
        }
    }
}

impl Measurement {
    /// From metres and radians. Refuses non-finite values, negative range and
    /// `|elevation| > 90°`; wraps the azimuth into \[0, 2π).
    pub fn new(range_m: f64, azimuth_rad: f64, elevation_rad: f64) -> Result<Self, SensorError> {
        Ok(Self {
            polar: Polar::new(range_m, azimuth_rad, elevation_rad)?,
        })
    }
    /// From metres and degrees.
    pub fn from_degrees(
        range_m: f64,
        azimuth_deg: f64,
        elevation_deg: f64,
    ) -> Result<Self, SensorError> {
        Ok(Self {
            polar: Polar::from_degrees(range_m, azimuth_deg, elevation_deg)?,
        })
    }
    /// The measurement as frame-crate polar coordinates.
    pub fn polar(&self) -> Polar {
        self.polar
    }
    /// Range, metres.
    pub fn range_m(&self) -> f64 {
        self.polar.range_m()
    }
    /// Azimuth, radians in \[0, 2π).
    pub fn azimuth_rad(&self) -> f64 {
        self.polar.azimuth_rad()
    }
    /// Elevation, radians.
    pub fn elevation_rad(&self) -> f64 {
        self.polar.elevation_rad()
    }
    /// Azimuth, degrees in \[0°, 360°).
    pub fn azimuth_deg(&self) -> f64 {
        self.polar.azimuth_deg()
    }
    /// Elevation, degrees.
    pub fn elevation_deg(&self) -> f64 {
        self.polar.elevation_deg()
    }
    /// `X_i`: the Cartesian coordinates of the measured polar triple (no correction).
    pub fn cartesian(&self) -> Vector3<f64> {
        self.polar.to_cartesian()
    }
    /// The azimuth residual `self − other`, wrapped into (−π, π\].
    pub fn azimuth_residual_rad(&self, other_rad: f64) -> f64 {
        wrap_pi(self.azimuth_rad() - other_rad)
    }
}

/// A radar with its biases and noise, on a stabilised platform.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Radar {
    /// Offset biases of the radar.
    pub offset: OffsetBiases,
    /// Attitude biases of its platform.
    pub attitude: AttitudeBiases,
    /// Random measurement error standard deviations.
    pub noise: MeasurementNoise,
}

impl Radar {
    /// The noise-free measurement of a target at `target_enu_m` in the radar's ENU frame.
    ///
    /// Fails if the biased elevation leaves \[−90°, 90°\] or the biased range is negative (see
    /// [`Radar::measure_with_errors`]).
    pub fn measure_exact(&self, target_enu_m: &Vector3<f64>) -> Result<Measurement, SensorError> {
        self.measure_with_errors(target_enu_m, [0.0; 3])
    }

    /// A noisy measurement; the noise is drawn from `rng` (three standard normal draws, in the
    /// order range, azimuth, elevation).
    pub fn measure<R: Rng + ?Sized>(
        &self,
        target_enu_m: &Vector3<f64>,
        rng: &mut R,
    ) -> Result<Measurement, SensorError> {
        self.measure_rotated(&self.attitude.platform_to_enu(), target_enu_m, rng)
    }

    /// [`Radar::measure`] with the platform rotation given: `platform_to_enu` must be
    /// `self.attitude.platform_to_enu()`, which callers that measure often compute once (the
    /// same numbers as [`Radar::measure`]).
    pub fn measure_rotated<R: Rng + ?Sized>(
        &self,
        platform_to_enu: &Matrix3<f64>,
        target_enu_m: &Vector3<f64>,
        rng: &mut R,
    ) -> Result<Measurement, SensorError> {
        let errors = self.draw_errors(rng);
        self.measure_in_platform(&platform_to_enu.tr_mul(target_enu_m), errors)
    }

    /// The random errors `[δr, δθ, δε]` of one plot, as [`Radar::measure`] draws them (three
    /// standard normals from `rng`, in the order range, azimuth, elevation, times their σ).
    pub fn draw_errors<R: Rng + ?Sized>(&self, rng: &mut R) -> [f64; 3] {
        let d: [f64; 3] = [
            StandardNormal.sample(rng),
            StandardNormal.sample(rng),
            StandardNormal.sample(rng),
        ];
        [
            d[0] * self.noise.range_m,
            d[1] * self.noise.azimuth_rad,
            d[2] * self.noise.elevation_rad,
        ]
    }

    /// [`Radar::measure_rotated`] of [`LANES`] targets with their random errors given
    /// ([`Radar::draw_errors`]), the forward model's arithmetic four plots at a time in SIMD
    /// lanes: lane for lane the same plots and errors (tested).
    pub fn measure_rotated_lanes(
        &self,
        platform_to_enu: &Matrix3<f64>,
        targets_enu_m: &[Vector3<f64>; LANES],
        errors: &[[f64; 3]; LANES],
    ) -> [Result<Measurement, SensorError>; LANES] {
        let (mut xp, mut e) = ([F64x4::default(); 3], [F64x4::default(); 3]);
        for (l, t) in targets_enu_m.iter().enumerate() {
            let x = platform_to_enu.tr_mul(t);
            for d in 0..3 {
                xp[d].0[l] = x[d];
                e[d].0[l] = errors[l][d];
            }
        }
        let v = pulp::Arch::new().dispatch(Forward {
            offset: &self.offset,
            xp,
            errors: e,
        });
        std::array::from_fn(|l| checked(v.map(|x| x.0[l])))
    }
    /// A noisy measurement of a target given in ECEF, the radar's site given as its ENU frame.
    pub fn measure_ecef<R: Rng + ?Sized>(
        &self,
        site: &EnuFrame,
        target: &Ecef,
        rng: &mut R,
    ) -> Result<Measurement, SensorError> {
        self.measure(&site.point_from_ecef(target).xyz(), rng)
    }

    /// The forward model with given random errors `[δr, δθ, δε]`.
    ///
    /// Fails with [`SensorError::ElevationOutOfRange`] if the biased elevation leaves
    /// \[−90°, 90°\], and with [`SensorError::NegativeMeasuredRange`] if the biased, noisy range
    /// `(1 + k_r) r_t + Δr + δr` is below zero (a target closer to the radar than a few range
    /// noise σ, or than a negative range offset): no radar reports a negative range, and
    /// clamping it to 0, as this function used to, would report a plot at the radar itself.
    pub fn measure_with_errors(
        &self,
        target_enu_m: &Vector3<f64>,
        errors: [f64; 3],
    ) -> Result<Measurement, SensorError> {
        self.measure_in_platform(
            &self.attitude.platform_to_enu().tr_mul(target_enu_m),
            errors,
        )
    }

    /// The forward model from the target's position in the platform frame, `xp = T_p2ENUᵀ X_ENU`.
    fn measure_in_platform(
        &self,
        xp: &Vector3<f64>,
        errors: [f64; 3],
    ) -> Result<Measurement, SensorError> {
        checked(forward(&self.offset, [xp.x, xp.y, xp.z], errors))
    }
}

/// The forward model's numbers from the target's position `xp` in the platform frame, over
/// [`Real`] (one plot, or four in lanes): `[r_t, (1 + k_r) r_t + Δr + δr, θ_t + Δθ + δθ,
/// ε_t + Δε + δε]` (the azimuth not wrapped), before [`checked`]'s checks.
#[inline(always)]
fn forward<T: Real>(o: &OffsetBiases, xp: [T; 3], errors: [T; 3]) -> [T; 4] {
    let (rt, tt, et) = cartesian_to_polar(xp);
    let elevation = et + T::splat(o.elevation_rad) + errors[2];
    let range_m = T::splat(1.0 + o.range_gain) * rt + T::splat(o.range_m) + errors[0];
    [
        rt,
        range_m,
        tt + T::splat(o.azimuth_rad) + errors[1],
        elevation,
    ]
}

/// [`forward`] in lanes as a [`pulp::WithSimd`] operation, compiled for each instruction set.
struct Forward<'a> {
    offset: &'a OffsetBiases,
    xp: [F64x4; 3],
    errors: [F64x4; 3],
}

impl pulp::WithSimd for Forward<'_> {
    type Output = [F64x4; 4];
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) -> [F64x4; 4] {
        forward(self.offset, self.xp, self.errors)
    }
}

/// The plot of [`forward`]'s `[r_t, range, azimuth, elevation]`, or why there is none.
fn checked([rt, range_m, azimuth_rad, elevation]: [f64; 4]) -> Result<Measurement, SensorError> {
    if elevation.abs() > FRAC_PI_2 {
        return Err(SensorError::ElevationOutOfRange {
            elevation_deg: elevation.to_degrees(),
        });
    }
    if range_m < 0.0 {
        return Err(SensorError::NegativeMeasuredRange {
            range_m,
            true_range_m: rt,
        });
    }
    Measurement::new(range_m, azimuth_rad, elevation)
}

/// `(r, θ, ε)` of a Cartesian ENU vector, without the zenith special case of
/// [`registration_frames::Polar`] (the azimuth is not wrapped).
#[inline(always)]
fn cartesian_to_polar<T: Real>(v: [T; 3]) -> (T, T, T) {
    let rho = v[0].hypot(v[1]);
    (norm3(v), v[0].atan2(v[1]), v[2].atan2(rho))
}

#[cfg(test)]
mod tests;

/// The README's example, compiled and run as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
