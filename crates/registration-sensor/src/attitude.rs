//! The platform's attitude biases and the rotation they make: the paper's yaw, pitch and roll
//! (eq 5), or the merged model's rotation vector, which also carries the merged azimuth.
//!
//! # The merged model's chart
//!
//! A model that estimates `Δθ − Δφ`, pitch and roll of a radar (and not its yaw) turns the plot,
//! after the range and elevation offsets, by one rotation `Q`. Which three numbers name `Q` is a
//! choice (a chart), and it matters beyond first order. The paper's reading, an azimuth offset
//! inside the attitude, `Q = T_Δη' T_Δψ' T_Δφ(−Δθ')`, gives a pure tilt (a rotation about a
//! horizontal axis) a vertical part of second order, about half the product of its pitch and roll.
//! The plots fix the radars' relative rotation well and a common tilt about the baseline poorly,
//! so in that chart the merged azimuth's error takes a part quadratic in the poorly known tilt
//! errors, which no first-order bound sees (measured on the paper's scenario at 0.5′ plots,
//! 500 runs: maximum likelihood's mean `e²/CRLB` 1.70 ± 0.20 on `Δθ2 − Δφ2`, and a bias of a
//! quarter of its RMSE).
//!
//! This crate therefore names `Q` by its rotation vector: `Q = exp([ω]×)` with
//! `ω = (Δη', −Δψ', Δθ')` in the platform's axes (x East, y North, z Up), so that to first order
//! `Δθ' = Δθ − Δφ`, `Δη' = Δη`, `Δψ' = Δψ` as in the Euler chart (eq 9, Proposition 1), and a
//! pure tilt has no azimuth at all. On the same runs, the same estimates read in this chart have
//! `e²/CRLB` 1.10 ± 0.07 on that component and no bias. [`AttitudeBiases::merged`] builds such
//! biases; the plot's own azimuth offset is then zero (it is inside `Q`).

use super::{SensorError, finite};
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use registration_frames::lanes::{Real, each3};

/// Attitude biases of a stabilised platform, `a = [Δφ, Δη, Δψ]` (yaw, pitch, roll), in the
/// paper's chart (eq 5) or in the merged model's (see the module docs and
/// [`AttitudeBiases::merged`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AttitudeBiases {
    pub(crate) yaw_rad: f64,
    pub(crate) pitch_rad: f64,
    pub(crate) roll_rad: f64,
    /// `Some(Δθ')`: the merged model's rotation vector `(Δη', −Δψ', Δθ')`, yaw zero.
    pub(crate) merged_azimuth_rad: Option<f64>,
}

impl AttitudeBiases {
    /// From radians; refuses non-finite values.
    pub fn new(yaw_rad: f64, pitch_rad: f64, roll_rad: f64) -> Result<Self, SensorError> {
        Ok(Self {
            yaw_rad: finite("yaw", yaw_rad)?,
            pitch_rad: finite("pitch", pitch_rad)?,
            roll_rad: finite("roll", roll_rad)?,
            merged_azimuth_rad: None,
        })
    }
    /// From degrees.
    pub fn from_degrees(yaw_deg: f64, pitch_deg: f64, roll_deg: f64) -> Result<Self, SensorError> {
        Self::new(
            yaw_deg.to_radians(),
            pitch_deg.to_radians(),
            roll_deg.to_radians(),
        )
    }
    /// The merged model's rotation: `exp([ω]×)` with the rotation vector
    /// `ω = (Δη', −Δψ', Δθ')` (radians; module docs). It carries the merged azimuth `Δθ'`, so
    /// the radar's own azimuth offset must be zero with it; yaw is zero. Refuses non-finite
    /// values.
    pub fn merged(
        azimuth_minus_yaw_rad: f64,
        pitch_rad: f64,
        roll_rad: f64,
    ) -> Result<Self, SensorError> {
        Ok(Self {
            yaw_rad: 0.0,
            pitch_rad: finite("pitch", pitch_rad)?,
            roll_rad: finite("roll", roll_rad)?,
            merged_azimuth_rad: Some(finite("azimuth minus yaw", azimuth_minus_yaw_rad)?),
        })
    }
    /// `Some(Δθ')` for the merged model's chart ([`AttitudeBiases::merged`]), `None` for the
    /// paper's yaw, pitch and roll.
    pub fn merged_azimuth_rad(&self) -> Option<f64> {
        self.merged_azimuth_rad
    }
    /// Yaw `Δφ`, radians (zero in the merged chart).
    pub fn yaw_rad(&self) -> f64 {
        self.yaw_rad
    }
    /// Pitch `Δη`, radians (the merged chart's `Δη'` there).
    pub fn pitch_rad(&self) -> f64 {
        self.pitch_rad
    }
    /// Roll `Δψ`, radians (the merged chart's `Δψ'` there).
    pub fn roll_rad(&self) -> f64 {
        self.roll_rad
    }
    /// `[Δφ, Δη, Δψ]`.
    pub fn to_array(&self) -> [f64; 3] {
        [self.yaw_rad, self.pitch_rad, self.roll_rad]
    }
    /// The same biases multiplied by `s` (used by the second-order checks).
    pub fn scaled(&self, s: f64) -> Self {
        Self {
            yaw_rad: self.yaw_rad * s,
            pitch_rad: self.pitch_rad * s,
            roll_rad: self.roll_rad * s,
            merged_azimuth_rad: self.merged_azimuth_rad.map(|a| a * s),
        }
    }

    /// The merged chart's rotation vector `(Δη', −Δψ', Δθ')`.
    fn rotation_vector(&self) -> Option<Vector3<f64>> {
        self.merged_azimuth_rad
            .map(|a| Vector3::new(self.pitch_rad, -self.roll_rad, a))
    }

    /// The single rotations `T_Δφ`, `T_Δη`, `T_Δψ` (eqs 2–4) and their derivatives.
    fn single_rotations(&self) -> ([Matrix3<f64>; 3], [Matrix3<f64>; 3]) {
        let (sf, cf) = Real::sin_cos(self.yaw_rad);
        let (se, ce) = Real::sin_cos(self.pitch_rad);
        let (ss, cs) = Real::sin_cos(self.roll_rad);
        (
            [
                Matrix3::new(cf, sf, 0.0, -sf, cf, 0.0, 0.0, 0.0, 1.0),
                Matrix3::new(1.0, 0.0, 0.0, 0.0, ce, -se, 0.0, se, ce),
                Matrix3::new(cs, 0.0, -ss, 0.0, 1.0, 0.0, ss, 0.0, cs),
            ],
            [
                Matrix3::new(-sf, cf, 0.0, -cf, -sf, 0.0, 0.0, 0.0, 0.0),
                Matrix3::new(0.0, 0.0, 0.0, 0.0, -se, -ce, 0.0, ce, -se),
                Matrix3::new(-ss, 0.0, -cs, 0.0, 0.0, 0.0, cs, 0.0, -ss),
            ],
        )
    }

    /// The exact platform → ENU rotation: `T_p2ENU = T_Δφ·T_Δη·T_Δψ` (eq 5), or `exp([ω]×)` in
    /// the merged chart.
    pub fn platform_to_enu(&self) -> Matrix3<f64> {
        match self.rotation_vector() {
            Some(w) => Rotation3::new(w).into_inner(),
            None => {
                let r = paper_rotation_lanes(self.yaw_rad, self.pitch_rad, self.roll_rad);
                Matrix3::from_fn(|i, j| r[i][j])
            }
        }
    }

    /// The derivatives of [`AttitudeBiases::platform_to_enu`] with respect to yaw, pitch and
    /// roll at these biases (in the merged chart: its `Δη'`, `Δψ'`, and a yaw turning the
    /// rotation about the local vertical from outside).
    pub fn platform_to_enu_derivatives(&self) -> [Matrix3<f64>; 3] {
        self.platform_to_enu_with_derivatives().1
    }

    /// [`AttitudeBiases::platform_to_enu`] and its derivatives together (one evaluation of the
    /// angles' sines and cosines).
    pub fn platform_to_enu_with_derivatives(&self) -> (Matrix3<f64>, [Matrix3<f64>; 3]) {
        let (q, d, _) = self.rotation_with_derivatives();
        (q, d)
    }

    /// [`AttitudeBiases::platform_to_enu_with_derivatives`] and, in the merged chart, the
    /// derivative with respect to the merged azimuth `Δθ'`.
    pub(crate) fn rotation_with_derivatives(
        &self,
    ) -> (Matrix3<f64>, [Matrix3<f64>; 3], Option<Matrix3<f64>>) {
        match self.rotation_vector() {
            Some(w) => {
                // ∂exp([ω]×)/∂ω_k = [J_l(ω) e_k]× exp([ω]×), J_l the left Jacobian of SO(3).
                let q = Rotation3::new(w).into_inner();
                let j = left_jacobian(&w);
                let d = |k: usize| j.column(k).into_owned().cross_matrix() * q;
                // The outer yaw: T_Δφ(f) = R_z(−f), so ∂/∂f at f = 0 is −[e_z]×.
                let yaw = -Vector3::<f64>::z().cross_matrix() * q;
                (q, [yaw, d(0), -d(1)], Some(d(2)))
            }
            None => {
                let ([yaw, pitch, roll], [d_yaw, d_pitch, d_roll]) = self.single_rotations();
                (
                    yaw * pitch * roll,
                    [
                        d_yaw * pitch * roll,
                        yaw * d_pitch * roll,
                        yaw * pitch * d_roll,
                    ],
                    None,
                )
            }
        }
    }

    /// The first-order skew matrix `Δ` of eq 9, `T_p2ENU ≈ I + Δ` (`[ω]×` in the merged chart).
    pub fn skew(&self) -> Matrix3<f64> {
        match self.rotation_vector() {
            Some(w) => w.cross_matrix(),
            None => {
                let (f, e, s) = (self.yaw_rad, self.pitch_rad, self.roll_rad);
                Matrix3::new(0.0, f, -s, -f, 0.0, -e, s, e, 0.0)
            }
        }
    }
}

/// The left Jacobian of SO(3), `J_l(ω) = I + b [ω]× + c [ω]×²` with `b = (1 − cos θ)/θ²` and
/// `c = (θ − sin θ)/θ³`, `θ = |ω|`: `exp([ω + δ]×) ≈ exp([J_l(ω) δ]×) exp([ω]×)`.
fn left_jacobian(w: &Vector3<f64>) -> Matrix3<f64> {
    let t = w.norm();
    let half = 0.5 * t;
    // 1 − cos θ = 2 sin²(θ/2) keeps its digits at small θ; θ − sin θ is summed as a series there.
    let b = if half > 0.0 {
        0.5 * (half.sin() / half).powi(2)
    } else {
        0.5
    };
    let t2 = t * t;
    let c = if t < 0.05 {
        1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0
    } else {
        (t - t.sin()) / (t2 * t)
    };
    let k = w.cross_matrix();
    Matrix3::identity() + k * b + k * k * c
}

/// A 3×3 matrix over [`Real`], by rows.
pub type Rows3<T> = [[T; 3]; 3];

/// The rows of an nalgebra 3×3 matrix.
pub fn rows_of(m: &Matrix3<f64>) -> Rows3<f64> {
    std::array::from_fn(|i| std::array::from_fn(|k| m[(i, k)]))
}

/// `a·b` over [`Real`], each entry `a_i0·b_0j + a_i1·b_1j + a_i2·b_2j` summed from the left:
/// the order of nalgebra's `Matrix3 * Matrix3`, so that for `f64` the bits are nalgebra's
/// (tested), and with [`F64x4`](registration_frames::lanes::F64x4) each lane's.
#[inline(always)]
pub fn mat3_mul<T: Real>(a: &Rows3<T>, b: &Rows3<T>) -> Rows3<T> {
    each3(|i| each3(|j| a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j]))
}

/// `a·x` over [`Real`], in the order of nalgebra's `Matrix3 * Vector3` (see [`mat3_mul`]).
#[inline(always)]
pub fn mat3_vec<T: Real>(a: &Rows3<T>, x: [T; 3]) -> [T; 3] {
    each3(|i| a[i][0] * x[0] + a[i][1] * x[1] + a[i][2] * x[2])
}

/// The paper chart's platform → ENU rotation `T_Δφ·T_Δη·T_Δψ` (eqs 2–5) over [`Real`]:
/// [`AttitudeBiases::platform_to_enu`] outside the merged chart (which calls this for `f64`),
/// and with [`F64x4`](registration_frames::lanes::F64x4) four attitudes at once, lane for lane
/// the same bits.
#[inline(always)]
pub fn paper_rotation_lanes<T: Real>(yaw_rad: T, pitch_rad: T, roll_rad: T) -> Rows3<T> {
    let (sf, cf) = yaw_rad.sin_cos();
    let (se, ce) = pitch_rad.sin_cos();
    let (ss, cs) = roll_rad.sin_cos();
    let (o, z) = (T::splat(1.0), T::splat(0.0));
    let yaw = [[cf, sf, z], [-sf, cf, z], [z, z, o]];
    let pitch = [[o, z, z], [z, ce, -se], [z, se, ce]];
    let roll = [[cs, z, -ss], [z, o, z], [ss, z, cs]];
    mat3_mul(&mat3_mul(&yaw, &pitch), &roll)
}

/// The rotation vector of a rotation matrix (angle below π), from its quaternion with `atan2`
/// (an angle from `acos` of the trace loses half its digits near zero).
pub(crate) fn rotation_vector_of(q: &Matrix3<f64>) -> Vector3<f64> {
    let u = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*q));
    let (mut w, mut v) = (u.scalar(), u.imag());
    if w < 0.0 {
        w = -w;
        v = -v;
    }
    let n = v.norm();
    if n == 0.0 {
        return Vector3::zeros();
    }
    v * (2.0 * n.atan2(w) / n)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use registration_frames::lanes::F64x4;

    fn bits3(m: &Matrix3<f64>) -> Vec<u64> {
        m.iter().map(|v| v.to_bits()).collect()
    }

    proptest! {
        /// The rotation over `Real` is nalgebra's product of the single rotations bit for bit
        /// (signed zeros included), and four lanes are four rotations.
        #[test]
        fn the_paper_rotation_is_nalgebras_product_and_lanes_are_scalars(
            angles in proptest::array::uniform4((
                prop_oneof![Just(0.0), Just(-0.0), -0.2f64..0.2, -7.0f64..7.0],
                prop_oneof![Just(0.0), -0.2f64..0.2, -7.0f64..7.0],
                prop_oneof![Just(-0.0), -0.2f64..0.2, -7.0f64..7.0],
            )),
            x in proptest::array::uniform3(-1e5f64..1e5),
        ) {
            let lanes = paper_rotation_lanes(
                F64x4(angles.map(|a| a.0)),
                F64x4(angles.map(|a| a.1)),
                F64x4(angles.map(|a| a.2)),
            );
            let xl = x.map(F64x4::splat);
            let rotated = mat3_vec(&lanes, xl);
            for (l, &(yaw, pitch, roll)) in angles.iter().enumerate() {
                let a = AttitudeBiases::new(yaw, pitch, roll).unwrap();
                let ([t_yaw, t_pitch, t_roll], _) = a.single_rotations();
                let nalgebra = t_yaw * t_pitch * t_roll;
                let ours = a.platform_to_enu();
                prop_assert_eq!(bits3(&ours), bits3(&nalgebra));
                let lane = Matrix3::from_fn(|i, j| lanes[i][j].0[l]);
                prop_assert_eq!(bits3(&lane), bits3(&ours));
                let v = nalgebra * Vector3::from(x);
                for i in 0..3 {
                    prop_assert_eq!(rotated[i].0[l].to_bits(), v[i].to_bits());
                }
            }
        }
    }

    fn merged(c: f64, e: f64, s: f64) -> AttitudeBiases {
        AttitudeBiases::merged(c, e, s).unwrap()
    }

    #[test]
    fn the_merged_chart_agrees_with_the_euler_chart_to_first_order() {
        for (c, e, s) in [(0.0, 0.0, 0.0), (-0.03, 0.02, 0.015), (1e-9, -2e-9, 3e-9)] {
            let m = merged(c, e, s);
            let euler = AttitudeBiases::new(-c, e, s).unwrap();
            let n = (c * c + e * e + s * s).sqrt();
            let diff = (m.platform_to_enu() - euler.platform_to_enu()).norm();
            assert!(diff <= 2.0 * n * n + 1e-15, "{diff} for {n}");
            assert!((m.skew() - euler.skew()).norm() < 1e-15);
        }
    }

    #[test]
    fn a_pure_tilt_has_no_merged_azimuth() {
        // Pitch and roll of 3° each in the Euler chart: an azimuth of about e·s/2 there.
        let tilt = AttitudeBiases::new(0.0, 0.05, 0.05)
            .unwrap()
            .platform_to_enu();
        let w = rotation_vector_of(&tilt);
        assert!(w.z.abs() > 1e-3, "{w}");
        // A rotation about a horizontal axis has a horizontal rotation vector.
        let axis = Vector3::new(0.6, -0.8, 0.0);
        let r = Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), 0.07);
        let w = rotation_vector_of(r.matrix());
        assert!(w.z.abs() < 1e-16 && (w.norm() - 0.07).abs() < 1e-16, "{w}");
    }

    #[test]
    fn the_rotation_vector_round_trips_at_every_size() {
        for scale in [0.0, 1e-12, 1e-7, 1e-3, 0.05, 0.5, 2.0] {
            let w = Vector3::new(0.3, -0.5, 0.81) * scale;
            let back = rotation_vector_of(Rotation3::new(w).matrix());
            assert!(
                (back - w).norm() <= 1e-15 * (1.0 + w.norm()),
                "{scale}: {back} vs {w}"
            );
        }
    }

    #[test]
    fn derivatives_match_finite_differences_in_both_charts() {
        let h = 1e-6;
        for chart in [false, true] {
            let make = |a: f64, y: f64, e: f64, s: f64| {
                if chart {
                    merged(a, e, s)
                } else {
                    AttitudeBiases::new(y, e, s).unwrap()
                }
            };
            let (c0, y0, e0, s0) = (0.034, if chart { 0.0 } else { 0.02 }, 0.017, -0.021);
            let (q, d, da) = make(c0, y0, e0, s0).rotation_with_derivatives();
            assert!((q - make(c0, y0, e0, s0).platform_to_enu()).norm() == 0.0);
            let central = |f: &dyn Fn(f64) -> AttitudeBiases| {
                (f(h).platform_to_enu() - f(-h).platform_to_enu()) / (2.0 * h)
            };
            let de = central(&|x| make(c0, y0, e0 + x, s0));
            let ds = central(&|x| make(c0, y0, e0, s0 + x));
            assert!(
                (de - d[1]).norm() < 1e-9,
                "chart {chart}: {}",
                (de - d[1]).norm()
            );
            assert!(
                (ds - d[2]).norm() < 1e-9,
                "chart {chart}: {}",
                (ds - d[2]).norm()
            );
            if chart {
                let dc = central(&|x| make(c0 + x, 0.0, e0, s0));
                assert!((dc - da.unwrap()).norm() < 1e-9);
                // The yaw column: a yaw turning Q from outside, T_Δφ(f) = R_z(−f).
                let outer = |f: f64| AttitudeBiases::new(f, 0.0, 0.0).unwrap().platform_to_enu();
                let dy = (outer(h) * q - outer(-h) * q) / (2.0 * h);
                assert!((dy - d[0]).norm() < 1e-9);
            } else {
                let dy = central(&|x| make(c0, y0 + x, e0, s0));
                assert!((dy - d[0]).norm() < 1e-9);
                assert!(da.is_none());
            }
        }
    }

    #[test]
    fn the_left_jacobian_is_smooth_across_its_series_switch() {
        for t in [0.049_999_999, 0.050_000_001] {
            let w = Vector3::new(t, 0.0, 0.0);
            let j = left_jacobian(&w);
            // About its own axis J_l is the identity; across it, b = (1 − cos θ)/θ².
            assert!((j * w - w).norm() < 1e-17);
            let b = (1.0 - t.cos()) / (t * t);
            assert!((j[(2, 1)] - b * t).abs() < 1e-12, "{t}");
        }
    }

    #[test]
    fn merged_refuses_non_finite_values() {
        assert!(AttitudeBiases::merged(f64::NAN, 0.0, 0.0).is_err());
        assert!(AttitudeBiases::merged(0.0, f64::INFINITY, 0.0).is_err());
        assert!(AttitudeBiases::merged(0.0, 0.0, f64::NAN).is_err());
    }
}
