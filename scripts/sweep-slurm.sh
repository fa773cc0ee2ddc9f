#!/usr/bin/env bash
# A sweep on a Slurm cluster (docs/sweeps.md): a job array runs shard K of N into its own
# database, then a job that starts once every array task has finished merges them.
#
#   bash scripts/sweep-slurm.sh CONFIG.yaml OUT_FOLDER [SHARDS] [CPUS_PER_TASK]
#
# SHARDS (default 16) array tasks, each `doggy sweep --shard K/SHARDS --jobs CPUS_PER_TASK`
# (default 8) into OUT_FOLDER/shard-K.sqlite, logs in OUT_FOLDER/logs/; then `doggy sweep merge`
# into OUT_FOLDER/sweep.sqlite. A shard that was cut off (time limit, preemption) resumes where it
# stopped when resubmitted: re-run this script and only the missing rows are computed. Extra
# sbatch options (partition, account, time) come from SBATCH_* environment variables, which
# sbatch reads itself, e.g. SBATCH_PARTITION=short SBATCH_TIMELIMIT=2:00:00. DOGGY names the
# program (default build/release/bin/doggy of this checkout; the nodes must see the same path).
set -euo pipefail
if [[ $# -lt 2 ]]; then
  echo "usage: $0 CONFIG.yaml OUT_FOLDER [SHARDS] [CPUS_PER_TASK]" >&2
  exit 2
fi
config=$(realpath "$1")
out=$(realpath -m "$2")
shards="${3:-16}"
cpus="${4:-8}"
doggy=$(realpath "${DOGGY:-$(dirname "$0")/../build/release/bin/doggy}")
[[ -x "$doggy" ]] || { echo "$0: no doggy program at $doggy (build it, or set DOGGY)" >&2; exit 2; }
[[ "$shards" =~ ^[1-9][0-9]*$ ]] || { echo "$0: SHARDS must be a positive integer, got '$shards'" >&2; exit 2; }
[[ "$cpus" =~ ^[1-9][0-9]*$ ]] || { echo "$0: CPUS_PER_TASK must be a positive integer, got '$cpus'" >&2; exit 2; }
mkdir -p "$out/logs"

# Each array task: its shard, into its own database (SQLite files must not be shared over NFS
# by concurrent writers).
array_job=$(sbatch --parsable --job-name=doggy-sweep --array="1-$shards" --cpus-per-task="$cpus" \
  --output="$out/logs/shard-%a.log" \
  --wrap="\"$doggy\" sweep --config \"$config\" --db \"$out/shard-\${SLURM_ARRAY_TASK_ID}.sqlite\" \
--shard \${SLURM_ARRAY_TASK_ID}/$shards --jobs $cpus --progress-interval 60")
array_job="${array_job%%;*}"

shard_files=()
for ((k = 1; k <= shards; ++k)); do shard_files+=("\"$out/shard-$k.sqlite\""); done
merge_job=$(sbatch --parsable --job-name=doggy-sweep-merge --dependency="afterok:$array_job" \
  --output="$out/logs/merge.log" \
  --wrap="\"$doggy\" sweep merge --db \"$out/sweep.sqlite\" ${shard_files[*]}")
echo "sweep-slurm: array job $array_job ($shards shards x $cpus CPUs), merge job $merge_job -> $out/sweep.sqlite"
