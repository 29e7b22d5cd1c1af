//! `reproduce-paper --check`: compares a fresh `summary.json` with a committed one.
//!
//! Works on the JSON trees only (no simulation types), so that it keeps working whatever the
//! simulation library's internals look like. Every key and array element is compared: numbers
//! within [`RELATIVE_TOLERANCE`] (or [`ABSOLUTE_TOLERANCE`] near zero), integers exactly,
//! strings, booleans and nulls exactly; a key or element present on one side only is a
//! difference. [`compare_summaries`] leaves out what depends on the machine's speed.

use serde_json::Value;

/// Numbers match when `|a − b| ≤ RELATIVE_TOLERANCE · max(|a|, |b|)` ...
pub const RELATIVE_TOLERANCE: f64 = 1e-9;
/// ... or `|a − b| ≤ ABSOLUTE_TOLERANCE` (near zero).
pub const ABSOLUTE_TOLERANCE: f64 = 1e-12;

/// The outcome of a comparison.
#[derive(Debug, Default)]
pub struct Comparison {
    /// Numbers compared (present on both sides as numbers).
    pub numbers: usize,
    /// One line per difference: `path: committed X, fresh Y (relative difference Z)`.
    pub differences: Vec<String>,
    /// Paths left out of the comparison, with the reason.
    pub ignored: Vec<String>,
}

impl Comparison {
    /// No differences.
    pub fn matches(&self) -> bool {
        self.differences.is_empty()
    }
}

/// Compares two JSON trees recursively; `path` names `committed`'s place (empty for the root).
pub fn compare_trees(committed: &Value, fresh: &Value, path: &str) -> Comparison {
    let mut c = Comparison::default();
    walk(committed, fresh, path, &mut c);
    c
}

/// Compares two `summary.json` trees, leaving out the top-level `timing` object and the
/// `holds`, `verdict` and `evidence` of every claim that is about timing (see [`is_timing_claim`]; a claim
/// is left out when it is one on either side). Everything else, the rest of those claims
/// included, is compared as by [`compare_trees`].
pub fn compare_summaries(committed: &Value, fresh: &Value) -> Comparison {
    let (mut committed, mut fresh) = (committed.clone(), fresh.clone());
    let mut ignored = Vec::new();
    let removed = [&mut committed, &mut fresh]
        .map(|v| v.as_object_mut().and_then(|o| o.remove("timing")).is_some());
    if removed.iter().any(|r| *r) {
        ignored.push("timing (machine-dependent)".to_string());
    }
    if let (Some(a), Some(b)) = (
        committed.get_mut("claims").and_then(Value::as_array_mut),
        fresh.get_mut("claims").and_then(Value::as_array_mut),
    ) {
        for (i, (ca, cb)) in a.iter_mut().zip(b.iter_mut()).enumerate() {
            if is_timing_claim(ca) || is_timing_claim(cb) {
                for claim in [&mut *ca, &mut *cb] {
                    if let Some(o) = claim.as_object_mut() {
                        o.remove("holds");
                        o.remove("verdict");
                        o.remove("evidence");
                    }
                }
                ignored.push(format!(
                    "claims[{i}].holds, claims[{i}].verdict, claims[{i}].evidence (the claim is about timing)"
                ));
            }
        }
    }
    let mut c = compare_trees(&committed, &fresh, "");
    c.ignored = ignored;
    c
}

/// A claim about timing: its statement speaks of computation, speed or time, or its evidence
/// quotes a duration in ns, µs or ms.
pub fn is_timing_claim(claim: &Value) -> bool {
    let text = |k: &str| {
        claim
            .get(k)
            .and_then(Value::as_str)
            .unwrap_or_default()
            .to_lowercase()
    };
    let statement = text("statement");
    let about_time = ["computation", "speed", "faster", "slower", "timing"]
        .iter()
        .any(|w| statement.contains(w));
    let evidence = text("evidence");
    let words: Vec<&str> = evidence.split_whitespace().collect();
    let quotes_duration = words.windows(2).any(|w| {
        let unit = w[1].trim_end_matches(|ch: char| !ch.is_alphanumeric());
        ["ns", "µs", "us", "ms"].contains(&unit) && w[0].parse::<f64>().is_ok()
    });
    about_time || quotes_duration
}

fn join_key(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

fn shown(v: &Value) -> String {
    let s = v.to_string();
    if s.chars().count() > 120 {
        format!("{}…", s.chars().take(120).collect::<String>())
    } else {
        s
    }
}

fn label(path: &str) -> &str {
    if path.is_empty() { "(root)" } else { path }
}

fn walk(a: &Value, b: &Value, path: &str, c: &mut Comparison) {
    match (a, b) {
        (Value::Object(oa), Value::Object(ob)) => {
            for (k, va) in oa {
                let p = join_key(path, k);
                match ob.get(k) {
                    Some(vb) => walk(va, vb, &p, c),
                    None => c
                        .differences
                        .push(format!("{p}: committed {}, fresh missing", shown(va))),
                }
            }
            for (k, vb) in ob {
                if !oa.contains_key(k) {
                    let p = join_key(path, k);
                    c.differences
                        .push(format!("{p}: committed missing, fresh {}", shown(vb)));
                }
            }
        }
        (Value::Array(xa), Value::Array(xb)) => {
            for i in 0..xa.len().max(xb.len()) {
                let p = format!("{path}[{i}]");
                match (xa.get(i), xb.get(i)) {
                    (Some(va), Some(vb)) => walk(va, vb, &p, c),
                    (Some(va), None) => c
                        .differences
                        .push(format!("{p}: committed {}, fresh missing", shown(va))),
                    (None, Some(vb)) => c
                        .differences
                        .push(format!("{p}: committed missing, fresh {}", shown(vb))),
                    (None, None) => {}
                }
            }
        }
        (Value::Number(na), Value::Number(nb)) => {
            c.numbers += 1;
            let same = match (na.as_i64(), nb.as_i64(), na.as_u64(), nb.as_u64()) {
                (Some(x), Some(y), _, _) => x == y,
                (_, _, Some(x), Some(y)) => x == y,
                _ => {
                    let (x, y) = (
                        na.as_f64().unwrap_or(f64::NAN),
                        nb.as_f64().unwrap_or(f64::NAN),
                    );
                    (x - y).abs()
                        <= (RELATIVE_TOLERANCE * x.abs().max(y.abs())).max(ABSOLUTE_TOLERANCE)
                }
            };
            if !same {
                let (x, y) = (
                    na.as_f64().unwrap_or(f64::NAN),
                    nb.as_f64().unwrap_or(f64::NAN),
                );
                let scale = x.abs().max(y.abs());
                let rel = if scale > 0.0 {
                    (x - y).abs() / scale
                } else {
                    0.0
                };
                c.differences.push(format!(
                    "{}: committed {na}, fresh {nb} (relative difference {rel:.3e})",
                    label(path)
                ));
            }
        }
        _ => {
            if a != b {
                c.differences.push(format!(
                    "{}: committed {}, fresh {}",
                    label(path),
                    shown(a),
                    shown(b)
                ));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn summary() -> Value {
        json!({
            "scenario": "paper-2013", "runs": 100, "seed": 1,
            "final_rmse": {"radar1": {"aam": {"pitch_deg": 2.9863181044344924, "zero": 0.0}},
                           "rectified_radar1_m": {"raw": [1250.1390548997879, 1305.6465858064216, 6673.5372610739605]}},
            "claims": [
                {"id": 1, "statement": "OBEM's elevation-bias RMSE is lower than AAM's (Fig 8b)", "holds": true,
                 "evidence": "final RMSE radar 1: OBEM 0.238° vs AAM 0.836°"},
                {"id": 5, "statement": "OBEM's state is 8 instead of 14, with about 80% less computation", "holds": false,
                 "evidence": "8 vs 14 states; one update 344 ns vs 730 ns: 53% less measured"}
            ],
            "propositions": {"aam_gramian_null_directions": ["Δθ1 + Δφ1", "Δθ2 + Δφ2"]},
            "timing": {"study_s": 0.0797, "aam_update_ns": 730.0, "obem_update_ns": 344.2}
        })
    }

    #[test]
    fn identical_trees_match() {
        let c = compare_summaries(&summary(), &summary());
        assert!(c.matches(), "{:?}", c.differences);
        // runs, seed, pitch, zero, 3 raw, 2 claim ids.
        assert_eq!(c.numbers, 9);
        let t = compare_trees(&summary(), &summary(), "");
        assert!(t.matches());
        assert_eq!(t.numbers, 12);
    }

    #[test]
    fn perturbed_number_fails_and_names_the_path() {
        let mut fresh = summary();
        fresh["final_rmse"]["rectified_radar1_m"]["raw"][1] =
            json!(1305.6465858064216 * (1.0 + 1e-8));
        let c = compare_summaries(&summary(), &fresh);
        assert_eq!(c.differences.len(), 1, "{:?}", c.differences);
        let d = &c.differences[0];
        assert!(
            d.starts_with(
                "final_rmse.rectified_radar1_m.raw[1]: committed 1305.6465858064216, fresh "
            ),
            "{d}"
        );
        assert!(d.contains("(relative difference 1.000e-8)"), "{d}");
    }

    #[test]
    fn within_tolerance_passes() {
        let mut fresh = summary();
        fresh["final_rmse"]["radar1"]["aam"]["pitch_deg"] =
            json!(2.9863181044344924 * (1.0 + 1e-10));
        fresh["final_rmse"]["radar1"]["aam"]["zero"] = json!(1e-13);
        assert!(compare_summaries(&summary(), &fresh).matches());
        fresh["final_rmse"]["radar1"]["aam"]["zero"] = json!(1e-11);
        let c = compare_summaries(&summary(), &fresh);
        assert_eq!(c.differences.len(), 1);
        assert!(
            c.differences[0].starts_with("final_rmse.radar1.aam.zero: committed 0.0, fresh 1e-11")
        );
    }

    #[test]
    fn missing_keys_and_elements_fail() {
        let mut fresh = summary();
        fresh["final_rmse"]["radar1"]["aam"]
            .as_object_mut()
            .unwrap()
            .remove("pitch_deg");
        fresh["propositions"]["extra"] = json!(1);
        fresh["final_rmse"]["rectified_radar1_m"]["raw"]
            .as_array_mut()
            .unwrap()
            .pop();
        let c = compare_summaries(&summary(), &fresh);
        let d = c.differences.join("\n");
        assert_eq!(c.differences.len(), 3, "{d}");
        assert!(
            d.contains(
                "final_rmse.radar1.aam.pitch_deg: committed 2.9863181044344924, fresh missing"
            ),
            "{d}"
        );
        assert!(
            d.contains("propositions.extra: committed missing, fresh 1"),
            "{d}"
        );
        assert!(
            d.contains(
                "final_rmse.rectified_radar1_m.raw[2]: committed 6673.5372610739605, fresh missing"
            ),
            "{d}"
        );
    }

    #[test]
    fn strings_booleans_and_integers_are_exact() {
        let mut fresh = summary();
        fresh["claims"][0]["holds"] = json!(false);
        fresh["claims"][0]["evidence"] = json!("final RMSE radar 1: OBEM 0.239° vs AAM 0.836°");
        fresh["seed"] = json!(2);
        fresh["propositions"]["aam_gramian_null_directions"][1] = json!("Δθ2 − Δφ2");
        let c = compare_summaries(&summary(), &fresh);
        let d = c.differences.join("\n");
        assert_eq!(c.differences.len(), 4, "{d}");
        assert!(
            d.contains("claims[0].holds: committed true, fresh false"),
            "{d}"
        );
        assert!(
            d.contains("seed: committed 1, fresh 2 (relative difference 5.000e-1)"),
            "{d}"
        );
    }

    #[test]
    fn timing_and_the_timing_claim_are_ignored() {
        let mut fresh = summary();
        fresh["timing"] =
            json!({"study_s": 0.2, "aam_update_ns": 801.0, "obem_update_ns": 350.0, "new": 1});
        fresh["claims"][1]["holds"] = json!(true);
        fresh["claims"][1]["evidence"] =
            json!("8 vs 14 states; one update 150 ns vs 730 ns: 79% less measured");
        let c = compare_summaries(&summary(), &fresh);
        assert!(c.matches(), "{:?}", c.differences);
        assert_eq!(c.ignored.len(), 2, "{:?}", c.ignored);
        // Missing on one side is ignored too.
        fresh.as_object_mut().unwrap().remove("timing");
        assert!(compare_summaries(&summary(), &fresh).matches());
        // The claim's statement and id are still compared.
        fresh["claims"][1]["statement"] =
            json!("OBEM's state is 8 instead of 14, with about 90% less computation");
        let c = compare_summaries(&summary(), &fresh);
        assert_eq!(c.differences.len(), 1, "{:?}", c.differences);
        assert!(c.differences[0].starts_with("claims[1].statement: "));
        // But not in a nested object, where `timing` is an ordinary key.
        let mut a = summary();
        a["final_rmse"]["timing"] = json!(1.0);
        let mut b = a.clone();
        b["final_rmse"]["timing"] = json!(2.0);
        assert_eq!(compare_summaries(&a, &b).differences.len(), 1);
    }

    #[test]
    fn timing_claims_are_recognised_by_content() {
        assert!(is_timing_claim(&summary()["claims"][1]));
        assert!(!is_timing_claim(&summary()["claims"][0]));
        assert!(is_timing_claim(
            &json!({"statement": "x", "evidence": "took 1.5 ms."})
        ));
        assert!(!is_timing_claim(
            &json!({"statement": "x", "evidence": "RMSE 1250 m, 6674 m"})
        ));
    }
}
