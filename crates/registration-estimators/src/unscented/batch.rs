//! The unscented filter as a batch estimator.

use super::{UnscentedFilter, UnscentedOptions};
use crate::estimator::{BatchEstimator, EpochSource, Solution, Step};
use crate::{BiasModel, PriorSigmas};

/// An [`UnscentedFilter`] as a batch estimator: one pass over the recording, a [`Step`] per
/// epoch (as [`crate::KalmanBatch`] does).
#[derive(Debug, Clone, PartialEq)]
pub struct UnscentedBatch {
    /// The model ([`BiasModel::aam_for`] for ABCM).
    pub model: BiasModel,
    /// The prior 1σ.
    pub prior: PriorSigmas,
    /// Form, plot model, scaling and noise centre.
    pub options: UnscentedOptions,
    /// Number of radars of the data.
    pub radars: usize,
}

impl BatchEstimator for UnscentedBatch {
    fn estimate<S: EpochSource>(
        &self,
        source: &mut S,
        observer: &mut dyn FnMut(&Step<'_>),
    ) -> Result<Solution, S::Error> {
        let mut f = UnscentedFilter::new(&self.model, &self.prior, self.options, self.radars)?;
        crate::estimator::one_pass(&mut f, source, observer, 1, 1)
    }
}
