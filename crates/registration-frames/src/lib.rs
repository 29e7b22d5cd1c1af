//! WGS-84 geodetic, ECEF and local ENU frames, and radar polar coordinates.
//!
//! This crate is the geometric foundation of the registration toolkit, and usable alone by anyone
//! who needs correct Earth frames.
//!
//! # Frames and conventions
//!
//! * **Geodetic** ([`Geodetic`]): WGS-84 latitude `L` (positive North, in \[−90°, 90°\]), longitude
//!   `R` (positive East, normalised to (−180°, 180°\]) and ellipsoidal height `H` in metres.
//! * **ECEF** ([`Ecef`]): Earth-centred, Earth-fixed Cartesian coordinates in metres; X towards
//!   (0°, 0°), Z towards the North pole.
//! * **ENU** ([`EnuFrame`], [`EnuPoint`], [`EnuVector`]): a local East-North-Up frame at a geodetic
//!   origin. Every ENU point carries its frame, so points of radar 1's frame and radar 2's frame
//!   cannot be mixed up: converting between them is explicit ([`EnuPoint::in_frame`]).
//! * **Radar polar** ([`Polar`]): range `r` (m), azimuth `θ` from true North, **clockwise** (towards
//!   East), in \[0°, 360°), and elevation `ε` above the local horizontal plane, in \[−90°, 90°\]:
//!   `x = r sinθ cosε` (East), `y = r cosθ cosε` (North), `z = r sinε` (Up).
//!
//! Angles are radians inside the crate. Degrees appear only in explicitly named constructors and
//! accessors (`from_degrees`, `lat_deg`, ...).
//!
//! # The formulas (Wang et al. 2013, eqs 11–13 and 19)
//!
//! Geodetic → ECEF (closed form), with `N = a/√(1 − e² sin²L)`:
//! `X = (N+H) cosL cosR`, `Y = (N+H) cosL sinR`, `Z = (N(1−e²)+H) sinL`.
//!
//! The ENU → ECEF rotation at origin `(L, R)` (paper eq 19, letters `a = sinL`, `b = cosL`,
//! `c = sinR`, `d = cosR`) is `T = [[−c, −a·d, b·d], [d, −a·c, b·c], [0, b, a]]`, and a point is
//! `X_ECEF = X_s + T·X_ENU` (eq 11), `X_s` the origin's ECEF position.
//!
//! ECEF → geodetic uses Bowring's (1976) iteration on the parametric latitude, run to convergence
//! (at most [`ECEF_TO_GEODETIC_MAX_ITERATIONS`] steps; two or three near the surface), with the height
//! from `H = p cosL + Z sinL − a²/N`, which has no division by `cos L` and is exact at the poles.
//! It was chosen over closed forms (Heikkinen, Vermeille) because it reaches full double precision
//! from −11 km to beyond geostationary height with a few lines whose error is easy to bound, and
//! because every step normalises a vector (the sine and cosine of a latitude, as `atan2` would
//! give them: no pole or equator singularity, and no trigonometric function until the one
//! `atan2` at the end). Inside the
//! evolute of the meridian ellipse (within about 43 km of the Earth's centre) the geodetic latitude
//! is not unique; points closer than [`MIN_GEOCENTRIC_DISTANCE_M`] are refused with
//! [`FrameError::NearEarthCentre`]. The iteration is written once over [`lanes::Real`]:
//! [`Ecef::to_geodetic_lanes`] converts four points at once in SIMD lanes, point for point the
//! bits of [`Ecef::to_geodetic`] (a Monte Carlo study's ships, four runs at a time).
//!
//! Every sine, cosine and arctangent of these conversions is the crate's own ([`trig`], through
//! [`lanes::Real::sin_cos`] and [`lanes::Real::atan2`]): within 2 ulp of the correctly rounded
//! values, and the same bits for one value and for each of four lanes, on every platform.
//!
//! # Example
//!
//! ```
//! use registration_frames::{EnuFrame, Geodetic, Polar};
//!
//! // Radar 1 on a ship at 40° N, 116° E, 10 m; a target 60 km East, 30 km North, 5 km up.
//! let radar1 = EnuFrame::at(Geodetic::from_degrees(40.0, 116.0, 10.0)?);
//! let target = radar1.point([60e3, 30e3, 5e3].into());
//!
//! // The same target in the ENU frame of a second ship, through ECEF.
//! let radar2 = EnuFrame::at(Geodetic::from_degrees(40.75, 115.34, 10.0)?);
//! let seen_by_2 = target.in_frame(&radar2);
//! let polar = Polar::from_cartesian(&seen_by_2.xyz());
//! assert!(polar.range_m() > 60e3);
//!
//! // Round trip back through geodetic coordinates.
//! let geo = target.to_geodetic()?;
//! let back = radar1.point_from_geodetic(&geo);
//! assert!((back.xyz() - target.xyz()).norm() < 1e-6);
//! # Ok::<(), registration_frames::FrameError>(())
//! ```

use lanes::Real;
use nalgebra::{Matrix3, Vector3};
use std::f64::consts::{FRAC_PI_2, PI, TAU};

mod geodetic;
pub mod lanes;
mod polar;
pub mod trig;
pub use polar::{
    Polar, hypot, polar_jacobian, polar_jacobian_lanes, polar_to_cartesian,
    polar_to_cartesian_lanes,
};

/// WGS-84 ellipsoid constants.
pub mod wgs84 {
    /// Semi-major axis `a`, metres.
    pub const A_M: f64 = 6_378_137.0;
    /// Flattening `f`.
    pub const F: f64 = 1.0 / 298.257_223_563;
    /// Semi-minor axis `b = a(1 − f)`, metres.
    pub const B_M: f64 = A_M * (1.0 - F);
    /// First eccentricity squared `e² = f(2 − f)`.
    pub const E2: f64 = F * (2.0 - F);
    /// Second eccentricity squared `e'² = e²/(1 − e²)`.
    pub const EP2: f64 = E2 / (1.0 - E2);
}

/// Geocentric distance below which [`Ecef::to_geodetic`] refuses the point: the evolute of the
/// meridian ellipse reaches `a·e² ≈ 42.7 km` from the centre, and inside it the geodetic latitude
/// is not unique.
pub const MIN_GEOCENTRIC_DISTANCE_M: f64 = 50_000.0;

/// Upper bound on Bowring iterations in [`Ecef::to_geodetic`].
pub const ECEF_TO_GEODETIC_MAX_ITERATIONS: usize = 12;

/// Errors of this crate.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FrameError {
    /// A value that must be finite is NaN or infinite.
    #[error("{field} must be finite, got {value}")]
    NonFinite {
        /// Which input.
        field: &'static str,
        /// The value given.
        value: f64,
    },
    /// Latitude outside \[−90°, 90°\].
    #[error("latitude must be within [-90°, 90°], got {lat_deg}°")]
    LatitudeOutOfRange {
        /// The latitude given, degrees.
        lat_deg: f64,
    },
    /// Elevation outside \[−90°, 90°\].
    #[error("elevation must be within [-90°, 90°], got {elevation_deg}°")]
    ElevationOutOfRange {
        /// The elevation given, degrees.
        elevation_deg: f64,
    },
    /// Negative range.
    #[error("range must be >= 0 m, got {range_m} m")]
    NegativeRange {
        /// The range given, metres.
        range_m: f64,
    },
    /// ECEF point too close to the Earth's centre for a unique geodetic position.
    #[error(
        "ECEF point is {distance_m} m from the Earth's centre; geodetic coordinates are defined \
         here only beyond {MIN_GEOCENTRIC_DISTANCE_M} m"
    )]
    NearEarthCentre {
        /// Distance of the point from the Earth's centre, metres.
        distance_m: f64,
    },
}

pub(crate) fn finite(field: &'static str, value: f64) -> Result<f64, FrameError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(FrameError::NonFinite { field, value })
    }
}

/// Wraps an angle difference into (−π, π\].
///
/// Use it wherever an azimuth residual is formed, so that 359° − 1° is −2°, not 358°.
pub fn wrap_pi(angle_rad: f64) -> f64 {
    if angle_rad > -PI && angle_rad <= PI {
        return angle_rad;
    }
    let w = (angle_rad + PI).rem_euclid(TAU) - PI;
    if w <= -PI { w + TAU } else { w }
}

/// Wraps an angle into \[0, 2π).
pub fn wrap_two_pi(angle_rad: f64) -> f64 {
    if (0.0..TAU).contains(&angle_rad) {
        return angle_rad;
    }
    // One turn below (a west azimuth from `atan2`): `angle % TAU` is the angle itself, so
    // `rem_euclid` is `angle + TAU`, without its `fmod` call. (At −TAU exactly `rem_euclid`
    // gives −0.)
    let w = if angle_rad > -TAU && angle_rad < 0.0 {
        angle_rad + TAU
    } else {
        angle_rad.rem_euclid(TAU)
    };
    // rem_euclid can round up to exactly TAU for tiny negative inputs.
    if w >= TAU { 0.0 } else { w }
}

/// A WGS-84 geodetic position: latitude, longitude (radians inside) and ellipsoidal height (m).
///
/// Constructors refuse non-finite values and latitudes outside \[−90°, 90°\]; longitudes are
/// normalised to (−180°, 180°\] (a value already in that interval is kept bit for bit).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geodetic {
    lat_rad: f64,
    lon_rad: f64,
    height_m: f64,
}

impl Geodetic {
    /// From latitude and longitude in degrees and height in metres.
    pub fn from_degrees(lat_deg: f64, lon_deg: f64, height_m: f64) -> Result<Self, FrameError> {
        finite("latitude", lat_deg)?;
        finite("longitude", lon_deg)?;
        finite("height", height_m)?;
        if !(-90.0..=90.0).contains(&lat_deg) {
            return Err(FrameError::LatitudeOutOfRange { lat_deg });
        }
        let lon_deg = if lon_deg > -180.0 && lon_deg <= 180.0 {
            lon_deg
        } else {
            let w = (lon_deg + 180.0).rem_euclid(360.0) - 180.0;
            if w <= -180.0 { w + 360.0 } else { w }
        };
        Ok(Self {
            lat_rad: lat_deg.to_radians(),
            lon_rad: lon_deg.to_radians(),
            height_m,
        })
    }

    /// From latitude and longitude in radians and height in metres.
    pub fn from_radians(lat_rad: f64, lon_rad: f64, height_m: f64) -> Result<Self, FrameError> {
        finite("latitude", lat_rad)?;
        finite("longitude", lon_rad)?;
        finite("height", height_m)?;
        if !(-FRAC_PI_2..=FRAC_PI_2).contains(&lat_rad) {
            return Err(FrameError::LatitudeOutOfRange {
                lat_deg: lat_rad.to_degrees(),
            });
        }
        Ok(Self {
            lat_rad,
            lon_rad: wrap_pi(lon_rad),
            height_m,
        })
    }

    /// Latitude, radians.
    pub fn lat_rad(&self) -> f64 {
        self.lat_rad
    }
    /// Longitude, radians, in (−π, π\].
    pub fn lon_rad(&self) -> f64 {
        self.lon_rad
    }
    /// Latitude, degrees.
    pub fn lat_deg(&self) -> f64 {
        self.lat_rad.to_degrees()
    }
    /// Longitude, degrees, in (−180°, 180°\].
    pub fn lon_deg(&self) -> f64 {
        self.lon_rad.to_degrees()
    }
    /// Ellipsoidal height, metres.
    pub fn height_m(&self) -> f64 {
        self.height_m
    }

    /// ECEF position (closed form, paper eqs 12–13).
    pub fn to_ecef(&self) -> Ecef {
        let (sl, cl) = Real::sin_cos(self.lat_rad);
        let (sr, cr) = Real::sin_cos(self.lon_rad);
        Ecef(self.ecef_from_trig(sl, cl, sr, cr))
    }

    /// [`Geodetic::to_ecef`] from the sines and cosines of latitude and longitude.
    fn ecef_from_trig(&self, sl: f64, cl: f64, sr: f64, cr: f64) -> Vector3<f64> {
        ecef_from_trig(self.height_m, sl, cl, sr, cr).into()
    }

    /// The ENU → ECEF rotation `T` at this position (paper eq 19).
    pub fn enu_to_ecef_rotation(&self) -> Matrix3<f64> {
        let (a, b) = Real::sin_cos(self.lat_rad);
        let (c, d) = Real::sin_cos(self.lon_rad);
        enu_to_ecef(a, b, c, d)
    }
}

/// A position in Earth-centred, Earth-fixed coordinates, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ecef(Vector3<f64>);

impl Ecef {
    /// From X, Y, Z in metres; refuses non-finite values.
    pub fn new(x_m: f64, y_m: f64, z_m: f64) -> Result<Self, FrameError> {
        Ok(Self(Vector3::new(
            finite("ECEF x", x_m)?,
            finite("ECEF y", y_m)?,
            finite("ECEF z", z_m)?,
        )))
    }

    /// From a vector in metres (not checked: for internal pipelines that produced it).
    pub fn from_vector(v_m: Vector3<f64>) -> Self {
        Self(v_m)
    }

    /// The coordinates as a vector, metres.
    pub fn vector(&self) -> Vector3<f64> {
        self.0
    }
}

/// Paper eqs 12–13 from the height and the sines and cosines of latitude and longitude, over
/// [`Real`] (the ENU frames of four points at once: [`EnuFrame::at_lanes`]).
#[inline(always)]
fn ecef_from_trig<T: Real>(height_m: T, sl: T, cl: T, sr: T, cr: T) -> [T; 3] {
    let one = T::splat(1.0);
    let n = T::splat(wgs84::A_M) / (one - T::splat(wgs84::E2) * sl * sl).sqrt();
    let nh = n + height_m;
    [
        nh * cl * cr,
        nh * cl * sr,
        (n * T::splat(1.0 - wgs84::E2) + height_m) * sl,
    ]
}

/// The lanes' part of [`EnuFrame::at_lanes`] (the sines and cosines of the latitudes and
/// longitudes, the origins in ECEF) as a [`pulp::WithSimd`] operation, compiled for each
/// instruction set.
struct FramesLanes {
    lat: lanes::F64x4,
    lon: lanes::F64x4,
    height: lanes::F64x4,
}

impl pulp::WithSimd for FramesLanes {
    type Output = (
        lanes::F64x4,
        lanes::F64x4,
        lanes::F64x4,
        lanes::F64x4,
        [lanes::F64x4; 3],
    );
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) -> Self::Output {
        let (a, b) = self.lat.sin_cos();
        let (c, d) = self.lon.sin_cos();
        (a, b, c, d, ecef_from_trig(self.height, a, b, c, d))
    }
}

/// The ENU → ECEF rotation `T` of paper eq 19 from `a = sin L`, `b = cos L`, `c = sin R`,
/// `d = cos R`.
fn enu_to_ecef(a: f64, b: f64, c: f64, d: f64) -> Matrix3<f64> {
    Matrix3::new(-c, -a * d, b * d, d, -a * c, b * c, 0.0, b, a)
}

/// A local East-North-Up frame at a geodetic origin.
///
/// Holds the origin's ECEF position `X_s` and the ENU → ECEF rotation `T` (paper eq 19), so that
/// conversions cost one matrix product.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnuFrame {
    origin: Geodetic,
    origin_ecef: Vector3<f64>,
    enu_to_ecef: Matrix3<f64>,
}

impl EnuFrame {
    /// The ENU frame at `origin`.
    pub fn at(origin: Geodetic) -> Self {
        let (a, b) = Real::sin_cos(origin.lat_rad);
        let (c, d) = Real::sin_cos(origin.lon_rad);
        Self {
            origin,
            origin_ecef: origin.ecef_from_trig(a, b, c, d),
            enu_to_ecef: enu_to_ecef(a, b, c, d),
        }
    }

    /// [`EnuFrame::at`] of [`LANES`](lanes::LANES) origins at once, their sines, cosines and
    /// ECEF positions in SIMD lanes: frame for frame the same numbers.
    pub fn at_lanes(origins: &[Geodetic; lanes::LANES]) -> [Self; lanes::LANES] {
        use lanes::F64x4;
        let (a, b, c, d, x) = pulp::Arch::new().dispatch(FramesLanes {
            lat: F64x4(origins.map(|g| g.lat_rad)),
            lon: F64x4(origins.map(|g| g.lon_rad)),
            height: F64x4(origins.map(|g| g.height_m)),
        });
        std::array::from_fn(|l| Self {
            origin: origins[l],
            origin_ecef: Vector3::new(x[0].0[l], x[1].0[l], x[2].0[l]),
            enu_to_ecef: enu_to_ecef(a.0[l], b.0[l], c.0[l], d.0[l]),
        })
    }

    /// The frame's origin.
    pub fn origin(&self) -> Geodetic {
        self.origin
    }
    /// The origin's ECEF position `X_s`, metres.
    pub fn origin_ecef(&self) -> Ecef {
        Ecef(self.origin_ecef)
    }
    /// The rotation `T` taking ENU components to ECEF components (orthonormal, det +1).
    pub fn enu_to_ecef_rotation(&self) -> Matrix3<f64> {
        self.enu_to_ecef
    }

    /// A point of this frame from its East, North, Up coordinates in metres.
    pub fn point(&self, enu_m: Vector3<f64>) -> EnuPoint {
        EnuPoint {
            frame: *self,
            enu_m,
        }
    }
    /// A vector (velocity, displacement) of this frame from its East, North, Up components.
    pub fn vector(&self, enu: Vector3<f64>) -> EnuVector {
        EnuVector { frame: *self, enu }
    }
    /// The ECEF point `p` expressed in this frame: `T^T (p − X_s)`.
    pub fn point_from_ecef(&self, p: &Ecef) -> EnuPoint {
        self.point(self.enu_to_ecef.tr_mul(&(p.0 - self.origin_ecef)))
    }
    /// The geodetic point `g` expressed in this frame.
    pub fn point_from_geodetic(&self, g: &Geodetic) -> EnuPoint {
        self.point_from_ecef(&g.to_ecef())
    }
    /// An ECEF vector (velocity, displacement) expressed in this frame: `T^T v`.
    pub fn vector_from_ecef(&self, v: &Vector3<f64>) -> EnuVector {
        self.vector(self.enu_to_ecef.tr_mul(v))
    }

    /// The affine map taking coordinates of `self` to coordinates of `to`:
    /// `x_to = R x_self + t`, `R = T_toᵀ T_self`, `t = T_toᵀ (X_s,self − X_s,to)`.
    pub fn transform_to(&self, to: &EnuFrame) -> EnuToEnu {
        EnuToEnu {
            rotation: to.enu_to_ecef.tr_mul(&self.enu_to_ecef),
            translation_m: to.enu_to_ecef.tr_mul(&(self.origin_ecef - to.origin_ecef)),
            from: *self,
            to: *to,
        }
    }
}

/// A point in a particular ENU frame, metres. It carries its frame, so it cannot be read as a point
/// of another frame by mistake.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnuPoint {
    frame: EnuFrame,
    enu_m: Vector3<f64>,
}

impl EnuPoint {
    /// East, North, Up coordinates, metres.
    pub fn xyz(&self) -> Vector3<f64> {
        self.enu_m
    }
    /// The frame this point is expressed in.
    pub fn frame(&self) -> &EnuFrame {
        &self.frame
    }
    /// ECEF position: `X_s + T·x` (paper eq 11).
    pub fn to_ecef(&self) -> Ecef {
        Ecef(self.frame.origin_ecef + self.frame.enu_to_ecef * self.enu_m)
    }
    /// Geodetic position.
    pub fn to_geodetic(&self) -> Result<Geodetic, FrameError> {
        self.to_ecef().to_geodetic()
    }
    /// The same point expressed in another ENU frame.
    pub fn in_frame(&self, to: &EnuFrame) -> EnuPoint {
        to.point_from_ecef(&self.to_ecef())
    }
    /// Polar coordinates (range, azimuth, elevation) of this point seen from the frame's origin.
    pub fn to_polar(&self) -> Polar {
        Polar::from_cartesian(&self.enu_m)
    }
}

/// A free vector (velocity, displacement) in a particular ENU frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnuVector {
    frame: EnuFrame,
    enu: Vector3<f64>,
}

impl EnuVector {
    /// East, North, Up components.
    pub fn xyz(&self) -> Vector3<f64> {
        self.enu
    }
    /// The frame this vector is expressed in.
    pub fn frame(&self) -> &EnuFrame {
        &self.frame
    }
    /// ECEF components: `T·v`.
    pub fn to_ecef(&self) -> Vector3<f64> {
        self.frame.enu_to_ecef * self.enu
    }
    /// The same vector in another ENU frame (rotation only).
    pub fn in_frame(&self, to: &EnuFrame) -> EnuVector {
        to.vector_from_ecef(&self.to_ecef())
    }
}

/// The affine map between two ENU frames, from [`EnuFrame::transform_to`]. Cheaper than going
/// through ECEF point by point when many points share the same pair of frames.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnuToEnu {
    /// `R = T_toᵀ T_from`.
    pub rotation: Matrix3<f64>,
    /// `t = T_toᵀ (X_s,from − X_s,to)`, metres.
    pub translation_m: Vector3<f64>,
    from: EnuFrame,
    to: EnuFrame,
}

impl EnuToEnu {
    /// Maps a point of the source frame into the target frame.
    ///
    /// A point of any other frame is first brought into the source frame through ECEF, so a wrong
    /// frame is never applied silently.
    pub fn apply(&self, p: &EnuPoint) -> EnuPoint {
        let x = if p.frame == self.from {
            p.enu_m
        } else {
            p.in_frame(&self.from).enu_m
        };
        self.to.point(self.rotation * x + self.translation_m)
    }
}

#[cfg(test)]
mod tests;

/// The README's example, compiled and run as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
