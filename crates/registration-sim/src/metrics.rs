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
    /// The storage index of `quantity` of `estimator` (`None`: the raw plots): where code that
    /// fills the metrics in bulk writes it, so that the order is [`MetricSet::new`]'s alone.
    pub fn slot(&self, estimator: Option<&str>, quantity: Quantity) -> Option<usize> {
        let m = Metric {
            estimator: estimator.map(str::to_string),
            quantity,
        };
        self.index(&m.name())
    }
    /// The storage index of a metric.
    pub fn index_of(&self, m: &Metric) -> Option<usize> {
        self.index(&m.name())
    }
}

/// Per-scan sums over runs: squared errors (NEES for the mean NEES) and the squares of those
/// per-run values, with the number of runs that had every plot at each scan.
///
/// The second sums give each RMSE its Monte Carlo interval ([`Accumulator::interval_at`]):
/// like the first, they are plain sums over runs, so shards merge them exactly.
#[derive(Debug, Clone, PartialEq)]
pub struct Accumulator {
    set: Arc<MetricSet>,
    /// Per scan, `2 m` sums (`m` metrics): the values, then their squares.
    sums: Vec<f64>,
    counts: Vec<usize>,
    runs: usize,
}

/// A Monte Carlo interval of an RMSE (or of a mean, for NEES), display units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    /// Lower end.
    pub low: f64,
    /// Upper end.
    pub high: f64,
}

/// The 0.975 quantile of the standard normal: two-sided 95% intervals.
pub const Z_95: f64 = 1.959_963_984_540_054;

impl Accumulator {
    pub(crate) fn new(set: Arc<MetricSet>, scans: usize) -> Self {
        Self {
            sums: vec![0.0; 2 * scans * set.len()],
            counts: vec![0; scans],
            runs: 0,
            set,
        }
    }
    pub(crate) fn push(&mut self, scan: usize, metrics: &[f64]) {
        let m = self.set.len();
        let (sums, squares) = self.sums[2 * scan * m..2 * (scan + 1) * m].split_at_mut(m);
        for ((x, q), y) in sums.iter_mut().zip(squares.iter_mut()).zip(metrics) {
            *x += y;
            *q += y * y;
        }
        self.counts[scan] += 1;
    }
    pub(crate) fn count_run(&mut self) {
        self.runs += 1;
    }
    /// An accumulator of these sums (scan-major, per scan the [`MetricSet`]'s sums then their
    /// squares'), counts and runs.
    pub(crate) fn from_parts(
        set: Arc<MetricSet>,
        sums: Vec<f64>,
        counts: Vec<usize>,
        runs: usize,
    ) -> Self {
        debug_assert_eq!(sums.len(), 2 * counts.len() * set.len());
        Self {
            set,
            sums,
            counts,
            runs,
        }
    }
    /// Every sum (scan-major, per scan the sums then the sums of squares, [`MetricSet`] order)
    /// and the per-scan counts.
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
    /// The raw sums at a scan (squared errors, NEES), in storage order.
    pub fn sums(&self, scan: usize) -> &[f64] {
        let m = self.set.len();
        &self.sums[2 * scan * m..(2 * scan + 1) * m]
    }
    /// The sums of the squares of the per-run values at a scan (fourth powers of the errors,
    /// squared NEES), in storage order.
    pub fn squares(&self, scan: usize) -> &[f64] {
        let m = self.set.len();
        &self.sums[(2 * scan + 1) * m..2 * (scan + 1) * m]
    }
    /// The RMSE (or mean, for NEES) of metric number `index` at `scan`, in display units
    /// (m, degrees).
    pub fn value_at(&self, index: usize, scan: usize) -> f64 {
        let mean = self.sums(scan)[index] / self.counts[scan] as f64;
        self.display(index, mean)
    }
    /// A mean over runs of metric `index` (a mean square error, or the mean NEES) in display
    /// units: the root for an RMSE, degrees for an angle.
    fn display(&self, index: usize, mean: f64) -> f64 {
        let metric = &self.set.metrics()[index];
        let v = if metric.is_mean() {
            mean
        } else {
            mean.max(0.0).sqrt()
        };
        if metric.is_angle() { v.to_degrees() } else { v }
    }
    /// The Monte Carlo 95% interval of metric `index` at `scan`, display units.
    ///
    /// The per-run values `v` (squared errors, or NEES) have the mean `m = Σv / n` and the
    /// sample variance `s² = (Σv² − n m²) / (n − 1)`; by the central limit theorem `m` lies in
    /// `m ± 1.96 s / √n` (clipped at 0) with 95% probability, and the RMSE in the roots of
    /// those ends. Asymptotic: with few runs, or errors with heavy tails, it is wider in truth.
    /// From the two sums alone, which shards merge exactly; `None` with fewer than two runs.
    pub fn interval_at(&self, index: usize, scan: usize) -> Option<Interval> {
        let n = self.counts[scan];
        if n < 2 {
            return None;
        }
        let nf = n as f64;
        let mean = self.sums(scan)[index] / nf;
        let var = ((self.squares(scan)[index] - nf * mean * mean) / (nf - 1.0)).max(0.0);
        let half = Z_95 * (var / nf).sqrt();
        Some(Interval {
            low: self.display(index, (mean - half).max(0.0)),
            high: self.display(index, mean + half),
        })
    }
    /// [`Accumulator::interval_at`] of the metric called `name`.
    pub fn interval(&self, name: &str, scan: usize) -> Option<Interval> {
        self.set.index(name).and_then(|i| self.interval_at(i, scan))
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

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    fn raw_only() -> Arc<MetricSet> {
        Arc::new(MetricSet::new(&[], 1))
    }

    #[test]
    fn the_interval_is_the_clt_interval_of_the_mean_square() {
        // Errors 1, 2, 3, 4 m: squares 1, 4, 9, 16; mean 7.5, sample variance 43.
        let mut a = Accumulator::new(raw_only(), 1);
        for e in [1.0f64, 2.0, 3.0, 4.0] {
            a.push(0, &[e * e, 0.0, 0.0]);
            a.count_run();
        }
        let i = a.interval_at(0, 0).unwrap();
        let half = 1.959_963_984_540_054 * (43.0f64 / 4.0).sqrt();
        assert!((i.low - (7.5 - half).sqrt()).abs() < 1e-12, "{i:?}");
        assert!((i.high - (7.5 + half).sqrt()).abs() < 1e-12, "{i:?}");
        assert!((a.value_at(0, 0) - 7.5f64.sqrt()).abs() < 1e-12);
        // All runs equal: no spread; one run: no interval.
        let mut b = Accumulator::new(raw_only(), 1);
        b.push(0, &[4.0, 0.0, 0.0]);
        assert!(b.interval_at(0, 0).is_none());
        b.push(0, &[4.0, 0.0, 0.0]);
        let i = b.interval_at(0, 0).unwrap();
        assert!(
            (i.low - 2.0).abs() < 1e-12 && (i.high - 2.0).abs() < 1e-12,
            "{i:?}"
        );
    }

    #[test]
    fn the_interval_covers_the_true_rmse_about_95_percent_of_the_time() {
        // 2000 studies of 200 runs with errors N(0, 3²): the true RMSE is 3 m.
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(11);
        let normal = Normal::new(0.0, 3.0).unwrap();
        let studies = 2000;
        let mut covered = 0;
        for _ in 0..studies {
            let mut a = Accumulator::new(raw_only(), 1);
            for _ in 0..200 {
                let e: f64 = normal.sample(&mut rng);
                a.push(0, &[e * e, 0.0, 0.0]);
            }
            let i = a.interval_at(0, 0).unwrap();
            covered += usize::from(i.low <= 3.0 && 3.0 <= i.high);
        }
        let share = covered as f64 / studies as f64;
        eprintln!("coverage of the 95% interval over {studies} studies: {share}");
        // The binomial 99.9% band around 0.95 over 2000 studies is ±0.016; the CLT interval of a
        // skewed (χ²₁) mean at n = 200 undercovers slightly, so the band is taken from 0.93.
        assert!((0.93..=0.966).contains(&share), "coverage {share}");
    }
}
