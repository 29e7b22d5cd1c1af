//! The exact inverse of the forward model (rectification) and its Jacobians.

use super::*;

/// The exact inverse of the forward model ("rectification"): a measurement and bias values → the
/// target's position in the radar's ENU frame, `T_p2ENU · f((r − Δr)/(1 + k_r), θ − Δθ, ε − Δε)`.
///
/// With noise-free data and the true biases it returns the true position.
///
/// The corrected range `ρ = (r − Δr)/(1 + k_r)` is deliberately not clamped. It is negative only
/// when the bias values exceed what the measured range allows (`r < Δr`: no target at those
/// biases gives such a plot, so it means a poor estimate or an outlier); the result is then the
/// smooth continuation of the formula, the point at distance `|ρ|` reflected through the radar,
/// which is what [`rectify_with_jacobian`]'s derivatives describe and what a filter relinearising
/// at an estimate needs. Callers that must reject such plots check `m.range_m() < offset.range_m()`
/// first; clamping `ρ` to 0 would put the plot at the radar and break the derivatives.
pub fn rectify(m: &Measurement, offset: &OffsetBiases, attitude: &AttitudeBiases) -> Vector3<f64> {
    let xp = remove_offsets(m, offset);
    attitude.platform_to_enu() * xp
}

/// The first step of [`rectify`]: the plot with its offset biases removed, in the platform frame
/// (`rectify(m, o, a) = a.platform_to_enu() * rectify_offsets(m, o)`, the same numbers), for
/// callers that rectify a plot with one offset and several attitudes, or many plots with one
/// attitude.
pub fn rectify_offsets(m: &Measurement, offset: &OffsetBiases) -> Vector3<f64> {
    remove_offsets(m, offset)
}

/// [`rectify`] and its exact Jacobians at the given bias values (for filters that relinearise at
/// their estimate rather than at zero bias).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RectifyJacobian {
    /// The rectified position in the radar's ENU frame, metres.
    pub x: Vector3<f64>,
    /// Derivatives with respect to `[Δr, k_r, Δθ, Δε]`.
    pub offsets: Matrix3x4<f64>,
    /// Derivatives with respect to `[Δφ, Δη, Δψ]`.
    pub attitude: Matrix3<f64>,
    /// Derivatives with respect to the measured `[r, θ, ε]`.
    pub measurement: Matrix3<f64>,
}

/// [`rectify`] with its exact Jacobians (see [`RectifyJacobian`]); a negative corrected range is
/// kept, as in [`rectify`].
pub fn rectify_with_jacobian(
    m: &Measurement,
    offset: &OffsetBiases,
    attitude: &AttitudeBiases,
) -> RectifyJacobian {
    let g = 1.0 + offset.range_gain;
    let rho = (m.range_m() - offset.range_m) / g;
    let theta = m.azimuth_rad() - offset.azimuth_rad;
    let eps = m.elevation_rad() - offset.elevation_rad;
    let j = polar_jacobian(rho, theta, eps);
    let xp = j.column(0) * rho;
    let (t, d, d_merged) = attitude.rotation_with_derivatives();
    let tj = t * j;
    let mut offsets = Matrix3x4::zeros();
    offsets.set_column(0, &(tj.column(0) * (-1.0 / g)));
    offsets.set_column(1, &(tj.column(0) * (-rho / g)));
    // In the merged chart the azimuth is inside the rotation (the plot's own offset is zero).
    match d_merged {
        Some(da) => offsets.set_column(2, &(da * xp)),
        None => offsets.set_column(2, &-tj.column(1)),
    }
    offsets.set_column(3, &-tj.column(2));
    let att = Matrix3::from_columns(&[d[0] * xp, d[1] * xp, d[2] * xp]);
    let mut meas = tj;
    meas.column_mut(0).scale_mut(1.0 / g);
    RectifyJacobian {
        x: t * xp,
        offsets,
        attitude: att,
        measurement: meas,
    }
}

/// The paper's rectification (section 3, Fig 10): the azimuth is corrected by the merged estimate
/// `azimuth_minus_yaw_rad = Δθ − Δφ` and yaw is set to zero; with pitch and roll given, the three
/// angles are the merged chart's rotation ([`AttitudeBiases::merged`]), without them
/// (`None`: as OBEM, which does not estimate them) the azimuth offset alone. A negative corrected
/// range is kept, as in [`rectify`].
pub fn rectify_merged(
    m: &Measurement,
    range_m: f64,
    range_gain: f64,
    azimuth_minus_yaw_rad: f64,
    elevation_rad: f64,
    pitch_roll_rad: Option<(f64, f64)>,
) -> Vector3<f64> {
    let offset = |azimuth_rad| OffsetBiases {
        range_m,
        range_gain,
        azimuth_rad,
        elevation_rad,
    };
    match pitch_roll_rad {
        None => remove_offsets(m, &offset(azimuth_minus_yaw_rad)),
        Some((pitch_rad, roll_rad)) => {
            // Not validated: a non-finite angle gives a non-finite point, as without pitch.
            let a = AttitudeBiases {
                yaw_rad: 0.0,
                pitch_rad,
                roll_rad,
                merged_azimuth_rad: Some(azimuth_minus_yaw_rad),
            };
            a.platform_to_enu() * remove_offsets(m, &offset(0.0))
        }
    }
}

/// The merged model's angles exactly equivalent to an azimuth offset and an attitude: the
/// `(Δθ', Δη', Δψ')` whose merged-chart rotation ([`AttitudeBiases::merged`], used by
/// [`rectify_merged`]) turns every plot as [`rectify`] does with azimuth offset `azimuth_rad`
/// and attitude `attitude`.
///
/// Both rectifications apply one rotation to the plot with its range and elevation offsets
/// removed: `Q = T_p2ENU T_Δφ(−Δθ)` (an azimuth offset turns the plot about the platform's
/// vertical, as a yaw of `−Δθ` inside the attitude would) and `exp([ω]×)`; so
/// `ω = (Δη', −Δψ', Δθ')` is the rotation vector of `Q`. To first order `Δθ' = Δθ − Δφ`,
/// `Δη' = Δη`, `Δψ' = Δψ` (Proposition 1); beyond it, for yaw 2°, pitch 1°, roll 1° and no
/// azimuth offset, `(Δθ', Δη', Δψ') ≈ (−2.00863°, 0.98242°, 1.01733°)` (the Euler chart
/// `T_Δη' T_Δψ' T_Δφ(−Δθ')` would give (−2.00002°, 0.9645°, 1.0343°)).
pub fn merged_equivalent(azimuth_rad: f64, attitude: &AttitudeBiases) -> MergedAngles {
    let inner = AttitudeBiases {
        yaw_rad: -azimuth_rad,
        pitch_rad: 0.0,
        roll_rad: 0.0,
        merged_azimuth_rad: None,
    };
    let w = attitude::rotation_vector_of(&(attitude.platform_to_enu() * inner.platform_to_enu()));
    MergedAngles {
        azimuth_minus_yaw_rad: w.z,
        pitch_rad: w.x,
        roll_rad: -w.y,
    }
}

/// The merged model's angles of one radar (see [`merged_equivalent`]), radians.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MergedAngles {
    /// The merged azimuth angle `Δθ'` (first order `Δθ − Δφ`): the rotation vector's vertical
    /// component.
    pub azimuth_minus_yaw_rad: f64,
    /// Pitch `Δη'` (first order `Δη`): the rotation vector's East component.
    pub pitch_rad: f64,
    /// Roll `Δψ'` (first order `Δψ`): minus the rotation vector's North component.
    pub roll_rad: f64,
}

/// The ECEF position of a rectified measurement.
pub fn rectify_ecef(
    site: &EnuFrame,
    m: &Measurement,
    offset: &OffsetBiases,
    attitude: &AttitudeBiases,
) -> Ecef {
    site.point(rectify(m, offset, attitude)).to_ecef()
}

fn remove_offsets(m: &Measurement, o: &OffsetBiases) -> Vector3<f64> {
    rectify_offsets_lanes(
        [m.range_m(), m.azimuth_rad(), m.elevation_rad()],
        [o.range_m, o.range_gain, o.azimuth_rad, o.elevation_rad],
    )
    .into()
}

/// [`rectify_offsets`] over [`Real`], from a plot's `[r, θ, ε]` (metres, radians) and the
/// offsets `[Δr, k_r, Δθ, Δε]`: with [`F64x4`](registration_frames::lanes::F64x4), four plots at
/// once, lane for lane the bits of [`rectify_offsets`] (which is this function for `f64`).
#[inline(always)]
pub fn rectify_offsets_lanes<T: Real>(plot: [T; 3], offset: [T; 4]) -> [T; 3] {
    polar_to_cartesian_lanes(
        (plot[0] - offset[0]) / (T::splat(1.0) + offset[1]),
        plot[1] - offset[2],
        plot[2] - offset[3],
    )
}
