//! The first-order blocks of a measurement (eqs 10, 15–19) and Proposition 2.

use super::*;

/// `M(X) = [[y, 0, −z], [−x, −z, 0], [0, y, x]]`, so that `Δ X = M(X) a` with `a = [Δφ, Δη, Δψ]`.
#[inline]
pub fn attitude_matrix(x: &Vector3<f64>) -> Matrix3<f64> {
    let m = attitude_matrix_lanes([x.x, x.y, x.z]);
    Matrix3::from_fn(|i, k| m[i][k])
}

/// [`attitude_matrix`] over [`Real`], by rows.
#[inline(always)]
pub fn attitude_matrix_lanes<T: Real>(x: [T; 3]) -> Rows3<T> {
    let z = T::splat(0.0);
    [[x[1], z, -x[2]], [-x[0], -x[2], z], [z, x[1], x[0]]]
}

/// `T·B` over [`Real`] for `T` by rows and `B` (3 × `K`) by columns, each entry summed in the
/// order of nalgebra's product ([`mat3_vec`] per column): for `f64` the bits of `T * B`.
#[inline(always)]
pub fn mul_columns<T: Real, const K: usize>(t: &Rows3<T>, b: &[[T; 3]; K]) -> [[T; 3]; K] {
    b.map(|c| mat3_vec(t, c))
}

/// [`FirstOrderEcef`] over [`Real`], matrices by columns (`ta[k][i]` is row `i`, column `k`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FirstOrderEcefLanes<T> {
    /// `T_i X_i`.
    pub tx: [T; 3],
    /// `T_i A_i`, columns for `[Δr, k_r, Δθ, Δε]`.
    pub ta: [[T; 3]; 4],
    /// `T_i C_i`, columns for range, azimuth, elevation.
    pub tc: [[T; 3]; 3],
    /// `D_i = T_i M(X_i)`, columns for `[Δφ, Δη, Δψ]`.
    pub d: [[T; 3]; 3],
}

/// `FirstOrder::at(m).in_ecef(t)` over [`Real`] for the plot `(range_m, azimuth_rad,
/// elevation_rad)` and the ENU → ECEF rotation `t` (by rows): with
/// [`F64x4`](registration_frames::lanes::F64x4) four plots at once, lane for lane the bits of
/// [`FirstOrder::at`] and [`FirstOrder::in_ecef`] (tested).
#[inline(always)]
pub fn first_order_ecef_lanes<T: Real>(
    range_m: T,
    azimuth_rad: T,
    elevation_rad: T,
    t: &Rows3<T>,
) -> FirstOrderEcefLanes<T> {
    let j = polar_jacobian_lanes(range_m, azimuth_rad, elevation_rad);
    let col = |k: usize| [j[0][k], j[1][k], j[2][k]];
    let (j0, j1, j2) = (col(0), col(1), col(2));
    // As in `FirstOrder::at`: the range column times r is X_i.
    let x = j0.map(|v| v * range_m);
    let neg = |v: [T; 3]| v.map(|e| -e);
    let m = attitude_matrix_lanes(x);
    let m_cols = std::array::from_fn(|k| [m[0][k], m[1][k], m[2][k]]);
    FirstOrderEcefLanes {
        tx: mat3_vec(t, x),
        ta: mul_columns(t, &[neg(j0), neg(x), neg(j1), neg(j2)]),
        tc: mul_columns(t, &[j0, j1, j2]),
        d: mul_columns(t, &m_cols),
    }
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
