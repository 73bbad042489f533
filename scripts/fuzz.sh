#!/usr/bin/env bash
# Builds the libFuzzer targets (clang, ASan + UBSan, build-fuzz/) and runs
# each one: first the committed corpus (test/fuzz/corpus/<target>/) once,
# then SECONDS of fuzzing from it with a fixed seed. New inputs go to a scratch
# folder (the committed corpus is not changed); a finding is written to
# build-fuzz/findings/ and fails the script. See docs/reliability.md.
# Usage: scripts/fuzz.sh [--seconds N] [--seed S] [--open-ended] [TARGET...]
#   --open-ended   no time limit per target (Ctrl-C to stop; slow-checks.sh)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${LOCUS_FUZZ_BUILD_DIR:-$root/build-fuzz}"
seconds=30
seed=1
targets=()
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) seconds="$2"; shift 2 ;;
    --seed) seed="$2"; shift 2 ;;
    --open-ended) seconds=0; shift ;;
    -h|--help) sed -n '2,9p' "$0"; exit 0 ;;
    *) targets+=("$1"); shift ;;
  esac
done
if [ "${#targets[@]}" -eq 0 ]; then
  targets=(fuzz_read_pcd fuzz_read_ply fuzz_read_xyz fuzz_read_obj fuzz_read_off
           fuzz_read_las fuzz_read_vtk fuzz_stage_chain)
fi
for tool in clang clang++; do
  command -v "$tool" >/dev/null || { echo "fuzz.sh: $tool not found (scripts/install-deps.sh installs it)" >&2; exit 1; }
done
mkdir -p "$build"
CC=clang CXX=clang++ cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DLOCUS_BUILD_FUZZERS=ON -DLOCUS_BUILD_TESTS=OFF -DLOCUS_BUILD_APPS=OFF \
  -DLOCUS_BUILD_EXAMPLES=OFF >"$build/configure.log" 2>&1 || { cat "$build/configure.log" >&2; exit 1; }
cmake --build "$build" --target fuzz_targets -j "${LOCUS_JOBS:-$(nproc)}"
findings="$build/findings"
mkdir -p "$findings"
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:allocator_may_return_null=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
status=0
printf '%-18s %8s %12s %10s %s\n' target seconds executions exec/s result
for t in "${targets[@]}"; do
  exe="$build/test/fuzz/$t"
  seeds="$root/test/fuzz/corpus/$t"
  work="$build/corpus/$t"
  mkdir -p "$work"
  log="$build/$t.log"
  # 1. The committed corpus, each input once.
  if ! "$exe" -runs=0 -rss_limit_mb=2048 -timeout=20 "$seeds" >"$log.replay" 2>&1; then
    echo "$t: the committed corpus fails (see $log.replay)" >&2
    tail -n 30 "$log.replay" >&2
    status=1
    continue
  fi
  # 2. Fuzzing from it, fixed seed.
  limit=()
  [ "$seconds" -gt 0 ] && limit=(-max_total_time="$seconds")
  result=ok
  if ! "$exe" -seed="$seed" "${limit[@]}" -max_len=4096 -timeout=20 -rss_limit_mb=2048 \
      -print_final_stats=1 -artifact_prefix="$findings/$t-" "$work" "$seeds" >"$log" 2>&1; then
    result="FINDING (see $log and $findings)"
    status=1
  fi
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  secs=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
  printf '%-18s %8s %12s %10s %s\n' "$t" "$seconds" "${runs:-?}" "${secs:-?}" "$result"
  [ "$result" = ok ] || grep -E "ERROR|runtime error|violated|SUMMARY" "$log" | head -n 5 >&2
done
exit $status
