//! The true biases of a radar (one value per physical bias) and the corrections an estimate
//! makes of them: what the state of a model stands for in the exact model ([`TrueBiases`],
//! [`biases_of`], [`Corrections`]), read from the component table ([`super::KindSpec`]).

use super::{Component, ComponentKind as K, PHYSICAL_PER_RADAR, Physical, Physical as P};
use crate::FilterError;
use crate::lanes::Real;
use registration_sensor::{AttitudeBiases, OffsetBiases};

/// The true biases of one radar and its platform (for metrics and tests).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TrueBiases {
    /// Offset biases of the radar.
    pub offset: OffsetBiases,
    /// Attitude biases of the platform.
    pub attitude: AttitudeBiases,
}

impl TrueBiases {
    /// The biases of a simulated radar and its platform.
    pub fn of(radar: &registration_sensor::Radar) -> Self {
        Self {
            offset: radar.offset,
            attitude: radar.attitude,
        }
    }

    /// `[Δr, k_r, Δθ, Δε, Δφ, Δη, Δψ]` (m, 1, rad), in [`Physical`] order; in the merged
    /// chart ([`TrueBiases::from_array_merged`]) the azimuth slot holds `Δθ'`.
    pub fn to_array(&self) -> [f64; PHYSICAL_PER_RADAR] {
        let o = self.offset.to_array();
        let a = self.attitude.to_array();
        let azimuth = self.attitude.merged_azimuth_rad().unwrap_or(o[2]);
        [o[0], o[1], azimuth, o[3], a[0], a[1], a[2]]
    }
    /// From `[Δr, k_r, Δθ, Δε, Δφ, Δη, Δψ]`; `radar` (0-based) names the radar in the error.
    pub fn from_array(v: [f64; PHYSICAL_PER_RADAR], radar: usize) -> Result<Self, FilterError> {
        let err = |e: registration_sensor::SensorError| FilterError::OutsideModel {
            radar: radar + 1,
            message: e.to_string(),
        };
        Ok(Self {
            offset: OffsetBiases::new(v[0], v[1], v[2], v[3]).map_err(err)?,
            attitude: AttitudeBiases::new(v[4], v[5], v[6]).map_err(err)?,
        })
    }
    /// From the same array in the merged model's chart: the azimuth slot is `Δθ'` and, with
    /// pitch and roll, the rotation vector of the platform's rotation
    /// ([`AttitudeBiases::merged`]); the radar's own azimuth offset is then zero, and the yaw
    /// slot must be zero (the merged model has no yaw).
    pub fn from_array_merged(
        v: [f64; PHYSICAL_PER_RADAR],
        radar: usize,
    ) -> Result<Self, FilterError> {
        debug_assert_eq!(v[4], 0.0, "the merged chart has no yaw");
        let err = |e: registration_sensor::SensorError| FilterError::OutsideModel {
            radar: radar + 1,
            message: e.to_string(),
        };
        Ok(Self {
            offset: OffsetBiases::new(v[0], v[1], 0.0, v[3]).map_err(err)?,
            attitude: AttitudeBiases::merged(v[2], v[5], v[6]).map_err(err)?,
        })
    }
    /// [`TrueBiases::from_array_merged`] if `merged`, else [`TrueBiases::from_array`].
    fn from_array_in(
        v: [f64; PHYSICAL_PER_RADAR],
        radar: usize,
        merged: bool,
    ) -> Result<Self, FilterError> {
        if merged {
            Self::from_array_merged(v, radar)
        } else {
            Self::from_array(v, radar)
        }
    }
}

/// Whether `components` carry radar `radar`'s rotation in the merged model's chart: they hold
/// its `Δθ − Δφ`, pitch and roll, and not its yaw. Their three angles are then the rotation
/// vector of the platform's rotation ([`AttitudeBiases::merged`], which says why), in the
/// estimators, the bounds, the truth and the corrections alike.
pub fn merged_chart(components: &[Component], radar: usize) -> bool {
    let has = |k| components.contains(&Component::new(k, radar));
    has(K::AzimuthMinusYaw) && has(K::Pitch) && has(K::Roll) && !has(K::Yaw)
}

/// Bias values per radar (`radars` of them) from a state: what the model does not estimate is
/// zero, a merged `Δθ − Δφ` is the azimuth offset with yaw zero (with pitch and roll, the three
/// are the merged chart's rotation vector: [`merged_chart`]). This is the point at which the
/// exact model is evaluated ([`crate::Linearisation::Iterated`]). A value the sensor model
/// refuses (a range gain ≤ −1) is an error ([`FilterError::OutsideModel`]).
pub fn biases_of(
    components: &[Component],
    values: &[f64],
    radars: usize,
) -> Result<Vec<TrueBiases>, FilterError> {
    let mut v = vec![[0.0f64; PHYSICAL_PER_RADAR]; radars];
    for (c, x) in components.iter().zip(values) {
        if let Some(r) = v.get_mut(c.radar) {
            r[c.spec().state as usize] = *x;
        }
    }
    v.into_iter()
        .enumerate()
        .map(|(r, b)| TrueBiases::from_array_in(b, r, merged_chart(components, r)))
        .collect()
}

/// The biases that rectify each radar's plots (`radars` of them) from a model's estimates: each
/// component's [`KindSpec::correction`] (yaw folded into the azimuth, so an AAM estimate
/// rectifies with `Δθ − Δφ` as OBEM's does, as in the paper's Fig 10); what the model does not
/// estimate is zero. A gain ≤ −1 is an error naming the radar.
pub fn corrections_of(
    components: &[Component],
    values: &[f64],
    radars: usize,
) -> Result<Vec<TrueBiases>, FilterError> {
    let mut out = Vec::with_capacity(radars);
    Corrections::new(components, radars).apply_into(values, &mut out)?;
    Ok(out)
}

/// [`corrections_of`] prepared once for a model, for callers that rectify with many states of
/// it (a study, every scan): the terms of each radar's corrections, in the components' order.
#[derive(Debug, Clone, PartialEq)]
pub struct Corrections {
    /// Per radar, `(physical slot, coefficient, component index)`.
    terms: Vec<Vec<(usize, f64, usize)>>,
    /// Per radar, whether its angles are in the merged chart ([`merged_chart`]).
    merged: Vec<bool>,
}

impl Corrections {
    /// The corrections of `components` for `radars` radars.
    pub fn new(components: &[Component], radars: usize) -> Self {
        let terms = (0..radars)
            .map(|radar| {
                components
                    .iter()
                    .enumerate()
                    .filter(|(_, c)| c.radar == radar)
                    .flat_map(|(i, c)| {
                        c.spec()
                            .correction
                            .iter()
                            .map(move |(p, k)| (*p as usize, *k, i))
                    })
                    .collect()
            })
            .collect();
        let merged = (0..radars).map(|r| merged_chart(components, r)).collect();
        Self { terms, merged }
    }

    /// The biases that rectify each radar's plots at the state `values` (see
    /// [`corrections_of`]), into `out` (cleared first).
    pub fn apply_into(&self, values: &[f64], out: &mut Vec<TrueBiases>) -> Result<(), FilterError> {
        out.clear();
        for (radar, terms) in self.terms.iter().enumerate() {
            let mut b = [0.0f64; PHYSICAL_PER_RADAR];
            for &(p, k, i) in terms {
                if let Some(x) = values.get(i) {
                    b[p] += k * x;
                }
            }
            out.push(TrueBiases::from_array_in(b, radar, self.merged[radar])?);
        }
        Ok(())
    }
}

impl Corrections {
    /// Whether no radar's corrections are in the merged chart: then they are linear in the state,
    /// and [`Corrections::values_lanes`] gives them.
    pub fn is_linear(&self) -> bool {
        !self.merged.contains(&true)
    }

    /// Each radar's corrections at the state `values` as the physical values `[Δr, k_r, Δθ, Δε,
    /// Δφ, Δη, Δψ]` over [`Real`] (with [`crate::lanes::F64x4`], four states at once), into `out`
    /// (cleared first). Where the corrections are linear ([`Corrections::is_linear`]) and valid
    /// ([`physical_valid_lanes`]), lane for lane the numbers of the biases
    /// [`Corrections::apply_into`] gives (tested).
    pub fn values_lanes<T: Real>(&self, values: &[T], out: &mut Vec<[T; PHYSICAL_PER_RADAR]>) {
        out.clear();
        for terms in &self.terms {
            let mut b = [T::splat(0.0); PHYSICAL_PER_RADAR];
            for &(p, k, i) in terms {
                if let Some(x) = values.get(i) {
                    b[p] += T::splat(k) * *x;
                }
            }
            out.push(b);
        }
    }
}

/// The lanes where [`TrueBiases::from_array`] accepts `v` (`[Δr, k_r, Δθ, Δε, Δφ, Δη, Δψ]`): every
/// value finite and the range gain above −1 (tested against it).
pub fn physical_valid_lanes<T: Real>(v: &[T; PHYSICAL_PER_RADAR]) -> T::Mask {
    let mut ok = T::not(v[1].le(T::splat(-1.0)));
    for x in v {
        ok = T::and(ok, x.finite());
    }
    ok
}

/// The key of a physical bias of radar `radar` (0-based), e.g. `azimuth_1_deg`, `yaw_2_deg`.
pub fn physical_key(radar: usize, p: Physical) -> String {
    let kind = match p {
        P::RangeOffset => K::RangeOffset,
        P::RangeGain => K::RangeGain,
        P::Azimuth => K::Azimuth,
        P::Elevation => K::Elevation,
        P::Yaw => K::Yaw,
        P::Pitch => K::Pitch,
        P::Roll => K::Roll,
    };
    Component::new(kind, radar).key()
}
