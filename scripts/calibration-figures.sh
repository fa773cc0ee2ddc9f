#!/usr/bin/env bash
# The calibration figures of docs/calibration.md (issue 6), from the command line as a user runs it:
#   1. rigid model, noise-free log (encoder quantisation only), 60 s: every parameter to 0.1 %;
#   2. rigid and bearing model, gyro noise on, 60 s: every true value within 3 σ;
# each from a guess 20 % off (--perturb 0.2) and compared with the truth (--truth robot/doggy.yaml),
# with the time each takes. The plants leave out the Coriolis terms, as the thesis' model does, and
# the calibrated model leaves them out too (--coriolis off): a model that fits its log. (The
# realistic case, a plant with them: scripts/calibration-hidden-truth.sh.)
#
# Usage: scripts/calibration-figures.sh [OUT_DIR]      (default: doggy-out/calibration-figures)
# Needs the release build (build/release/bin/doggy). About 2 minutes on the 2-core machine.
set -euo pipefail
cd "$(dirname "$0")/.."
doggy=build/release/bin/doggy
[[ -x $doggy ]] || { echo "calibration-figures: build the release preset first" >&2; exit 2; }
out=${1:-doggy-out/calibration-figures}
mkdir -p "$out"

run() {  # name model noise
  local name=$1 model=$2 noise=$3
  "$doggy" simulate --excitation calibration --model "$model" --coriolis off --sensor-noise "$noise" \
    --out "$out/$name-log" 2>&1 | tail -1
  local start end
  start=$(date +%s.%N)
  "$doggy" calibrate --log "$out/$name-log/log.csv" --model "$model" --coriolis off --perturb 0.2 --truth robot/doggy.yaml \
    --out "$out/$name" 2>&1 | grep -v ' ± '
  end=$(date +%s.%N)
  echo "$name: calibrate took $(awk "BEGIN { printf \"%.1f\", $end - $start }") s (wall clock)"
}

run rigid-noise-free rigid off
run rigid-noisy rigid on
run bearing-noisy bearing on
