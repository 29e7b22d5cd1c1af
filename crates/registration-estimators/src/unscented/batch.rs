//! The unscented filter as a batch estimator.

use super::{UnscentedFilter, UnscentedOptions};
use crate::estimator::{
    BatchEstimator, EpochSource, Estimator, RecursiveEstimator, Solution, Step,
};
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
        let mut nis = 0.0;
        let mut rows = 0usize;
        source.replay(&mut |epoch| {
            let update = RecursiveEstimator::update(&mut f, epoch)?;
            nis += update.nis;
            rows += update.rows;
            observer(&Step {
                pass: 1,
                passes: 1,
                epoch,
                update,
                estimator: &f,
            });
            Ok(())
        })?;
        let updates = f.updates();
        Ok(Solution {
            model: self.model.clone(),
            state: f.state().to_vec(),
            covariance: f.covariance().clone(),
            updates,
            mean_nis_per_row: nis / rows.max(1) as f64,
            mean_nis: nis / updates.max(1) as f64,
            passes: 1,
        })
    }
}
