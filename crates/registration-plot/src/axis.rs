//! Axis ranges and tick values: round numbers on linear and logarithmic axes.

/// `n × 10^e`, as the nearest `f64` to the decimal (so `0.3` and not `0.30000000000000004`).
fn decimal(n: i64, e: i32) -> f64 {
    format!("{n}e{e}").parse().unwrap_or(f64::NAN)
}

/// Round ticks in `[lo, hi]`, at most `max` of them (and at least one step apart): the
/// multiples of the smallest step `1`, `2` or `5 × 10^k` that leaves no more than `max`.
pub(crate) fn linear_ticks(lo: f64, hi: f64, max: usize) -> Vec<f64> {
    if !(lo.is_finite() && hi.is_finite() && hi > lo) || max == 0 {
        return Vec::new();
    }
    let raw = (hi - lo) / max as f64;
    let mut k = raw.log10().floor() as i32;
    loop {
        for m in [1, 2, 5] {
            let step = decimal(m, k);
            // A hair of slack keeps ends such as 0.3 / 0.1 = 2.9999999999999996.
            let first = (lo / step - 1e-9).ceil() as i64;
            let last = (hi / step + 1e-9).floor() as i64;
            if last - first < max as i64 {
                return (first..=last).map(|i| decimal(i * m, k)).collect();
            }
        }
        k += 1;
    }
}

/// Ticks of a logarithmic axis over `[lo, hi]` (`0 < lo < hi`), at most `max`: `1, 2, 5 × 10^k`
/// when that leaves 3 to `max`, else the powers of ten (every second, third… decade when there
/// are too many); within less than a decade, [`linear_ticks`].
pub(crate) fn log_ticks(lo: f64, hi: f64, max: usize) -> Vec<f64> {
    if !(lo > 0.0 && hi.is_finite() && hi > lo) || max == 0 {
        return Vec::new();
    }
    let (e0, e1) = (lo.log10().floor() as i32 - 1, hi.log10().ceil() as i32 + 1);
    let within = |v: &f64| (lo..=hi).contains(v);
    let ones_twos_fives: Vec<f64> = (e0..=e1)
        .flat_map(|e| [1, 2, 5].map(|m| decimal(m, e)))
        .filter(within)
        .collect();
    if ones_twos_fives.len() > max {
        for stride in 1.. {
            let decades: Vec<f64> = (e0..=e1)
                .filter(|e| e.rem_euclid(stride) == 0)
                .map(|e| decimal(1, e))
                .filter(within)
                .collect();
            if decades.len() <= max {
                return decades;
            }
        }
    }
    if ones_twos_fives.len() >= 3 {
        ones_twos_fives
    } else {
        linear_ticks(lo, hi, max)
    }
}

/// A tick label: the shortest decimal of `v` to 12 digits, in exponent form beyond 10⁻⁴ to 10⁶
/// (`1e-5`), so that `0.1 + 0.2` reads `0.3`.
pub(crate) fn tick_label(v: f64) -> String {
    let v: f64 = format!("{v:.11e}").parse().unwrap_or(v);
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if (1e-4..1e6).contains(&a) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// The smallest and largest of `values` that pass `keep`, if any.
pub(crate) fn extent(
    values: impl Iterator<Item = f64>,
    keep: impl Fn(f64) -> bool,
) -> Option<(f64, f64)> {
    values.filter(|v| keep(*v)).fold(None, |acc, v| match acc {
        None => Some((v, v)),
        Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
    })
}

/// A linear range around `extent`, padded by 6 % of its span (10 % of a single value; not below
/// 0 when the values are not); `0` to `1` when there is nothing to show.
pub(crate) fn linear_range(extent: Option<(f64, f64)>) -> (f64, f64) {
    let Some((lo, hi)) = extent else {
        return (0.0, 1.0);
    };
    let pad = if hi > lo {
        (hi - lo) * 0.06
    } else if hi != 0.0 {
        hi.abs() * 0.1
    } else {
        0.5
    };
    let low = if lo >= 0.0 {
        (lo - pad).max(0.0)
    } else {
        lo - pad
    };
    (low, hi + pad)
}

/// A logarithmic range around `extent` (positive), padded by 6 % of its decades and at least a
/// factor 1.1 each side; `0.5` to `2` when there is nothing to show.
pub(crate) fn log_range(extent: Option<(f64, f64)>) -> (f64, f64) {
    let Some((lo, hi)) = extent else {
        return (0.5, 2.0);
    };
    let pad = ((hi / lo).ln() * 0.06).max(1.1f64.ln()).exp();
    (lo / pad, hi * pad)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_ticks_are_round_and_bounded() {
        assert_eq!(linear_ticks(0.0, 1.0, 6), [0.0, 0.2, 0.4, 0.6, 0.8, 1.0]);
        assert_eq!(linear_ticks(0.6, 4.0, 6), [1.0, 2.0, 3.0, 4.0]);
        assert_eq!(linear_ticks(-3.0, 47.0, 6), [0.0, 10.0, 20.0, 30.0, 40.0]);
        assert_eq!(linear_ticks(0.93, 1.27, 6), [1.0, 1.1, 1.2]);
        assert_eq!(linear_ticks(0.0, 0.3, 4), [0.0, 0.1, 0.2, 0.3]);
        assert!(linear_ticks(1.0, 1.0, 6).is_empty());
        assert!(linear_ticks(f64::NAN, 1.0, 6).is_empty());
    }

    #[test]
    fn log_ticks_choose_the_density() {
        assert_eq!(log_ticks(0.4, 12.0, 6), [0.5, 1.0, 2.0, 5.0, 10.0]);
        assert_eq!(
            log_ticks(0.009, 1100.0, 6),
            [0.01, 0.1, 1.0, 10.0, 100.0, 1000.0]
        );
        assert_eq!(log_ticks(1e-7, 1e7, 6), [1e-6, 1e-3, 1.0, 1e3, 1e6]);
        // Less than a decade: linear steps.
        assert_eq!(log_ticks(0.9, 1.6, 6), [1.0, 1.2, 1.4, 1.6]);
        assert!(log_ticks(0.0, 1.0, 6).is_empty());
    }

    #[test]
    fn labels_are_short() {
        assert_eq!(tick_label(0.5), "0.5");
        assert_eq!(tick_label(1.0), "1");
        assert_eq!(tick_label(20.0), "20");
        assert_eq!(tick_label(0.0), "0");
        assert_eq!(tick_label(0.1 + 0.2), "0.3");
        assert_eq!(tick_label(-0.25), "-0.25");
        assert_eq!(tick_label(1e-5), "1e-5");
        assert_eq!(tick_label(2e6), "2e6");
    }

    #[test]
    fn ranges_pad_and_fall_back() {
        let (lo, hi) = linear_range(Some((0.1, 10.1)));
        assert!(lo == 0.0 && (hi - 10.7).abs() < 1e-9, "{lo} {hi}");
        let (lo, hi) = linear_range(Some((-2.0, 2.0)));
        assert!(
            (lo + 2.24).abs() < 1e-9 && (hi - 2.24).abs() < 1e-9,
            "{lo} {hi}"
        );
        assert_eq!(linear_range(None), (0.0, 1.0));
        assert_eq!(linear_range(Some((0.0, 0.0))), (0.0, 0.5));
        let (lo, hi) = linear_range(Some((0.3, 0.3)));
        assert!(
            (lo - 0.27).abs() < 1e-12 && (hi - 0.33).abs() < 1e-12,
            "{lo} {hi}"
        );
        let (lo, hi) = log_range(Some((1.0, 1000.0)));
        assert!(
            lo < 1.0 / 1.5 && lo > 1.0 / 1.6 && hi > 1500.0 && hi < 1600.0,
            "{lo} {hi}"
        );
        let (lo, hi) = log_range(Some((2.0, 2.0)));
        assert!((lo - 2.0 / 1.1).abs() < 1e-12 && (hi - 2.2).abs() < 1e-12);
        assert_eq!(log_range(None), (0.5, 2.0));
        let e = extent([f64::NAN, -1.0, 3.0, 0.5].into_iter(), |v| v > 0.0);
        assert_eq!(e, Some((0.5, 3.0)));
        assert_eq!(extent([f64::NAN].into_iter(), f64::is_finite), None);
    }
}
