//! The registration equation for one synchronous pair (eqs 14–18).

use nalgebra::{Matrix3, SMatrix, Vector3};
use registration_frames::EnuFrame;
use registration_sensor::{FirstOrder, Measurement, MeasurementNoise};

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
        // Difference the site positions first: both are ~6.4e6 m, their difference is small.
        let z = (radar2.site.origin_ecef().vector() - radar1.site.origin_ecef().vector())
            + (b2.tx - b1.tx);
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

/// `(TC) Σ (TC)ᵀ` for diagonal `Σ`.
fn weighted_gram(tc: &Matrix3<f64>, noise: &MeasurementNoise) -> Matrix3<f64> {
    let s = [noise.range_m(), noise.azimuth_rad(), noise.elevation_rad()];
    let mut scaled = *tc;
    for (j, sj) in s.iter().enumerate() {
        scaled.column_mut(j).scale_mut(*sj);
    }
    scaled * scaled.transpose()
}
