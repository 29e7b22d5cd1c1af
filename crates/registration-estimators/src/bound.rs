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

use crate::exact::{StateMap, check_epoch, linearise_exact};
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
