//! Plots corrected with an estimate, with their covariance.
//!
//! A plot `m` of radar `j` rectified with the estimate `b̂` is `x = g(m; b̂)` in the radar's ENU
//! frame (`registration_sensor::rectify`, the exact inverse of eqs 1–8). To first order its
//! error has two independent parts: the plot's own noise, `G_m Σ_j G_mᵀ` with
//! `G_m = ∂g/∂m`, and the estimate's uncertainty, `G_b P_j G_bᵀ` with `G_b = ∂g/∂b` over the
//! model's components of radar `j` and `P_j` their block of the estimate's covariance. The
//! correlation between plots (they share the estimate) is not carried per plot.

use crate::component::corrections_of;
use crate::{BiasModel, FilterError, TrueBiases};
use nalgebra::{DMatrix, Matrix3, Vector3};
use registration_sensor::{Measurement, MeasurementNoise, rectify_with_jacobian};

/// A component of the state (its index) and the physical biases it corrects, with their
/// coefficients.
type Column = (usize, Vec<(usize, f64)>);

/// What corrects each radar's plots, and how uncertain that is.
#[derive(Debug, Clone)]
pub struct Correction {
    fixes: Vec<TrueBiases>,
    /// Per radar: its components (index in the state) with their physical biases and
    /// coefficients (`registration_estimators::KindSpec::correction`).
    columns: Vec<Vec<Column>>,
    covariance: DMatrix<f64>,
}

impl Correction {
    /// The correction by the estimate `state` of `model` with covariance `covariance` (m, 1,
    /// rad) for `radars` radars.
    pub fn new(
        model: &BiasModel,
        state: &[f64],
        covariance: &DMatrix<f64>,
        radars: usize,
    ) -> Result<Self, FilterError> {
        model.check_radars(radars)?;
        let n = model.len();
        if state.len() != n || covariance.nrows() != n || covariance.ncols() != n {
            return Err(FilterError::DimensionMismatch {
                model: model.name().to_string(),
                components: n,
                states: state.len(),
            });
        }
        let mut columns = vec![Vec::new(); radars];
        for (i, c) in model.components().iter().enumerate() {
            columns[c.radar].push((
                i,
                c.spec()
                    .correction
                    .iter()
                    .map(|(p, k)| (*p as usize, *k))
                    .collect(),
            ));
        }
        Ok(Self {
            fixes: corrections_of(model.components(), state, radars)?,
            columns,
            covariance: covariance.clone(),
        })
    }

    /// The biases that rectify radar `radar`'s plots.
    pub fn fix(&self, radar: usize) -> &TrueBiases {
        &self.fixes[radar]
    }

    /// Plot `m` of radar `radar` (noise `noise`) rectified: its position in the radar's ENU frame
    /// and that position's covariance, m².
    pub fn rectify(
        &self,
        radar: usize,
        m: &Measurement,
        noise: &MeasurementNoise,
    ) -> (Vector3<f64>, Matrix3<f64>) {
        let fix = &self.fixes[radar];
        let jac = rectify_with_jacobian(m, &fix.offset, &fix.attitude);
        let physical = |p: usize| -> Vector3<f64> {
            if p < 4 {
                jac.offsets.column(p).into_owned()
            } else {
                jac.attitude.column(p - 4).into_owned()
            }
        };
        let mut cov = jac.measurement * noise.covariance() * jac.measurement.transpose();
        let cols: Vec<(usize, Vector3<f64>)> = self.columns[radar]
            .iter()
            .map(|(i, parts)| {
                let g = parts
                    .iter()
                    .fold(Vector3::zeros(), |g, (p, k)| g + physical(*p) * *k);
                (*i, g)
            })
            .collect();
        for (i, gi) in &cols {
            for (j, gj) in &cols {
                cov += gi * gj.transpose() * self.covariance[(*i, *j)];
            }
        }
        (jac.x, cov)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::PriorSigmas;
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};
    use registration_sensor::rectify;

    #[test]
    fn the_covariance_matches_monte_carlo() {
        // OBEM of two radars, an estimate with some covariance; radar 2's plot.
        let model = BiasModel::obem_for(2);
        let n = model.len();
        let state = vec![150.0, 0.004, 0.01, 0.02, -80.0, -0.002, -0.015, 0.03];
        let prior = PriorSigmas::default();
        let mut p = DMatrix::<f64>::zeros(n, n);
        for (i, c) in model.components().iter().enumerate() {
            p[(i, i)] = (0.1 * c.prior_sigma(&prior)).powi(2);
        }
        p[(4, 5)] = 0.5 * (p[(4, 4)] * p[(5, 5)]).sqrt();
        p[(5, 4)] = p[(4, 5)];
        let c = Correction::new(&model, &state, &p, 2).unwrap();
        let m = Measurement::from_degrees(80e3, 40.0, 3.0).unwrap();
        let noise = MeasurementNoise::from_degrees(50.0, 0.2, 0.2).unwrap();
        let (x, cov) = c.rectify(1, &m, &noise);
        assert!((x - rectify(&m, &c.fix(1).offset, &c.fix(1).attitude)).norm() < 1e-9);
        // Draw the noise and the estimate, rectify, compare the sample covariance.
        let chol = p.clone().cholesky().unwrap().l();
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        let draws = 20_000;
        let mut sum = Matrix3::zeros();
        for _ in 0..draws {
            let z: Vec<f64> = (0..n).map(|_| StandardNormal.sample(&mut rng)).collect();
            let b = chol.clone() * nalgebra::DVector::from_vec(z);
            let s: Vec<f64> = state.iter().zip(b.iter()).map(|(a, d)| a + d).collect();
            let fix = corrections_of(model.components(), &s, 2).unwrap()[1];
            let w: [f64; 3] = std::array::from_fn(|_| StandardNormal.sample(&mut rng));
            let noisy = Measurement::new(
                m.range_m() + w[0] * noise.range_m(),
                m.azimuth_rad() + w[1] * noise.azimuth_rad(),
                m.elevation_rad() + w[2] * noise.elevation_rad(),
            )
            .unwrap();
            let d = rectify(&noisy, &fix.offset, &fix.attitude) - x;
            sum += d * d.transpose();
        }
        let sample = sum / draws as f64;
        for i in 0..3 {
            // Diagonal within 5% (sampling error ≈ √(2/20000) = 1%, plus second-order terms).
            let r = sample[(i, i)] / cov[(i, i)];
            assert!((r - 1.0).abs() < 0.05, "axis {i}: sample/predicted {r}");
        }
        // The estimate's part is there: larger than the noise's alone.
        let bias_part = c.rectify(1, &m, &noise).1
            - Correction::new(&model, &state, &DMatrix::zeros(n, n), 2)
                .unwrap()
                .rectify(1, &m, &noise)
                .1;
        assert!(bias_part.trace() > 0.0, "{bias_part}");
    }
}
