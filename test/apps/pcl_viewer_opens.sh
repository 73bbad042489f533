#!/usr/bin/env bash
# pcl_viewer opens every cloud, line set and mesh `locus run` writes: it
# loads each file (its "[done ..." line) and keeps running (under Xvfb) until
# the timeout stops it. Usage: pcl_viewer_opens.sh LOCUS WORKDIR
set -euo pipefail
locus="$1"
work="$2"
if ! command -v pcl_viewer >/dev/null || ! command -v xvfb-run >/dev/null; then
  echo "pcl_viewer or xvfb-run missing (scripts/install-deps.sh installs them)"
  exit 77
fi
rm -rf "$work"
mkdir -p "$work"
"$locus" synth torus "$work/torus.pcd" --points 4000 --noise 0.25h -q
"$locus" run "$work/torus.pcd" "$work/run" --no-pictures -q
files=(cleaned.pcd curvature.pcd lines.vtk mesh.vtk)
cd "$work/run"
status=0
timeout 20 xvfb-run -a stdbuf -o0 -e0 pcl_viewer "${files[@]}" >"$work/viewer.log" 2>&1 || status=$?
if [ "$status" -ne 124 ]; then
  echo "pcl_viewer exited with $status before the timeout:"
  cat "$work/viewer.log"
  exit 1
fi
for f in "${files[@]}"; do
  if ! grep -q "Loading $f \[done" "$work/viewer.log"; then
    echo "pcl_viewer did not load $f:"
    cat "$work/viewer.log"
    exit 1
  fi
done
echo "pcl_viewer opened ${files[*]}"
