//! A component's final errors against each run's own bound: [`Efficiency`] and its sums.

/// One component's final errors `e` against each run's own Cramér–Rao bound `c` (its variance),
/// over the runs with an estimate and a finite bound.
///
/// `(RMSE/√CRLB)²` of [`super::ContenderResult::rmse`] over [`super::Comparison::crlb_sd`] is
/// `Σe²/Σc` ([`Efficiency::pooled`]): where the runs' bounds differ by tens of times, a few runs
/// decide it ([`Efficiency::effective_runs`]), so it comes here with its Monte Carlo standard
/// error, and beside it the run-by-run mean of `e²/c`, which weighs every run alike. Both are 1
/// for an efficient estimator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Efficiency {
    /// Runs counted.
    pub runs: usize,
    /// Mean over runs of `e²/c`.
    pub run_by_run: f64,
    /// Its Monte Carlo standard error (the runs' spread over `√runs`).
    pub run_by_run_se: f64,
    /// `Σe²/Σc`.
    pub pooled: f64,
    /// Its Monte Carlo standard error (delta method: `√Σ(e² − pooled·c)² / Σc`).
    pub pooled_se: f64,
    /// `(Σc)²/Σc²`: the number of equally bounded runs that would give `pooled` the same
    /// precision.
    pub effective_runs: f64,
}

/// Sums over runs for an [`Efficiency`]: [`EfficiencySums::push`] each run's squared error and
/// bound, then [`EfficiencySums::efficiency`].
#[derive(Debug, Clone, Copy, Default)]
pub struct EfficiencySums {
    runs: usize,
    z2: f64,
    z2_sq: f64,
    e2: f64,
    e4: f64,
    c: f64,
    c2: f64,
    e2c: f64,
}

impl EfficiencySums {
    /// Adds one run: its squared error `e2` and its bound `c` (a variance, finite and > 0).
    pub fn push(&mut self, e2: f64, c: f64) {
        self.runs += 1;
        self.z2 += e2 / c;
        self.z2_sq += (e2 / c).powi(2);
        self.e2 += e2;
        self.e4 += e2 * e2;
        self.c += c;
        self.c2 += c * c;
        self.e2c += e2 * c;
    }

    /// Adds another's runs.
    pub fn add(&mut self, o: &EfficiencySums) {
        self.runs += o.runs;
        self.z2 += o.z2;
        self.z2_sq += o.z2_sq;
        self.e2 += o.e2;
        self.e4 += o.e4;
        self.c += o.c;
        self.c2 += o.c2;
        self.e2c += o.e2c;
    }

    /// The statistics of the runs pushed; `None` before any.
    pub fn efficiency(&self) -> Option<Efficiency> {
        if self.runs == 0 || self.c <= 0.0 {
            return None;
        }
        let n = self.runs as f64;
        let mean = self.z2 / n;
        // Sample variances (n − 1), zero for one run.
        let spread = if self.runs > 1 {
            ((self.z2_sq - n * mean * mean) / (n - 1.0)).max(0.0)
        } else {
            0.0
        };
        let pooled = self.e2 / self.c;
        let resid = (self.e4 - 2.0 * pooled * self.e2c + pooled * pooled * self.c2).max(0.0);
        Some(Efficiency {
            runs: self.runs,
            run_by_run: mean,
            run_by_run_se: (spread / n).sqrt(),
            pooled,
            pooled_se: resid.sqrt() / self.c,
            effective_runs: self.c * self.c / self.c2,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, LogNormal, StandardNormal};

    #[test]
    fn efficiency_of_errors_at_their_bounds_is_one() {
        let mut s = EfficiencySums::default();
        for c in [1.0, 4.0, 0.25, 100.0] {
            s.push(c, c);
        }
        let f = s.efficiency().unwrap();
        assert_eq!((f.runs, f.pooled, f.run_by_run), (4, 1.0, 1.0));
        assert_eq!((f.pooled_se, f.run_by_run_se), (0.0, 0.0));
        // One run of bound 100 among three of 1: about one effective run.
        let mut s = EfficiencySums::default();
        for c in [1.0, 1.0, 1.0, 100.0] {
            s.push(c, c);
        }
        assert!((s.efficiency().unwrap().effective_runs - 103.0 * 103.0 / 10003.0).abs() < 1e-12);
        assert!(EfficiencySums::default().efficiency().is_none());
    }

    #[test]
    fn the_intervals_cover_one_for_efficient_errors_with_uneven_bounds() {
        // Bounds spread log-normally (σ = 1: a third of the runs effective), errors at them:
        // the 95% intervals of both ratios contain 1 about 95% of the time (on 300 runs the
        // pooled one covers only about 92%: its errors are heavy-tailed).
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        let spread = LogNormal::new(0.0, 1.0).unwrap();
        let (trials, runs) = (400, 1000);
        let (mut pooled, mut by_run) = (0, 0);
        for _ in 0..trials {
            let mut s = EfficiencySums::default();
            for _ in 0..runs {
                let c: f64 = spread.sample(&mut rng);
                let z: f64 = StandardNormal.sample(&mut rng);
                s.push(c * z * z, c);
            }
            let f = s.efficiency().unwrap();
            pooled += usize::from((f.pooled - 1.0).abs() <= 1.96 * f.pooled_se);
            by_run += usize::from((f.run_by_run - 1.0).abs() <= 1.96 * f.run_by_run_se);
        }
        // Binomial(400, 0.95): 3.3 standard deviations either side of 380.
        for covered in [pooled, by_run] {
            assert!(
                (366..=394).contains(&covered),
                "covered {pooled}, {by_run} of {trials}"
            );
        }
    }
}
