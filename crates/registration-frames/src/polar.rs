//! Radar polar coordinates ↔ local Cartesian (East, North, Up).

use crate::lanes::Real;
use crate::{FrameError, finite, wrap_two_pi};
use nalgebra::{Matrix3, Vector3};
use std::f64::consts::FRAC_PI_2;

/// Range (m), azimuth from North clockwise (rad, in \[0, 2π)) and elevation (rad, in \[−π/2, π/2\]).
///
/// At the zenith or nadir (`x = y = 0`) the azimuth is undefined; [`Polar::from_cartesian`] then
/// returns azimuth 0 and elevation ±90°. At the origin it returns all zeros.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Polar {
    range_m: f64,
    azimuth_rad: f64,
    elevation_rad: f64,
}

impl Polar {
    /// From radians. Refuses non-finite values, negative range and `|elevation| > π/2`; the
    /// azimuth is wrapped into \[0, 2π).
    pub fn new(range_m: f64, azimuth_rad: f64, elevation_rad: f64) -> Result<Self, FrameError> {
        finite("range", range_m)?;
        finite("azimuth", azimuth_rad)?;
        finite("elevation", elevation_rad)?;
        if range_m < 0.0 {
            return Err(FrameError::NegativeRange { range_m });
        }
        if elevation_rad.abs() > FRAC_PI_2 {
            return Err(FrameError::ElevationOutOfRange {
                elevation_deg: elevation_rad.to_degrees(),
            });
        }
        Ok(Self {
            range_m,
            azimuth_rad: wrap_two_pi(azimuth_rad),
            elevation_rad,
        })
    }

    /// From degrees (azimuth and elevation), range in metres.
    pub fn from_degrees(
        range_m: f64,
        azimuth_deg: f64,
        elevation_deg: f64,
    ) -> Result<Self, FrameError> {
        finite("elevation", elevation_deg)?;
        if elevation_deg.abs() > 90.0 {
            return Err(FrameError::ElevationOutOfRange { elevation_deg });
        }
        Self::new(
            range_m,
            azimuth_deg.to_radians(),
            elevation_deg.to_radians().clamp(-FRAC_PI_2, FRAC_PI_2),
        )
    }

    /// Polar coordinates of a Cartesian ENU vector (see the type docs for the zenith).
    pub fn from_cartesian(enu_m: &Vector3<f64>) -> Self {
        let horizontal = hypot(enu_m.x, enu_m.y);
        let azimuth_rad = if horizontal == 0.0 {
            0.0
        } else {
            wrap_two_pi(Real::atan2(enu_m.x, enu_m.y))
        };
        let elevation_rad = if horizontal == 0.0 && enu_m.z == 0.0 {
            0.0
        } else {
            Real::atan2(enu_m.z, horizontal)
        };
        Self {
            range_m: enu_m.norm(),
            azimuth_rad,
            elevation_rad,
        }
    }

    /// Range, metres.
    pub fn range_m(&self) -> f64 {
        self.range_m
    }
    /// Azimuth from North, clockwise, radians in \[0, 2π).
    pub fn azimuth_rad(&self) -> f64 {
        self.azimuth_rad
    }
    /// Elevation above the horizontal, radians.
    pub fn elevation_rad(&self) -> f64 {
        self.elevation_rad
    }
    /// Azimuth, degrees in \[0°, 360°).
    pub fn azimuth_deg(&self) -> f64 {
        self.azimuth_rad.to_degrees()
    }
    /// Elevation, degrees.
    pub fn elevation_deg(&self) -> f64 {
        self.elevation_rad.to_degrees()
    }
    /// Cartesian East, North, Up, metres.
    pub fn to_cartesian(&self) -> Vector3<f64> {
        polar_to_cartesian(self.range_m, self.azimuth_rad, self.elevation_rad)
    }
    /// Jacobian of the polar → Cartesian map at this point (see [`polar_jacobian`]).
    pub fn jacobian(&self) -> Matrix3<f64> {
        polar_jacobian(self.range_m, self.azimuth_rad, self.elevation_rad)
    }
}

/// `√(a² + b²)`: `(a·a + b·b).sqrt()` where the squares neither overflow nor underflow (within
/// an ulp or so of [`f64::hypot`], at a fraction of its cost), else [`f64::hypot`] itself.
#[inline]
pub fn hypot(a: f64, b: f64) -> f64 {
    let s = a * a + b * b;
    if s.is_finite() && s >= f64::MIN_POSITIVE {
        s.sqrt()
    } else {
        a.hypot(b)
    }
}

/// `x = r sinθ cosε`, `y = r cosθ cosε`, `z = r sinε` (no range checks: any real input).
#[inline]
pub fn polar_to_cartesian(range_m: f64, azimuth_rad: f64, elevation_rad: f64) -> Vector3<f64> {
    polar_to_cartesian_lanes(range_m, azimuth_rad, elevation_rad).into()
}

/// [`polar_to_cartesian`] over [`Real`]: with [`crate::lanes::F64x4`], four plots at once, lane
/// for lane the bits of [`polar_to_cartesian`] (which is this function for `f64`).
#[inline(always)]
pub fn polar_to_cartesian_lanes<T: Real>(range_m: T, azimuth_rad: T, elevation_rad: T) -> [T; 3] {
    let (st, ct) = azimuth_rad.sin_cos();
    let (se, ce) = elevation_rad.sin_cos();
    [range_m * st * ce, range_m * ct * ce, range_m * se]
}

/// Jacobian of [`polar_to_cartesian`]; its columns are `∂/∂r`, `∂/∂θ`, `∂/∂ε`:
/// `[sinθ cosε, cosθ cosε, sinε]`, `[y, −x, 0]`, `[−r sinθ sinε, −r cosθ sinε, r cosε]`.
#[inline]
pub fn polar_jacobian(range_m: f64, azimuth_rad: f64, elevation_rad: f64) -> Matrix3<f64> {
    let j = polar_jacobian_lanes(range_m, azimuth_rad, elevation_rad);
    Matrix3::from_fn(|i, k| j[i][k])
}

/// [`polar_jacobian`] over [`Real`], by rows (`j[i][k]` is row `i`, column `k`): with
/// [`crate::lanes::F64x4`], four plots at once, lane for lane the bits of [`polar_jacobian`]
/// (which is this function for `f64`).
#[inline(always)]
pub fn polar_jacobian_lanes<T: Real>(range_m: T, azimuth_rad: T, elevation_rad: T) -> [[T; 3]; 3] {
    let (st, ct) = azimuth_rad.sin_cos();
    let (se, ce) = elevation_rad.sin_cos();
    let r = range_m;
    [
        [st * ce, r * ct * ce, -r * st * se],
        [ct * ce, -r * st * ce, -r * ct * se],
        [se, T::splat(0.0), r * ce],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hypot_is_f64_hypot_within_an_ulp_at_every_scale() {
        let mut worst = 0.0f64;
        for ea in (-320..=305).step_by(5) {
            for eb in (-320..=305).step_by(7) {
                for (ma, mb) in [(1.0, 1.0), (1.7, -0.3), (-9.99, 4.2)] {
                    let (a, b) = (ma * 10f64.powi(ea), mb * 10f64.powi(eb));
                    let (fast, exact) = (hypot(a, b), a.hypot(b));
                    assert!(fast.is_finite() == exact.is_finite(), "{a} {b}");
                    if exact > 0.0 && exact.is_finite() {
                        worst = worst.max((fast - exact).abs() / (exact * f64::EPSILON));
                    }
                }
            }
        }
        assert!(worst <= 1.0, "{worst} ulp");
        assert_eq!(hypot(0.0, 0.0), 0.0);
        assert_eq!(hypot(3.0, 4.0), 5.0);
        assert!(hypot(f64::NAN, 1.0).is_nan());
        assert_eq!(hypot(f64::INFINITY, 1.0), f64::INFINITY);
    }

    #[test]
    fn zenith_and_origin_are_defined() {
        let p = Polar::from_cartesian(&Vector3::new(0.0, 0.0, 5.0));
        assert_eq!((p.azimuth_rad(), p.elevation_rad()), (0.0, FRAC_PI_2));
        let p = Polar::from_cartesian(&Vector3::zeros());
        assert_eq!(
            (p.range_m(), p.azimuth_rad(), p.elevation_rad()),
            (0.0, 0.0, 0.0)
        );
    }

    #[test]
    fn azimuth_is_clockwise_from_north() {
        let east = Polar::from_cartesian(&Vector3::new(1.0, 0.0, 0.0));
        assert!((east.azimuth_deg() - 90.0).abs() < 1e-12);
        let west = Polar::from_cartesian(&Vector3::new(-1.0, 0.0, 0.0));
        assert!((west.azimuth_deg() - 270.0).abs() < 1e-12);
    }

    #[test]
    fn bad_polar_refused() {
        assert!(matches!(
            Polar::new(-1.0, 0.0, 0.0),
            Err(FrameError::NegativeRange { .. })
        ));
        assert!(matches!(
            Polar::from_degrees(1.0, 0.0, 91.0),
            Err(FrameError::ElevationOutOfRange { .. })
        ));
        assert!(matches!(
            Polar::new(f64::NAN, 0.0, 0.0),
            Err(FrameError::NonFinite { .. })
        ));
        assert!(
            (Polar::from_degrees(1.0, -90.0, 0.0).unwrap().azimuth_deg() - 270.0).abs() < 1e-12
        );
    }
}
