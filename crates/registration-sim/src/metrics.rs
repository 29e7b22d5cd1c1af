//! The per-scan quantities of a study, keyed by (estimator, quantity), and their accumulation.

use registration_estimators::{BiasModel, Component, ComponentKind};
use std::collections::HashMap;
use std::sync::Arc;

/// What a metric measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Quantity {
    /// The error of an estimator's estimate of a component (a merged `Δθ−Δφ` is also derived
    /// from an AAM-like model's `Δθ` and `Δφ`).
    Bias(Component),
    /// The gross range bias error `(Δr̂ + k̂·r_k) − (Δr + k_r·r_t,k)` of a radar (`r_k` measured,
    /// `r_t,k` true range), averaged over targets.
    GrossRange {
        /// Radar index (0-based).
        radar: usize,
    },
    /// A radar's plots rectified with the estimate, minus the true target position, in that
    /// radar's ENU frame, averaged over targets.
    Rectified {
        /// Radar index (0-based).
        radar: usize,
        /// 0 East, 1 North, 2 Up.
        axis: usize,
        /// With the estimated pitch and roll left out (the paper's "AAM without pitch and roll").
        without_pitch_roll: bool,
    },
    /// The raw plot (no correction) minus the true position, radar's ENU frame.
    Raw {
        /// Radar index (0-based).
        radar: usize,
        /// 0 East, 1 North, 2 Up.
        axis: usize,
    },
    /// Normalised estimation error squared (a mean over runs, not an RMSE).
    Nees,
}

const AXES: [&str; 3] = ["east", "north", "up"];

/// One metric: a quantity of an estimator (none for raw plots).
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Metric {
    /// The estimator's name (`None` for [`Quantity::Raw`]).
    pub estimator: Option<String>,
    /// What it measures.
    pub quantity: Quantity,
}

impl Metric {
    /// A column name with unit, e.g. `aam_elevation_1_deg`, `obem_gross_range_2_m`,
    /// `aam_rectified_1_east_m`, `raw_1_up_m`, `obem_nees`.
    pub fn name(&self) -> String {
        let e = self.estimator.as_deref().unwrap_or("raw");
        match self.quantity {
            Quantity::Bias(c) => format!("{e}_{}", c.key()),
            Quantity::GrossRange { radar } => format!("{e}_gross_range_{}_m", radar + 1),
            Quantity::Rectified {
                radar,
                axis,
                without_pitch_roll,
            } => format!(
                "{e}{}_rectified_{}_{}_m",
                if without_pitch_roll {
                    "_without_pitch_roll"
                } else {
                    ""
                },
                radar + 1,
                AXES[axis]
            ),
            Quantity::Raw { radar, axis } => format!("raw_{}_{}_m", radar + 1, AXES[axis]),
            Quantity::Nees => format!("{e}_nees"),
        }
    }
    /// Whether this metric is an angle (stored in radians, displayed in degrees).
    pub fn is_angle(&self) -> bool {
        matches!(self.quantity, Quantity::Bias(c) if c.unit() == registration_estimators::Unit::Degrees)
    }
    /// Whether the summary is a mean (NEES) rather than an RMSE.
    pub fn is_mean(&self) -> bool {
        self.quantity == Quantity::Nees
    }
}

/// The metrics of a study, in storage order, with a lookup by name.
#[derive(Debug, Clone, PartialEq)]
pub struct MetricSet {
    metrics: Vec<Metric>,
    by_name: HashMap<String, usize>,
}

/// The bias quantities reported for a model: its components, and `Δθ−Δφ` of each radar whose
/// azimuth and yaw it estimates separately.
pub(crate) fn bias_quantities(model: &BiasModel) -> Vec<Component> {
    let mut out: Vec<Component> = model.components().to_vec();
    for r in 0..model.radars() {
        let has = |k| model.position(Component::new(k, r)).is_some();
        if has(ComponentKind::Azimuth) && has(ComponentKind::Yaw) {
            out.push(Component::new(ComponentKind::AzimuthMinusYaw, r));
        }
    }
    out
}

/// Whether a model estimates any pitch or roll.
pub(crate) fn has_pitch_roll(model: &BiasModel) -> bool {
    model
        .components()
        .iter()
        .any(|c| matches!(c.kind, ComponentKind::Pitch | ComponentKind::Roll))
}

impl MetricSet {
    /// The metrics of `estimators` (name and model) for `radars` radars: per estimator its bias
    /// quantities, gross range per radar (where it estimates offset and gain), rectified
    /// positions per radar (and without pitch and roll where it estimates them), NEES; then the
    /// raw plots per radar.
    pub fn new(estimators: &[(String, BiasModel)], radars: usize) -> Self {
        let mut metrics = Vec::new();
        for (name, model) in estimators {
            let m = |quantity| Metric {
                estimator: Some(name.clone()),
                quantity,
            };
            for c in bias_quantities(model) {
                metrics.push(m(Quantity::Bias(c)));
            }
            for radar in 0..radars {
                let has = |k| model.position(Component::new(k, radar)).is_some();
                if has(ComponentKind::RangeOffset) && has(ComponentKind::RangeGain) {
                    metrics.push(m(Quantity::GrossRange { radar }));
                }
            }
            let variants: &[bool] = if has_pitch_roll(model) {
                &[false, true]
            } else {
                &[false]
            };
            for &without_pitch_roll in variants {
                for radar in 0..radars {
                    for axis in 0..3 {
                        metrics.push(m(Quantity::Rectified {
                            radar,
                            axis,
                            without_pitch_roll,
                        }));
                    }
                }
            }
            metrics.push(m(Quantity::Nees));
        }
        for radar in 0..radars {
            for axis in 0..3 {
                metrics.push(Metric {
                    estimator: None,
                    quantity: Quantity::Raw { radar, axis },
                });
            }
        }
        let by_name = metrics
            .iter()
            .enumerate()
            .map(|(i, m)| (m.name(), i))
            .collect();
        Self { metrics, by_name }
    }
    /// Every metric, in storage order.
    pub fn metrics(&self) -> &[Metric] {
        &self.metrics
    }
    /// Number of metrics.
    pub fn len(&self) -> usize {
        self.metrics.len()
    }
    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.metrics.is_empty()
    }
    /// The storage index of a metric by name.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.by_name.get(name).copied()
    }
    /// The storage index of a metric.
    pub fn index_of(&self, m: &Metric) -> Option<usize> {
        self.index(&m.name())
    }
}

/// Per-scan sums over runs: squared errors (mean for NEES), with the number of runs that had
/// every plot at each scan.
#[derive(Debug, Clone, PartialEq)]
pub struct Accumulator {
    set: Arc<MetricSet>,
    sums: Vec<f64>,
    counts: Vec<usize>,
    runs: usize,
}

impl Accumulator {
    pub(crate) fn new(set: Arc<MetricSet>, scans: usize) -> Self {
        Self {
            sums: vec![0.0; scans * set.len()],
            counts: vec![0; scans],
            runs: 0,
            set,
        }
    }
    pub(crate) fn push(&mut self, scan: usize, metrics: &[f64]) {
        let m = self.set.len();
        for (x, y) in self.sums[scan * m..(scan + 1) * m].iter_mut().zip(metrics) {
            *x += y;
        }
        self.counts[scan] += 1;
    }
    pub(crate) fn count_run(&mut self) {
        self.runs += 1;
    }
    /// An accumulator of these sums (scan-major, [`MetricSet`] order), counts and runs.
    pub(crate) fn from_parts(
        set: Arc<MetricSet>,
        sums: Vec<f64>,
        counts: Vec<usize>,
        runs: usize,
    ) -> Self {
        debug_assert_eq!(sums.len(), counts.len() * set.len());
        Self {
            set,
            sums,
            counts,
            runs,
        }
    }
    /// Every sum (scan-major, [`MetricSet`] order) and the per-scan counts.
    pub(crate) fn parts(&self) -> (&[f64], &[usize]) {
        (&self.sums, &self.counts)
    }
    /// The metrics accumulated.
    pub fn metrics(&self) -> &MetricSet {
        &self.set
    }
    /// Number of runs that contributed to `scan` (fewer than [`Accumulator::runs`] when a radar
    /// could not report a target at that scan in some runs).
    pub fn count(&self, scan: usize) -> usize {
        self.counts[scan]
    }
    /// Scans of runs that could not be used, over all runs.
    pub fn dropped_pairs(&self) -> usize {
        self.counts.iter().map(|c| self.runs - c).sum()
    }
    /// Number of runs accumulated.
    pub fn runs(&self) -> usize {
        self.runs
    }
    /// Number of scans.
    pub fn scans(&self) -> usize {
        self.counts.len()
    }
    /// The raw sums at a scan, in storage order.
    pub fn sums(&self, scan: usize) -> &[f64] {
        let m = self.set.len();
        &self.sums[scan * m..(scan + 1) * m]
    }
    /// The RMSE (or mean, for NEES) of metric number `index` at `scan`, in display units
    /// (m, degrees).
    pub fn value_at(&self, index: usize, scan: usize) -> f64 {
        let metric = &self.set.metrics()[index];
        let mean = self.sums(scan)[index] / self.counts[scan] as f64;
        let v = if metric.is_mean() { mean } else { mean.sqrt() };
        if metric.is_angle() { v.to_degrees() } else { v }
    }
    /// The RMSE (or mean) of the metric called `name` at `scan`, display units.
    pub fn value(&self, name: &str, scan: usize) -> Option<f64> {
        self.set.index(name).map(|i| self.value_at(i, scan))
    }
    /// The curve of the metric called `name` over scans, display units.
    pub fn curve(&self, name: &str) -> Option<Vec<f64>> {
        let i = self.set.index(name)?;
        Some((0..self.scans()).map(|k| self.value_at(i, k)).collect())
    }
}
