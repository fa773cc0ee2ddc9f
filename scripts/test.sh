#!/usr/bin/env bash
# Installs the dependencies, builds doggy and runs the test suite:
#   1. the release build and every default test (ctest --preset release, label `slow` excluded);
#   2. the suites that parse input and manage memory again under AddressSanitizer and
#      UndefinedBehaviorSanitizer (ctest --preset asan: label `sanitize`).
# Slow experiments are not part of this; run them with: ctest --preset slow
set -euo pipefail
cd "$(dirname "$0")/.."

bash scripts/install-deps.sh

jobs=$(nproc)
cmake --preset release
cmake --build --preset release -j "$jobs"
ctest --preset release

cmake --preset asan
cmake --build --preset asan -j "$jobs" --target doggy_sanitize_tests
ctest --preset asan
