#!/usr/bin/env bash
# Regenerates the pictures of the README's tour (and of docs/) into docs/images/ from doggy
# commands. Each picture's command is written out below; the README and docs/ show the same
# command beside the picture. Small settings, so the whole script runs in a few minutes on the
# 2-core machine.
#
#   bash scripts/docs-figures.sh                 # all pictures, with build/release/bin/doggy
#   DOGGY=/path/to/doggy bash scripts/docs-figures.sh
#   bash scripts/docs-figures.sh --help-text     # print every subcommand's --help as Markdown
#                                                # (the last section of docs/command-line.md)
#
# Needs gnuplot (the commands draw their plots with it; the export picture is drawn here).
set -euo pipefail
cd "$(dirname "$0")/.."

DOGGY=${DOGGY:-build/release/bin/doggy}
if [[ ! -x "$DOGGY" ]]; then
  echo "docs-figures.sh: no doggy program at '$DOGGY' (build it: cmake --preset release && cmake --build --preset release --target doggy, or set DOGGY)" >&2
  exit 2
fi

if [[ "${1:-}" == "--help-text" ]]; then
  for subcommand in simulate calibrate render-boards calibrate-cameras bat pil reproduce "tasks generate" throw-task throw track play listen react \
      bench tune sweep "sweep merge" "sweep compare" "sweep report" export deploy; do
    echo "### \`doggy $subcommand\`"
    echo
    echo '```'
    # shellcheck disable=SC2086  # "tasks generate" is two words on purpose
    "$DOGGY" $subcommand --help | sed "s|$PWD/|<source>/|g"
    echo '```'
    echo
  done
  exit 0
fi

images=docs/images
mkdir -p "$images"
work=$(mktemp -d "${TMPDIR:-/tmp}/doggy-docs-figures.XXXXXX")
trap 'rm -rf "$work"' EXIT

# Copies one PNG into docs/images/ under its new name and prints its size.
keep() {
  cp "$1" "$images/$2"
  echo "docs-figures.sh: $images/$2 ($(du -k "$images/$2" | cut -f1) kB)"
}

# Redraws a plot from the .gp and .dat files its command wrote beside it (as their header says:
# "restyle freely, then run it again"), on a smaller canvas so that the PNG stays small, and
# keeps it: rerender DIR NAME.gp WIDTH,HEIGHT FONTSCALE OUT.png [GNUPLOT LINE ...]. The extra
# lines (say, an x range) go after the script's `set output`.
rerender() {
  local dir=$1 gp=$2 size=$3 scale=$4 out=$5
  shift 5
  local extra=""
  for line in "$@"; do extra+="$line"$'\n'; done
  sed -e "s/^set terminal pngcairo size [0-9]*,[0-9]* /set terminal pngcairo size $size fontscale $scale /" \
    "$dir/$gp" > "$dir/docs-$gp"
  if [[ -n "$extra" ]]; then
    awk -v extra="$extra" '{ print } /^set output output_file$/ { printf "%s", extra }' \
      "$dir/docs-$gp" > "$dir/docs-$gp.tmp" && mv "$dir/docs-$gp.tmp" "$dir/docs-$gp"
  fi
  (cd "$dir" && gnuplot -e "output_file='docs-$out'" "docs-$gp")
  keep "$dir/docs-$out" "$out"
}

# --- compare solvers: doggy bench (README) ------------------------------------------------------
# The default tasks and solvers with one solve per run instead of three (the same rows; only the
# solve-time spread differs).
"$DOGGY" bench --repeats 1 --out "$work/bench"
keep "$work/bench/errors.png" bench-errors.png
rerender "$work/bench" trajectories.gp 1300,730 0.85 bench-trajectories.png

# --- the solvers' cost against the horizon: doggy bench --scaling (docs/performance.md) ---------
# One solve per point instead of three (about 25 s instead of a minute; the same iterations).
"$DOGGY" bench --scaling --repeats 1 --out "$work/bench-scaling"
rerender "$work/bench-scaling" scaling.gp 1000,680 0.85 bench-scaling.png

# --- a controller in the plant and the firmware: doggy bat --firmware sil (README) --------------
"$DOGGY" bat --firmware sil --plant bearing --sensor-noise on --out "$work/bat-sil"
rerender "$work/bat-sil" bat.gp 1300,900 0.85 bat-sil.png

# --- reproduce the thesis: doggy reproduce random-goals (README) --------------------------------
"$DOGGY" reproduce random-goals --out "$work/random-goals"
rerender "$work/random-goals" random-goals.gp 1100,760 0.72 reproduce-random-goals.png

# --- tune the weights: doggy tune (README) -------------------------------------------------------
"$DOGGY" tune --config experiments/tune/example.yaml --out "$work/tune"
keep "$work/tune/tune.png" tune.png

# --- a sweep and its report: doggy sweep, doggy sweep report (docs/sweeps.md) -------------------
"$DOGGY" sweep --config experiments/sweeps/example.yaml --db "$work/example.sqlite"
"$DOGGY" sweep report --db "$work/example.sqlite" --out "$work/sweep-report"
keep "$work/sweep-report/tradeoffs.png" sweep-tradeoffs.png

# --- calibrate: doggy simulate, doggy calibrate (README) -----------------------------------------
"$DOGGY" simulate --excitation calibration --model bearing --out "$work/sim"
"$DOGGY" calibrate --log "$work/sim/log.csv" --model bearing --perturb 0.2 --truth robot/doggy.yaml \
  --out "$work/cal"
# validation.png draws all 60 s; the picture shows 3 s of it, where the lines can be told apart.
rerender "$work/cal" validation.gp 1050,700 0.8 calibrate-validation.png "set xrange [4:7]"

# --- deploy: the policy doggy export writes, as doggy deploy plays it (README) ------------------
# doggy export draws no plot; gnuplot draws its policy.csv: the feedforward torques u_ff and the
# position gains K_i,i (torque of joint i per radian of joint i's link angle) over the 250 steps.
"$DOGGY" export --out "$work/export"
gnuplot <<EOF
set terminal pngcairo size 900,520 enhanced font "sans,10"
set output "$work/export/policy.png"
set datafile separator ","
set key autotitle columnhead top right
set multiplot layout 2,1 title "doggy export: the tloc-ls policy of the Table 5.1 task (policy.csv), as doggy deploy streams it"
set ylabel "u_{ff} (N m)"
set grid
set format x ""
plot for [i=1:3] "$work/export/policy.csv" using (\$1*0.004):(column(1+i)) with lines lw 1.5 \
     title sprintf("u_{ff,%d} (%s)", i, i==1 ? "yaw" : i==2 ? "pitch" : "roll")
set format x "%g"
set xlabel "time (s)"
set ylabel "K_{i,i} (N m/rad)"
plot "$work/export/policy.csv" using (\$1*0.004):"K_1_1" with lines lw 1.5 title "K_{1,1}", \
     "" using (\$1*0.004):"K_2_2" with lines lw 1.5 title "K_{2,2}", \
     "" using (\$1*0.004):"K_3_3" with lines lw 1.5 dt 2 title "K_{3,3}"
unset multiplot
EOF
keep "$work/export/policy.png" export-policy.png

echo "docs-figures.sh: done; look at each picture before committing it"
