#!/usr/bin/env bash
# Builds the tests (not the benchmarks) with AddressSanitizer and
# UndefinedBehaviorSanitizer (GCC, build-asan/) and runs them; any report
# fails (UBSan does not recover, ASan aborts). See docs/reliability.md.
# Usage: scripts/sanitize.sh [--fast]
#   --fast   the CI tier: the I/O, common and reliability tests only (the
#            bad-input matrix and the fuzz corpus replay; not determinism)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${LOCUS_ASAN_BUILD_DIR:-$root/build-asan}"
jobs="${LOCUS_JOBS:-$(nproc)}"
fast=0
[ "${1:-}" = "--fast" ] && fast=1
mkdir -p "$build"
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DLOCUS_SANITIZE=address,undefined -DLOCUS_BUILD_TESTS=ON -DLOCUS_BUILD_APPS=ON \
  -DLOCUS_BUILD_EXAMPLES=OFF -DLOCUS_BUILD_BENCHMARKS=OFF \
  >"$build/configure.log" 2>&1 || { cat "$build/configure.log" >&2; exit 1; }
# Leaks are reported too; PCL's and VTK's own one-time allocations are not
# LOCUS's (test/sanitizers/lsan.supp).
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:strict_string_checks=1}"
export LSAN_OPTIONS="${LSAN_OPTIONS:-suppressions=$root/test/sanitizers/lsan.supp:print_suppressions=0}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
cd "$build"
if [ "$fast" -eq 1 ]; then
  cmake --build . -j "$jobs" --target test_io test_point_types test_reliability
  # The determinism tests run every stage six times: slow under ASan, left
  # to the full run.
  ctest --output-on-failure -j "$jobs" --timeout 1800 -L "io|common|reliability" \
    -E "Determinism"
else
  cmake --build . -j "$jobs"
  ctest --output-on-failure -j "$jobs" --timeout 3600
fi
