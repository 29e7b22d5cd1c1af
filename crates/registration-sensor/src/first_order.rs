//! The first-order blocks of a measurement (eqs 10, 15–19) and Proposition 2.

use super::*;

/// `M(X) = [[y, 0, −z], [−x, −z, 0], [0, y, x]]`, so that `Δ X = M(X) a` with `a = [Δφ, Δη, Δψ]`.
#[inline]
pub fn attitude_matrix(x: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(x.y, 0.0, -x.z, -x.x, -x.z, 0.0, 0.0, x.y, x.x)
}

/// The first-order blocks of one measurement in its radar's local frame (eqs 10, 15–19).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FirstOrder {
    /// `X_i`, Cartesian coordinates of the measured polar triple, metres.
    pub x: Vector3<f64>,
    /// `A_i = −[∂f/∂r, X_i, ∂f/∂θ, ∂f/∂ε]`, columns for `[Δr, k_r, Δθ, Δε]`.
    pub a: Matrix3x4<f64>,
    /// `C_i = [∂f/∂r, ∂f/∂θ, ∂f/∂ε]`.
    pub c: Matrix3<f64>,
    /// `M(X_i)`, columns for `[Δφ, Δη, Δψ]`.
    pub m: Matrix3<f64>,
}

impl FirstOrder {
    /// The blocks at measurement `meas`.
    pub fn at(meas: &Measurement) -> Self {
        let j = polar_jacobian(meas.range_m(), meas.azimuth_rad(), meas.elevation_rad());
        // The range column of j times r is X_i itself: reuse it rather than a second sin/cos.
        let x = j.column(0) * meas.range_m();
        let mut a = Matrix3x4::zeros();
        a.set_column(0, &-j.column(0));
        a.set_column(1, &-x);
        a.set_column(2, &-j.column(1));
        a.set_column(3, &-j.column(2));
        Self {
            x,
            a,
            c: j,
            m: attitude_matrix(&x),
        }
    }

    /// The blocks rotated into ECEF by the radar's ENU → ECEF rotation `T`.
    pub fn in_ecef(&self, t: &Matrix3<f64>) -> FirstOrderEcef {
        FirstOrderEcef {
            tx: t * self.x,
            ta: t * self.a,
            tc: t * self.c,
            d: t * self.m,
        }
    }
}

/// [`FirstOrder`] blocks multiplied by the ENU → ECEF rotation `T_i`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FirstOrderEcef {
    /// `T_i X_i`.
    pub tx: Vector3<f64>,
    /// `T_i A_i`.
    pub ta: Matrix3x4<f64>,
    /// `T_i C_i`.
    pub tc: Matrix3<f64>,
    /// `D_i = T_i M(X_i)`.
    pub d: Matrix3<f64>,
}

/// Errors of a polar measurement: range (m), azimuth (rad, wrapped into (−π, π\]), elevation (rad).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PolarError {
    /// Range error, metres.
    pub range_m: f64,
    /// Azimuth error, radians.
    pub azimuth_rad: f64,
    /// Elevation error, radians.
    pub elevation_rad: f64,
}

/// Proposition 2, first order: the measurement errors that attitude biases `a` cause for a target
/// at true ENU position `x` (eq 29 ff.). Undefined at the zenith (`x = y = 0`).
pub fn proposition2_first_order(x: &Vector3<f64>, a: &AttitudeBiases) -> PolarError {
    let rho2 = x.x * x.x + x.y * x.y;
    PolarError {
        range_m: 0.0,
        azimuth_rad: -a.yaw_rad + (x.y * x.z * a.roll_rad - x.x * x.z * a.pitch_rad) / rho2,
        elevation_rad: -(x.x * a.roll_rad + x.y * a.pitch_rad) / rho2.sqrt(),
    }
}

/// The exact measurement errors that attitude biases `a` cause for a target at true ENU position
/// `x`: polar coordinates of `T_p2ENUᵀ x` minus those of `x`, azimuth wrapped.
pub fn attitude_induced_errors_exact(x: &Vector3<f64>, a: &AttitudeBiases) -> PolarError {
    let xp = a.platform_to_enu().tr_mul(x);
    let (r0, t0, e0) = cartesian_to_polar(x);
    let (r1, t1, e1) = cartesian_to_polar(&xp);
    PolarError {
        range_m: r1 - r0,
        azimuth_rad: wrap_pi(t1 - t0),
        elevation_rad: e1 - e0,
    }
}
