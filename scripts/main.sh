#!/usr/bin/env bash
# Installs the dependencies, builds doggy and runs the main job on its built-in defaults.
# Until the solver benchmark lands, the main job is the plant simulation: `doggy simulate`
# writes config.yaml, simulation.csv, summary.json and simulation.png into doggy-out/simulate.
set -euo pipefail
cd "$(dirname "$0")/.."

bash scripts/install-deps.sh

cmake --preset release
cmake --build --preset release -j "$(nproc)" --target doggy
./build/release/bin/doggy simulate "$@"
