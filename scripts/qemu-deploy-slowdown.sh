#!/usr/bin/env bash
# How much slower than real time the free-running image must run in QEMU for `doggy deploy` to
# play every step (docs/firmware.md, "Deploy to QEMU"): for each slowdown, builds
# doggy_fw_free_running with that DOGGY_SAMPLE_CLOCK_SLOWDOWN (in build/m4-slowdown-N), exports a
# 100-step policy, runs the image with its UART on a pseudo-terminal and deploys the policy to it,
# then prints what the device played.
#
# Usage: scripts/qemu-deploy-slowdown.sh [SLOWDOWN ...]      (default: 1 3 5 10 20)
# Needs the release build (build/release/bin/doggy) and qemu-system-arm.
set -euo pipefail
cd "$(dirname "$0")/.."
doggy=build/release/bin/doggy
[[ -x $doggy ]] || { echo "qemu-deploy-slowdown: build the release preset first" >&2; exit 2; }
work=$(mktemp -d)
trap 'kill "${qemu_pid:-0}" 2>/dev/null || true; rm -rf "$work"' EXIT
sed 's/^horizon_s: 1.0 /horizon_s: 0.4 /' problems/batting.yaml > "$work/short.yaml"
"$doggy" export --config "$work/short.yaml" --t-d 0.3 --out "$work/export" > /dev/null 2>&1

printf '%-9s %-8s %-9s %-9s %-6s %-6s\n' slowdown status schedule fallback stale wall_s
for n in ${@:-1 3 5 10 20}; do
  {
    build=build/m4-slowdown-$n
    cmake --preset m4 -B "$build" -DDOGGY_SAMPLE_CLOCK_SLOWDOWN="$n" > /dev/null
    cmake --build "$build" --target doggy_fw_free_running > /dev/null
    qemu-system-arm -machine mps2-an386 -nodefaults -display none -monitor none \
      -chardev pty,id=link -serial chardev:link -kernel "$build/firmware/doggy_fw_free_running.elf" \
      > "$work/qemu.out" 2>&1 &
    qemu_pid=$!
    for _ in $(seq 50); do grep -q /dev/pts "$work/qemu.out" && break; sleep 0.1; done
    device=$(grep -o '/dev/pts/[0-9]*' "$work/qemu.out" | head -1)
    start=$(date +%s.%N)
    "$doggy" deploy --port "$device" --policy "$work/export/policy.frames" --out "$work/deploy-$n" > /dev/null 2>&1 || true
    end=$(date +%s.%N)
    kill "$qemu_pid"; wait "$qemu_pid" 2>/dev/null || true
    python3 - "$work/deploy-$n/summary.json" "$n" "$start" "$end" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
print(f"{sys.argv[2]:<9} {s['status']:<8} {s['samples_in_schedule']:<9} {s['samples_in_fallback']:<9} "
      f"{s['counters']['gain_steps_stale']:<6} {float(sys.argv[4]) - float(sys.argv[3]):.1f}")
PY
  }
done
