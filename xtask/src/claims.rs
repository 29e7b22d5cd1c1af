//! The paper's five claims, checked against the measured numbers.

use super::*;

pub(crate) struct Claim {
    pub(crate) id: u32,
    pub(crate) statement: &'static str,
    /// On the point estimates (the final RMSEs themselves).
    pub(crate) holds: bool,
    /// With the Monte Carlo 95% intervals of the compared RMSEs (claims 1–4; claim 5, about
    /// timing, has none and repeats `holds`).
    pub(crate) verdict: Verdict,
    pub(crate) evidence: String,
    /// How far from the threshold, positive where the claim holds: the logarithm of the ratio
    /// the claim compares (the smallest over what it compares), for locating a crossover.
    pub(crate) margin: f64,
}

/// A claim's verdict with the Monte Carlo intervals.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Verdict {
    /// Every comparison holds with the intervals apart.
    Holds,
    /// Some comparison fails with the intervals apart.
    DoesNotHold,
    /// Neither: the runs cannot tell at 95%.
    Undecided,
}

impl Verdict {
    /// As the report and summary.json write it.
    pub(crate) fn name(self) -> &'static str {
        match self {
            Verdict::Holds => "holds",
            Verdict::DoesNotHold => "does not hold",
            Verdict::Undecided => "undecided at 95%",
        }
    }
}

/// A final RMSE with its Monte Carlo 95% interval (`low..high`; a threshold has `low = high`).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Est {
    pub(crate) value: f64,
    pub(crate) low: f64,
    pub(crate) high: f64,
}

impl Est {
    fn exact(value: f64) -> Self {
        Est {
            value,
            low: value,
            high: value,
        }
    }
    /// `value [low, high]` with `d` decimals.
    fn show(self, d: usize) -> String {
        format!(
            "{:.d$} [{:.d$}, {:.d$}]",
            self.value,
            self.low,
            self.high,
            d = d
        )
    }
}

/// The verdict of the comparisons `a < b` each claims: holds if every `a`'s interval is below
/// its `b`'s, does not hold if some `a`'s is above its `b`'s, undecided otherwise.
pub(crate) fn verdict(below: &[(Est, Est)]) -> Verdict {
    if below.iter().all(|(a, b)| a.high < b.low) {
        Verdict::Holds
    } else if below.iter().any(|(a, b)| a.low > b.high) {
        Verdict::DoesNotHold
    } else {
        Verdict::Undecided
    }
}

/// The smallest of `ln(a / b)` over the pairs: positive when every `a` is above its `b`.
fn least_log_ratio(pairs: &[(f64, f64)]) -> f64 {
    pairs
        .iter()
        .map(|(a, b)| (a / b).ln())
        .fold(f64::INFINITY, f64::min)
}

/// Claims 1–4 from the study's final RMSEs; claim 5 too when the update timings (AAM, OBEM,
/// ns) are given.
pub(crate) fn claims(
    sc: &Scenario,
    acc: &Accumulator,
    updates_ns: Option<(f64, f64)>,
) -> Vec<Claim> {
    let last = acc.scans() - 1;
    let v = |m: &str| acc.value(m, last).expect("checked in reproduce");
    // With fewer than two runs there is no interval: every comparison is undecided.
    let e = |m: &str| {
        let value = v(m);
        acc.interval(m, last).map_or(
            Est {
                value,
                low: 0.0,
                high: f64::INFINITY,
            },
            |i| Est {
                value,
                low: i.low,
                high: i.high,
            },
        )
    };
    use pm::*;
    let (ea1, ea2, eo1, eo2) = (
        v(ElevationAam1),
        v(ElevationAam2),
        v(ElevationObem1),
        v(ElevationObem2),
    );
    let (iea1, iea2, ieo1, ieo2) = (
        e(ElevationAam1),
        e(ElevationAam2),
        e(ElevationObem1),
        e(ElevationObem2),
    );
    let iaz = [e(AzYawAam1), e(AzYawAam2), e(AzYawObem1), e(AzYawObem2)];
    let ipr = [e(PitchAam1), e(PitchAam2), e(RollAam1), e(RollAam2)];
    let irect_o = [e(ObemX), e(ObemY), e(ObemZ)];
    let irect_a = [e(AamX), e(AamY), e(AamZ)];
    let az = [v(AzYawAam1), v(AzYawAam2), v(AzYawObem1), v(AzYawObem2)];
    let az_max = az.iter().fold(0.0f64, |m, x| m.max(*x));
    let pr = [v(PitchAam1), v(PitchAam2), v(RollAam1), v(RollAam2)];
    let truth_pr = [
        sc.ships[0].radar.pitch_deg,
        sc.ships[1].radar.pitch_deg,
        sc.ships[0].radar.roll_deg,
        sc.ships[1].radar.roll_deg,
    ];
    let pr_rel: Vec<f64> = pr
        .iter()
        .zip(&truth_pr)
        .map(|(e, t)| e / t.abs().max(1e-12))
        .collect();
    let rect_o = [v(ObemX), v(ObemY), v(ObemZ)];
    let rect_a = [v(AamX), v(AamY), v(AamZ)];
    let mut out = vec![
        Claim {
            id: 1,
            statement: "OBEM's elevation-bias RMSE is lower than AAM's (Fig 8b)",
            holds: eo1 < ea1 && eo2 < ea2,
            verdict: verdict(&[(ieo1, iea1), (ieo2, iea2)]),
            margin: least_log_ratio(&[(ea1, eo1), (ea2, eo2)]),
            evidence: format!(
                "final RMSE [95% interval] radar 1: OBEM {}° vs AAM {}°; radar 2: OBEM {}° vs AAM {}°",
                ieo1.show(3),
                iea1.show(3),
                ieo2.show(3),
                iea2.show(3)
            ),
        },
        Claim {
            id: 2,
            statement: "The RMSE of Δθ − Δφ is below 0.5° (Fig 8c)",
            holds: az_max < 0.5,
            verdict: verdict(&iaz.map(|a| (a, Est::exact(0.5)))),
            margin: least_log_ratio(&[(0.5, az_max)]),
            evidence: format!(
                "final RMSE [95% interval] AAM {}°, {}°; OBEM {}°, {}° (radar 1, radar 2; threshold 0.5°)",
                iaz[0].show(3),
                iaz[1].show(3),
                iaz[2].show(3),
                iaz[3].show(3)
            ),
        },
        Claim {
            id: 3,
            statement: "AAM's pitch and roll estimates deviate from the truth significantly (Fig 9)",
            holds: pr_rel.iter().all(|x| *x >= 0.5),
            verdict: verdict(
                &ipr.iter()
                    .zip(&truth_pr)
                    .map(|(e, t)| (Est::exact(0.5 * t.abs()), *e))
                    .collect::<Vec<_>>(),
            ),
            margin: least_log_ratio(&pr_rel.iter().map(|x| (*x, 0.5)).collect::<Vec<_>>()),
            evidence: format!(
                "final RMSE [95% interval] pitch {}°, {}°, roll {}°, {}° (platform 1, 2), i.e. {:.0}–{:.0}% of the true biases (threshold 50%)",
                ipr[0].show(3),
                ipr[1].show(3),
                ipr[2].show(3),
                ipr[3].show(3),
                100.0 * pr_rel.iter().fold(f64::INFINITY, |m, x| m.min(*x)),
                100.0 * pr_rel.iter().fold(0.0f64, |m, x| m.max(*x))
            ),
        },
        Claim {
            id: 4,
            statement: "Radar 1's measurements rectified with OBEM are closer to the truth than with AAM (Fig 10)",
            holds: rect_o.iter().zip(&rect_a).all(|(o, a)| o < a),
            verdict: verdict(&[
                (irect_o[0], irect_a[0]),
                (irect_o[1], irect_a[1]),
                (irect_o[2], irect_a[2]),
            ]),
            margin: least_log_ratio(&[
                (rect_a[0], rect_o[0]),
                (rect_a[1], rect_o[1]),
                (rect_a[2], rect_o[2]),
            ]),
            evidence: format!(
                "final RMSE [95% interval] x, y, z: OBEM {}, {}, {} m vs AAM {}, {}, {} m (raw {:.0}, {:.0}, {:.0} m)",
                irect_o[0].show(0),
                irect_o[1].show(0),
                irect_o[2].show(0),
                irect_a[0].show(0),
                irect_a[1].show(0),
                irect_a[2].show(0),
                v(RawX),
                v(RawY),
                v(RawZ)
            ),
        },
    ];
    if let Some((aam_ns, obem_ns)) = updates_ns {
        let ratio = obem_ns / aam_ns;
        out.push(Claim {
            id: 5,
            statement: "OBEM's state is 8 instead of 14, with about 80% less computation",
            holds: ratio <= 0.3,
            verdict: if ratio <= 0.3 {
                Verdict::Holds
            } else {
                Verdict::DoesNotHold
            },
            margin: least_log_ratio(&[(0.3, ratio)]),
            evidence: format!(
                "8 vs 14 states; one update (build Z, H, R + filter) {:.0} ns vs {:.0} ns: {:.0}% less measured (threshold 70%); the N³ operation count gives (8/14)³ = 0.19, i.e. 81% less",
                obem_ns,
                aam_ns,
                100.0 * (1.0 - ratio)
            ),
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn est(value: f64, low: f64, high: f64) -> Est {
        Est { value, low, high }
    }

    #[test]
    fn verdicts_need_the_intervals_apart() {
        let low = est(1.0, 0.9, 1.1);
        let high = est(2.0, 1.8, 2.2);
        let near = est(1.15, 1.05, 1.25);
        assert_eq!(verdict(&[(low, high)]), Verdict::Holds);
        assert_eq!(verdict(&[(high, low)]), Verdict::DoesNotHold);
        assert_eq!(verdict(&[(low, near)]), Verdict::Undecided);
        // One comparison failing decides; one undecided keeps the claim undecided.
        assert_eq!(verdict(&[(low, high), (high, low)]), Verdict::DoesNotHold);
        assert_eq!(verdict(&[(low, high), (low, near)]), Verdict::Undecided);
        // A threshold is an interval of one point.
        assert_eq!(verdict(&[(low, Est::exact(1.2))]), Verdict::Holds);
        assert_eq!(verdict(&[(low, Est::exact(1.05))]), Verdict::Undecided);
        assert_eq!(low.show(2), "1.00 [0.90, 1.10]");
    }
}
