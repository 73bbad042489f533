#!/usr/bin/env bash
# The README's demo command: installs the dependencies, builds the locus tool
# and runs the whole pipeline (`locus run`) on the bundled Stanford bunny and
# on a synthetic noisy torus with outliers (scored against its exact truth),
# writing every output and picture under locus-demo-output/ (or $1).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
out="${1:-$root/locus-demo-output}"
bash "$root/scripts/install-deps.sh"
bash "$root/scripts/build.sh" -DLOCUS_BUILD_APPS=ON >/dev/null
locus="${LOCUS_BUILD_DIR:-$root/build}/bin/locus"
mkdir -p "$out"
say() { printf '\n== %s\n' "$*"; }

say "locus run: the Stanford bunny scan (35,947 points, y up) -> curvature, lines, quad mesh"
"$locus" run "$root/data/stanford-bunny.obj" "$out/bunny" --up y --force

say "locus synth: a torus with exact curvature (20k points, noise 0.25 h, 5% outliers)"
"$locus" synth torus "$out/torus.pcd" --points 20000 --noise 0.25h --outliers 0.05 --quiet

say "locus run: the noisy torus"
"$locus" run "$out/torus.pcd" "$out/torus" --force

say "locus eval: the torus run against the truth (curvature, outliers, denoising, lines, mesh)"
for f in curvature.pcd lines.vtk mesh.ply; do
  "$locus" eval "$out/torus/$f" "$out/torus.pcd" \
    --removed-indices "$out/torus/removed_indices.txt"
done

cat <<MSG

Demo outputs:
  $out/bunny/  and  $out/torus/
    cleaned.pcd        the survivors, denoised, with normals
    curvature.pcd      k1 k2 d1 d2 confidence flags per point (PointCurvature)
    removed_indices.txt  input indices removed (outliers, NaN points)
    lines.vtk          lines of curvature (family 1 / 2)
    mesh.ply mesh.vtk  the quad-dominant mesh
    report.json        every stage: options, counts, seconds, peak memory
Pictures:
  $out/bunny/curvature.png  $out/bunny/lines.png  $out/bunny/mesh.png
  $out/torus/curvature.png  $out/torus/lines.png  $out/torus/mesh.png
Look at them interactively:
  pcl_viewer $out/bunny/curvature.pcd               # number keys: colour by k1, k2, ...
  pcl_viewer $out/bunny/cleaned.pcd $out/bunny/lines.vtk
  pcl_viewer $out/bunny/mesh.vtk
MSG
