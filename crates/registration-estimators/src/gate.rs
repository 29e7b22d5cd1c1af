//! Outlier gating: epochs whose plots do not fit the others are found and left out.
//!
//! An epoch's misfit at biases `b` is its profile residual on the exact model, the whitened
//! residual after the target's position has been fitted to the epoch's plots alone:
//! `q(b) = min_u Σ_j ‖Σ_j^{-1/2}(m_j − h(x_j(u); b_j))‖²`. With the true biases and Gaussian
//! plot noise, `q` is χ² with `3(k − 1)` degrees of freedom for an epoch of `k` radars (3k
//! measurements less the target's 3 coordinates), whatever estimator produced `b`.
//!
//! A sequential filter that gates each update on its own innovation is blind at the start, when
//! its prior is wide: a gross outlier among the first updates passes the gate and moves the
//! estimate, and later, good epochs may then be rejected. So the gate here works on whole
//! estimates ([`estimate_gated`]):
//!
//! 1. estimate on every epoch (any estimator: the caller's closure);
//! 2. compute every epoch's misfit at that estimate, and a robust scale `s`, the median of
//!    `q_e / median(χ²_{dof_e})` over the epochs, at least 1: an outlier that pulled the estimate
//!    inflates every misfit, and `s` keeps the gate from rejecting good epochs for it;
//! 3. reject the epochs with `q_e / s` beyond the `1 − p` quantile of `χ²_{dof_e}` (`p` the gate
//!    probability, [`DEFAULT_GATE_PROBABILITY`] by default); if the rejected set changed,
//!    estimate again without them and go back to 2 (at most [`MAX_GATE_ROUNDS`] estimates).
//!
//! On clean data a good epoch is rejected with probability about `p`, and the scale never
//! tightens the gate below the χ² quantile. When the data do not fit the model at all (files
//! swapped, wrong units) the scale grows with the misfits and the gate rejects few epochs: that
//! case is for the fit test of the estimate's innovations, not for the gate.

use crate::component::biases_of;
use crate::exact::{StateMap, check_epoch, initial_target, profile_target, target_from_plots};
use crate::{BiasModel, Epoch, EpochSource, FilterError, TrueBiases};
use nalgebra::Vector3;
use statrs::distribution::{ChiSquared, ContinuousCDF};

/// The default gate probability: a good epoch is rejected about once in 10,000.
pub const DEFAULT_GATE_PROBABILITY: f64 = 1e-4;

/// The largest gate probability accepted (larger ones reject good data routinely).
pub const MAX_GATE_PROBABILITY: f64 = 0.05;

/// Most estimates made by [`estimate_gated`] (the first on every epoch included).
pub const MAX_GATE_ROUNDS: usize = 5;

/// One epoch's misfit at some biases: its profile residual and degrees of freedom.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Misfit {
    /// The whitened squared residual after the target is fitted, `q`.
    pub chi2: f64,
    /// Its degrees of freedom, `3(k − 1)` for `k` radars.
    pub dof: usize,
}

/// The misfits of epochs at fixed biases.
#[derive(Debug, Clone)]
pub struct MisfitModel {
    biases: Vec<TrueBiases>,
    map: StateMap,
    states: usize,
    radars: usize,
}

impl MisfitModel {
    /// The misfits at the estimate `state` of `model` for data of `radars` radars.
    pub fn new(model: &BiasModel, state: &[f64], radars: usize) -> Result<Self, FilterError> {
        model.check_radars(radars)?;
        Ok(Self {
            biases: biases_of(model.components(), state, radars)?,
            map: StateMap::new(model, radars),
            states: model.len(),
            radars,
        })
    }

    /// The misfit of `epoch`; `None` when the exact model cannot predict its plots at these
    /// biases from any start, or its plots do not determine the target (such an epoch is not
    /// gated). An epoch no estimator accepts (one sighting, a radar twice) is an error.
    ///
    /// The target is fitted from the plots' weighted mean first; when that fails or leaves a
    /// residual beyond `SUSPECT_PER_DOF` per degree of freedom (a gross outlier drags the mean
    /// far from every plot, even to a radar's own site), from each plot alone as well, and the
    /// smallest residual is the misfit.
    pub fn misfit(&self, epoch: &Epoch<'_>) -> Result<Option<Misfit>, FilterError> {
        check_epoch(epoch, Some(self.radars))?;
        let dof = 3 * (epoch.sightings.len() - 1);
        let fit = |mut u: Vector3<f64>| {
            profile_target(epoch, &self.biases, &mut u, &self.map, self.states)
                .ok()
                .filter(|t| t.target_information().is_some())
                .map(|t| t.r.norm_squared())
                .filter(|c| c.is_finite())
        };
        let mut best = fit(initial_target(epoch, &self.biases));
        if best.is_none_or(|c| c > SUSPECT_PER_DOF * dof as f64) {
            for k in 0..epoch.sightings.len() {
                if let Some(c) = fit(target_from_plots(epoch, &self.biases, Some(k))) {
                    best = Some(best.map_or(c, |b| b.min(c)));
                }
            }
        }
        Ok(best.map(|chi2| Misfit { chi2, dof }))
    }
}

/// A misfit per degree of freedom beyond which [`MisfitModel::misfit`] tries other starts.
pub const SUSPECT_PER_DOF: f64 = 4.0;

/// The gate: its probability, `0` for none.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutlierGate {
    probability: f64,
}

impl Default for OutlierGate {
    fn default() -> Self {
        Self {
            probability: DEFAULT_GATE_PROBABILITY,
        }
    }
}

impl OutlierGate {
    /// A gate of probability `p`: 0 (no gate) or in (0, [`MAX_GATE_PROBABILITY`]]; `None`
    /// otherwise.
    pub fn new(p: f64) -> Option<Self> {
        (p == 0.0 || (p > 0.0 && p <= MAX_GATE_PROBABILITY)).then_some(Self { probability: p })
    }

    /// No gate.
    pub fn off() -> Self {
        Self { probability: 0.0 }
    }

    /// The probability that a good epoch is rejected.
    pub fn probability(&self) -> f64 {
        self.probability
    }

    /// Whether the gate rejects anything at all.
    pub fn is_on(&self) -> bool {
        self.probability > 0.0
    }

    /// The `1 − p` quantile of χ² with `dof` degrees of freedom (infinite when off).
    pub fn threshold(&self, dof: usize) -> f64 {
        if !self.is_on() || dof == 0 {
            return f64::INFINITY;
        }
        ChiSquared::new(dof as f64)
            .map(|c| c.inverse_cdf(1.0 - self.probability))
            .unwrap_or(f64::INFINITY)
    }

    /// Decides on `misfits` (one per epoch, in order; `None` is never rejected).
    pub fn decide(&self, misfits: &[Option<Misfit>]) -> GateDecision {
        let mut ratios: Vec<f64> = misfits
            .iter()
            .flatten()
            .map(|m| m.chi2 / chi2_median(m.dof))
            .collect();
        let scale = if ratios.is_empty() {
            1.0
        } else {
            let mid = ratios.len() / 2;
            let (_, m, _) = ratios.select_nth_unstable_by(mid, f64::total_cmp);
            m.max(1.0)
        };
        let mut rejected = vec![false; misfits.len()];
        if self.is_on() {
            for (r, m) in rejected.iter_mut().zip(misfits) {
                if let Some(m) = m {
                    *r = m.chi2 / scale > self.threshold(m.dof);
                }
            }
        }
        GateDecision { scale, rejected }
    }
}

/// The median of χ² with `dof` degrees of freedom.
fn chi2_median(dof: usize) -> f64 {
    ChiSquared::new(dof.max(1) as f64)
        .map(|c| c.inverse_cdf(0.5))
        .unwrap_or(1.0)
}

/// What the gate decided for a set of epochs.
#[derive(Debug, Clone, PartialEq)]
pub struct GateDecision {
    /// The robust scale of the misfits (≥ 1).
    pub scale: f64,
    /// Per epoch, whether it is rejected.
    pub rejected: Vec<bool>,
}

/// A source with some of its epochs (by their index in replay order) left out.
pub struct WithoutEpochs<'a, S> {
    source: &'a mut S,
    excluded: &'a [bool],
}

impl<'a, S: EpochSource> WithoutEpochs<'a, S> {
    /// `source` without the epochs `excluded` marks (epochs beyond its length are kept).
    pub fn new(source: &'a mut S, excluded: &'a [bool]) -> Self {
        Self { source, excluded }
    }
}

impl<S: EpochSource> EpochSource for WithoutEpochs<'_, S> {
    type Error = S::Error;
    fn replay(
        &mut self,
        visit: &mut dyn FnMut(&Epoch<'_>) -> Result<(), S::Error>,
    ) -> Result<(), S::Error> {
        let mut i = 0usize;
        let excluded = self.excluded;
        self.source.replay(&mut |e| {
            let skip = excluded.get(i).copied().unwrap_or(false);
            i += 1;
            if skip { Ok(()) } else { visit(e) }
        })
    }
}

/// An epoch the gate left out.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rejection {
    /// Its index among the source's epochs, in replay order.
    pub epoch: usize,
    /// Its misfit at the final estimate.
    pub misfit: Misfit,
    /// The gate it failed: `misfit.chi2 / scale` exceeded this.
    pub threshold: f64,
    /// The robust scale it was divided by.
    pub scale: f64,
}

/// The outcome of [`estimate_gated`].
#[derive(Debug, Clone)]
pub struct Gated<T> {
    /// The caller's result of the last estimate (on the epochs not rejected).
    pub result: T,
    /// The epochs rejected, in order.
    pub rejected: Vec<Rejection>,
    /// Epochs in the source.
    pub epochs: usize,
    /// Estimates made.
    pub rounds: usize,
    /// Whether the rejected set settled within [`MAX_GATE_ROUNDS`] estimates.
    pub settled: bool,
    /// Why the gate stopped before it settled, when an estimate could not be evaluated (the
    /// previous round's estimate and rejections are then the result).
    pub stopped: Option<String>,
}

/// Estimates with `estimate` (called with the source less the rejected epochs and their number;
/// it returns its result and the estimate of `model`, m/1/rad), gating as the module says;
/// `radars` is the data's number of radars. With the gate off this is one call of `estimate` on
/// every epoch.
pub fn estimate_gated<S: EpochSource, T>(
    source: &mut S,
    gate: &OutlierGate,
    model: &BiasModel,
    radars: usize,
    mut estimate: impl FnMut(&mut WithoutEpochs<'_, S>, usize) -> Result<(T, Vec<f64>), S::Error>,
) -> Result<Gated<T>, S::Error> {
    let mut excluded: Vec<bool> = Vec::new();
    // The misfits the current exclusions were decided on.
    let mut deciding: Vec<Option<Misfit>> = Vec::new();
    let mut previous: Option<(T, Vec<Rejection>, usize)> = None;
    let mut rounds = 0;
    loop {
        let rejected = excluded.iter().filter(|r| **r).count();
        let (result, state) = estimate(&mut WithoutEpochs::new(source, &excluded), rejected)?;
        rounds += 1;
        if !gate.is_on() {
            return Ok(Gated {
                result,
                rejected: Vec::new(),
                epochs: 0,
                rounds,
                settled: true,
                stopped: None,
            });
        }
        let at = match MisfitModel::new(model, &state, radars) {
            Ok(at) => at,
            // An estimate the exact model cannot be evaluated at (e.g. a range gain ≤ −1, on
            // data that do not fit): the previous round's estimate stands, if there is one.
            Err(e) => {
                let stopped = Some(e.to_string());
                return Ok(match previous {
                    Some((result, rejected, epochs)) => Gated {
                        result,
                        rejected,
                        epochs,
                        rounds,
                        settled: false,
                        stopped,
                    },
                    None => Gated {
                        result,
                        rejected: Vec::new(),
                        epochs: 0,
                        rounds,
                        settled: false,
                        stopped,
                    },
                });
            }
        };
        let mut misfits = Vec::new();
        source.replay(&mut |e| {
            misfits.push(at.misfit(e)?);
            Ok(())
        })?;
        let decision = gate.decide(&misfits);
        let rejections: Vec<Rejection> = excluded
            .iter()
            .enumerate()
            .filter(|(_, r)| **r)
            .map(|(i, _)| {
                let misfit = misfits[i]
                    .or(deciding.get(i).copied().flatten())
                    .unwrap_or(Misfit {
                        chi2: f64::NAN,
                        dof: 0,
                    });
                Rejection {
                    epoch: i,
                    misfit,
                    threshold: gate.threshold(misfit.dof),
                    scale: decision.scale,
                }
            })
            .collect();
        let settled = decision.rejected == excluded
            || (excluded.is_empty() && !decision.rejected.contains(&true));
        if settled || rounds == MAX_GATE_ROUNDS {
            return Ok(Gated {
                result,
                rejected: rejections,
                epochs: misfits.len(),
                rounds,
                settled,
                stopped: None,
            });
        }
        previous = Some((result, rejections, misfits.len()));
        excluded = decision.rejected;
        deciding = misfits;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(chi2: f64) -> Option<Misfit> {
        Some(Misfit { chi2, dof: 3 })
    }

    #[test]
    fn gate_probability_is_validated() {
        assert!(OutlierGate::new(0.0).is_some());
        assert!(OutlierGate::new(1e-4).is_some());
        assert!(OutlierGate::new(MAX_GATE_PROBABILITY).is_some());
        for p in [-1e-4, 0.06, 1.0, f64::NAN, f64::INFINITY] {
            assert!(OutlierGate::new(p).is_none(), "{p}");
        }
    }

    #[test]
    fn threshold_is_the_chi_square_quantile() {
        // χ²(3) upper 1e-4 quantile: 21.108 (tables).
        let t = OutlierGate::default().threshold(3);
        assert!((t - 21.108).abs() < 0.01, "{t}");
        assert_eq!(OutlierGate::off().threshold(3), f64::INFINITY);
    }

    #[test]
    fn an_outlier_is_rejected_and_the_scale_follows_the_bulk() {
        // 99 misfits at the χ²(3) median, one far out.
        let mut v: Vec<Option<Misfit>> = (0..99).map(|_| m(2.366)).collect();
        v.push(m(1e4));
        v.push(None);
        let d = OutlierGate::default().decide(&v);
        assert!((d.scale - 1.0).abs() < 1e-3, "{}", d.scale);
        assert_eq!(d.rejected.iter().filter(|r| **r).count(), 1);
        assert!(d.rejected[99] && !d.rejected[100]);
        // Every misfit ten times larger: the scale absorbs it, the outlier still goes.
        let w: Vec<Option<Misfit>> = v
            .iter()
            .map(|x| {
                x.map(|m| Misfit {
                    chi2: 10.0 * m.chi2,
                    ..m
                })
            })
            .collect();
        let d = OutlierGate::default().decide(&w);
        assert!((d.scale - 10.0).abs() < 0.01, "{}", d.scale);
        assert_eq!(d.rejected.iter().filter(|r| **r).count(), 1);
        // Off: nothing rejected.
        assert!(!OutlierGate::off().decide(&v).rejected.contains(&true));
    }

    #[test]
    fn small_misfits_never_tighten_the_gate() {
        let v: Vec<Option<Misfit>> = (0..50)
            .map(|i| m(if i == 0 { 15.0 } else { 0.1 }))
            .collect();
        let d = OutlierGate::default().decide(&v);
        assert_eq!(d.scale, 1.0);
        assert!(!d.rejected.contains(&true), "15 < 21.1 must pass");
    }
}
