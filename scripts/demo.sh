#!/usr/bin/env bash
# The README's demo command: installs the dependencies, builds the locus tool
# and runs the stages that exist on bundled data, writing every product to
# locus-demo-output/ (or $1).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
out="${1:-$root/locus-demo-output}"
bash "$root/scripts/install-deps.sh"
bash "$root/scripts/build.sh" -DLOCUS_BUILD_APPS=ON >/dev/null
locus="${LOCUS_BUILD_DIR:-$root/build}/bin/locus"
mkdir -p "$out"
say() { printf '\n== %s\n' "$*"; }

say "locus info: the bundled Stanford bunny (mesh vertices as a scan)"
"$locus" info "$root/data/stanford-bunny.obj" --report "$out/bunny_info.json"

say "locus normals: oriented PCA normals for the bunny"
"$locus" normals "$root/data/stanford-bunny.obj" "$out/bunny_normals.pcd" \
  --report "$out/bunny_normals.json"

say "locus synth: the reference torus (20k points, noise 0.25 h, 5% outliers)"
"$locus" synth torus "$out/torus.pcd" --points 20000 --noise 0.25h --outliers 0.05 \
  --report "$out/torus_synth.json"

say "locus eval: the noisy torus scored against its own ground truth"
"$locus" eval "$out/torus.pcd" "$out/torus.pcd" --report "$out/torus_eval.json"

printf '\nDemo outputs are in %s\n' "$out"
printf 'Look at them with: pcl_viewer %s/bunny_normals.pcd -normals 1 0.002\n' "$out"
