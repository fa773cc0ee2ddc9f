#!/usr/bin/env bash
# Sweep throughput on 1 and on 2 cores (issue 7's target: >= 1.8x from the second core): the
# same sweep into fresh databases with --jobs 1 and --jobs 2, alternately, ROUNDS times each; the
# rates (each from the sweep's own last line, "... evaluations/s") and their medians are printed,
# and the speed-up is the ratio of the medians. Alternating and taking medians matters on a
# shared virtual machine: here the single-job rate alone varies by about ±10 % from run to run.
# Usage: bash scripts/sweep-throughput.sh [CONFIG] [BUILD_DIR] [ROUNDS]
#   (defaults: experiments/sweeps/thousand.yaml, 1,000 evaluations; build/release; 3 rounds:
#    about 3 min on 2 cores)
set -euo pipefail
cd "$(dirname "$0")/.."
config="${1:-experiments/sweeps/thousand.yaml}"
doggy="${2:-build/release}/bin/doggy"
rounds="${3:-3}"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

rate() {  # jobs round → evaluations/s
  "$doggy" sweep --config "$config" --db "$work/jobs-$1-$2.sqlite" --jobs "$1" --progress-interval 600 2>&1 |
    sed -n 's/.* \([0-9.]*\) evaluations\/s; .*/\1/p'
}
median() { tr ' ' '\n' | sort -g | awk '{ v[NR] = $1 } END { print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }
ones=() twos=()
for ((r = 1; r <= rounds; ++r)); do
  ones+=("$(rate 1 "$r")")
  twos+=("$(rate 2 "$r")")
  echo "sweep-throughput: round $r: ${ones[-1]} evaluations/s with 1 job, ${twos[-1]} with 2 jobs" >&2
  "$doggy" sweep compare "$work/jobs-1-$r.sqlite" "$work/jobs-2-$r.sqlite" > /dev/null
done
one=$(echo "${ones[*]}" | median)
two=$(echo "${twos[*]}" | median)
awk -v one="$one" -v two="$two" -v config="$config" -v rounds="$rounds" 'BEGIN {
  printf "sweep-throughput: %s, median of %d rounds: %.2f evaluations/s with 1 job, %.2f with 2 jobs: %.2fx (same rows)\n", config, rounds, one, two, two / one
}'
