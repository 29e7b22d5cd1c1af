//! The Cramér–Rao bound after every scan of one run, for the study's figures.
//!
//! [`Study::bounds_per_scan`] accumulates the Fisher information of a model's components
//! ([`FisherInformation`]: exact Jacobians at the true biases and target positions, each epoch's
//! target position a nuisance) over one run's true trajectory, scan by scan, and keeps after
//! each scan the CRLB `J⁻¹` (while `J` is singular, none) and the Bayesian bound
//! `(J + P₀⁻¹)⁻¹` with the scenario's prior. The plots themselves are not used, only the
//! geometry, so the bound of a run does not depend on its noise; the ships' and target's process
//! noise do change the geometry from run to run, which is why [`crate::compare`] averages the
//! bounds over runs, while a figure of every scan uses one run's (`run` 0 in the paper's).

use crate::{SimError, Study};
use nalgebra::DMatrix;
use registration_estimators::{BiasModel, Component, Epoch, FisherInformation};
use registration_frames::EnuFrame;

/// The bounds of one run after every scan (see the module's documentation).
#[derive(Debug, Clone)]
pub struct ScanBounds {
    model: BiasModel,
    crlb: Vec<Option<DMatrix<f64>>>,
    bayesian: Vec<DMatrix<f64>>,
    /// Per scan, per target, per radar: the true range, metres (NaN where the radar did not
    /// report the target).
    ranges_m: Vec<Vec<Vec<f64>>>,
}

impl ScanBounds {
    /// The model the bounds are of.
    pub fn model(&self) -> &BiasModel {
        &self.model
    }
    /// Number of scans.
    pub fn scans(&self) -> usize {
        self.bayesian.len()
    }
    /// The CRLB after `scan` (internal units, m, 1, rad), `None` while the information is
    /// singular.
    pub fn crlb(&self, scan: usize) -> Option<&DMatrix<f64>> {
        self.crlb[scan].as_ref()
    }
    /// The Bayesian bound after `scan` (internal units).
    pub fn bayesian(&self, scan: usize) -> &DMatrix<f64> {
        &self.bayesian[scan]
    }
    /// The true range of `target` from `radar` at `scan`, metres (NaN if not reported).
    pub fn range_m(&self, scan: usize, target: usize, radar: usize) -> f64 {
        self.ranges_m[scan][target][radar]
    }
    /// The bound's standard deviation of the linear combination `Σ wᵢ cᵢ` of components
    /// (`√(wᵀ P w)`, internal units) after `scan`, `P` the CRLB (`bayesian` false; NaN while
    /// singular) or the Bayesian bound; NaN if a component is not in the model.
    pub fn sd_of(&self, scan: usize, bayesian: bool, weights: &[(Component, f64)]) -> f64 {
        let p = if bayesian {
            Some(&self.bayesian[scan])
        } else {
            self.crlb[scan].as_ref()
        };
        let Some(p) = p else { return f64::NAN };
        let mut idx = Vec::with_capacity(weights.len());
        for (c, w) in weights {
            match self.model.position(*c) {
                Some(i) => idx.push((i, *w)),
                None => return f64::NAN,
            }
        }
        let mut v = 0.0;
        for &(i, wi) in &idx {
            for &(j, wj) in &idx {
                v += wi * wj * p[(i, j)];
            }
        }
        v.max(0.0).sqrt()
    }
}

impl Study {
    /// The CRLB and Bayesian bound of `model`'s components after every scan of run `run`'s true
    /// trajectory (see the module [`crate::bounds`]). Scans at which fewer than two radars see
    /// a target add nothing for it.
    pub fn bounds_per_scan(&self, run: usize, model: &BiasModel) -> Result<ScanBounds, SimError> {
        let radars = self.radars().len();
        let records = self.recording(run)?;
        let ferr = |scan, source| SimError::Filter { run, scan, source };
        let truth = model.true_state(self.truth());
        let prior = self.scenario().estimator.prior();
        let mut fisher = FisherInformation::new(model, radars).map_err(|e| ferr(0, e))?;
        let mut out = ScanBounds {
            model: model.clone(),
            crlb: Vec::with_capacity(records.len()),
            bayesian: Vec::with_capacity(records.len()),
            ranges_m: Vec::with_capacity(records.len()),
        };
        for r in &records {
            let sites: Vec<EnuFrame> = r.sites();
            let mut ranges = Vec::with_capacity(r.measurements.len());
            for t in 0..r.measurements.len() {
                ranges.push(
                    (0..radars)
                        .map(|i| {
                            if r.measurements[t][i].is_some() {
                                r.target_enu_m[t][i].norm()
                            } else {
                                f64::NAN
                            }
                        })
                        .collect(),
                );
                let sightings = r.sightings(t, &sites, self.radars());
                if sightings.len() < 2 {
                    continue;
                }
                let reference = sightings[0].radar;
                let target = sites[reference]
                    .point(r.target_enu_m[t][reference])
                    .to_ecef();
                let epoch = Epoch {
                    track: t as u32,
                    time_s: r.scan as f64 * self.scenario().period_s,
                    sightings: &sightings,
                };
                fisher
                    .add(&epoch, &truth, &target)
                    .map_err(|e| ferr(r.scan, e))?;
            }
            out.ranges_m.push(ranges);
            out.crlb.push(fisher.crlb());
            out.bayesian
                .push(fisher.bayesian_bound(&prior).map_err(|e| ferr(r.scan, e))?);
        }
        Ok(out)
    }
}
