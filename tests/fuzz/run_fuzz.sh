#!/usr/bin/env bash
# Fuzzes every parser at the daemon's edges for a bounded time each:
#   run_fuzz.sh [SECONDS_PER_TARGET] [TARGET...]     (default 60 s, every target)
# Configures its own clang build directory (FUZZ_BUILD_DIR, default build/fuzz) with the libraries
# instrumented too (-fsanitize=fuzzer-no-link,address,undefined), builds the targets, and runs
# each from its hand-made seeds (tests/fuzz/seeds/TARGET, never changed) and what earlier runs
# found (tests/fuzz/corpus/TARGET). After a run the corpus is rebuilt as the smallest set of
# inputs that, with the seeds, reaches every edge reached so far (commit it: it grows with what
# the runs find). Exits
# non-zero when a target is missing or on any crash, leak, timeout or undefined behaviour; the
# reproducer is left in FUZZ_ARTIFACTS (default build/fuzz/artifacts).
set -euo pipefail

seconds="${1:-60}"
shift || true
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
src="$(cd "$here/../.." && pwd)"
build="${FUZZ_BUILD_DIR:-$src/build/fuzz}"
artifacts="${FUZZ_ARTIFACTS:-$build/artifacts}"
all_targets=(fuzz_scip_decoder fuzz_vehicle_codec fuzz_candump fuzz_mast_registers fuzz_scan_line
             fuzz_config fuzz_scenario fuzz_command_request)
targets=("${@:-${all_targets[@]}}")

CC=clang CXX=clang++ cmake -S "$src" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DFORKLIFT_BUILD_BENCH=OFF -DFORKLIFT_WERROR=ON \
  -DFORKLIFT_SANITIZE=fuzzer-no-link,address,undefined >/dev/null
ninja -C "$build" -j"$(nproc)" "${targets[@]}"

mkdir -p "$artifacts"
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
# One target: fuzz, then rebuild its corpus. Targets run side by side, one per core; the output
# of each goes to its own log, printed when it ends.
fuzz_one() {
  local target=$1 binary seeds corpus work fresh status before
  binary="$build/tests/fuzz/$target"
  seeds="$here/seeds/$target"
  corpus="$here/corpus/$target"
  if [[ ! -x $binary ]]; then
    echo "run_fuzz.sh: $target was not built ($binary)" >&2
    return 1
  fi
  if [[ ! -d $seeds ]] || [[ -z "$(ls -A "$seeds")" ]]; then
    echo "run_fuzz.sh: $target has no seeds ($seeds)" >&2
    return 1
  fi
  mkdir -p "$corpus"
  work="$(mktemp -d)"
  echo "== $target: ${seconds} s from $(ls "$seeds" | wc -l) seeds and $(ls "$corpus" | wc -l) found inputs"
  status=0
  "$binary" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -max_len=16384 \
    -print_final_stats=1 -artifact_prefix="$artifacts/$target-" "$work" "$corpus" "$seeds" || status=$?
  if [[ $status -ne 0 ]]; then
    rm -rf "$work"
    echo "run_fuzz.sh: $target found a failure (exit $status); reproducer in $artifacts" >&2
    return "$status"
  fi
  # The new corpus: beyond the seeds, the fewest inputs that reach every edge (edges only, not
  # hit counts: those would keep thousands of near-copies).
  fresh="$(mktemp -d)"
  cp "$seeds"/* "$fresh"/
  before=$(ls "$corpus" | wc -l)
  "$binary" -merge=1 -use_counters=0 -use_value_profile=0 -max_len=16384 "$fresh" "$corpus" "$work" \
    >/dev/null 2>&1
  (cd "$seeds" && ls) | while read -r seed; do rm -f "$fresh/$seed"; done
  find "$corpus" -mindepth 1 -maxdepth 1 -type f ! -name .keep -delete
  find "$fresh" -mindepth 1 -maxdepth 1 -type f -exec mv {} "$corpus"/ \;
  echo "== $target: found inputs $before -> $(ls "$corpus" | wc -l)"
  rm -rf "$work" "$fresh"
}

logs="$(mktemp -d)"
trap 'rm -rf "$logs"' EXIT
for target in "${targets[@]}"; do
  while (( $(jobs -rp | wc -l) >= $(nproc) )); do wait -n || true; done
  ( status=0; fuzz_one "$target" > "$logs/$target.log" 2>&1 || status=$?; echo "$status" > "$logs/$target.rc" ) &
done
wait
failed=0
for target in "${targets[@]}"; do
  grep -E "^== |^run_fuzz|SUMMARY|stat::number_of_executed_units" "$logs/$target.log" || true
  if [[ "$(cat "$logs/$target.rc" 2>/dev/null)" != 0 ]]; then
    failed=1
    echo "run_fuzz.sh: $target failed; the end of its log:" >&2
    tail -40 "$logs/$target.log" >&2
  fi
done
exit "$failed"
