#!/usr/bin/env bash
# Regenerates the README's pictures (docs/images/bunny_*.png, 800x600) from a
# `locus run` of the bundled Stanford bunny. Run it after a change that
# changes what the run produces; it uses the built tool ($LOCUS_BUILD_DIR or
# build/).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
locus="${LOCUS_BUILD_DIR:-$root/build}/bin/locus"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
"$locus" run "$root/data/stanford-bunny.obj" "$work/run" --up y --no-pictures --quiet
images="$root/docs/images"
mkdir -p "$images"
common=(--up y --size 800x600 --quiet)
"$locus" render "$work/run/curvature.pcd" "$images/bunny_curvature.png" --color mean "${common[@]}"
"$locus" render "$work/run/cleaned.pcd" "$images/bunny_lines.png" \
  --lines "$work/run/lines.vtk" "${common[@]}"
"$locus" render "$work/run/curvature.pcd" "$images/bunny_mesh.png" \
  --mesh "$work/run/mesh.ply" --color mean "${common[@]}"
cp "$work/run/report.json" "$images/bunny_report.json"
echo "pictures in $images"
