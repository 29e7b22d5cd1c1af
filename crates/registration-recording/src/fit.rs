//! Whether the data fit the model: the normalised innovations of an estimate against their
//! chi-square band.
//!
//! When the model, the noise σ and the data agree, each epoch's NIS `νᵀS⁻¹ν` is χ² with as many
//! degrees of freedom as the epoch has scalar measurements (3 for two radars), and their sum over
//! `n` rows is χ²(n). [`NisFit`] compares the sum over the whole pass, and over its last fifth
//! (where the prior no longer helps), with the two-sided band of probability
//! [`FIT_BAND_PROBABILITY`]; outside either, the fit is poor and [`NisFit::causes`] names what
//! usually causes it.

use statrs::distribution::{ChiSquared, ContinuousCDF};

/// Probability of the chi-square band (two-sided): a consistent estimate falls outside it once in
/// a thousand recordings.
pub const FIT_BAND_PROBABILITY: f64 = 0.999;

/// The NIS sum of a set of epochs and its band.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NisTest {
    /// Epochs.
    pub epochs: u64,
    /// Scalar measurements (degrees of freedom).
    pub rows: u64,
    /// Σ NIS.
    pub sum: f64,
    /// The band of `sum / rows` (the mean NIS per measurement, about 1 when consistent).
    pub band: (f64, f64),
}

/// The two-sided band of probability `probability` of the mean `χ²(rows) / rows` (the mean NIS
/// per scalar measurement of consistent data); `(0, ∞)` for no rows.
pub fn chi_square_mean_band(rows: u64, probability: f64) -> (f64, f64) {
    if rows == 0 {
        return (0.0, f64::INFINITY);
    }
    let tail = 0.5 * (1.0 - probability);
    match ChiSquared::new(rows as f64) {
        Ok(c) => (
            c.inverse_cdf(tail) / rows as f64,
            c.inverse_cdf(1.0 - tail) / rows as f64,
        ),
        Err(_) => (0.0, f64::INFINITY),
    }
}

/// One block of consecutive epochs of a [`NisBlocks`] series.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NisBlock {
    /// The mean time of its epochs, seconds.
    pub time_s: f64,
    /// Its mean NIS per scalar measurement (`Σ NIS / Σ rows`).
    pub mean_per_row: f64,
    /// The 95% band of that mean for consistent data ([`chi_square_mean_band`]).
    pub band: (f64, f64),
}

/// The NIS of a pass in blocks of consecutive epochs, for a figure: a long recording's NIS
/// decimated without losing what it says, each block's mean per measurement with the band a
/// consistent estimate keeps it in 95% of the time. Epochs whose NIS is not finite are skipped.
#[derive(Debug, Clone)]
pub struct NisBlocks {
    per_block: u64,
    blocks: Vec<NisBlock>,
    epochs: u64,
    time_sum: f64,
    nis_sum: f64,
    rows: u64,
}

impl NisBlocks {
    /// Blocks of `ceil(epochs / max_blocks)` epochs (at least one), for a pass of `epochs`.
    pub fn new(epochs: u64, max_blocks: u64) -> Self {
        Self {
            per_block: epochs.div_ceil(max_blocks.max(1)).max(1),
            blocks: Vec::new(),
            epochs: 0,
            time_sum: 0.0,
            nis_sum: 0.0,
            rows: 0,
        }
    }
    /// Epochs per block.
    pub fn per_block(&self) -> u64 {
        self.per_block
    }
    /// Adds the next epoch: its time, NIS and scalar measurements.
    pub fn add(&mut self, time_s: f64, nis: f64, rows: usize) {
        if !nis.is_finite() {
            return;
        }
        self.epochs += 1;
        self.time_sum += time_s;
        self.nis_sum += nis;
        self.rows += rows as u64;
        if self.epochs == self.per_block {
            self.close();
        }
    }
    fn close(&mut self) {
        if self.epochs == 0 || self.rows == 0 {
            return;
        }
        self.blocks.push(NisBlock {
            time_s: self.time_sum / self.epochs as f64,
            mean_per_row: self.nis_sum / self.rows as f64,
            band: chi_square_mean_band(self.rows, 0.95),
        });
        (self.epochs, self.time_sum, self.nis_sum, self.rows) = (0, 0.0, 0.0, 0);
    }
    /// Every block, the last (possibly shorter) one included.
    pub fn finish(mut self) -> Vec<NisBlock> {
        self.close();
        self.blocks
    }
}

impl NisTest {
    /// The test of `sum` over `rows` scalar measurements of `epochs` epochs.
    pub fn new(epochs: u64, rows: u64, sum: f64) -> Self {
        let band = chi_square_mean_band(rows, FIT_BAND_PROBABILITY);
        Self {
            epochs,
            rows,
            sum,
            band,
        }
    }
    /// The mean NIS per scalar measurement.
    pub fn mean_per_row(&self) -> f64 {
        if self.rows == 0 {
            f64::NAN
        } else {
            self.sum / self.rows as f64
        }
    }
    /// Whether the mean is within the band (or there is nothing to test).
    pub fn within(&self) -> bool {
        self.rows == 0 || (self.band.0..=self.band.1).contains(&self.mean_per_row())
    }
}

/// The fit of an estimate: the whole last pass and its last fifth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NisFit {
    /// Every epoch of the last pass.
    pub all: NisTest,
    /// The last fifth of the epochs.
    pub last_fifth: NisTest,
}

impl NisFit {
    /// Whether both tests pass.
    pub fn good(&self) -> bool {
        self.all.within() && self.last_fifth.within()
    }
    /// What usually causes a poor fit, worded for the user (empty when the fit is good).
    pub fn causes(&self) -> Vec<String> {
        let mut out = Vec::new();
        for (what, t) in [
            ("the whole recording", &self.all),
            ("its last fifth", &self.last_fifth),
        ] {
            if t.within() {
                continue;
            }
            let m = t.mean_per_row();
            let (lo, hi) = t.band;
            if m > hi {
                out.push(format!(
                    "mean NIS per measurement {m:.3} over {what} ({} epochs) is above its {:.1}% band [{lo:.3}, {hi:.3}]: the innovations are larger than the model expects — noise σ too small, a bias the model does not estimate, plot files of two radars swapped, navigation of the wrong ship, or time stamps in other units (ms, another clock)",
                    t.epochs,
                    100.0 * FIT_BAND_PROBABILITY
                ));
            } else {
                out.push(format!(
                    "mean NIS per measurement {m:.3} over {what} ({} epochs) is below its {:.1}% band [{lo:.3}, {hi:.3}]: the innovations are smaller than the model expects — noise σ too large, or the same plots given for two radars",
                    t.epochs,
                    100.0 * FIT_BAND_PROBABILITY
                ));
            }
        }
        out
    }
}

/// Accumulates the NIS of a pass to test its fit; `epochs` is the number of epochs of a pass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitCounter {
    epochs: u64,
    seen: u64,
    all: (u64, f64),
    last: (u64, u64, f64),
}

impl FitCounter {
    /// A counter for passes of `epochs` epochs.
    pub fn new(epochs: u64) -> Self {
        Self {
            epochs,
            seen: 0,
            all: (0, 0.0),
            last: (0, 0, 0.0),
        }
    }
    /// One epoch's NIS and its number of scalar measurements.
    pub fn add(&mut self, nis: f64, rows: usize) {
        self.all.0 += rows as u64;
        self.all.1 += nis;
        // The last fifth: epochs from ⌊4n/5⌋ on (at least the last one).
        if self.seen >= (self.epochs * 4 / 5).min(self.epochs.saturating_sub(1)) {
            self.last.0 += 1;
            self.last.1 += rows as u64;
            self.last.2 += nis;
        }
        self.seen += 1;
    }
    /// The fit so far.
    pub fn fit(&self) -> NisFit {
        NisFit {
            all: NisTest::new(self.seen, self.all.0, self.all.1),
            last_fifth: NisTest::new(self.last.0, self.last.1, self.last.2),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nis_blocks_average_and_band() {
        let mut b = NisBlocks::new(10, 4);
        assert_eq!(b.per_block(), 3);
        for k in 0..10 {
            b.add(k as f64, 3.0 * (k + 1) as f64, 3);
        }
        b.add(99.0, f64::NAN, 3);
        let blocks = b.finish();
        assert_eq!(blocks.len(), 4);
        // Epochs 0, 1, 2: NIS 3, 6, 9 over 9 rows.
        assert_eq!(blocks[0].time_s, 1.0);
        assert_eq!(blocks[0].mean_per_row, 2.0);
        // The last block holds epoch 9 alone.
        assert_eq!((blocks[3].time_s, blocks[3].mean_per_row), (9.0, 10.0));
        // χ²(9)/9 95%: 2.700/9 and 19.023/9 (tables).
        let (lo, hi) = blocks[0].band;
        assert!((lo - 2.700 / 9.0).abs() < 1e-3 && (hi - 19.023 / 9.0).abs() < 1e-3);
        assert!(
            blocks[3].band.1 > blocks[0].band.1,
            "fewer rows, wider band"
        );
    }

    #[test]
    fn band_of_a_chi_square_mean() {
        // χ²(600)/600: 99.9% two-sided band, about 1 ± 3.29·√(2/600).
        let t = NisTest::new(200, 600, 600.0);
        assert!(t.within());
        assert!(
            (t.band.0 - (1.0 - 3.29 * (2.0f64 / 600.0).sqrt())).abs() < 0.02,
            "{:?}",
            t.band
        );
        assert!(
            (t.band.1 - (1.0 + 3.29 * (2.0f64 / 600.0).sqrt())).abs() < 0.03,
            "{:?}",
            t.band
        );
        assert!(!NisTest::new(200, 600, 900.0).within());
        assert!(!NisTest::new(200, 600, 300.0).within());
    }

    #[test]
    fn the_last_fifth_is_tested_apart() {
        let mut c = FitCounter::new(100);
        for k in 0..100 {
            // Consistent at first, then ten times too large.
            c.add(if k < 80 { 3.0 } else { 30.0 }, 3);
        }
        let f = c.fit();
        assert_eq!(f.last_fifth.epochs, 20);
        assert!(!f.good());
        assert!(!f.last_fifth.within());
        let causes = f.causes();
        assert!(
            causes
                .iter()
                .any(|c| c.contains("its last fifth") && c.contains("above")),
            "{causes:?}"
        );
        let mut ok = FitCounter::new(10);
        for _ in 0..10 {
            ok.add(3.0, 3);
        }
        assert!(ok.fit().good() && ok.fit().causes().is_empty());
    }
}
