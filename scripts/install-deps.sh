#!/usr/bin/env bash
# Installs every Debian package LOCUS needs to build, test and benchmark
# (xvfb: off-screen pictures without a display; pcl-tools: pcl_viewer, which
# a test opens every output of `locus run` in; clang, its sanitizer and
# fuzzer runtimes and libomp: the fuzz targets and ThreadSanitizer builds of
# docs/reliability.md; parallel: GNU parallel, which fans out the jobs of
# `locus tile` in docs/tiles.md and its test).
# Idempotent and quiet unless something fails. Run as root (or with sudo).
set -euo pipefail

PACKAGES=(
  build-essential cmake ninja-build ccache pkg-config git
  libpcl-dev libceres-dev libqhull-dev libflann-dev libeigen3-dev
  libvtk9-dev libopenmpi-dev libboost-dev
  libgtest-dev libgmock-dev libbenchmark-dev libcli11-dev nlohmann-json3-dev
  libdxflib-dev libx11-dev
  xvfb xauth pcl-tools
  clang-format
  clang libclang-rt-14-dev libomp-14-dev
  parallel
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if [ "${#missing[@]}" -eq 0 ]; then
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  SUDO="sudo"
fi
log="$(mktemp -t locus-install-deps.XXXXXX.log)"
export DEBIAN_FRONTEND=noninteractive
if ! { $SUDO apt-get update -qq && \
       $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"; } >"$log" 2>&1; then
  echo "install-deps: apt-get failed installing: ${missing[*]}" >&2
  tail -n 30 "$log" >&2
  exit 1
fi
rm -f "$log"
