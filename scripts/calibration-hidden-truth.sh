#!/usr/bin/env bash
# The hidden-truth figures of docs/calibration.md (issue 15 §6): a robot that is not the shipped
# one (stiffness, damping, Coulomb friction and motor inertia moved by 6-15 %, the factors of
# hiddenTruth() in tests/unit/test_calibrate_command.cpp) simulated with doggy simulate's default
# plant (the bearing with the Coriolis terms, gyro noise seed 1, the 60 s calibration motion) and
# calibrated from the shipped file with --model bearing, with and without the Coriolis terms in
# the calibrated model. Per run: the largest relative error of the dynamics parameters, the
# largest |z| with the sigma doggy calibrate reports and with the sigma of (J^T J)^-1 as it is
# (z_score_if_model_fits), the model check's verdict and the times.
#
# Usage: scripts/calibration-hidden-truth.sh [OUT_DIR]   (default: doggy-out/calibration-hidden-truth)
# Needs the release build (build/release/bin/doggy). About 1.5 minutes on the 2-core machine.
set -euo pipefail
cd "$(dirname "$0")/.."
doggy=build/release/bin/doggy
[[ -x $doggy ]] || { echo "calibration-hidden-truth: build the release preset first" >&2; exit 2; }
out=${1:-doggy-out/calibration-hidden-truth}
mkdir -p "$out"

cat > "$out/hidden_truth.py" <<'EOF'
# robot/doggy.yaml with the hidden truth's factors: python3 hidden_truth.py IN OUT
import re, sys
factors = {  # key: per-entry factors, as hiddenTruth() in tests/unit/test_calibrate_command.cpp
    "motor_inertia_kgm2": [1.08, 0.93, 1.12],
    "belt_stiffness_Nm_per_rad": [0.90, 1.07, 0.94],
    "belt_damping_Nms_per_rad": [1.12, 0.91, 1.06],
    "coulomb_friction_Nm": [0.93, 1.10, 0.88],
    "stiffness_Nm_per_rad": [1.09, 0.92],  # bearing k_b
    "damping_Nms_per_rad": [0.87, 1.15],   # bearing d_b
}
text = open(sys.argv[1]).read()
for key, scale in factors.items():
    pattern = re.compile(r"^(\s*" + key + r":\s*)\[([^\]]*)\]", re.M)
    matches = list(pattern.finditer(text))
    if len(matches) != 1:
        sys.exit(f"calibration-hidden-truth: {sys.argv[1]}: key {key} found {len(matches)} times, expected once")
    values = [float(v) for v in matches[0].group(2).split(",")]
    if len(values) != len(scale):
        sys.exit(f"calibration-hidden-truth: {sys.argv[1]}: {key} has {len(values)} entries, expected {len(scale)}")
    moved = ", ".join(repr(v * f) for v, f in zip(values, scale))
    text = text[: matches[0].start()] + f"{matches[0].group(1)}[{moved}]" + text[matches[0].end():]
open(sys.argv[2], "w").write(text)
EOF

cat > "$out/figures.py" <<'EOF'
# The figures of one run from its summary.json: python3 figures.py SUMMARY CORIOLIS COMMAND_SECONDS
import json, sys
summary = json.load(open(sys.argv[1]))
name = f"coriolis {sys.argv[2]}"
def largest(table):
    values = {key: abs(v) for key, v in table.items() if v is not None}
    return f"{max(values.values()):.3g} ({max(values, key=values.get)})" if values else "none (sigma withheld)"
dynamics = {key: e for key, e in summary["relative_error"].items() if not key.startswith("sensors.")}
print(f"{name}: largest relative error of the dynamics parameters {largest(dynamics)}; "
      f"of every parameter {largest(summary['relative_error'])}")
print(f"{name}: largest |z| {largest(summary['z_score'])}; "
      f"with the sigma of (J^T J)^-1 as it is {largest(summary['z_score_if_model_fits'])}")
check = summary["model_check"]
print(f"{name}: model check {'failed' if check['mismatch'] else 'passed'}, sigma {check['standard_deviation_action']}; "
      f"reduced chi-square {check['reduced_chi_square']:.3g}; whiteness bound {check['whiteness_bound']:.3g}")
for group, g in check["groups"].items():
    whiteness = (f", autocorrelation sum {g['autocorrelation_sum']:.3g}, lag-1 {g['lag1_autocorrelation']:.3g}, "
                 f"tau {g['correlation_time']:.3g}") if "autocorrelation_sum" in g else ""
    print(f"{name}:   {group:<24} rms {g['rms']:.3g} (bound {g['rms_bound']:.4g}){whiteness}"
          f"{'' if g['passed'] else '  FAILED'}")
print(f"{name}: {summary['iterations']} iterations, calibration {summary['total_time_s']:.1f} s "
      f"(solve {summary['solve_time_s']:.1f} s, covariance {summary['covariance_time_s']:.1f} s), "
      f"whole command {float(sys.argv[3]):.1f} s")
EOF

/usr/bin/python3 "$out/hidden_truth.py" robot/doggy.yaml "$out/truth.yaml"
"$doggy" simulate --params "$out/truth.yaml" --excitation calibration --out "$out/log" 2>&1 | tail -1

for coriolis in on off; do
  start=$(date +%s.%N)
  "$doggy" calibrate --log "$out/log/log.csv" --model bearing --coriolis "$coriolis" --truth "$out/truth.yaml" \
    --out "$out/coriolis-$coriolis" > "$out/coriolis-$coriolis.log" 2>&1
  end=$(date +%s.%N)
  /usr/bin/python3 "$out/figures.py" "$out/coriolis-$coriolis/summary.json" "$coriolis" \
    "$(awk "BEGIN { print $end - $start }")"
done
