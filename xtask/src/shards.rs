//! Shard files on disk: written whole or not at all, read and merged with errors that exit
//! with code 2 (bad input).

use super::*;
use registration_sim::shard::{Merged, ShardFile, merge, scenario_fingerprint};

/// The task of `reproduce-paper`'s shards.
pub(crate) const PAPER: &str = "reproduce-paper";
/// The task of `sweep`'s shards.
pub(crate) const SWEEP: &str = "sweep";

/// Writes `file` as `dir/shard-K-of-N.json` (through a temporary file and a rename, so a
/// shard file is never half-written); other files in `dir` are left alone.
pub(crate) fn write_shard(dir: &Path, file: &ShardFile) -> Res<()> {
    std::fs::create_dir_all(dir).map_err(|e| format!("--out {}: {e}", dir.display()))?;
    let name = file.shard.file_name();
    let path = dir.join(&name);
    let tmp = dir.join(format!(".{name}.partial-{}", std::process::id()));
    if let Err(e) = std::fs::write(&tmp, file.to_json()) {
        let _ = std::fs::remove_file(&tmp);
        return Err(format!("{}: {e}", tmp.display()).into());
    }
    std::fs::rename(&tmp, &path).map_err(|e| format!("{}: {e}", path.display()))?;
    eprintln!("wrote {}", path.display());
    Ok(())
}

/// Reads the shard files `paths` of `task` and merges them; with `scenario`, checks that it is
/// the shards' scenario (their runs and seed applied). Exits with code 2 on any problem.
pub(crate) fn read_and_merge(
    paths: &[PathBuf],
    task: &str,
    scenario: Option<&Path>,
    root: &Path,
) -> Merged {
    let mut files = Vec::new();
    for p in paths {
        let name = p.display().to_string();
        let text = std::fs::read_to_string(p).unwrap_or_else(|e| fail(2, format!("{name}: {e}")));
        let f = ShardFile::from_json(&text, &name).unwrap_or_else(|e| fail(2, e.to_string()));
        if f.header.task != task {
            fail(
                2,
                format!(
                    "{name}: a shard of `cargo xtask {0}`, not of `{task}`: merge it with `cargo xtask {0} --merge`",
                    f.header.task
                ),
            );
        }
        files.push((name, f));
    }
    let merged = merge(&files).unwrap_or_else(|e| fail(2, e.to_string()));
    if let Some(path) = scenario {
        let sc = load_scenario(
            root,
            path.to_path_buf(),
            Some(merged.scenario.runs),
            Some(merged.scenario.seed),
        );
        let (_, hash) = scenario_fingerprint(&sc);
        if hash != merged.header.scenario_sha256 {
            fail(
                2,
                format!(
                    "--scenario {}: not the shards' scenario (SHA-256 {hash}, the shards' {})",
                    path.display(),
                    merged.header.scenario_sha256
                ),
            );
        }
    }
    merged
}
