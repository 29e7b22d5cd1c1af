//! The registration equation for one synchronous pair (eqs 14–18), in the paper's two-radar
//! layout; [`crate::Observation`] is the same for any number of radars.

use crate::observation::weighted_gram;
use nalgebra::{Matrix3, SMatrix, Vector3};
use registration_frames::EnuFrame;
use registration_sensor::{
    FirstOrder, FirstOrderEcef, Measurement, MeasurementNoise, rectify_with_jacobian,
};

/// Number of columns of the full first-order model `[T_1A_1, −T_2A_2, D_1, −D_2]`.
pub const FULL_COLUMNS: usize = 14;

/// One radar's part of a synchronous pair.
#[derive(Debug, Clone, Copy)]
pub struct RadarObservation<'a> {
    /// The raw measurement.
    pub measurement: Measurement,
    /// The radar's local ENU frame at the measurement time (its position is known exactly).
    pub site: &'a EnuFrame,
    /// The radar's measurement noise σ.
    pub noise: MeasurementNoise,
}

/// `Z`, `R` and the fourteen first-order columns for one synchronous pair.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairBlocks {
    /// `Z = X_2s − X_1s + T_2X_2 − T_1X_1`, metres (ECEF).
    pub z: Vector3<f64>,
    /// `[T_1A_1, −T_2A_2, D_1, −D_2]`: columns for `[Δr1, k1, Δθ1, Δε1, Δr2, k2, Δθ2, Δε2,
    /// Δφ1, Δη1, Δψ1, Δφ2, Δη2, Δψ2]`.
    pub columns: SMatrix<f64, 3, FULL_COLUMNS>,
    /// `R = T_1C_1Σ_1C_1ᵀT_1ᵀ + T_2C_2Σ_2C_2ᵀT_2ᵀ`, m².
    pub r: Matrix3<f64>,
}

impl PairBlocks {
    /// Builds the blocks for radar 1's and radar 2's observations of the same target.
    pub fn new(radar1: &RadarObservation<'_>, radar2: &RadarObservation<'_>) -> Self {
        let t1 = radar1.site.enu_to_ecef_rotation();
        let t2 = radar2.site.enu_to_ecef_rotation();
        let b1 = FirstOrder::at(&radar1.measurement).in_ecef(&t1);
        let b2 = FirstOrder::at(&radar2.measurement).in_ecef(&t2);
        Self::assemble(radar1, radar2, &b1, &b2, b1.tx, b2.tx)
    }

    /// The blocks of an iterated (relinearised) filter: the exact rectification of both plots and
    /// its Jacobians at the bias values `biases` (the current estimate), as the pseudo-measurement
    /// `Z̃ = H̃ b − F(b)` with `F(b) = X_1s + T_1 g_1(b_1) − X_2s − T_2 g_2(b_2)` and `H̃ = ∂F/∂b`,
    /// so that `Z̃ = H̃ β` to first order around `b` rather than around zero. At `b = 0` these are
    /// the paper's blocks.
    pub fn at_estimate(
        radar1: &RadarObservation<'_>,
        radar2: &RadarObservation<'_>,
        biases: &[crate::TrueBiases; 2],
    ) -> Self {
        let obs = [radar1, radar2];
        let mut columns = SMatrix::<f64, 3, FULL_COLUMNS>::zeros();
        let mut f = radar1.site.origin_ecef().vector() - radar2.site.origin_ecef().vector();
        let mut b_full = [0.0; FULL_COLUMNS];
        let mut r = Matrix3::zeros();
        for i in 0..2 {
            let o = obs[i];
            let t = o.site.enu_to_ecef_rotation();
            let j = rectify_with_jacobian(&o.measurement, &biases[i].offset, &biases[i].attitude);
            let sign = if i == 0 { 1.0 } else { -1.0 };
            f += t * j.x * sign;
            columns
                .fixed_view_mut::<3, 4>(0, 4 * i)
                .copy_from(&(t * j.offsets * sign));
            columns
                .fixed_view_mut::<3, 3>(0, 8 + 3 * i)
                .copy_from(&(t * j.attitude * sign));
            // In the merged chart the azimuth slot holds the rotation's `Δθ'`.
            let b = biases[i].to_array();
            b_full[4 * i..4 * i + 4].copy_from_slice(&b[..4]);
            b_full[8 + 3 * i..11 + 3 * i].copy_from_slice(&b[4..]);
            r += weighted_gram(&(t * j.measurement), &o.noise);
        }
        let z = columns * nalgebra::SVector::<f64, FULL_COLUMNS>::from(b_full) - f;
        Self { z, columns, r }
    }

    fn assemble(
        radar1: &RadarObservation<'_>,
        radar2: &RadarObservation<'_>,
        b1: &FirstOrderEcef,
        b2: &FirstOrderEcef,
        tx1: Vector3<f64>,
        tx2: Vector3<f64>,
    ) -> Self {
        // Difference the site positions first: both are ~6.4e6 m, their difference is small.
        let z =
            (radar2.site.origin_ecef().vector() - radar1.site.origin_ecef().vector()) + (tx2 - tx1);
        let mut columns = SMatrix::<f64, 3, FULL_COLUMNS>::zeros();
        columns.fixed_view_mut::<3, 4>(0, 0).copy_from(&b1.ta);
        columns.fixed_view_mut::<3, 4>(0, 4).copy_from(&-b2.ta);
        columns.fixed_view_mut::<3, 3>(0, 8).copy_from(&b1.d);
        columns.fixed_view_mut::<3, 3>(0, 11).copy_from(&-b2.d);
        let r = weighted_gram(&b1.tc, &radar1.noise) + weighted_gram(&b2.tc, &radar2.noise);
        Self { z, columns, r }
    }

    /// `H` for a layout: the columns named by `columns`, in order.
    #[inline]
    pub fn h<const N: usize>(&self, columns: &[usize; N]) -> SMatrix<f64, 3, N> {
        SMatrix::<f64, 3, N>::from_fn(|i, j| self.columns[(i, columns[j])])
    }
}
