#!/usr/bin/env bash
# Fuzzes the SCIP 2.0 decoder for a bounded time: run_fuzz.sh [SECONDS] (default 60).
# Configures its own clang build directory (FUZZ_BUILD_DIR, default build/fuzz), builds
# fuzz_scip_decoder with -fsanitize=fuzzer,address,undefined and runs it from the committed seed
# corpus tests/fuzz/corpus (new inputs go to a temporary directory, the corpus stays as
# committed). Exits non-zero on any crash, leak, timeout or undefined behaviour; the reproducer is
# left in FUZZ_ARTIFACTS (default build/fuzz/artifacts).
set -euo pipefail

seconds="${1:-60}"
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
src="$(cd "$here/../.." && pwd)"
build="${FUZZ_BUILD_DIR:-$src/build/fuzz}"
artifacts="${FUZZ_ARTIFACTS:-$build/artifacts}"

CC=clang CXX=clang++ cmake -S "$src" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DFORKLIFT_BUILD_BENCH=OFF -DFORKLIFT_WERROR=ON >/dev/null
ninja -C "$build" -j2 fuzz_scip_decoder

work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
mkdir -p "$artifacts"
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
"$build/tests/fuzz/fuzz_scip_decoder" -max_total_time="$seconds" -timeout=10 \
  -rss_limit_mb=2048 -max_len=16384 -print_final_stats=1 -artifact_prefix="$artifacts/" \
  "$work" "$here/corpus"
