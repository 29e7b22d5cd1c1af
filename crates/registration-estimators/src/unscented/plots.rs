//! The predicted quantity of an epoch: every radar's plot, rectified at bias values with a noise
//! value removed, in the reference radar's ENU frame.

use super::PlotModel;
use crate::{Epoch, FilterError, TrueBiases};
use nalgebra::{Matrix3, Vector3};
use registration_sensor::{OffsetBiases, proposition2_first_order, rectify, rectify_merged};

/// One epoch's plots and the fixed part of their transformation into the reference radar's ENU
/// frame: radar `i`'s point `x` (its own ENU frame) is `shift_i + rot_i·x` there, with
/// `rot_i = T_0ᵀT_i` and `shift_i = T_0ᵀ(X_is − X_0s)`. The site difference is taken in ECEF
/// once, so the large ECEF coordinates never meet the sigma-point arithmetic.
pub(super) struct Geometry<'e> {
    epoch: &'e Epoch<'e>,
    rot: Vec<Matrix3<f64>>,
    shift: Vec<Vector3<f64>>,
    plots: PlotModel,
    centre: Vec<[f64; 3]>,
}

/// The offsets that remove both the biases and a noise value `v = [δr, δθ, δε]` from a plot:
/// `(r − δr − Δr)/(1 + k) = (r − (Δr + δr))/(1 + k)` and likewise for the angles, so the noise
/// folds into the offsets and the exact [`rectify`] applies unchanged.
fn with_noise(
    o: &OffsetBiases,
    v: &[f64; 3],
    angles: [f64; 2],
    radar: usize,
) -> Result<OffsetBiases, FilterError> {
    OffsetBiases::new(
        o.range_m() + v[0],
        o.range_gain(),
        o.azimuth_rad() + v[1] + angles[0],
        o.elevation_rad() + v[2] + angles[1],
    )
    .map_err(|e| FilterError::OutsideModel {
        radar: radar + 1,
        message: e.to_string(),
    })
}

impl<'e> Geometry<'e> {
    pub(super) fn new(epoch: &'e Epoch<'e>, plots: PlotModel, at: Option<&[TrueBiases]>) -> Self {
        let reference = epoch.sightings[0].observation.site;
        let t0 = reference.enu_to_ecef_rotation();
        let x0 = reference.origin_ecef().vector();
        let (rot, shift) = epoch
            .sightings
            .iter()
            .map(|s| {
                let site = s.observation.site;
                (
                    t0.tr_mul(&site.enu_to_ecef_rotation()),
                    t0.tr_mul(&(site.origin_ecef().vector() - x0)),
                )
            })
            .unzip();
        let centre = match at {
            None => vec![[0.0; 3]; epoch.sightings.len()],
            Some(b) => crate::fused_points(epoch.sightings, b)
                .iter()
                .zip(epoch.sightings)
                .map(|(f, s)| {
                    let m = &s.observation.measurement;
                    [
                        m.range_m() - f.range_m(),
                        registration_frames::wrap_pi(m.azimuth_rad() - f.azimuth_rad()),
                        m.elevation_rad() - f.elevation_rad(),
                    ]
                })
                .collect(),
        };
        Self {
            epoch,
            rot,
            shift,
            plots,
            centre,
        }
    }

    /// The noise value sighting `i`'s sigma points are centred on.
    pub(super) fn centre(&self, i: usize) -> [f64; 3] {
        self.centre[i]
    }

    /// Number of sightings.
    pub(super) fn len(&self) -> usize {
        self.rot.len()
    }

    /// The 1σ of sighting `i`'s noise `[δr, δθ, δε]` (m, rad, rad).
    pub(super) fn noise_sigmas(&self, i: usize) -> [f64; 3] {
        let n = self.epoch.sightings[i].observation.noise;
        [n.range_m(), n.azimuth_rad(), n.elevation_rad()]
    }

    /// Radar index (0-based) of sighting `i`.
    pub(super) fn radar(&self, i: usize) -> usize {
        self.epoch.sightings[i].radar
    }

    /// Sighting `i`'s plot with noise `v` removed, rectified at `b`, in the reference frame.
    ///
    /// The noisy plot is never rebuilt as a `Measurement`: the rectified point comes from the
    /// polar → Cartesian map directly, which needs no wrapping (azimuth enters through sin and
    /// cos) and no validation, so a sigma point whose elevation passes ±90° continues smoothly
    /// over the zenith instead of being clamped or refused. A range gain ≤ −1 (in `b`) is refused
    /// as [`FilterError::OutsideModel`], and so is a non-finite point.
    pub(super) fn point(
        &self,
        i: usize,
        b: &TrueBiases,
        v: &[f64; 3],
    ) -> Result<Vector3<f64>, FilterError> {
        let s = &self.epoch.sightings[i];
        let m = &s.observation.measurement;
        let c = self.centre[i];
        let v = &[v[0] + c[0], v[1] + c[1], v[2] + c[2]];
        let x = match self.plots {
            PlotModel::Exact => rectify(
                m,
                &with_noise(&b.offset, v, [0.0; 2], s.radar)?,
                &b.attitude,
            ),
            PlotModel::AttitudeConversion => {
                // Proposition 2 at the plot with offsets (and noise) removed; its errors are
                // measured − true, so they are removed like the offsets. No rotation.
                let o = with_noise(&b.offset, v, [0.0; 2], s.radar)?;
                let xp = rectify_merged(
                    m,
                    o.range_m(),
                    o.range_gain(),
                    o.azimuth_rad(),
                    o.elevation_rad(),
                    None,
                );
                let e = proposition2_first_order(&xp, &b.attitude);
                let o = with_noise(&b.offset, v, [e.azimuth_rad, e.elevation_rad], s.radar)?;
                // Δr_c is zero at first order; kept so that the formula reads as the others.
                rectify_merged(
                    m,
                    o.range_m() + (1.0 + o.range_gain()) * e.range_m,
                    o.range_gain(),
                    o.azimuth_rad(),
                    o.elevation_rad(),
                    None,
                )
            }
        };
        let p = self.shift[i] + self.rot[i] * x;
        if p.iter().all(|c| c.is_finite()) {
            Ok(p)
        } else {
            Err(FilterError::OutsideModel {
                radar: s.radar + 1,
                message: "the rectified plot is not finite".into(),
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{RadarObservation, Sighting};
    use registration_frames::{EnuFrame, Geodetic};
    use registration_sensor::{AttitudeBiases, Measurement, MeasurementNoise, Radar};

    fn sites() -> [EnuFrame; 2] {
        [
            EnuFrame::at(Geodetic::from_degrees(40.0, 116.0, 10.0).unwrap()),
            EnuFrame::at(Geodetic::from_degrees(40.75, 115.34, 10.0).unwrap()),
        ]
    }

    fn truth(attitude: AttitudeBiases) -> TrueBiases {
        TrueBiases {
            offset: OffsetBiases::from_degrees(300.0, 0.01, 2.0, 2.0).unwrap(),
            attitude,
        }
    }

    /// `visit` sees the geometry of one noise-free epoch of a target at `x` (site 1's frame).
    fn with_epoch(
        b: &TrueBiases,
        x: Vector3<f64>,
        plots: PlotModel,
        mut visit: impl FnMut(&Geometry),
    ) {
        let sites = sites();
        let noise = MeasurementNoise::from_degrees(50.0, 0.5, 0.5).unwrap();
        let radar = Radar {
            offset: b.offset,
            attitude: b.attitude,
            noise,
        };
        let p = sites[0].point(x);
        let s: Vec<Sighting> = (0..2)
            .map(|i| Sighting {
                radar: i,
                observation: RadarObservation {
                    measurement: radar.measure_exact(&p.in_frame(&sites[i]).xyz()).unwrap(),
                    site: &sites[i],
                    noise,
                },
            })
            .collect();
        let e = Epoch {
            track: 0,
            time_s: 0.0,
            sightings: &s,
        };
        visit(&Geometry::new(&e, plots, None));
    }

    const TARGETS: [[f64; 3]; 3] = [[60e3, 30e3, 5e3], [-100e3, 150e3, 9e3], [20e3, -80e3, 2e3]];

    #[test]
    fn exact_points_coincide_at_the_truth() {
        let b = truth(AttitudeBiases::from_degrees(2.0, 1.0, 1.0).unwrap());
        for x in TARGETS {
            with_epoch(&b, x.into(), PlotModel::Exact, |g| {
                let p0 = g.point(0, &b, &[0.0; 3]).unwrap();
                let p1 = g.point(1, &b, &[0.0; 3]).unwrap();
                // The target in site 1's frame, and both rectified plots on it.
                assert!((p0 - Vector3::from(x)).norm() < 1e-6, "{p0}");
                assert!((p1 - p0).norm() < 1e-6, "{}", (p1 - p0).norm());
            });
        }
    }

    #[test]
    fn removing_noise_is_rectifying_the_corrected_plot() {
        let b = truth(AttitudeBiases::from_degrees(2.0, 1.0, 1.0).unwrap());
        with_epoch(&b, TARGETS[0].into(), PlotModel::Exact, |g| {
            let v = [40.0, 0.01, -0.004];
            let m = g.epoch.sightings[1].observation.measurement;
            let corrected = Measurement::new(
                m.range_m() - v[0],
                m.azimuth_rad() - v[1],
                m.elevation_rad() - v[2],
            )
            .unwrap();
            let want = g.shift[1] + g.rot[1] * rectify(&corrected, &b.offset, &b.attitude);
            assert!((g.point(1, &b, &v).unwrap() - want).norm() < 1e-8);
        });
    }

    #[test]
    fn a_non_finite_point_is_outside_the_model() {
        let b = truth(AttitudeBiases::default());
        with_epoch(&b, TARGETS[0].into(), PlotModel::Exact, |g| {
            assert!(matches!(
                g.point(1, &b, &[f64::NAN, 0.0, 0.0]),
                Err(FilterError::OutsideModel { radar: 2, .. })
            ));
        });
    }

    /// ABCM's rectified point minus the target, in site 1's frame, for attitude `a`.
    fn abcm_error(a: AttitudeBiases, x: [f64; 3]) -> f64 {
        let b = truth(a);
        let mut worst = 0.0f64;
        with_epoch(&b, x.into(), PlotModel::AttitudeConversion, |g| {
            for i in 0..2 {
                let p = g.point(i, &b, &[0.0; 3]).unwrap();
                worst = worst.max((p - Vector3::from(x)).norm());
            }
        });
        worst
    }

    #[test]
    fn abcm_is_exact_for_yaw_and_second_order_for_pitch_and_roll() {
        for x in TARGETS {
            // A yaw is an azimuth change: Δθ_c = −Δφ exactly.
            assert!(abcm_error(AttitudeBiases::from_degrees(2.0, 0.0, 0.0).unwrap(), x) < 1e-6);
            // Pitch and roll: halving them divides the error by about 4 (a sign error in the
            // conversion would leave a first-order error, divided by 2).
            let a = AttitudeBiases::from_degrees(0.0, 1.0, 1.0).unwrap();
            let (full, half) = (abcm_error(a, x), abcm_error(a.scaled(0.5), x));
            assert!(full > 1.0, "{full}");
            assert!((3.5..4.5).contains(&(full / half)), "{full} {half}");
        }
    }
}
