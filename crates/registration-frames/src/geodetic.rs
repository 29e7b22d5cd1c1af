//! ECEF → geodetic: Bowring's iteration (crate docs), written once over [`Real`] for one point
//! ([`Ecef::to_geodetic`]) or [`LANES`] points at a time ([`Ecef::to_geodetic_lanes`]), with the
//! same numbers.

use crate::lanes::{F64x4, LANES, Real};
use crate::wgs84::{A_M, B_M, E2, EP2, F};
use crate::{
    ECEF_TO_GEODETIC_MAX_ITERATIONS, Ecef, FrameError, Geodetic, MIN_GEOCENTRIC_DISTANCE_M, finite,
    hypot,
};
use std::f64::consts::PI;

/// What Bowring's iteration gives at a point: the latitude as `atan2(num, den)`, its sine and
/// cosine (`num`, `den` normalised), and the height.
struct Latitude<T> {
    num: T,
    den: T,
    height_m: T,
}

/// Bowring's iteration at distance `p` from the polar axis and height `z` over the equatorial
/// plane (metres), lane by lane until each lane converges.
#[inline(always)]
fn bowring<T: Real>(p: T, z: T) -> Latitude<T> {
    let one_f = T::splat(1.0 - F);
    // Parametric latitude β (as sin, cos) guessed from the sphere, then Bowring's update.
    // β follows from the latitude without trigonometry: tan β = (1 − f) tan L.
    let (mut sb, mut cb) = {
        let n = z.hypot(one_f * p);
        (z / n, one_f * p / n)
    };
    let nan = T::splat(f64::NAN);
    let (mut num, mut den, mut sl, mut cl) = (nan, nan, nan, nan);
    let mut done = T::not(T::all_true());
    for _ in 0..ECEF_TO_GEODETIC_MAX_ITERATIONS {
        let next_num = z + T::splat(EP2 * B_M) * sb * sb * sb;
        let next_den = p - T::splat(E2 * A_M) * cb * cb * cb;
        let n = next_num.hypot(next_den);
        let (s, c) = (next_num / n, next_den / n);
        // The sine of the latitude's step. Convergence is at least linear with ratio < 1e-2
        // (cubic near the surface): a step below 1e-14 rad leaves an error far below it.
        let step = (s * cl - c * sl).abs();
        let live = T::not(done);
        num = T::select(live, next_num, num);
        den = T::select(live, next_den, den);
        sl = T::select(live, s, sl);
        cl = T::select(live, c, cl);
        done = T::or(done, step.le(T::splat(1e-14)));
        if T::all(done) {
            break;
        }
        // A unit vector scaled by at most 1: no overflow or underflow.
        let n = (cl * cl + T::splat((1.0 - F) * (1.0 - F)) * sl * sl).sqrt();
        let live = T::not(done);
        sb = T::select(live, one_f * sl / n, sb);
        cb = T::select(live, cl / n, cb);
    }
    let one = T::splat(1.0);
    Latitude {
        num,
        den,
        height_m: p * cl + z * sl - T::splat(A_M) * (one - T::splat(E2) * sl * sl).sqrt(),
    }
}

/// The longitude of `(x, y)` at distance `p` from the polar axis: 0 on the axis, in (−π, π\].
#[inline(always)]
fn longitude<T: Real>(x: T, y: T, p: T) -> T {
    let zero = T::splat(0.0);
    let lon = T::select(p.le(zero), zero, y.atan2(x));
    let pi = T::splat(PI);
    T::select(lon.le(-pi), pi, lon)
}

impl Ecef {
    /// The distance from the polar axis, for a point that has a geodetic position (finite, not
    /// near the Earth's centre).
    fn axis_distance(&self) -> Result<f64, FrameError> {
        let [x, y, z] = [self.0.x, self.0.y, self.0.z];
        for (field, v) in [("ECEF x", x), ("ECEF y", y), ("ECEF z", z)] {
            finite(field, v)?;
        }
        let p = hypot(x, y);
        let distance_m = hypot(p, z);
        if distance_m < MIN_GEOCENTRIC_DISTANCE_M {
            return Err(FrameError::NearEarthCentre { distance_m });
        }
        Ok(p)
    }

    /// Geodetic position (Bowring's iteration to convergence; see the crate docs).
    ///
    /// On the polar axis the longitude is set to 0. Points closer than
    /// [`MIN_GEOCENTRIC_DISTANCE_M`] to the Earth's centre give [`FrameError::NearEarthCentre`].
    pub fn to_geodetic(&self) -> Result<Geodetic, FrameError> {
        let p = self.axis_distance()?;
        let lat = bowring(p, self.0.z);
        Ok(Geodetic {
            lat_rad: Real::atan2(lat.num, lat.den),
            lon_rad: longitude(self.0.x, self.0.y, p),
            height_m: lat.height_m,
        })
    }

    /// [`Ecef::to_geodetic`] of [`LANES`] points at once, in SIMD lanes: point for point the same
    /// numbers and errors, in about a third of the time.
    pub fn to_geodetic_lanes(points: &[Ecef; LANES]) -> [Result<Geodetic, FrameError>; LANES] {
        let p = points.map(|e| e.axis_distance());
        // A point refused computes on the equator (harmless), and keeps its error.
        let (pv, zv) = (
            F64x4(std::array::from_fn(|l| *p[l].as_ref().unwrap_or(&A_M))),
            F64x4(std::array::from_fn(|l| {
                if p[l].is_ok() { points[l].0.z } else { 0.0 }
            })),
        );
        let (xv, yv) = (F64x4(points.map(|e| e.0.x)), F64x4(points.map(|e| e.0.y)));
        let (lat_rad, lon_rad, height_m) = pulp::Arch::new().dispatch(GeodeticLanes {
            p: pv,
            z: zv,
            x: xv,
            y: yv,
        });
        std::array::from_fn(|l| {
            p[l].clone()?;
            Ok(Geodetic {
                lat_rad: lat_rad.0[l],
                lon_rad: lon_rad.0[l],
                height_m: height_m.0[l],
            })
        })
    }
}

/// The lanes' part of [`Ecef::to_geodetic_lanes`] (latitude, longitude, height from the axis
/// distances `p` and the coordinates) as a [`pulp::WithSimd`] operation, compiled for each
/// instruction set.
struct GeodeticLanes {
    p: F64x4,
    z: F64x4,
    x: F64x4,
    y: F64x4,
}

impl pulp::WithSimd for GeodeticLanes {
    type Output = (F64x4, F64x4, F64x4);
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) -> Self::Output {
        let lat = bowring(self.p, self.z);
        (
            lat.num.atan2(lat.den),
            longitude(self.x, self.y, self.p),
            lat.height_m,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// Lane for lane the scalar conversion's bits, errors included, from the deep ocean to
        /// beyond geostationary height and near the centre.
        #[test]
        fn lanes_are_the_scalar_conversion(
            pts in proptest::array::uniform4((
                -4.5e7f64..4.5e7, -4.5e7f64..4.5e7, -4.5e7f64..4.5e7,
            )),
            scale in prop_oneof![Just(1.0), Just(1e-3), Just(0.15)],
        ) {
            let points = pts.map(|(x, y, z)| Ecef::from_vector([x * scale, y * scale, z * scale].into()));
            let lanes = Ecef::to_geodetic_lanes(&points);
            for (e, got) in points.iter().zip(&lanes) {
                match (e.to_geodetic(), got) {
                    (Ok(a), Ok(b)) => {
                        prop_assert_eq!(a.lat_rad.to_bits(), b.lat_rad.to_bits());
                        prop_assert_eq!(a.lon_rad.to_bits(), b.lon_rad.to_bits());
                        prop_assert_eq!(a.height_m.to_bits(), b.height_m.to_bits());
                    }
                    (Err(a), Err(b)) => prop_assert_eq!(&a, b),
                    (a, b) => prop_assert!(false, "{:?} against {:?}", a, b),
                }
            }
        }
    }

    #[test]
    fn lanes_keep_each_points_error_and_the_poles() {
        let points = [
            Ecef::from_vector([0.0, 0.0, B_M].into()),
            Ecef::from_vector([f64::NAN, 0.0, 0.0].into()),
            Ecef::from_vector([1000.0, 0.0, 0.0].into()),
            Ecef::from_vector([-6_378_137.0, -0.0, 0.0].into()),
        ];
        let got = Ecef::to_geodetic_lanes(&points);
        let north = got[0].as_ref().unwrap();
        assert_eq!(
            (north.lat_rad, north.lon_rad),
            (std::f64::consts::FRAC_PI_2, 0.0)
        );
        assert!(north.height_m.abs() < 1e-8, "{}", north.height_m);
        assert!(matches!(
            got[1],
            Err(FrameError::NonFinite {
                field: "ECEF x",
                ..
            })
        ));
        assert!(matches!(got[2], Err(FrameError::NearEarthCentre { .. })));
        assert_eq!(got[3].as_ref().unwrap().lon_rad, PI);
    }
}
