#!/usr/bin/env bash
# Fuzzes the link's receive path (FrameDecoder, SequenceFilter, decodePayload of every message
# type; tests/fuzz/fuzz_link.cpp) with libFuzzer under AddressSanitizer and
# UndefinedBehaviorSanitizer, for a bounded time:
#
#   scripts/fuzz.sh [seconds]     (default 60)
#
# Configures and builds the fuzz preset (clang, the firmware alone), writes the seed corpus (a
# valid frame and payload of every type, from the encoder itself) into build/fuzz/seeds, and
# runs the fuzzer on it plus the corpus it grew in earlier runs (build/fuzz/corpus). Exits
# non-zero on any crash, leak, sanitizer report or failed oracle; the input that caused it is
# kept in build/fuzz/artifacts/ (replay: build/fuzz/tests/fuzz/fuzz_link FILE).
set -euo pipefail
cd "$(dirname "$0")/.."

seconds=${1:-60}
if ! [[ "$seconds" =~ ^[0-9]+$ ]] || [ "$seconds" -lt 1 ]; then
  echo "usage: scripts/fuzz.sh [seconds]" >&2
  exit 2
fi

cmake --preset fuzz
cmake --build --preset fuzz -j "$(nproc)" --target fuzz_link fuzz_link_seeds

build=build/fuzz
rm -rf "$build/seeds"
mkdir -p "$build/seeds" "$build/corpus" "$build/artifacts"
"$build/tests/fuzz/fuzz_link_seeds" "$build/seeds"

# -max_len above the decoder's largest encoded frame (2048-byte payload: 2071 bytes), so that
# overlong input is reached too.
"$build/tests/fuzz/fuzz_link" \
  -max_total_time="$seconds" -max_len=4400 -timeout=10 -rss_limit_mb=2048 \
  -print_final_stats=1 -artifact_prefix="$build/artifacts/" \
  "$build/corpus" "$build/seeds"
