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
    // (A loop: a closure here was left as a call.)
    let mut out = [[T::splat(0.0); 3]; K];
    for k in 0..K {
        out[k] = mat3_vec(t, b[k]);
    }
    out
}

/// [`FirstOrder`] over [`Real`], matrices by columns (`a[k][i]` is row `i`, column `k`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FirstOrderLanes<T> {
    /// `X_i`, metres.
    pub x: [T; 3],
    /// `A_i`, columns for `[Δr, k_r, Δθ, Δε]`.
    pub a: [[T; 3]; 4],
    /// `C_i`, columns for range, azimuth, elevation.
    pub c: [[T; 3]; 3],
    /// `M(X_i)`, columns for `[Δφ, Δη, Δψ]`.
    pub m: [[T; 3]; 3],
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

/// The columns of a row-major 3×3 matrix.
#[inline(always)]
fn columns<T: Real>(m: &Rows3<T>) -> [[T; 3]; 3] {
    each3(|k| [m[0][k], m[1][k], m[2][k]])
}

impl<T: Real> FirstOrderLanes<T> {
    /// The blocks at the plot `(range_m, azimuth_rad, elevation_rad)`: [`FirstOrder::at`] (which
    /// is this for `f64`), and with [`F64x4`](registration_frames::lanes::F64x4) four plots at
    /// once, lane for lane the same bits.
    #[inline(always)]
    pub fn at(range_m: T, azimuth_rad: T, elevation_rad: T) -> Self {
        let [j0, j1, j2] = columns(&polar_jacobian_lanes(range_m, azimuth_rad, elevation_rad));
        // The range column of j times r is X_i itself: reuse it rather than a second sin/cos.
        let x = each3(|i| j0[i] * range_m);
        let neg = |v: [T; 3]| each3(|i| -v[i]);
        Self {
            x,
            a: [neg(j0), neg(x), neg(j1), neg(j2)],
            c: [j0, j1, j2],
            m: columns(&attitude_matrix_lanes(x)),
        }
    }

    /// The blocks rotated into ECEF by the ENU → ECEF rotation `t` (by rows):
    /// [`FirstOrder::in_ecef`] (which is this for `f64`), lane for lane.
    #[inline(always)]
    pub fn in_ecef(&self, t: &Rows3<T>) -> FirstOrderEcefLanes<T> {
        FirstOrderEcefLanes {
            tx: mat3_vec(t, self.x),
            ta: mul_columns(t, &self.a),
            tc: mul_columns(t, &self.c),
            d: mul_columns(t, &self.m),
        }
    }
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
    FirstOrderLanes::at(range_m, azimuth_rad, elevation_rad).in_ecef(t)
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

/// A 3 × `K` matrix from its columns.
fn from_columns<const K: usize>(c: &[[f64; 3]; K]) -> nalgebra::SMatrix<f64, 3, K> {
    nalgebra::SMatrix::from_fn(|i, k| c[k][i])
}

/// The columns of a 3 × `K` matrix.
fn to_columns<const K: usize>(m: &nalgebra::SMatrix<f64, 3, K>) -> [[f64; 3]; K] {
    std::array::from_fn(|k| [m[(0, k)], m[(1, k)], m[(2, k)]])
}

impl FirstOrder {
    /// The blocks at measurement `meas` ([`FirstOrderLanes::at`] for `f64`).
    pub fn at(meas: &Measurement) -> Self {
        let b = FirstOrderLanes::at(meas.range_m(), meas.azimuth_rad(), meas.elevation_rad());
        Self {
            x: b.x.into(),
            a: from_columns(&b.a),
            c: from_columns(&b.c),
            m: from_columns(&b.m),
        }
    }

    /// The blocks rotated into ECEF by the radar's ENU → ECEF rotation `T`
    /// ([`FirstOrderLanes::in_ecef`] for `f64`).
    pub fn in_ecef(&self, t: &Matrix3<f64>) -> FirstOrderEcef {
        let lanes = FirstOrderLanes {
            x: self.x.into(),
            a: to_columns(&self.a),
            c: to_columns(&self.c),
            m: to_columns(&self.m),
        };
        let b = lanes.in_ecef(&rows_of(t));
        FirstOrderEcef {
            tx: b.tx.into(),
            ta: from_columns(&b.ta),
            tc: from_columns(&b.tc),
            d: from_columns(&b.d),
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
    let (r0, t0, e0) = cartesian_to_polar([x.x, x.y, x.z]);
    let (r1, t1, e1) = cartesian_to_polar([xp.x, xp.y, xp.z]);
    PolarError {
        range_m: r1 - r0,
        azimuth_rad: wrap_pi(t1 - t0),
        elevation_rad: e1 - e0,
    }
}
