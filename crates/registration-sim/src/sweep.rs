//! Sweeps: the same study (seed, runs) at each value of one scenario parameter, and where a
//! yes/no property of the results changes between values.
//!
//! The parameter is [`ANGLE_NOISE_DEG`] (every radar's azimuth and elevation noise σ, in
//! degrees) or any numeric key of the scenario as a dotted path (`period_s`,
//! `ships[1].radar.sigma_range_m`, `target.position_m[2]`); a key under `ships` without an
//! index sets it on every ship (any list of tables likewise). Every value's scenario is checked
//! by the scenario's own validation before anything runs. Every value uses the same seed and
//! runs, so the same random draws: the curves over the values are smooth.

use crate::shard::Partial;
use crate::{AngleUnit, Scenario};
use crate::{InputError, SimError, Study};
use serde::{Deserialize, Serialize};
use std::ops::Range;

/// The sweep parameter that sets both noise σ of every radar's angles, degrees.
pub const ANGLE_NOISE_DEG: &str = "angle_noise_deg";

/// What a sweep varies and over which values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepSpec {
    /// [`ANGLE_NOISE_DEG`], or a numeric key of the scenario (see the module's documentation).
    pub parameter: String,
    /// The values, strictly increasing.
    pub values: Vec<f64>,
}

/// A sweep that cannot be set up: a bad list, key or value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SweepError {
    /// The list of values is not a list of finite, strictly increasing numbers.
    #[error("{option}: {message}")]
    List {
        /// The option or key it was given for.
        option: String,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// The key is not a numeric key of the scenario.
    #[error("--set: key `{key}`: {message}")]
    Key {
        /// The key as given.
        key: String,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// A value makes the scenario invalid (the scenario's own message and key).
    #[error("{0}")]
    Value(InputError),
}

/// Parses `0.1,0.2,0.5`: finite numbers, strictly increasing; `option` names it in errors.
pub fn parse_values(text: &str, option: &str) -> Result<Vec<f64>, SweepError> {
    let bad = |message: String| SweepError::List {
        option: option.into(),
        message,
    };
    let mut values: Vec<f64> = Vec::new();
    for (i, item) in text.split(',').enumerate() {
        let item = item.trim();
        let v: f64 = item.parse().map_err(|_| {
            bad(format!(
                "item {} `{}` is not a number: give numbers separated by commas, e.g. 0.1,0.2,0.5",
                i + 1,
                registration_recording::shortened(item)
            ))
        })?;
        if !v.is_finite() {
            return Err(bad(format!("item {} `{item}` is not finite", i + 1)));
        }
        if let Some(last) = values.last()
            && v <= *last
        {
            return Err(bad(format!(
                "values must be strictly increasing: item {} ({v}) is not above {last}",
                i + 1
            )));
        }
        values.push(v);
    }
    Ok(values)
}

/// Parses `KEY=LIST` (the `--set` option).
pub fn parse_set(text: &str) -> Result<SweepSpec, SweepError> {
    let Some((key, list)) = text.split_once('=') else {
        return Err(SweepError::List {
            option: "--set".into(),
            message: format!(
                "`{}` is not KEY=LIST, e.g. ships.radar.sigma_range_m=10,50,100",
                registration_recording::shortened(text)
            ),
        });
    };
    let key = key.trim();
    Ok(SweepSpec {
        parameter: key.into(),
        values: parse_values(list, &format!("--set {key}"))?,
    })
}

/// One step of a key path.
#[derive(Debug, Clone, PartialEq)]
enum Step {
    Key(String),
    Index(usize),
}

fn parse_path(key: &str) -> Result<Vec<Step>, String> {
    let bad = || {
        "is not a key path: use names of lower-case letters, digits and `_` joined by `.`, \
         each optionally with an index, e.g. ships[1].radar.sigma_range_m"
            .to_string()
    };
    let mut steps = Vec::new();
    for part in key.split('.') {
        let (name, mut rest) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        let ok = |c: char| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_';
        if name.is_empty() || !name.chars().all(ok) {
            return Err(bad());
        }
        steps.push(Step::Key(name.into()));
        while !rest.is_empty() {
            let close = rest.find(']').ok_or_else(bad)?;
            if !rest.starts_with('[') {
                return Err(bad());
            }
            let i: usize = rest[1..close].parse().map_err(|_| bad())?;
            steps.push(Step::Index(i));
            rest = &rest[close + 1..];
        }
    }
    Ok(steps)
}

fn kind(v: &toml::Value) -> &'static str {
    match v {
        toml::Value::String(_) => "text",
        toml::Value::Integer(_) | toml::Value::Float(_) => "number",
        toml::Value::Boolean(_) => "boolean",
        toml::Value::Datetime(_) => "date",
        toml::Value::Array(_) => "list",
        toml::Value::Table(_) => "table",
    }
}

fn is_number(v: &toml::Value) -> bool {
    matches!(v, toml::Value::Integer(_) | toml::Value::Float(_))
}

/// Every numeric key of `tree` below `prefix` (lists of tables once, without an index).
fn numeric_keys(tree: &toml::Value, prefix: &str, out: &mut Vec<String>) {
    let join = |k: &str| {
        if prefix.is_empty() {
            k.to_string()
        } else {
            format!("{prefix}.{k}")
        }
    };
    let toml::Value::Table(t) = tree else { return };
    for (k, v) in t {
        match v {
            v if is_number(v) && !(prefix.is_empty() && k == "runs") => out.push(join(k)),
            v if is_number(v) => {}
            toml::Value::Table(_) => numeric_keys(v, &join(k), out),
            toml::Value::Array(items) if !items.is_empty() && items.iter().all(is_number) => {
                out.push(format!("{}[0..{}]", join(k), items.len() - 1));
            }
            toml::Value::Array(items) => {
                let mut inner = Vec::new();
                for item in items {
                    numeric_keys(item, &join(k), &mut inner);
                }
                for key in inner {
                    if !out.contains(&key) {
                        out.push(key);
                    }
                }
            }
            _ => {}
        }
    }
}

/// Sets the number at `steps` (every element of a list of tables not indexed) to `value`.
fn set_in(node: &mut toml::Value, steps: &[Step], at: &str, value: f64) -> Result<(), String> {
    match steps.split_first() {
        None => match node {
            toml::Value::Float(f) => {
                *f = value;
                Ok(())
            }
            toml::Value::Integer(i) => {
                if value.fract() != 0.0 || value.abs() > 9.0e15 {
                    return Err(format!(
                        "`{at}` is a whole number: {value} is not one (give whole numbers)"
                    ));
                }
                *i = value as i64;
                Ok(())
            }
            other => Err(format!(
                "`{at}` is not a number but a {}: only numeric keys can be swept",
                kind(other)
            )),
        },
        Some((Step::Key(k), rest)) => {
            let toml::Value::Table(t) = node else {
                return Err(format!("`{at}` is a {}, not a table", kind(node)));
            };
            let path = if at.is_empty() {
                k.clone()
            } else {
                format!("{at}.{k}")
            };
            let child = t
                .get_mut(k.as_str())
                .ok_or_else(|| format!("`{path}` is not in this scenario"))?;
            match child {
                toml::Value::Array(items) if !matches!(rest.first(), Some(Step::Index(_))) => {
                    if !items.is_empty() && items.iter().all(|v| matches!(v, toml::Value::Table(_)))
                    {
                        for item in items.iter_mut() {
                            set_in(item, rest, &path, value)?;
                        }
                        Ok(())
                    } else {
                        Err(format!(
                            "`{path}` is a list of {}: give an index, e.g. {path}[0]",
                            items.len()
                        ))
                    }
                }
                _ => set_in(child, rest, &path, value),
            }
        }
        Some((Step::Index(i), rest)) => {
            let toml::Value::Array(items) = node else {
                return Err(format!("`{at}` is a {}, not a list", kind(node)));
            };
            let len = items.len();
            let item = items.get_mut(*i).ok_or_else(|| {
                format!(
                    "`{at}[{i}]`: index out of range, `{at}` has {len} entries (0 to {})",
                    len.saturating_sub(1)
                )
            })?;
            set_in(item, rest, &format!("{at}[{i}]"), value)
        }
    }
}

impl SweepSpec {
    /// `scenario` with the parameter set to `value`, not yet validated.
    fn apply(&self, scenario: &Scenario, value: f64) -> Result<Scenario, SweepError> {
        let mut sc = scenario.clone();
        if self.parameter == ANGLE_NOISE_DEG {
            for ship in &mut sc.ships {
                ship.radar.sigma_azimuth = value;
                ship.radar.sigma_elevation = value;
                ship.radar.angle_noise_unit = AngleUnit::Deg;
            }
            return Ok(sc);
        }
        let key_error = |message: String| SweepError::Key {
            key: self.parameter.clone(),
            message,
        };
        let steps = parse_path(&self.parameter).map_err(key_error)?;
        if steps == [Step::Key("runs".into())] {
            return Err(key_error(
                "`runs` is not swept: use --runs (every value runs the same runs)".into(),
            ));
        }
        let mut tree = toml::Value::try_from(&sc).map_err(|e| key_error(e.to_string()))?;
        if let Err(message) = set_in(&mut tree, &steps, "", value) {
            let mut keys = Vec::new();
            numeric_keys(&tree, "", &mut keys);
            return Err(key_error(format!(
                "{message}. The numeric keys of this scenario: {}. A key under `ships` (or \
                 another list of tables) without an index sets every entry, `ships[0].…` only \
                 the first; lists of numbers take an index (`target.position_m[2]`); `runs` is \
                 --runs",
                keys.join(", ")
            )));
        }
        sc = tree.try_into().map_err(|e: toml::de::Error| {
            key_error(format!("the scenario does not take {value} there: {e}"))
        })?;
        Ok(sc)
    }

    /// The scenario at `value`, validated; `file` names the base scenario in errors.
    pub fn scenario_at(
        &self,
        scenario: &Scenario,
        value: f64,
        file: &str,
    ) -> Result<Scenario, SweepError> {
        let sc = self.apply(scenario, value)?;
        sc.validate().map_err(|e| {
            SweepError::Value(InputError::in_toml(
                file,
                None,
                e.key_name(),
                format!("{} (with {} = {value})", e.message, self.parameter),
            ))
        })?;
        Ok(sc)
    }

    /// The parameter as a symbol for reports (`σ` for the angle noise, else the key).
    pub fn symbol(&self) -> &str {
        if self.parameter == ANGLE_NOISE_DEG {
            "σ"
        } else {
            &self.parameter
        }
    }

    /// The parameter's unit from its name (`deg`, `m`, `s`, `m/s`, `m/s²`), empty if none.
    pub fn unit(&self) -> &'static str {
        let last = self.parameter.rsplit('.').next().unwrap_or_default();
        let key = last.split('[').next().unwrap_or_default();
        [
            ("_deg", "deg"),
            ("_mps2", "m/s²"),
            ("_mps", "m/s"),
            ("_m", "m"),
            ("_s", "s"),
        ]
        .iter()
        .find(|(suffix, _)| key.ends_with(suffix))
        .map_or("", |(_, unit)| unit)
    }

    /// An axis label: what is swept, with its unit.
    pub fn axis_label(&self) -> String {
        if self.parameter == ANGLE_NOISE_DEG {
            "angle noise σ of azimuth and elevation, every radar (deg)".into()
        } else if self.unit().is_empty() {
            self.parameter.clone()
        } else {
            format!("{} ({})", self.parameter, self.unit())
        }
    }

    /// Whether a logarithmic axis fits the values: all positive, spanning a factor 10 or more.
    pub fn log_axis(&self) -> bool {
        log_axis_fits(&self.values)
    }
}

/// Whether a logarithmic axis fits `values`: all positive and finite, spanning a factor of 10
/// or more.
pub fn log_axis_fits(values: &[f64]) -> bool {
    let positive = values.iter().all(|v| v.is_finite() && *v > 0.0);
    let (lo, hi) = values
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(l, h), v| (l.min(*v), h.max(*v)));
    positive && !values.is_empty() && hi / lo >= 10.0
}

/// A sweep ready to run: one validated study per value.
#[derive(Debug, Clone)]
pub struct Sweep {
    base: Scenario,
    spec: SweepSpec,
    studies: Vec<Study>,
}

impl Sweep {
    /// Checks the parameter and every value's scenario (`file` names the base in errors) and
    /// prepares the studies.
    pub fn new(base: Scenario, spec: SweepSpec, file: &str) -> Result<Self, SweepError> {
        if spec.values.is_empty() {
            return Err(SweepError::List {
                option: spec.parameter.clone(),
                message: "no values".into(),
            });
        }
        let mut studies = Vec::new();
        for &v in &spec.values {
            let sc = spec.scenario_at(&base, v, file)?;
            studies.push(Study::new(sc).map_err(|e| match e {
                SimError::Scenario(e) => SweepError::Value(InputError {
                    file: file.into(),
                    ..e
                }),
                other => SweepError::Value(InputError::in_toml(
                    file,
                    None,
                    &spec.parameter,
                    format!("{other} (at {v})"),
                )),
            })?);
        }
        Ok(Self {
            base,
            spec,
            studies,
        })
    }

    /// The base scenario.
    pub fn base(&self) -> &Scenario {
        &self.base
    }
    /// The parameter and values.
    pub fn spec(&self) -> &SweepSpec {
        &self.spec
    }
    /// One study per value, in order.
    pub fn studies(&self) -> &[Study] {
        &self.studies
    }

    /// Runs every value's study, one value after the other, each kept as its accumulator only
    /// (memory: one accumulator per value); `progress(value index, runs done)`.
    pub fn run(
        &self,
        progress: &(dyn Fn(usize, usize) + Sync),
    ) -> Result<Vec<crate::Accumulator>, SimError> {
        self.studies
            .iter()
            .enumerate()
            .map(|(i, s)| s.run(&|n| progress(i, n)))
            .collect()
    }

    /// Runs `runs` of every value's study, one value after the other (memory: one partial per
    /// value); `progress(value index, runs done)`.
    pub fn run_partial(
        &self,
        runs: Range<usize>,
        progress: &(dyn Fn(usize, usize) + Sync),
    ) -> Result<Vec<Partial>, SimError> {
        self.studies
            .iter()
            .enumerate()
            .map(|(i, s)| s.run_partial(runs.clone(), &|n| progress(i, n)))
            .collect()
    }
}

/// Where a yes/no property changes between two neighbouring values of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct Crossover {
    /// The last value before the change.
    pub before: f64,
    /// The first value after it.
    pub after: f64,
    /// Whether the property holds from `after` on.
    pub holds_after: bool,
    /// Where the margin, interpolated between the two values, is zero (linearly in the
    /// logarithm of the value when both are positive); `None` unless the margins have the signs
    /// of `holds` (positive where it holds) at both ends.
    pub estimate: Option<f64>,
}

/// Every change of `holds` along `values`, with the zero of `margins` (positive where the
/// property holds, e.g. a log ratio) interpolated between the two values.
pub fn crossovers(values: &[f64], holds: &[bool], margins: &[f64]) -> Vec<Crossover> {
    let n = values.len().min(holds.len()).min(margins.len());
    let mut out = Vec::new();
    for i in 1..n {
        if holds[i] == holds[i - 1] {
            continue;
        }
        let (x0, x1, m0, m1) = (values[i - 1], values[i], margins[i - 1], margins[i]);
        let signs = (m0 > 0.0) == holds[i - 1] && (m1 > 0.0) == holds[i];
        let estimate = (signs && m0.is_finite() && m1.is_finite() && m0 != m1).then(|| {
            let t = m0 / (m0 - m1);
            if x0 > 0.0 && x1 > 0.0 {
                (x0.ln() + t * (x1.ln() - x0.ln())).exp()
            } else {
                x0 + t * (x1 - x0)
            }
        });
        out.push(Crossover {
            before: x0,
            after: x1,
            holds_after: holds[i],
            estimate,
        });
    }
    out
}

/// `x` to `digits` significant digits, without trailing zeros.
pub fn significant(x: f64, digits: usize) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let e = x.abs().log10().floor() as i32;
    let decimals = (digits as i32 - 1 - e).max(0) as usize;
    let s = format!("{x:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').into()
    } else {
        s
    }
}

/// Where a property holds along a sweep, in words: `holds for σ ≥ 0.1 deg (not for σ ≤ 0.05;
/// crossover ≈ 0.071 deg)`; `symbol` and `unit` name the parameter.
pub fn describe(
    symbol: &str,
    unit: &str,
    values: &[f64],
    holds: &[bool],
    margins: &[f64],
) -> String {
    let n = values.len().min(holds.len());
    let u = if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    };
    if n == 0 {
        return "no values".into();
    }
    let range = format!("{symbol} = {} to {}{u}", values[0], values[n - 1]);
    if holds[..n].iter().all(|h| *h) {
        return format!("holds at every value ({range})");
    }
    if holds[..n].iter().all(|h| !*h) {
        return format!("holds at no value ({range})");
    }
    let cs = crossovers(&values[..n], &holds[..n], margins);
    let estimates: Vec<String> = cs
        .iter()
        .map(|c| match c.estimate {
            Some(x) => format!("≈ {}{u}", significant(x, 2)),
            None => format!("between {} and {}{u}", c.before, c.after),
        })
        .collect();
    if let [c] = &cs[..] {
        let (yes, no) = if c.holds_after {
            (format!("≥ {}", c.after), format!("≤ {}", c.before))
        } else {
            (format!("≤ {}", c.before), format!("≥ {}", c.after))
        };
        return format!(
            "holds for {symbol} {yes}{u}, not for {symbol} {no}{u} (crossover {})",
            estimates[0]
        );
    }
    // Several changes: the stretches where it holds and where it does not.
    let mut yes = Vec::new();
    let mut no = Vec::new();
    let mut start = 0;
    for i in 1..=n {
        if i == n || holds[i] != holds[start] {
            let stretch = if i - 1 == start {
                format!("{}", values[start])
            } else {
                format!("{}–{}", values[start], values[i - 1])
            };
            if holds[start] { &mut yes } else { &mut no }.push(stretch);
            start = i;
        }
    }
    format!(
        "holds at {symbol} = {}{u}, not at {}{u} (crossovers {})",
        yes.join(", "),
        no.join(", "),
        estimates.join(", ")
    )
}

#[cfg(test)]
mod tests;
