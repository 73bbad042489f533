#!/usr/bin/env bash
# ThreadSanitizer on LOCUS's OpenMP paths (docs/reliability.md): clang with
# its own OpenMP runtime (libomp) and the Archer tool, build-tsan/. GCC's
# libgomp is not instrumented, and every Debian PCL library links it; so that
# only one OpenMP runtime is ever loaded, a private folder maps libgomp.so.1
# to libomp (which implements GCC's GOMP entry points) for the whole process.
# Runs the determinism tests (every stage at 1, 2 and 5 threads) and the
# thread-identity tests of each stage. Races inside the uninstrumented
# libraries (PCL, FLANN, Ceres) are not seen.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${LOCUS_TSAN_BUILD_DIR:-$root/build-tsan}"
llvm="${LOCUS_LLVM_DIR:-/usr/lib/llvm-14}"
for f in "$llvm/lib/libomp.so.5" "$llvm/lib/libarcher.so"; do
  [ -e "$f" ] || { echo "tsan.sh: $f missing (apt-get install libomp-14-dev)" >&2; exit 1; }
done
mkdir -p "$build/omp"
ln -sf "$llvm/lib/libomp.so.5" "$build/omp/libgomp.so.1"
ln -sf "$llvm/lib/libomp.so.5" "$build/omp/libomp.so.5"
# The environment of every run, the tests' discovery at build time included.
export LD_LIBRARY_PATH="$build/omp${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
export OMP_TOOL_LIBRARIES="$llvm/lib/libarcher.so"
export TSAN_OPTIONS="${TSAN_OPTIONS:-halt_on_error=1:ignore_noninstrumented_modules=1:second_deadlock_stack=1:suppressions=$root/test/sanitizers/tsan.supp}"
CC=clang CXX=clang++ cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DLOCUS_SANITIZE=thread -DLOCUS_BUILD_TESTS=ON -DLOCUS_BUILD_APPS=OFF \
  -DLOCUS_BUILD_EXAMPLES=OFF >"$build/configure.log" 2>&1 || { cat "$build/configure.log" >&2; exit 1; }
cmake --build "$build" -j "${LOCUS_JOBS:-$(nproc)}" --target test_reliability \
  test_robust_curvature_estimation test_irls_outlier_removal
# One runtime only: the process must not load GCC's libgomp.
if ldd "$build/test/test_reliability" | grep -q "/libgomp.so.1 =>.*x86_64-linux-gnu"; then
  echo "tsan.sh: GCC's libgomp would be loaded" >&2; exit 1
fi
cd "$build"
./test/test_reliability --gtest_filter='Stages/Determinism.*'
./test/test_robust_curvature_estimation --gtest_filter='*Thread*'
./test/filters/test_irls_outlier_removal --gtest_filter='*Thread*'
echo "tsan.sh: no race reported"
