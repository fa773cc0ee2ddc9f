#!/usr/bin/env bash
# CI check of sharded sweeps (issue 7): the tiny sweep run whole and in two shards through GNU
# parallel, the shards merged, and the merged database compared with the whole one (`doggy sweep
# compare`: the same keys, settings, status and metrics apart from the solve times).
# Usage: bash scripts/sweep-shard-check.sh [BUILD_DIR]   (default build/release; < 10 s on 2 cores)
set -euo pipefail
cd "$(dirname "$0")/.."
doggy="${1:-build/release}/bin/doggy"
config=experiments/sweeps/tiny.yaml
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

"$doggy" sweep --config "$config" --db "$work/whole.sqlite" --progress-interval 60
# One job per shard, each shard into its own database, as on a cluster.
parallel --will-cite --halt now,fail=1 --jobs 2 \
  "$doggy" sweep --config "$config" --db "$work/shard-{}.sqlite" --shard {}/2 --jobs 1 --progress-interval 60 \
  ::: 1 2
"$doggy" sweep merge --db "$work/merged.sqlite" "$work/shard-1.sqlite" "$work/shard-2.sqlite"
"$doggy" sweep compare "$work/whole.sqlite" "$work/merged.sqlite"
echo "sweep-shard-check: the merged shards equal the unsharded sweep"
