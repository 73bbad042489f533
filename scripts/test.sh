#!/usr/bin/env bash
# The README's test command: installs the dependencies, builds LOCUS with its
# tests and runs the whole suite with ctest.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/scripts/install-deps.sh"
bash "$root/scripts/build.sh" -DLOCUS_BUILD_TESTS=ON -DLOCUS_BUILD_APPS=ON
build="${LOCUS_BUILD_DIR:-$root/build}"
cd "$build"
ctest --output-on-failure -j "${LOCUS_JOBS:-$(nproc)}" --timeout 900
