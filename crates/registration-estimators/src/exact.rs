//! The exact measurement model of one epoch, with the target position as a nuisance parameter.
//!
//! Radar `j` at ECEF origin `o_j`, with ENU → ECEF rotation `T_j`, sees a target at ECEF
//! `p = o_0 + T_0 u` (`u`: the target in the reference radar's ENU frame, which keeps the numbers
//! small) at `x_j = T_jᵀ(p − o_j)` in its own frame, and reports `m_j = h(x_j; b_j) + w_j`, `h` the
//! sensor's forward model (`registration-sensor`, eqs 1–8) at the radar's biases `b_j`, `w_j`
//! Gaussian with `Σ_j = diag(σ_r², σ_θ², σ_ε²)`.
//!
//! The Jacobians come from the exact inverse: rectification `g(m; b)` inverts `h` in `m`, so
//! `∂h/∂x = (∂g/∂m)⁻¹` and `∂h/∂b = −(∂g/∂m)⁻¹ ∂g/∂b`, both evaluated at the predicted plot
//! `h(x_j; b_j)` ([`registration_sensor::rectify_with_jacobian`]).
//!
//! With every residual whitened (`Σ^{-1/2}`), an epoch contributes `E` (rows × states, the
//! Jacobian in the bias state) and `F` (rows × 3, in `u`). Eliminating `u` (Schur complement)
//! leaves the epoch's information on the biases, `EᵀE − VᵀU⁻¹V` with `U = FᵀF`, `V = FᵀE`:
//! the information of the profile likelihood, summed over epochs by batch maximum likelihood
//! ([`crate::MaximumLikelihood`]) and by the Cramér–Rao bound ([`crate::FisherInformation`]).

use crate::observation::{check_radar_known, check_sightings};
use crate::{BiasModel, Epoch, FilterError, PHYSICAL_PER_RADAR, Sighting, TrueBiases};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use registration_frames::wrap_pi;
use registration_sensor::{Radar, rectify, rectify_with_jacobian};

/// Where each physical bias of each radar sits in a model's state (`None`: not estimated).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct StateMap {
    slots: Vec<[Option<usize>; PHYSICAL_PER_RADAR]>,
}

impl StateMap {
    /// Where radar `radar`'s physical biases sit in the state (`None` for a radar beyond the
    /// data's).
    pub(crate) fn slots(&self, radar: usize) -> Option<&[Option<usize>; PHYSICAL_PER_RADAR]> {
        self.slots.get(radar)
    }

    /// The map of `model` for data of `radars` radars.
    pub(crate) fn new(model: &BiasModel, radars: usize) -> Self {
        let mut slots = vec![[None; PHYSICAL_PER_RADAR]; radars];
        for (i, c) in model.components().iter().enumerate() {
            if let Some(s) = slots.get_mut(c.radar) {
                s[c.spec().state as usize] = Some(i);
            }
        }
        Self { slots }
    }
}

/// Refuses epochs that no estimator can use: fewer than two sightings, a radar twice, a radar
/// beyond the data's `radars` (the checks of [`crate::observation`]).
pub(crate) fn check_epoch(epoch: &Epoch<'_>, radars: Option<usize>) -> Result<(), FilterError> {
    check_sightings(epoch.sightings)?;
    if let Some(n) = radars {
        for s in epoch.sightings {
            check_radar_known(s.radar, n)?;
        }
    }
    Ok(())
}

/// One epoch linearised on the exact model at biases `b` and target `u`: whitened residuals and
/// Jacobians.
#[derive(Debug, Clone)]
pub(crate) struct EpochTerms {
    /// Whitened residuals `Σ^{-1/2}(m − h)`, azimuths wrapped (3 per sighting).
    pub r: DVector<f64>,
    /// Whitened Jacobian of `h` in the bias state (rows × states).
    pub e: DMatrix<f64>,
    /// Whitened Jacobian of `h` in `u` (rows × 3).
    pub f: DMatrix<f64>,
}

impl EpochTerms {
    /// `U = FᵀF`, Cholesky-factorised; `None` if the target is not determined by the epoch.
    pub(crate) fn target_information(&self) -> Option<nalgebra::Cholesky<f64, nalgebra::U3>> {
        let f = &self.f;
        let u = Matrix3::from_fn(|i, j| f.column(i).dot(&f.column(j)));
        u.cholesky()
    }

    /// The epoch's reduced information `EᵀE − VᵀU⁻¹V` added to `info`, the reduced gradient
    /// `Eᵀr − VᵀU⁻¹Fᵀr` added to `grad`; returns `(U⁻¹Fᵀr, U⁻¹V)`, the target's Gauss–Newton step
    /// being `U⁻¹Fᵀr − U⁻¹V δb`.
    pub(crate) fn reduce(
        &self,
        info: &mut DMatrix<f64>,
        grad: Option<&mut DVector<f64>>,
    ) -> Result<(Vector3<f64>, DMatrix<f64>), FilterError> {
        let chol = self.target_information().ok_or_else(|| {
            FilterError::InvalidObservation(
                "the plots of an epoch do not determine the target's position".into(),
            )
        })?;
        let v = self.f.tr_mul(&self.e); // 3 × n
        let fr = self.f.tr_mul(&self.r); // 3
        let mut uv = v.clone();
        let mut ufr = Vector3::new(fr[0], fr[1], fr[2]);
        chol.solve_mut(&mut ufr);
        for mut col in uv.column_iter_mut() {
            let mut c = Vector3::new(col[0], col[1], col[2]);
            chol.solve_mut(&mut c);
            col.copy_from(&c);
        }
        info.gemm_tr(1.0, &self.e, &self.e, 1.0);
        info.gemm_tr(-1.0, &v, &uv, 1.0);
        if let Some(g) = grad {
            g.gemv_tr(1.0, &self.e, &self.r, 1.0);
            g.gemv_tr(-1.0, &uv, &fr, 1.0);
        }
        Ok((ufr, uv))
    }
}

/// Linearises `epoch` at per-radar biases `biases` and target `u` (reference ENU, metres); the
/// residuals use the measured plots. `map` places the biases in the state.
pub(crate) fn linearise_exact(
    epoch: &Epoch<'_>,
    biases: &[TrueBiases],
    u: &Vector3<f64>,
    map: &StateMap,
    states: usize,
) -> Result<EpochTerms, FilterError> {
    linearise_exact_in(
        epoch.sightings[0].observation.site,
        epoch,
        biases,
        u,
        map,
        states,
    )
}

/// [`linearise_exact`] with the target `u` in the ENU frame `reference` (e.g. a fusion centre's)
/// instead of the first radar's; `epoch` may then hold a single sighting.
pub(crate) fn linearise_exact_in(
    reference: &registration_frames::EnuFrame,
    epoch: &Epoch<'_>,
    biases: &[TrueBiases],
    u: &Vector3<f64>,
    map: &StateMap,
    states: usize,
) -> Result<EpochTerms, FilterError> {
    let s = epoch.sightings;
    let rows = 3 * s.len();
    let mut r = DVector::zeros(rows);
    let mut e = DMatrix::zeros(rows, states);
    let mut f = DMatrix::zeros(rows, 3);
    let reference = Reference::of(reference);
    for (k, sighting) in s.iter().enumerate() {
        let b = biases.get(sighting.radar).copied().unwrap_or_default();
        let t = linearise_sighting(&reference, sighting, &b, u)?;
        let slots = map.slots.get(sighting.radar);
        for row in 0..3 {
            let i = 3 * k + row;
            r[i] = t.r[row];
            for c in 0..3 {
                f[(i, c)] = t.hu[(row, c)];
            }
            if let Some(slots) = slots {
                for (p, slot) in slots.iter().enumerate() {
                    if let Some(col) = slot {
                        e[(i, *col)] = t.hb[(row, p)];
                    }
                }
            }
        }
    }
    Ok(EpochTerms { r, e, f })
}

/// The frame targets are given in: its ENU → ECEF rotation and ECEF origin.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Reference {
    pub(crate) rotation: Matrix3<f64>,
    pub(crate) origin: Vector3<f64>,
}

impl Reference {
    pub(crate) fn of(frame: &registration_frames::EnuFrame) -> Self {
        Self {
            rotation: frame.enu_to_ecef_rotation(),
            origin: frame.origin_ecef().vector(),
        }
    }
}

/// One sighting linearised on the exact model, whitened.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SightingTerms {
    /// `Σ^{-1/2}(m − h)`, the azimuth wrapped.
    pub r: Vector3<f64>,
    /// The Jacobian in the radar's physical biases ([`crate::Physical`] order).
    pub hb: nalgebra::SMatrix<f64, 3, PHYSICAL_PER_RADAR>,
    /// The Jacobian in the target (reference ENU).
    pub hu: Matrix3<f64>,
}

/// `sighting` linearised at its radar's biases `b` and the target `u` (in `reference`'s ENU
/// frame, metres).
pub(crate) fn linearise_sighting(
    reference: &Reference,
    sighting: &Sighting<'_>,
    b: &TrueBiases,
    u: &Vector3<f64>,
) -> Result<SightingTerms, FilterError> {
    let o = &sighting.observation;
    let tj = o.site.enu_to_ecef_rotation();
    let rot = tj.tr_mul(&reference.rotation);
    let x = rot * u + tj.tr_mul(&(reference.origin - o.site.origin_ecef().vector()));
    let radar = Radar {
        offset: b.offset,
        attitude: b.attitude,
        noise: o.noise,
    };
    let outside = |message: String| FilterError::OutsideModel {
        radar: sighting.radar + 1,
        message,
    };
    let predicted = radar
        .measure_exact(&x)
        .map_err(|err| outside(err.to_string()))?;
    let jac = rectify_with_jacobian(&predicted, &b.offset, &b.attitude);
    let hm = jac.measurement.try_inverse().ok_or_else(|| {
        outside("the predicted plot is at the radar or at the zenith".to_string())
    })?;
    let sigma = [
        o.noise.range_m(),
        o.noise.azimuth_rad(),
        o.noise.elevation_rad(),
    ];
    if sigma.iter().any(|v| v.is_nan() || *v <= 0.0) {
        return Err(FilterError::InvalidObservation(format!(
            "radar {}: the exact-model estimators need every noise sigma > 0",
            sighting.radar + 1
        )));
    }
    let m = &o.measurement;
    let res = [
        m.range_m() - predicted.range_m(),
        wrap_pi(m.azimuth_rad() - predicted.azimuth_rad()),
        m.elevation_rad() - predicted.elevation_rad(),
    ];
    let w = Vector3::new(1.0 / sigma[0], 1.0 / sigma[1], 1.0 / sigma[2]);
    let mut hb = nalgebra::SMatrix::<f64, 3, PHYSICAL_PER_RADAR>::zeros();
    hb.fixed_view_mut::<3, 4>(0, 0)
        .copy_from(&(-hm * jac.offsets));
    hb.fixed_view_mut::<3, 3>(0, 4)
        .copy_from(&(-hm * jac.attitude));
    let mut hu = hm * rot;
    for row in 0..3 {
        hb.row_mut(row).scale_mut(w[row]);
        hu.row_mut(row).scale_mut(w[row]);
    }
    Ok(SightingTerms {
        r: Vector3::new(res[0] * w[0], res[1] * w[1], res[2] * w[2]),
        hb,
        hu,
    })
}

/// The target of an epoch in the reference radar's ENU frame from its plots rectified with
/// `biases`, weighted by their range noise (a start for Gauss–Newton).
pub(crate) fn initial_target(epoch: &Epoch<'_>, biases: &[TrueBiases]) -> Vector3<f64> {
    target_from_plots(epoch, biases, None)
}

/// [`initial_target`] from every plot, or from the `only`-th sighting's plot alone.
pub(crate) fn target_from_plots(
    epoch: &Epoch<'_>,
    biases: &[TrueBiases],
    only: Option<usize>,
) -> Vector3<f64> {
    let reference = epoch.sightings[0].observation.site;
    let mut sum = Vector3::zeros();
    let mut weight = 0.0;
    for (k, s) in epoch.sightings.iter().enumerate() {
        if only.is_some_and(|o| o != k) {
            continue;
        }
        let o = &s.observation;
        let b = biases.get(s.radar).copied().unwrap_or_default();
        let p = o
            .site
            .point(rectify(&o.measurement, &b.offset, &b.attitude));
        let w = 1.0 / (o.noise.range_m().powi(2) + 1.0);
        sum += reference.point_from_ecef(&p.to_ecef()).xyz() * w;
        weight += w;
    }
    sum / weight
}

/// Most Gauss–Newton steps of one target per pass.
const TARGET_ITERATIONS: usize = 5;

/// Moves `u` to the epoch's best target position at fixed biases (Gauss–Newton in `u` alone,
/// until its step is below a millimetre, the last step taken to first order) and returns the
/// epoch linearised there, so that every
/// pass evaluates the profile likelihood of the biases.
pub(crate) fn profile_target(
    epoch: &Epoch<'_>,
    biases: &[crate::TrueBiases],
    u: &mut Vector3<f64>,
    map: &StateMap,
    n: usize,
) -> Result<EpochTerms, FilterError> {
    let mut terms = linearise_exact(epoch, biases, u, map, n)?;
    for _ in 0..TARGET_ITERATIONS {
        let Some(chol) = terms.target_information() else {
            break;
        };
        let fr = terms.f.tr_mul(&terms.r);
        let du = chol.solve(&Vector3::new(fr[0], fr[1], fr[2]));
        *u += du;
        if du.norm() < 1e-3 {
            // A step below a millimetre moves the residuals to first order, r ← r − F δu (the
            // terms' Jacobians change by δu over the range, 10⁻⁸ of them): no new linearisation.
            terms.r -= &terms.f * du;
            break;
        }
        terms = linearise_exact(epoch, biases, u, map, n)?;
    }
    Ok(terms)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::{RadarObservation, Sighting, biases_of};
    use registration_frames::{EnuFrame, Geodetic};
    use registration_sensor::{AttitudeBiases, MeasurementNoise, OffsetBiases};

    /// Two radars on fixed sites 80 km apart with every kind of bias (shared by the bound's
    /// tests).
    pub(crate) fn two_biased_radars() -> ([EnuFrame; 2], MeasurementNoise, [Radar; 2]) {
        let sites = [
            EnuFrame::at(Geodetic::from_degrees(40.0, 116.0, 10.0).unwrap()),
            EnuFrame::at(Geodetic::from_degrees(40.6, 115.4, 30.0).unwrap()),
        ];
        let noise = MeasurementNoise::from_degrees(50.0, 0.1, 0.2).unwrap();
        let radars = [
            Radar {
                offset: OffsetBiases::from_degrees(300.0, 0.01, 2.0, 1.5).unwrap(),
                attitude: AttitudeBiases::from_degrees(1.0, 0.8, -1.2).unwrap(),
                noise,
            },
            Radar {
                offset: OffsetBiases::from_degrees(-200.0, -0.005, -1.0, 0.5).unwrap(),
                attitude: AttitudeBiases::from_degrees(-2.0, 0.3, 0.6).unwrap(),
                noise,
            },
        ];
        (sites, noise, radars)
    }

    /// Both radars' noise-free plots of a target at ECEF `target`.
    pub(crate) fn exact_sightings<'a>(
        sites: &'a [EnuFrame; 2],
        radars: &[Radar; 2],
        noise: MeasurementNoise,
        target: &registration_frames::Ecef,
    ) -> Vec<Sighting<'a>> {
        (0..2)
            .map(|i| Sighting {
                radar: i,
                observation: RadarObservation {
                    measurement: radars[i]
                        .measure_exact(&sites[i].point_from_ecef(target).xyz())
                        .unwrap(),
                    site: &sites[i],
                    noise,
                },
            })
            .collect()
    }

    #[test]
    fn jacobians_match_finite_differences() {
        let (sites, noise, radars) = two_biased_radars();
        let target = sites[0].point(Vector3::new(60e3, 30e3, 5e3)).to_ecef();
        let sightings = exact_sightings(&sites, &radars, noise, &target);
        let epoch = Epoch {
            track: 0,
            time_s: 0.0,
            sightings: &sightings,
        };
        for model in [BiasModel::aam(), BiasModel::merged()] {
            let n = model.len();
            let map = StateMap::new(&model, 2);
            let b0: Vec<f64> = (0..n).map(|k| 0.001 * (k as f64 + 1.0)).collect();
            let u0 = Vector3::new(59e3, 31e3, 4.9e3);
            let res = |b: &[f64], u: &Vector3<f64>| {
                let biases = biases_of(model.components(), b, 2).unwrap();
                linearise_exact(&epoch, &biases, u, &map, n).unwrap()
            };
            let t = res(&b0, &u0);
            for k in 0..n {
                let h = if model.components()[k].kind == crate::ComponentKind::RangeOffset {
                    1e-3
                } else {
                    1e-7
                };
                let mut bp = b0.clone();
                bp[k] += h;
                let mut bm = b0.clone();
                bm[k] -= h;
                // r = Σ^{-1/2}(m − h): ∂r/∂b = −E.
                let d = (res(&bm, &u0).r - res(&bp, &u0).r) / (2.0 * h);
                let err = (d - t.e.column(k)).norm() / t.e.column(k).norm().max(1e-9);
                assert!(err < 1e-5, "{} column {k}: {err}", model.name());
            }
            for c in 0..3 {
                let mut up = u0;
                up[c] += 1e-2;
                let mut um = u0;
                um[c] -= 1e-2;
                let d = (res(&b0, &um).r - res(&b0, &up).r) / 2e-2;
                let err = (d - t.f.column(c)).norm() / t.f.column(c).norm();
                assert!(err < 1e-5, "target column {c}: {err}");
            }
        }
    }
}
