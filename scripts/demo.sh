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

say "locus curvature: robust curvature of the bunny (oriented normals from above)"
"$locus" curvature "$out/bunny_normals.pcd" "$out/bunny_curvature.pcd" \
  --report "$out/bunny_curvature.json"

say "locus outliers: the torus's outliers removed by the IRLS weight votes"
"$locus" outliers "$out/torus.pcd" "$out/torus_inliers.pcd" \
  --removed-indices "$out/torus_removed.txt" --report "$out/torus_outliers.json"
"$locus" eval "$out/torus_inliers.pcd" "$out/torus.pcd" \
  --removed-indices "$out/torus_removed.txt"

say "locus curvature + eval: curvature of the surviving torus points against the truth"
"$locus" curvature "$out/torus_inliers.pcd" "$out/torus_curvature.pcd" \
  --report "$out/torus_curvature.json"
"$locus" eval "$out/torus_curvature.pcd" "$out/torus.pcd" --report "$out/torus_eval.json"

say "locus denoise: the surviving torus points moved by the normal energy"
"$locus" denoise "$out/torus_inliers.pcd" "$out/torus_denoised.pcd" \
  --report "$out/torus_denoise.json"
"$locus" eval "$out/torus_denoised.pcd" "$out/torus.pcd"

say "locus lines: lines of curvature of the kitten (the default chain first), evenly spaced"
"$locus" lines "$root/data/kitten.xyz" "$out/kitten_lines.vtk" --spacing 6 \
  --report "$out/kitten_lines.json"

printf '\nDemo outputs are in %s\n' "$out"
printf 'Look at them with: pcl_viewer %s/bunny_curvature.pcd (colour by k1, k2, flags)\n' "$out"
printf 'and the lines: pcl_viewer %s/kitten_lines.vtk\n' "$out"
