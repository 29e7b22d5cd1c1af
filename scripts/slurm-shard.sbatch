#!/bin/bash
# One shard of a study per task of a Slurm job array: array task K of N runs `--shard K/N`.
#
#   cargo build --release -p xtask
#   sbatch --array=1-N scripts/slurm-shard.sbatch DIR TASK [OPTIONS...]
#
# e.g. `sbatch --array=1-4 --wait scripts/slurm-shard.sbatch shards reproduce-paper --runs 1000`,
# then `cargo xtask reproduce-paper --merge shards/shard-*-of-4.json --out result`. TASK is
# `reproduce-paper` or `sweep`, OPTIONS those of the task (not --shard or --out). Submit from
# the workspace root (a job starts in the folder it was submitted from); XTASK names the
# binary if it is not target/release/xtask. The array must be 1-N.
#SBATCH --job-name=registration-shard
#SBATCH --cpus-per-task=1
#SBATCH --output=slurm-%A_%a.out
set -euo pipefail
if [ $# -lt 2 ]; then
  echo "usage: sbatch --array=1-N $0 DIR TASK [OPTIONS...]" >&2
  exit 2
fi
dir=$1
task=$2
shift 2
: "${SLURM_ARRAY_TASK_ID:?submit as a job array: sbatch --array=1-N}"
count=${SLURM_ARRAY_TASK_COUNT:-$SLURM_ARRAY_TASK_MAX}
# The study's threads: the CPUs Slurm gave the task.
export RAYON_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1}
exec "${XTASK:-target/release/xtask}" "$task" "$@" --shard "$SLURM_ARRAY_TASK_ID/$count" --out "$dir"
