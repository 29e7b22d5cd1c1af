//! The paper's five claims, checked against the measured numbers.

use super::*;

pub(crate) struct Claim {
    pub(crate) id: u32,
    pub(crate) statement: &'static str,
    pub(crate) holds: bool,
    pub(crate) evidence: String,
    /// How far from the threshold, positive where the claim holds: the logarithm of the ratio
    /// the claim compares (the smallest over what it compares), for locating a crossover.
    pub(crate) margin: f64,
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
    use pm::*;
    let (ea1, ea2, eo1, eo2) = (
        v(ElevationAam1),
        v(ElevationAam2),
        v(ElevationObem1),
        v(ElevationObem2),
    );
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
            margin: least_log_ratio(&[(ea1, eo1), (ea2, eo2)]),
            evidence: format!(
                "final RMSE radar 1: OBEM {eo1:.3}° vs AAM {ea1:.3}°; radar 2: OBEM {eo2:.3}° vs AAM {ea2:.3}°"
            ),
        },
        Claim {
            id: 2,
            statement: "The RMSE of Δθ − Δφ is below 0.5° (Fig 8c)",
            holds: az_max < 0.5,
            margin: least_log_ratio(&[(0.5, az_max)]),
            evidence: format!(
                "final RMSE AAM {:.3}°, {:.3}°; OBEM {:.3}°, {:.3}° (radar 1, radar 2)",
                az[0], az[1], az[2], az[3]
            ),
        },
        Claim {
            id: 3,
            statement: "AAM's pitch and roll estimates deviate from the truth significantly (Fig 9)",
            holds: pr_rel.iter().all(|x| *x >= 0.5),
            margin: least_log_ratio(&pr_rel.iter().map(|x| (*x, 0.5)).collect::<Vec<_>>()),
            evidence: format!(
                "final RMSE pitch {:.3}°, {:.3}°, roll {:.3}°, {:.3}° (platform 1, 2), i.e. {:.0}–{:.0}% of the true biases (threshold 50%)",
                pr[0],
                pr[1],
                pr[2],
                pr[3],
                100.0 * pr_rel.iter().fold(f64::INFINITY, |m, x| m.min(*x)),
                100.0 * pr_rel.iter().fold(0.0f64, |m, x| m.max(*x))
            ),
        },
        Claim {
            id: 4,
            statement: "Radar 1's measurements rectified with OBEM are closer to the truth than with AAM (Fig 10)",
            holds: rect_o.iter().zip(&rect_a).all(|(o, a)| o < a),
            margin: least_log_ratio(&[
                (rect_a[0], rect_o[0]),
                (rect_a[1], rect_o[1]),
                (rect_a[2], rect_o[2]),
            ]),
            evidence: format!(
                "final RMSE x, y, z: OBEM {:.0}, {:.0}, {:.0} m vs AAM {:.0}, {:.0}, {:.0} m (raw {:.0}, {:.0}, {:.0} m)",
                rect_o[0],
                rect_o[1],
                rect_o[2],
                rect_a[0],
                rect_a[1],
                rect_a[2],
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
