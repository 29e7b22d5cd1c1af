//! The Cramér–Rao bound of a bias model and its Bayesian form with the prior.
//!
//! The Fisher information of the biases, with every epoch's target position a nuisance, is the
//! sum over epochs of the reduced information `EᵀE − VᵀU⁻¹V` of [`crate::exact`], evaluated at
//! the true biases (stated in the model's own parametrisation, [`crate::BiasModel::true_state`])
//! and the true target positions. Its inverse bounds the covariance of any unbiased estimator of
//! the model's components from those epochs (the CRLB); with the prior's information `P₀⁻¹`
//! added it is the bound of the Bayesian (Van Trees) form for a Gaussian prior whose information
//! does not depend on the biases, which is what MAP and the filters should be compared with
//! early in a recording.

use crate::exact::{StateMap, check_epoch, initial_target, linearise_exact, profile_target};
use crate::{BiasModel, Epoch, FilterError, PriorSigmas, biases_of};
use nalgebra::DMatrix;
use registration_frames::Ecef;

/// The Fisher information of a model's biases, accumulated epoch by epoch.
#[derive(Debug, Clone, PartialEq)]
pub struct FisherInformation {
    model: BiasModel,
    radars: usize,
    map: StateMap,
    info: DMatrix<f64>,
    epochs: usize,
}

impl FisherInformation {
    /// An empty information for `model` with data of `radars` radars.
    pub fn new(model: &BiasModel, radars: usize) -> Result<Self, FilterError> {
        model.check_radars(radars)?;
        let n = model.len();
        Ok(Self {
            model: model.clone(),
            radars,
            map: StateMap::new(model, radars),
            info: DMatrix::zeros(n, n),
            epochs: 0,
        })
    }

    /// Adds the information of `epoch`'s radars (their sites and noise; the plots themselves are
    /// not used) about the biases at their true values `true_state` (the model's order, m, 1,
    /// rad) for a target truly at `target`.
    pub fn add(
        &mut self,
        epoch: &Epoch<'_>,
        true_state: &[f64],
        target: &Ecef,
    ) -> Result<(), FilterError> {
        check_epoch(epoch, Some(self.radars))?;
        let biases = biases_of(self.model.components(), true_state, self.radars)?;
        let u = epoch.sightings[0]
            .observation
            .site
            .point_from_ecef(target)
            .xyz();
        let terms = linearise_exact(epoch, &biases, &u, &self.map, self.model.len())?;
        terms.reduce(&mut self.info, None)?;
        self.epochs += 1;
        Ok(())
    }

    /// The information of `epochs`, each with its true target (`targets`, in order), about the
    /// biases at their true values `true_state` ([`FisherInformation::add`] for each).
    pub fn of_epochs(
        model: &BiasModel,
        radars: usize,
        epochs: &[Epoch<'_>],
        true_state: &[f64],
        targets: &[Ecef],
    ) -> Result<Self, FilterError> {
        let mut fisher = Self::new(model, radars)?;
        for (epoch, target) in epochs.iter().zip(targets) {
            fisher.add(epoch, true_state, target)?;
        }
        Ok(fisher)
    }

    /// Adds the information of a recorded `epoch` at the biases `state` (the model's order, m, 1,
    /// rad), its target where the epoch's plots put it at those biases (the profile
    /// likelihood's best position): the bound a recording's geometry gives when the truth is
    /// not known, e.g. at the estimate. An epoch whose target the plots do not determine is
    /// skipped (`Ok(false)`).
    pub fn add_fitted(&mut self, epoch: &Epoch<'_>, state: &[f64]) -> Result<bool, FilterError> {
        check_epoch(epoch, Some(self.radars))?;
        let biases = biases_of(self.model.components(), state, self.radars)?;
        let mut u = initial_target(epoch, &biases);
        let n = self.model.len();
        let fitted = profile_target(epoch, &biases, &mut u, &self.map, n)?;
        if fitted.target_information().is_none() {
            return Ok(false);
        }
        fitted.reduce(&mut self.info, None)?;
        self.epochs += 1;
        Ok(true)
    }

    /// The model.
    pub fn model(&self) -> &BiasModel {
        &self.model
    }
    /// Epochs added.
    pub fn epochs(&self) -> usize {
        self.epochs
    }
    /// The information matrix (units of the state: m, 1, rad).
    pub fn information(&self) -> &DMatrix<f64> {
        &self.info
    }
    /// The Cramér–Rao bound `J⁻¹`; `None` while the information is singular (too few epochs, or
    /// a model with unobservable directions such as AAM's `Δθ + Δφ`).
    pub fn crlb(&self) -> Option<DMatrix<f64>> {
        self.info.clone().cholesky().map(|c| c.inverse())
    }
    /// The Bayesian bound `(J + P₀⁻¹)⁻¹` with the prior 1σ `prior`.
    pub fn bayesian_bound(&self, prior: &PriorSigmas) -> Result<DMatrix<f64>, FilterError> {
        let mut j = self.info.clone();
        for (k, v) in self.model.prior_variances(prior)?.iter().enumerate() {
            j[(k, k)] += 1.0 / v;
        }
        j.cholesky()
            .map(|c| c.inverse())
            .ok_or(FilterError::NotPositiveDefinite {
                which: "information",
                update: self.epochs,
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    /// On noiseless plots the fitted target is the true one, so the information at the true
    /// biases equals the information with the true target given.
    #[test]
    fn fitted_target_gives_the_true_information_on_exact_plots() {
        let (sites, noise, radars) = crate::exact::tests::two_biased_radars();
        let model = BiasModel::aam();
        let truth: Vec<crate::TrueBiases> = radars
            .iter()
            .map(|r| crate::TrueBiases {
                offset: r.offset,
                attitude: r.attitude,
            })
            .collect();
        let state = model.true_state(&truth);
        let mut given = FisherInformation::new(&model, 2).unwrap();
        let mut fitted = FisherInformation::new(&model, 2).unwrap();
        for k in 0..20 {
            let target = sites[0]
                .point(Vector3::new(
                    60e3 - 3e3 * k as f64,
                    30e3 + 1e3 * k as f64,
                    5e3,
                ))
                .to_ecef();
            let sightings = crate::exact::tests::exact_sightings(&sites, &radars, noise, &target);
            let epoch = Epoch {
                track: 0,
                time_s: k as f64,
                sightings: &sightings,
            };
            given.add(&epoch, &state, &target).unwrap();
            assert!(fitted.add_fitted(&epoch, &state).unwrap());
        }
        assert_eq!(fitted.epochs(), 20);
        let (a, b) = (given.information(), fitted.information());
        let rel = (a - b).norm() / a.norm();
        assert!(rel < 1e-6, "relative difference {rel}");
    }
}
