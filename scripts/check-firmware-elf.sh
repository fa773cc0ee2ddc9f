#!/usr/bin/env bash
# Static checks of the Cortex-M4 firmware images (the m4 preset):
#   1. no dynamic allocation: no heap function (malloc, free, calloc, realloc, _sbrk, newlib's
#      reentrant _malloc_r … and operator new / delete) and no exception throwing (whose objects
#      come from the heap) is linked into any image;
#   2. bounded stack: every function's frame, from the compiler's -fstack-usage reports (.su),
#      is static (no alloca or variable-length array) and at most DOGGY_MAX_STACK_FRAME bytes
#      (default 4096); the largest are listed;
#   3. bounded stack depth: the deepest call chain (-fcallgraph-info=su reports, .ci) fits the
#      stack that mps2_an386.ld reserves, and nothing recurses or calls through a pointer;
#   4. the images' code and RAM sizes (arm-none-eabi-size), for the record.
#
# Usage: scripts/check-firmware-elf.sh [M4_BUILD_DIR]      (default: build/m4)
# Exit status: 0 all checks pass, 1 a check failed, 77 the m4 build is missing (ctest counts 77
# as a skip; with DOGGY_REQUIRE_M4=1 a missing build is a failure, 1).
set -euo pipefail
cd "$(dirname "$0")/.."

build_dir=${1:-build/m4}
max_frame=${DOGGY_MAX_STACK_FRAME:-4096}

missing() {
  echo "check-firmware-elf: $1" >&2
  if [[ ${DOGGY_REQUIRE_M4:-0} == 1 ]]; then exit 1; fi
  echo "check-firmware-elf: skipped (build it with: cmake --preset m4 && cmake --build --preset m4)" >&2
  exit 77
}

for tool in arm-none-eabi-nm arm-none-eabi-size; do
  command -v "$tool" >/dev/null ||
    missing "$tool not found: install the Debian package gcc-arm-none-eabi (scripts/install-deps.sh)"
done
shopt -s nullglob
images=("$build_dir"/firmware/*.elf)
[[ ${#images[@]} -gt 0 ]] || missing "no firmware image in $build_dir/firmware/"

failed=0

# --- 1. no heap, no throwing --------------------------------------------------------------------
# Mangled operator new/delete of every flavour (sized, aligned, nothrow, arrays): _Znw*, _Zna*,
# _Zdl*, _Zda*.
forbidden='^(malloc|free|calloc|realloc|reallocarray|memalign|aligned_alloc|posix_memalign|valloc|pvalloc|'
forbidden+='sbrk|_sbrk|_sbrk_r|_malloc_r|_free_r|_calloc_r|_realloc_r|_memalign_r|'
forbidden+='__cxa_allocate_exception|__cxa_throw|_Zn[wa].*|_Zd[la].*)$'
for elf in "${images[@]}"; do
  found=$(arm-none-eabi-nm "$elf" | awk '{print $NF}' | grep -E "$forbidden" | sort -u || true)
  if [[ -n $found ]]; then
    echo "check-firmware-elf: FAIL $(basename "$elf") links heap or exception functions:" >&2
    sed 's/^/  /' <<<"$found" >&2
    echo "  (arm-none-eabi-nm -C $elf; the link map beside it says which object pulled them in)" >&2
    failed=1
  else
    echo "check-firmware-elf: ok   $(basename "$elf"): no heap or exception functions"
  fi
done

# --- 2. stack frames ----------------------------------------------------------------------------
# A .su line: "file:line:column:function<TAB>bytes<TAB>static|dynamic|dynamic,bounded".
su_files=()
while IFS= read -r -d '' f; do su_files+=("$f"); done < <(find "$build_dir" -name '*.su' -print0)
[[ ${#su_files[@]} -gt 0 ]] || missing "no stack-usage reports (.su) under $build_dir (built without -fstack-usage?)"
# The function is what follows the first ":line:column:".
frames=$(cat "${su_files[@]}" | awk -F'\t' 'NF >= 3 && match($1, /:[0-9]+:[0-9]+:/) {
  printf "%d\t%s\t%s\n", $2, $3, substr($1, RSTART + RLENGTH) }' | sort -rn)
functions=$(wc -l <<<"$frames")
largest=$(head -n 1 <<<"$frames" | cut -f1)
echo "check-firmware-elf: stack frames of $functions functions (${#su_files[@]} objects); the largest:"
head -n 5 <<<"$frames" | awk -F'\t' '{ printf "  %6d bytes  %-16s %s\n", $1, $2, $3 }'
unbounded=$(awk -F'\t' '$2 == "dynamic"' <<<"$frames")
if [[ -n $unbounded ]]; then
  echo "check-firmware-elf: FAIL frames of unbounded size (alloca, variable-length arrays):" >&2
  sed 's/^/  /' <<<"$unbounded" >&2
  failed=1
fi
if (( largest > max_frame )); then
  echo "check-firmware-elf: FAIL frames above the bound of $max_frame bytes:" >&2
  awk -F'\t' -v max="$max_frame" '$1 > max { printf "  %6d bytes  %s\n", $1, $3 }' <<<"$frames" >&2
  failed=1
else
  echo "check-firmware-elf: ok   largest frame $largest bytes <= $max_frame"
fi

# --- 3. the deepest call chain -------------------------------------------------------------------
# The call graph with frame sizes (-fcallgraph-info=su: one .ci per object) from main and from
# the static constructors (which run before main on the same stack), searched for its deepest
# chain; it must fit the stack the linker script reserves (.stack) with an allowance for what the
# graph does not show: the library leaves (newlib's memcpy and memset push a few registers), the
# assembly leaves (the calibration loop: no stack; the Kalman filter's rank-1 update,
# firmware/core/src/cortex_m4/kalman_rank1_update.S: 64 bytes, VPUSH of s16-s31) and one exception
# entry with the FPU context (104 bytes).
# Recursion or a call through a pointer would make the depth unknowable: both fail the check.
allowance=256
read -r -d '' callgraph_awk <<'AWK' || true
function title_of(line) {
  if (!match(line, /title: "[^"]*"/)) return ""
  return substr(line, RSTART + 8, RLENGTH - 9)
}
function depth(t,   n, i, c, d, best, bestc, cs, alias) {
  if (t in memo) return memo[t]
  # GCC emits a constructor or destructor once (C2/D2, the base-object version) and makes the
  # complete-object symbol (C1/D1) an alias of it.
  if (!(t in size) && !(t in adj)) {
    alias = t
    if (sub(/C1E/, "C2E", alias) || sub(/D1E/, "D2E", alias)) {
      if (alias in size) { memo[t] = depth(alias); worst_next[t] = alias; size[t] = 0; return memo[t] }
    }
  }
  if (t in onstack) { recursive[t] = 1; return 0 }
  onstack[t] = 1
  best = 0; bestc = ""
  n = split(adj[t], cs, " ")
  for (i = 1; i <= n; ++i) {
    c = cs[i]
    if (c == "__indirect_call") { indirect[t] = 1; continue }
    d = depth(c)
    if (d > best) { best = d; bestc = c }
  }
  delete onstack[t]
  if (!(t in size)) unknown[t] = 1
  memo[t] = size[t] + best
  worst_next[t] = bestc
  return memo[t]
}
/^node:/ {
  t = title_of($0)
  if (match($0, /\\n[0-9]+ bytes \(/)) {
    b = substr($0, RSTART + 2, RLENGTH - 2) + 0
    if (!(t in size) || b > size[t]) size[t] = b
    if (index($0, "bytes (dynamic") && !index($0, "bounded")) dynamic[t] = 1
  }
  if (match($0, /label: "[^\\"]*/)) label[t] = substr($0, RSTART + 8, RLENGTH - 8)
}
/^edge:/ {
  if (!match($0, /sourcename: "[^"]*"/)) next
  s = substr($0, RSTART + 13, RLENGTH - 14)
  if (!match($0, /targetname: "[^"]*"/)) next
  d = substr($0, RSTART + 13, RLENGTH - 14)
  if ((s SUBSEP d) in edge) next
  edge[s SUBSEP d] = 1
  adj[s] = adj[s] " " d
}
END {
  worst = 0
  for (t in size) if (t == "main" || t ~ /^_GLOBAL__sub_I_/) { d = depth(t); if (d > worst) { worst = d; entry = t } }
  printf "%d\n", worst
  for (t = entry; t != ""; t = worst_next[t]) printf "  %6d  %s\n", size[t], (t in label ? label[t] : t)
  for (t in recursive) printf "recursion %s\n", (t in label ? label[t] : t)
  for (t in indirect) printf "indirect %s\n", (t in label ? label[t] : t)
  for (t in unknown) if (t in memo) printf "unknown %s\n", t
}
AWK
image_names=()
for elf in "${images[@]}"; do image_names+=("$(basename "$elf" .elf)"); done
for elf in "${images[@]}"; do
  name=$(basename "$elf" .elf)
  # This image's objects: the libraries' and its own, not the other images' (each has a main).
  exclude=()
  for other in "${image_names[@]}"; do
    [[ $other == "$name" ]] || exclude+=(-not -path "*/CMakeFiles/$other.dir/*")
  done
  ci_files=()
  while IFS= read -r -d '' f; do ci_files+=("$f"); done < <(find "$build_dir/firmware" -name '*.ci' "${exclude[@]}" -print0)
  [[ ${#ci_files[@]} -gt 0 ]] || missing "no call-graph reports (.ci) under $build_dir/firmware (built without -fcallgraph-info=su?)"
  report=$(awk "$callgraph_awk" "${ci_files[@]}")
  depth=$(head -n 1 <<<"$report")
  stack=$(arm-none-eabi-size -A "$elf" | awk '$1 == ".stack" { print $2 }')
  echo "check-firmware-elf: $name: deepest call chain $depth bytes (+ $allowance allowance) of a ${stack:-0}-byte stack:"
  grep -E '^ ' <<<"$report" || true
  grep -E '^unknown ' <<<"$report" | sed 's/^unknown /  not in the graph (library or assembly): /' || true
  if grep -qE '^(recursion|indirect) ' <<<"$report"; then
    echo "check-firmware-elf: FAIL $name: the stack depth is unbounded or unknown:" >&2
    grep -E '^(recursion|indirect) ' <<<"$report" | sed 's/^/  /' >&2
    failed=1
  elif [[ -z ${stack:-} ]] || (( depth + allowance > stack )); then
    echo "check-firmware-elf: FAIL $name: the deepest chain does not fit the stack (DOGGY_STACK_SIZE in mps2_an386.ld)" >&2
    failed=1
  else
    echo "check-firmware-elf: ok   $name: $((depth + allowance)) <= $stack bytes"
  fi
done

# --- 4. sizes -----------------------------------------------------------------------------------
# Code memory: what the image loads (vectors, code, constants, the initial values of .data);
# RAM: .data, .bss, the no-init section and the reserved stack.
for elf in "${images[@]}"; do
  arm-none-eabi-size -A "$elf" | awk -v name="$(basename "$elf")" '
    $1 == ".vectors" || $1 == ".text" || $1 == ".ARM.exidx" || $1 == ".init_array" { code += $2 }
    $1 == ".data" { code += $2; ram += $2 }
    $1 == ".bss" || $1 == ".noinit" { ram += $2; static_ram += $2 }
    $1 == ".data" { static_ram += $2 }
    $1 == ".stack" { stack = $2; ram += $2 }
    END { printf "check-firmware-elf: size %s: code %d bytes, RAM %d bytes (%d static data + %d stack)\n",
                 name, code, ram, static_ram, stack }'
done

if (( failed )); then exit 1; fi
echo "check-firmware-elf: all checks passed"
