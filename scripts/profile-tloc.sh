#!/usr/bin/env bash
# Where a TLOC solve's time goes: `perf record --call-graph dwarf` on one Google Benchmark of
# doggy_benchmarks (the release build has no frame pointers, so the call graph is unwound from
# DWARF), then the inclusive share of each phase of the solve, as a percentage of the phases
# together (the unwinder does not reach Solver::solve from every deep sample, so the solve's own
# total is not a reliable denominator; the phases are disjoint and cover all but the cost sums
# and copies between them):
#   rollouts        the rollouts of the iterations (TlocSolver::rollout, with the line search's)
#                   and of the initial prediction (solvers::rollOut)
#   linearisation   DiscreteModel's linearisedDiscretisation or stepWithJacobians
#   cost expansion  BattingProblem::stageExpansion and terminalExpansion
#   backward pass   RiccatiRecursion::run and ::resolve without the two above: eq. (5.4) itself
# Needs `perf` (Debian's linux-perf) and a kernel that lets this user sample
# (/proc/sys/kernel/perf_event_paranoid ≤ 2).
# Usage: bash scripts/profile-tloc.sh [BENCHMARK_FILTER] [BUILD_DIR]
#   (defaults: BM_Tloc/4/0, the thesis' four-iteration solve; build/release. BM_Tloc/4/1 is the
#    same with exact Jacobians, BM_TlocImproved the tloc-ls cold solve. About 20 s.)
set -euo pipefail
cd "$(dirname "$0")/.."
filter="${1:-BM_Tloc/4/0}"
benchmarks="${2:-build/release}/bin/doggy_benchmarks"
command -v perf > /dev/null || { echo "profile-tloc: perf is not installed (Debian: linux-perf)" >&2; exit 2; }
[ -x "$benchmarks" ] || { echo "profile-tloc: $benchmarks is missing (build the release preset)" >&2; exit 2; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

perf record --quiet --call-graph dwarf,16384 -F 1000 -o "$work/perf.data" \
  "$benchmarks" --benchmark_filter="^${filter}\$|^${filter}/" --benchmark_min_time=2 --benchmark_repetitions=1 \
  > "$work/benchmark.txt" 2> "$work/record.txt"
perf report -i "$work/perf.data" --children --stdio -g none --percent-limit 0.01 2> /dev/null > "$work/report.txt"
grep -E "^${filter}" "$work/benchmark.txt" | sed 's/^/profile-tloc: benchmark: /' >&2 || true

# Each report line: children%  self%  command  object  [.] symbol. Sum the inclusive shares.
awk -v filter="$filter" '
  function share(pattern,   total, i) {
    total = 0
    for (i = 1; i <= n; ++i) if (symbol[i] ~ pattern) total += children[i]
    return total
  }
  /^ +[0-9.]+% +[0-9.]+%/ {
    ++n
    children[n] = $1 + 0
    line = $0
    sub(/^.*\[\.\] /, "", line)
    symbol[n] = line
  }
  END {
    rollouts = share("^doggy::solvers::TlocSolver::rollout$") + share("^doggy::solvers::rollOut$")
    linearisation = share("^doggy::robot::DiscreteModel<3>::(linearisedDiscretisation|stepWithJacobians)$")
    expansion = share("^doggy::problems::BattingProblem::(stageExpansion|terminalExpansion)$")
    riccati = share("^doggy::solvers::RiccatiRecursion::(run|resolve)$")
    phases = rollouts + riccati
    if (phases <= 0) { print "profile-tloc: no samples in the solve phases" > "/dev/stderr"; exit 1 }
    printf "profile-tloc: %s: rollouts %.0f %%, linearisation %.0f %%, cost expansion %.0f %%, backward pass %.0f %%\n",
           filter, 100 * rollouts / phases, 100 * linearisation / phases, 100 * expansion / phases,
           100 * (riccati - linearisation - expansion) / phases
  }' "$work/report.txt"
