#!/usr/bin/env bash
# Sweep throughput on 1 and on 2 cores (issue 7's target: >= 1.8x from the second core): the
# same sweep into a fresh database with --jobs 1 and then --jobs 2, each rate taken from the
# sweep's own last line ("... evaluations/s").
# Usage: bash scripts/sweep-throughput.sh [CONFIG] [BUILD_DIR]
#   (default experiments/sweeps/thousand.yaml, 1,000 evaluations, about 2 min in all on 2 cores)
set -euo pipefail
cd "$(dirname "$0")/.."
config="${1:-experiments/sweeps/thousand.yaml}"
doggy="${2:-build/release}/bin/doggy"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

rate() {  # jobs → evaluations/s
  "$doggy" sweep --config "$config" --db "$work/jobs-$1.sqlite" --jobs "$1" --progress-interval 600 2>&1 |
    sed -n 's/.* \([0-9.]*\) evaluations\/s; .*/\1/p'
}
one=$(rate 1)
two=$(rate 2)
"$doggy" sweep compare "$work/jobs-1.sqlite" "$work/jobs-2.sqlite" > /dev/null
awk -v one="$one" -v two="$two" -v config="$config" 'BEGIN {
  printf "sweep-throughput: %s: %.2f evaluations/s with 1 job, %.2f with 2 jobs: %.2fx (same rows)\n", config, one, two, two / one
}'
