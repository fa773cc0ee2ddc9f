#!/usr/bin/env bash
# Installs the dependencies, builds doggy and runs the test suite:
#   0. the Cortex-M4 firmware images (cmake --preset m4) and their static checks (no heap,
#      bounded stack: scripts/check-firmware-elf.sh);
#   1. the release build; the hard-coded-gain image (doggy_fw_hardcoded: `doggy export --format
#      header` of the default task compiled into the m4 firmware, thesis §5.5.4); every default test (ctest --preset release, label `slow` excluded),
#      among them the images in QEMU (label m4: test_qemu_link), which must run here
#      (DOGGY_REQUIRE_M4=1: a missing QEMU or image fails instead of skipping);
#   2. the suites that parse input and manage memory again under AddressSanitizer and
#      UndefinedBehaviorSanitizer (ctest --preset asan: label `sanitize`).
#   3. the link's receive path under libFuzzer for 60 s (scripts/fuzz.sh: preset fuzz, clang).
# Slow experiments are not part of this; run them with: ctest --preset slow
set -euo pipefail
cd "$(dirname "$0")/.."

bash scripts/install-deps.sh

jobs=$(nproc)

# --- 0. the Cortex-M4 build ----------------------------------------------------------------------
cmake --preset m4
cmake --build --preset m4 -j "$jobs"
bash scripts/check-firmware-elf.sh build/m4
export DOGGY_REQUIRE_M4=1

# --- 1. release ----------------------------------------------------------------------------------
cmake --preset release
cmake --build --preset release -j "$jobs"
# The hard-coded-gain image test_pil plays: the default task's tloc-ls policy compiled in.
build/release/bin/doggy export --format header --solver tloc-ls --out build/policy-headers
cmake --preset m4 -DDOGGY_POLICY_HEADER_DIR="$PWD/build/policy-headers"
cmake --build --preset m4 -j "$jobs" --target doggy_fw_hardcoded
bash scripts/check-firmware-elf.sh build/m4
ctest --preset release

# --- 1b. sweeps: the tiny sweep in two shards through GNU parallel, merged, equal to one run ----
bash scripts/sweep-shard-check.sh build/release

# --- 2. sanitizers -------------------------------------------------------------------------------
cmake --preset asan
cmake --build --preset asan -j "$jobs" --target doggy_sanitize_tests
ctest --preset asan

# --- 3. fuzzing ----------------------------------------------------------------------------------
bash scripts/fuzz.sh 60
