//! A study split into shards: each shard runs a contiguous range of whole blocks of runs and
//! keeps its per-scan sums exactly ([`Partial`]); merged, they give the unsharded study's
//! [`Accumulator`] bit for bit.
//!
//! A study sums its runs in blocks of [`BLOCK_RUNS`] (in `f64`, in run order) and the blocks'
//! sums exactly ([`ExactSum`]), so the total is the correctly rounded sum of the block sums,
//! whatever their order or grouping. A shard is cut at block boundaries ([`ShardSpec::runs`]),
//! so its blocks are the unsharded study's blocks and the merge of every shard's exact sums is
//! the unsharded total.
//!
//! # Shard files
//!
//! [`ShardFile::to_json`] writes one JSON object: first what must match for shards to be merged
//! (`format`, `version`, `task`, `scenario_sha256`, `seed`, `runs`, `scans`, `block_runs`, the
//! sweep, if any), then the shard (`shard: [K, N]`, `run_range`), its time, the scenario itself
//! (`scenario_toml`: the parsed scenario serialised again as TOML, so that comments and layout
//! do not matter; `scenario_sha256` is the SHA-256 of that text) and per study (one, or one per
//! sweep value) the metric names, the per-scan counts and every sum's partials (per scan, the
//! metrics' sums of their per-run values, then of the squares of those) as JSON numbers
//! (Rust's shortest round-trip form, read back exactly).

use crate::exact::ExactSum;
use crate::sweep::{Sweep, SweepSpec};
use crate::{Accumulator, BLOCK_RUNS, MetricSet, Scenario, Study};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::ops::Range;
use std::sync::Arc;

/// The exact per-scan sums of some runs of a study (see the module's documentation).
#[derive(Debug, Clone)]
pub struct Partial {
    set: Arc<MetricSet>,
    sums: Vec<ExactSum>,
    counts: Vec<usize>,
    runs: usize,
}

impl Partial {
    /// No runs yet.
    pub(crate) fn new(set: Arc<MetricSet>, scans: usize) -> Self {
        Self {
            sums: vec![ExactSum::new(); 2 * scans * set.len()],
            counts: vec![0; scans],
            runs: 0,
            set,
        }
    }

    /// Adds a block's sums exactly.
    pub(crate) fn add_block(&mut self, block: &Accumulator) {
        let (sums, counts) = block.parts();
        for (s, x) in self.sums.iter_mut().zip(sums) {
            s.add(*x);
        }
        for (a, b) in self.counts.iter_mut().zip(counts) {
            *a += b;
        }
        self.runs += block.runs();
    }

    /// Adds another partial of the same study exactly.
    ///
    /// # Errors
    ///
    /// When `other` has other metrics or another number of scans.
    pub fn merge(&mut self, other: &Partial) -> Result<(), String> {
        if self.set.metrics() != other.set.metrics() || self.counts.len() != other.counts.len() {
            return Err("the partial results have different metrics or scans".into());
        }
        for (s, o) in self.sums.iter_mut().zip(&other.sums) {
            s.add_sum(o);
        }
        for (a, b) in self.counts.iter_mut().zip(&other.counts) {
            *a += b;
        }
        self.runs += other.runs;
        Ok(())
    }

    /// The sums rounded to `f64`: the study's accumulator over these runs.
    pub fn accumulator(&self) -> Accumulator {
        Accumulator::from_parts(
            self.set.clone(),
            self.sums.iter().map(ExactSum::value).collect(),
            self.counts.clone(),
            self.runs,
        )
    }

    /// Number of runs summed.
    pub fn runs(&self) -> usize {
        self.runs
    }
}

/// Shard `index` of `count` (1-based, `K/N` on the command line).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ShardSpec {
    /// Which shard, 1 to `count`.
    pub index: usize,
    /// How many shards.
    pub count: usize,
}

impl std::str::FromStr for ShardSpec {
    type Err = String;

    /// `K/N` with `1 ≤ K ≤ N`.
    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || format!("`{s}` is not a shard: use K/N with 1 <= K <= N, e.g. 2/4");
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count): (usize, usize) = (
            k.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if index == 0 || index > count {
            return Err(bad());
        }
        Ok(Self { index, count })
    }
}

impl std::fmt::Display for ShardSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl ShardSpec {
    /// The runs of this shard out of `runs`: the blocks of [`BLOCK_RUNS`] runs split as evenly
    /// as whole blocks allow (shard `K` of `N` gets blocks `⌊(K−1)B/N⌋ .. ⌊KB/N⌋` of `B`; empty
    /// when there are fewer blocks than shards).
    pub fn runs(self, runs: usize) -> Range<usize> {
        let blocks = runs.div_ceil(BLOCK_RUNS);
        let edge = |k: usize| ((k * blocks / self.count) * BLOCK_RUNS).min(runs);
        edge(self.index - 1)..edge(self.index)
    }

    /// The file name of this shard's partial result, `shard-K-of-N.json`.
    pub fn file_name(self) -> String {
        format!("shard-{}-of-{}.json", self.index, self.count)
    }
}

/// A shard file that cannot be read or merged: the file and what is wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}: {message}")]
pub struct ShardError {
    /// The file (or files) concerned.
    pub file: String,
    /// What is wrong and what is expected.
    pub message: String,
}

/// The scenario as a shard records it: the parsed scenario serialised again as TOML, and the
/// SHA-256 of that text in lower-case hex.
pub fn scenario_fingerprint(sc: &Scenario) -> (String, String) {
    let text = toml::to_string(sc).expect("a scenario serialises as TOML");
    let hex = sha256_hex(&text);
    (text, hex)
}

fn sha256_hex(text: &str) -> String {
    Sha256::digest(text.as_bytes())
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// What must be equal for shards to be merged.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShardHeader {
    /// Always [`FORMAT`].
    pub format: String,
    /// The version of `registration-sim` that wrote the file.
    pub version: String,
    /// What the shards are of (`reproduce-paper`, `sweep`): chosen by the writer.
    pub task: String,
    /// SHA-256 of `scenario_toml` (see [`scenario_fingerprint`]).
    pub scenario_sha256: String,
    /// The seed.
    pub seed: u64,
    /// Runs of the whole study (every shard together).
    pub runs: usize,
    /// Scans per run.
    pub scans: usize,
    /// Runs per block ([`BLOCK_RUNS`] of the writer).
    pub block_runs: usize,
    /// The sweep, for a shard of a sweep.
    pub sweep: Option<SweepSpec>,
}

/// The `format` of shard files.
pub const FORMAT: &str = "registration-sim shard 2";

/// One study's sums in a shard file.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct StudyRecord {
    metrics: Vec<String>,
    runs: usize,
    counts: Vec<usize>,
    /// Per scan, per metric the partials of the exact sum of its values, then per metric those
    /// of the sum of their squares.
    sums: Vec<Vec<f64>>,
    /// The sums that are not finite: index into `sums`, and `inf`, `-inf` or `nan`.
    non_finite: Vec<(usize, String)>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct Record {
    #[serde(flatten)]
    header: ShardHeader,
    shard: [usize; 2],
    run_range: [usize; 2],
    seconds: f64,
    scenario_toml: String,
    studies: Vec<StudyRecord>,
}

/// A shard's partial results with what identifies them.
#[derive(Debug, Clone)]
pub struct ShardFile {
    /// What must match for merging.
    pub header: ShardHeader,
    /// Which shard.
    pub shard: ShardSpec,
    /// The runs it covers.
    pub run_range: Range<usize>,
    /// How long its study took, seconds (machine-dependent).
    pub seconds: f64,
    /// The scenario (a sweep's base scenario) with the study's runs and seed.
    pub scenario: Scenario,
    /// One partial per study: one, or one per sweep value in order.
    pub partials: Vec<Partial>,
}

impl ShardFile {
    /// A shard of `task` on `scenario` (a sweep's base, with `sweep`) with its `partials`.
    pub fn new(
        task: &str,
        scenario: &Scenario,
        sweep: Option<SweepSpec>,
        shard: ShardSpec,
        partials: Vec<Partial>,
        seconds: f64,
    ) -> Self {
        let (_, hash) = scenario_fingerprint(scenario);
        Self {
            header: ShardHeader {
                format: FORMAT.into(),
                version: env!("CARGO_PKG_VERSION").into(),
                task: task.into(),
                scenario_sha256: hash,
                seed: scenario.seed,
                runs: scenario.runs,
                scans: scenario.scans,
                block_runs: BLOCK_RUNS,
                sweep,
            },
            shard,
            run_range: shard.runs(scenario.runs),
            seconds,
            scenario: scenario.clone(),
            partials,
        }
    }

    /// The file's text (one line of JSON and a line end).
    pub fn to_json(&self) -> String {
        let (scenario_toml, _) = scenario_fingerprint(&self.scenario);
        let studies = self
            .partials
            .iter()
            .map(|p| StudyRecord {
                metrics: p.set.metrics().iter().map(|m| m.name()).collect(),
                runs: p.runs,
                counts: p.counts.clone(),
                sums: p.sums.iter().map(|s| s.partials().to_vec()).collect(),
                non_finite: p
                    .sums
                    .iter()
                    .enumerate()
                    .filter(|(_, s)| s.special() != 0.0 || s.special().is_nan())
                    .map(|(i, s)| (i, special_name(s.special()).into()))
                    .collect(),
            })
            .collect();
        let record = Record {
            header: self.header.clone(),
            shard: [self.shard.index, self.shard.count],
            run_range: [self.run_range.start, self.run_range.end],
            seconds: self.seconds,
            scenario_toml,
            studies,
        };
        serde_json::to_string(&record).expect("a shard serialises") + "\n"
    }

    /// Reads a shard file's text; `file` names it in errors. Checks the format, the version,
    /// the scenario's hash, that the metrics are those the scenario gives, and the shapes.
    pub fn from_json(text: &str, file: &str) -> Result<Self, ShardError> {
        let err = |message: String| ShardError {
            file: file.into(),
            message,
        };
        let value: serde_json::Value = serde_json::from_str(text)
            .map_err(|e| err(format!("not a shard file (not JSON: {e})")))?;
        match value.get("format").and_then(|f| f.as_str()) {
            Some(FORMAT) => {}
            Some(other) => {
                return Err(err(format!(
                    "format `{}` is not `{FORMAT}`",
                    registration_recording::shortened(other)
                )));
            }
            None => {
                return Err(err(format!(
                    "not a shard file (no `format`; shard files say `{FORMAT}`)"
                )));
            }
        }
        let r: Record = serde_json::from_value(value)
            .map_err(|e| err(format!("not a valid shard file: {e}")))?;
        let version = env!("CARGO_PKG_VERSION");
        if r.header.version != version {
            return Err(err(format!(
                "written by registration-sim {}, this is {version}: rerun the shard",
                registration_recording::shortened(&r.header.version)
            )));
        }
        if r.header.block_runs != BLOCK_RUNS {
            return Err(err(format!(
                "blocks of {} runs, this build sums blocks of {BLOCK_RUNS}: rerun the shard",
                r.header.block_runs
            )));
        }
        if sha256_hex(&r.scenario_toml) != r.header.scenario_sha256 {
            return Err(err(
                "its scenario does not match its scenario_sha256 (the file was edited?)".into(),
            ));
        }
        let scenario = Scenario::from_toml_str(&r.scenario_toml, file)
            .map_err(|e| err(format!("its scenario is not valid: {e}")))?;
        if (scenario.seed, scenario.runs, scenario.scans)
            != (r.header.seed, r.header.runs, r.header.scans)
        {
            return Err(err(
                "seed, runs or scans differ from its scenario's (the file was edited?)".into(),
            ));
        }
        let shard = ShardSpec {
            index: r.shard[0],
            count: r.shard[1],
        };
        if shard.index == 0 || shard.index > shard.count {
            return Err(err(format!(
                "shard {}/{} is not K/N with 1 <= K <= N",
                r.shard[0], r.shard[1]
            )));
        }
        let run_range = r.run_range[0]..r.run_range[1];
        if run_range != shard.runs(scenario.runs) {
            return Err(err(format!(
                "runs {}..{} are not shard {shard}'s of {} runs ({:?})",
                run_range.start,
                run_range.end,
                scenario.runs,
                shard.runs(scenario.runs)
            )));
        }
        let sets: Vec<Arc<MetricSet>> = match &r.header.sweep {
            None => vec![study_set(scenario.clone(), file)?],
            Some(spec) => Sweep::new(scenario.clone(), spec.clone(), file)
                .map_err(|e| err(format!("its sweep is not valid: {e}")))?
                .studies()
                .iter()
                .map(|s| Arc::new(s.metrics().clone()))
                .collect(),
        };
        if sets.len() != r.studies.len() {
            return Err(err(format!(
                "{} studies, its scenario and sweep give {}",
                r.studies.len(),
                sets.len()
            )));
        }
        let mut partials = Vec::new();
        for (i, (set, s)) in sets.into_iter().zip(r.studies).enumerate() {
            let names: Vec<String> = set.metrics().iter().map(|m| m.name()).collect();
            if names != s.metrics {
                return Err(err(format!(
                    "study {}: its metrics are not those its scenario gives",
                    i + 1
                )));
            }
            let scans = scenario.scans;
            if s.counts.len() != scans || s.sums.len() != 2 * scans * names.len() {
                return Err(err(format!(
                    "study {}: {} counts and {} sums, expected {scans} and {}",
                    i + 1,
                    s.counts.len(),
                    s.sums.len(),
                    2 * scans * names.len()
                )));
            }
            if s.runs != run_range.len() || s.counts.iter().any(|c| *c > s.runs) {
                return Err(err(format!(
                    "study {}: {} runs counted for a shard of {} runs",
                    i + 1,
                    s.runs,
                    run_range.len()
                )));
            }
            let mut specials = vec![0.0; s.sums.len()];
            for (k, name) in &s.non_finite {
                let v = match name.as_str() {
                    "inf" => f64::INFINITY,
                    "-inf" => f64::NEG_INFINITY,
                    "nan" => f64::NAN,
                    _ => {
                        return Err(err(format!(
                            "study {}: non_finite value `{}` is not inf, -inf or nan",
                            i + 1,
                            registration_recording::shortened(name)
                        )));
                    }
                };
                *specials.get_mut(*k).ok_or_else(|| {
                    err(format!(
                        "study {}: non_finite index {k} out of range",
                        i + 1
                    ))
                })? = v;
            }
            let sums = s
                .sums
                .iter()
                .zip(&specials)
                .map(|(p, sp)| ExactSum::from_parts(p, *sp))
                .collect();
            partials.push(Partial {
                set,
                sums,
                counts: s.counts,
                runs: s.runs,
            });
        }
        Ok(Self {
            header: r.header,
            shard,
            run_range,
            seconds: r.seconds,
            scenario,
            partials,
        })
    }
}

fn study_set(sc: Scenario, file: &str) -> Result<Arc<MetricSet>, ShardError> {
    let study = Study::new(sc).map_err(|e| ShardError {
        file: file.into(),
        message: format!("its scenario is not valid: {e}"),
    })?;
    Ok(Arc::new(study.metrics().clone()))
}

fn special_name(x: f64) -> &'static str {
    if x.is_nan() {
        "nan"
    } else if x > 0.0 {
        "inf"
    } else {
        "-inf"
    }
}

/// Every shard of a study merged.
#[derive(Debug, Clone)]
pub struct Merged {
    /// What the shards shared.
    pub header: ShardHeader,
    /// The scenario (a sweep's base).
    pub scenario: Scenario,
    /// One partial per study, every shard's runs summed exactly.
    pub partials: Vec<Partial>,
    /// The shards' times added up, seconds.
    pub seconds: f64,
    /// How many shards.
    pub shards: usize,
}

/// Merges the shards `files` (name, shard): every shard `1..=N` of one study exactly once, all
/// with the same header (format, version, task, scenario hash, seed, runs, scans, blocks and
/// sweep). The error names the files and what differs or is missing.
pub fn merge(files: &[(String, ShardFile)]) -> Result<Merged, ShardError> {
    let Some((first_name, first)) = files.first() else {
        return Err(ShardError {
            file: "--merge".into(),
            message: "no shard files given".into(),
        });
    };
    for (name, f) in &files[1..] {
        let (a, b) = (&first.header, &f.header);
        let field = |what: &str, x: String, y: String| ShardError {
            file: name.clone(),
            message: format!(
                "{what} {y} differs from {first_name}'s {x}: shards of different studies cannot be merged"
            ),
        };
        if a.task != b.task {
            return Err(field("task", a.task.clone(), b.task.clone()));
        }
        if a.scenario_sha256 != b.scenario_sha256 {
            // Name the plain fields first: they say more than a hash.
            if a.seed != b.seed {
                return Err(field("seed", a.seed.to_string(), b.seed.to_string()));
            }
            if a.runs != b.runs {
                return Err(field("runs", a.runs.to_string(), b.runs.to_string()));
            }
            return Err(field(
                "scenario (SHA-256)",
                a.scenario_sha256.clone(),
                b.scenario_sha256.clone(),
            ));
        }
        if a.sweep != b.sweep {
            let show = |s: &Option<SweepSpec>| match s {
                None => "none".to_string(),
                Some(s) => format!("{} = {:?}", s.parameter, s.values),
            };
            return Err(field("sweep", show(&a.sweep), show(&b.sweep)));
        }
        if a != b {
            return Err(field("header", format!("{a:?}"), format!("{b:?}")));
        }
        if f.shard.count != first.shard.count {
            return Err(field(
                "shard count",
                first.shard.count.to_string(),
                f.shard.count.to_string(),
            ));
        }
    }
    let n = first.shard.count;
    let mut by_index: Vec<Option<&(String, ShardFile)>> = vec![None; n];
    for entry in files {
        let slot = &mut by_index[entry.1.shard.index - 1];
        if let Some(earlier) = slot {
            return Err(ShardError {
                file: entry.0.clone(),
                message: format!("shard {} is also given as {}", entry.1.shard, earlier.0),
            });
        }
        *slot = Some(entry);
    }
    let missing: Vec<String> = by_index
        .iter()
        .enumerate()
        .filter(|(_, s)| s.is_none())
        .map(|(k, _)| format!("{}/{n}", k + 1))
        .collect();
    if !missing.is_empty() {
        return Err(ShardError {
            file: "--merge".into(),
            message: format!(
                "shard{} {} missing (every shard 1/{n} to {n}/{n} is needed)",
                if missing.len() > 1 { "s" } else { "" },
                missing.join(", "),
            ),
        });
    }
    // In shard order (the sums are exact: any order gives the same bits).
    let mut shards = by_index.into_iter().flatten();
    let (_, f0) = shards.next().expect("n >= 1");
    let mut partials = f0.partials.clone();
    let mut seconds = f0.seconds;
    for (name, f) in shards {
        for (p, q) in partials.iter_mut().zip(&f.partials) {
            p.merge(q).map_err(|message| ShardError {
                file: name.clone(),
                message,
            })?;
        }
        seconds += f.seconds;
    }
    Ok(Merged {
        header: first.header.clone(),
        scenario: first.scenario.clone(),
        partials,
        seconds,
        shards: n,
    })
}
