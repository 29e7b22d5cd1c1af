//! The estimator interface: epochs in; estimates with 1σ, covariance and NIS out.
//!
//! * [`RecursiveEstimator`]: updated epoch by epoch (the Kalman filter, [`crate::BiasFilter`]).
//! * [`BatchEstimator`]: sees the whole recording through an [`EpochSource`], which it may replay
//!   as often as it needs (the two-pass Kalman estimate, [`KalmanBatch`]; batch maximum
//!   likelihood will be another).
//!
//! Both report through [`Estimator`]: the model, the state and its covariance, in internal units
//! (m, 1, rad); [`Estimator::estimates`] converts to display units.

use crate::{
    BiasFilter, BiasModel, Epoch, Estimate, FilterError, Linearisation, PriorSigmas, TrueBiases,
    Update, dynamic,
};
use nalgebra::DMatrix;

/// What every estimator reports.
pub trait Estimator {
    /// The bias model estimated.
    fn model(&self) -> &BiasModel;
    /// The estimate, in the model's component order (m, 1, rad).
    fn state(&self) -> &[f64];
    /// Its covariance (m, 1, rad).
    fn covariance(&self) -> &DMatrix<f64>;

    /// Every component's estimate and 1σ in display units.
    fn estimates(&self) -> Vec<Estimate> {
        Estimate::all_of(self.model().components(), self.state(), self.covariance())
    }
    /// The estimate of component `c` (m, 1, rad), if the model has it.
    fn value_of(&self, c: crate::Component) -> Option<f64> {
        self.model().position(c).map(|i| self.state()[i])
    }
    /// NEES against every radar's true biases (χ² with as many degrees of freedom as states
    /// when consistent).
    fn nees(&self, truth: &[TrueBiases]) -> f64 {
        dynamic::nees(
            self.state(),
            self.covariance(),
            &self.model().true_state(truth),
        )
    }
    /// The biases that rectify each of `radars` radars' plots (see [`crate::corrections_of`]).
    fn corrections(&self, radars: usize) -> Result<Vec<TrueBiases>, FilterError> {
        crate::corrections_of(self.model().components(), self.state(), radars)
    }
}

/// An estimator updated epoch by epoch.
pub trait RecursiveEstimator: Estimator {
    /// One update with an epoch; returns its NIS.
    fn update(&mut self, epoch: &Epoch<'_>) -> Result<Update, FilterError>;
    /// Number of updates so far.
    fn updates(&self) -> usize;
}

/// A recording that can be replayed, epoch by epoch in time order, as often as needed.
pub trait EpochSource {
    /// The source's own errors (reading files, ...); estimator errors convert into it.
    type Error: From<FilterError>;
    /// Calls `visit` with every epoch in time order.
    fn replay(
        &mut self,
        visit: &mut dyn FnMut(&Epoch<'_>) -> Result<(), Self::Error>,
    ) -> Result<(), Self::Error>;
}

/// One step of a batch estimate, as shown to an observer.
pub struct Step<'a> {
    /// Pass number, from 1.
    pub pass: usize,
    /// Number of passes.
    pub passes: usize,
    /// The epoch just used.
    pub epoch: &'a Epoch<'a>,
    /// What the update did.
    pub update: Update,
    /// The estimator after the update.
    pub estimator: &'a dyn Estimator,
}

/// The outcome of a batch estimate.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// The model.
    pub model: BiasModel,
    /// The estimate (m, 1, rad).
    pub state: Vec<f64>,
    /// Its covariance (m, 1, rad).
    pub covariance: DMatrix<f64>,
    /// Epochs used in the last pass.
    pub updates: usize,
    /// Mean NIS per scalar measurement row of the last pass (about 1 when consistent; multiply
    /// by 3 for two radars' 3-row epochs).
    pub mean_nis_per_row: f64,
    /// Mean NIS per epoch of the last pass (about 3 for two radars when consistent).
    pub mean_nis: f64,
    /// Passes made over the data.
    pub passes: usize,
}

impl Estimator for Solution {
    fn model(&self) -> &BiasModel {
        &self.model
    }
    fn state(&self) -> &[f64] {
        &self.state
    }
    fn covariance(&self) -> &DMatrix<f64> {
        &self.covariance
    }
}

/// An estimator that sees the whole recording.
pub trait BatchEstimator {
    /// Estimates the biases from `source`; `observer` sees every step of every pass.
    fn estimate<S: EpochSource>(
        &self,
        source: &mut S,
        observer: &mut dyn FnMut(&Step<'_>),
    ) -> Result<Solution, S::Error>;
}

/// The Kalman filter as a batch estimator: one pass linearised as `linearisation` says; with
/// [`Linearisation::Iterated`], a second pass linearised at the first pass's final estimate (a
/// Gauss–Newton step), which avoids the early, poor linearisations of a single pass.
#[derive(Debug, Clone, PartialEq)]
pub struct KalmanBatch {
    /// The model.
    pub model: BiasModel,
    /// The prior 1σ.
    pub prior: PriorSigmas,
    /// The linearisation.
    pub linearisation: Linearisation,
    /// Number of radars of the data.
    pub radars: usize,
}

impl KalmanBatch {
    /// The passes this estimator makes.
    pub fn passes(&self) -> usize {
        if self.linearisation == Linearisation::Iterated {
            2
        } else {
            1
        }
    }
}

impl BatchEstimator for KalmanBatch {
    fn estimate<S: EpochSource>(
        &self,
        source: &mut S,
        observer: &mut dyn FnMut(&Step<'_>),
    ) -> Result<Solution, S::Error> {
        let passes = self.passes();
        let mut lin = self.linearisation.clone();
        let mut last = None;
        for pass in 1..=passes {
            let mut f = BiasFilter::new(&self.model, &self.prior, lin.clone(), self.radars)?;
            let solution = one_pass(&mut f, source, observer, pass, passes)?;
            if pass < passes {
                lin = Linearisation::At(f.current_biases()?);
            }
            last = Some(solution);
        }
        Ok(last.expect("at least one pass"))
    }
}

/// One pass of a recursive estimator `f` over `source` (pass `pass` of `passes`, shown to
/// `observer`), as a [`Solution`].
pub(crate) fn one_pass<S: EpochSource, F: RecursiveEstimator>(
    f: &mut F,
    source: &mut S,
    observer: &mut dyn FnMut(&Step<'_>),
    pass: usize,
    passes: usize,
) -> Result<Solution, S::Error> {
    let mut nis = 0.0;
    let mut rows = 0usize;
    source.replay(&mut |epoch| {
        let update = f.update(epoch)?;
        nis += update.nis;
        rows += update.rows;
        observer(&Step {
            pass,
            passes,
            epoch,
            update,
            estimator: &*f,
        });
        Ok(())
    })?;
    let updates = f.updates();
    Ok(Solution {
        model: f.model().clone(),
        state: f.state().to_vec(),
        covariance: f.covariance().clone(),
        updates,
        mean_nis_per_row: nis / rows.max(1) as f64,
        mean_nis: nis / updates.max(1) as f64,
        passes,
    })
}

/// Epochs held in memory, as a source (replayed from the slice).
#[derive(Debug, Clone, Copy)]
pub struct EpochSlice<'s, 'a>(pub &'s [Epoch<'a>]);

impl EpochSource for EpochSlice<'_, '_> {
    type Error = FilterError;
    fn replay(
        &mut self,
        visit: &mut dyn FnMut(&Epoch<'_>) -> Result<(), FilterError>,
    ) -> Result<(), FilterError> {
        self.0.iter().try_for_each(visit)
    }
}
