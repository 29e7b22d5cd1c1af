//! The rules a scenario must satisfy, each problem with its key path.

use super::locate::{Problem, Step};
use super::{GeodeticDeg, Scenario};

/// The most scans a radar may make over a recording (its plots are held in memory).
const MAX_RADAR_SCANS: f64 = 1e7;

impl Scenario {
    /// Every problem of the scenario, in file order of the checks.
    pub(super) fn problems(&self) -> Vec<Problem> {
        use Step::{Index, Key};
        let mut out = Vec::new();
        let mut bad = |path: Vec<Step>, message: String| out.push(Problem { path, message });
        fn finite_or(bad: &mut impl FnMut(Vec<Step>, String), path: Vec<Step>, v: f64) -> bool {
            if v.is_finite() {
                true
            } else {
                bad(path, format!("must be a finite number, got {v}"));
                false
            }
        }
        if self.runs == 0 {
            bad(vec![Key("runs")], "must be at least 1".into());
        }
        if self.scans == 0 {
            bad(vec![Key("scans")], "must be at least 1".into());
        }
        if finite_or(&mut bad, vec![Key("period_s")], self.period_s) && self.period_s <= 0.0 {
            bad(
                vec![Key("period_s")],
                format!("must be > 0 s, got {}", self.period_s),
            );
        }
        let geo = |bad: &mut dyn FnMut(Vec<Step>, String), base: Vec<Step>, g: &GeodeticDeg| {
            for (k, v) in [
                ("lat_deg", g.lat_deg),
                ("lon_deg", g.lon_deg),
                ("height_m", g.height_m),
            ] {
                let mut p = base.clone();
                p.push(Key(k));
                if !v.is_finite() {
                    bad(p, format!("must be a finite number, got {v}"));
                } else if k == "lat_deg" && !(-90.0..=90.0).contains(&v) {
                    bad(
                        p,
                        format!("latitude must be within [-90, 90] degrees, got {v}"),
                    );
                }
            }
        };
        if let Some(g) = &self.fusion_centre {
            geo(&mut bad, vec![Key("fusion_centre")], g);
        }
        let vec3 = |bad: &mut dyn FnMut(Vec<Step>, String),
                    base: Vec<Step>,
                    key: &'static str,
                    v: &[f64; 3],
                    nonneg: bool| {
            for x in v {
                let mut p = base.clone();
                p.push(Key(key));
                if !x.is_finite() {
                    bad(p, format!("must be finite numbers, got {x}"));
                } else if nonneg && *x < 0.0 {
                    bad(p, format!("standard deviations must be >= 0, got {x}"));
                }
            }
        };
        let targets = self.all_targets();
        if targets.is_empty() {
            bad(
                vec![Key("targets")],
                "a scenario needs a [target] or at least one [[targets]] entry".into(),
            );
        }
        let one = self.target.is_some() as usize;
        for (i, t) in targets.iter().enumerate() {
            let base = if i < one {
                vec![Key("target")]
            } else {
                vec![Key("targets"), Index(i - one)]
            };
            vec3(&mut bad, base.clone(), "position_m", &t.position_m, false);
            vec3(
                &mut bad,
                base.clone(),
                "velocity_mps",
                &t.velocity_mps,
                false,
            );
            vec3(
                &mut bad,
                base,
                "process_noise_mps2",
                &t.process_noise_mps2,
                true,
            );
        }
        let mut names: Vec<String> = Vec::new();
        for (i, e) in self.estimators.iter().enumerate() {
            let at = |k: &'static str| vec![Key("estimators"), Index(i), Key(k)];
            if let Err(m) = e.bias_model(self.ships.len().max(2)) {
                bad(at("model"), m);
            }
            if e.method != "kalman" {
                bad(
                    at("method"),
                    format!("unknown method `{}`: `kalman` is the only one", e.method),
                );
            }
            if let Err(m) = e.linearisation() {
                bad(at("linearisation"), m);
            }
            let label = e.label();
            if names.contains(&label) {
                bad(
                    at("name"),
                    format!("two estimators are called `{label}`: give each a distinct `name`"),
                );
            }
            names.push(label);
        }
        let e = &self.estimator;
        for (k, v) in [
            ("prior_range_m", e.prior_range_m),
            ("prior_range_gain", e.prior_range_gain),
            ("prior_angle_deg", e.prior_angle_deg),
        ] {
            if !(v.is_finite() && v > 0.0) {
                bad(
                    vec![Key("estimator"), Key(k)],
                    format!("prior standard deviations must be finite and > 0, got {v}"),
                );
            }
        }
        if self.ships.len() < 2 {
            bad(
                vec![Key("ships")],
                format!(
                    "registration needs two or more radars; {} ships given",
                    self.ships.len()
                ),
            );
        }
        for (i, s) in self.ships.iter().enumerate() {
            let base = vec![Key("ships"), Index(i)];
            let with = |k: &'static str| {
                let mut p = base.clone();
                p.push(Key(k));
                p
            };
            geo(&mut bad, with("start"), &s.start);
            vec3(&mut bad, base.clone(), "position_m", &s.position_m, false);
            vec3(
                &mut bad,
                base.clone(),
                "velocity_mps",
                &s.velocity_mps,
                false,
            );
            vec3(
                &mut bad,
                base.clone(),
                "process_noise_mps2",
                &s.process_noise_mps2,
                true,
            );
            let r = &s.radar;
            let rp = |k: &'static str| {
                let mut p = with("radar");
                p.push(Key(k));
                p
            };
            for (k, v) in r.bias_fields() {
                finite_or(&mut bad, rp(k), v);
            }
            if r.range_gain.is_finite() && r.range_gain <= -1.0 {
                bad(
                    rp("range_gain"),
                    format!("must be > -1, got {}", r.range_gain),
                );
            }
            for (k, v) in [
                ("sigma_range_m", r.sigma_range_m),
                ("sigma_azimuth", r.sigma_azimuth),
                ("sigma_elevation", r.sigma_elevation),
            ] {
                if finite_or(&mut bad, rp(k), v) && v < 0.0 {
                    bad(rp(k), format!("standard deviations must be >= 0, got {v}"));
                }
            }
            // Timing: the span is only known when `scans` and `period_s` are valid.
            let span = self.span_s();
            let span_known = self.scans > 0 && span.is_finite() && span > 0.0;
            if let Some(v) = r.period_s
                && finite_or(&mut bad, rp("period_s"), v)
            {
                if v <= 0.0 {
                    bad(rp("period_s"), format!("must be > 0 s, got {v}"));
                } else if span_known && span / v > MAX_RADAR_SCANS {
                    bad(
                        rp("period_s"),
                        format!(
                            "{v} s gives more than {MAX_RADAR_SCANS:e} scans over the recording's \
                             span (scans x period_s = {span} s): use a longer period"
                        ),
                    );
                }
            }
            if let Some(v) = r.first_scan_s
                && finite_or(&mut bad, rp("first_scan_s"), v)
            {
                if v < 0.0 {
                    bad(rp("first_scan_s"), format!("must be >= 0 s, got {v}"));
                } else if span_known && v >= span {
                    bad(
                        rp("first_scan_s"),
                        format!(
                            "must be before the end of the recording (scans x period_s = {span} s), got {v}"
                        ),
                    );
                }
            }
            if let Some(v) = r.detection_probability
                && !(v > 0.0 && v <= 1.0)
            {
                bad(
                    rp("detection_probability"),
                    format!("must be in (0, 1], got {v}"),
                );
            }
            if let Some(v) = r.clock_offset_s
                && finite_or(&mut bad, rp("clock_offset_s"), v)
                && span_known
                && v.abs() >= span
            {
                bad(
                    rp("clock_offset_s"),
                    format!(
                        "its size must be less than the recording's span (scans x period_s = {span} s), got {v}"
                    ),
                );
            }
        }
        out
    }

    /// Why the Monte Carlo study cannot run this (valid) scenario: a radar whose timing is not
    /// the scenario's (the study pairs the radars' plots scan by scan, every plot reported, at
    /// true time). Empty when every radar scans with the scenario.
    pub(super) fn study_problems(&self) -> Vec<Problem> {
        use Step::{Index, Key};
        let mut out = Vec::new();
        let hint = "the Monte Carlo study needs synchronous radars that report every plot at true \
                    time; use `radar-registration simulate` for a recording of this scenario";
        for (i, s) in self.ships.iter().enumerate() {
            let t = s.radar.timing(self.period_s);
            let radar = i + 1;
            let mut bad = |key: &'static str, what: String| {
                out.push(Problem {
                    path: vec![Key("ships"), Index(i), Key("radar"), Key(key)],
                    message: format!("radar {radar} has {what}: {hint}"),
                })
            };
            if t.period_s != self.period_s {
                bad(
                    "period_s",
                    format!(
                        "period_s = {} s (the scenario's is {} s)",
                        t.period_s, self.period_s
                    ),
                );
            }
            if t.first_scan_s != 0.0 {
                bad(
                    "first_scan_s",
                    format!("first_scan_s = {} s", t.first_scan_s),
                );
            }
            if t.detection_probability != 1.0 {
                bad(
                    "detection_probability",
                    format!("detection_probability = {}", t.detection_probability),
                );
            }
            if t.clock_offset_s != 0.0 {
                bad(
                    "clock_offset_s",
                    format!("clock_offset_s = {} s", t.clock_offset_s),
                );
            }
        }
        out
    }
}
