#!/usr/bin/env bash
# Installs the dependencies, builds doggy and runs the main job on its built-in defaults.
# The main job is the solver benchmark: `doggy bench` runs tloc, tloc-ls, ipopt and nlopt on the 10
# built-in tasks (experiments/tasks/default.csv), each solve's policy in closed loop in the
# plant, and writes results.csv, summary.md, summary.json, tasks.csv, the plots and config.yaml
# into doggy-out/bench. Arguments are passed on to it (e.g. --solvers tloc,nlopt --random 50).
set -euo pipefail
cd "$(dirname "$0")/.."

bash scripts/install-deps.sh

cmake --preset release
cmake --build --preset release -j "$(nproc)" --target doggy
./build/release/bin/doggy bench "$@"
