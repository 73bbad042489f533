#!/usr/bin/env bash
# Scale benchmark (issue 26): each stage and the chain of `locus` at several
# cloud sizes, 1 and 2 threads, beside PCL's command-line peers in the same
# run: seconds, points per second, peak resident memory and bytes per point.
# Peak memory is bench/peak_rss's (build/bench/peak_rss, built with the
# benchmarks): the larger of ru_maxrss and VmRSS sampled every 10 ms. Without
# it, /usr/bin/time %M (ru_maxrss alone), which misses `locus run`'s peak:
# run resets the high-water mark before each stage (peak_rss.cpp).
# The cloud is the reference torus with 0.25 h of noise and 5% uniform
# outliers (locus synth); `--scan FILE` adds a real scan. The whole pipeline's
# row (`locus run` to the mesh) writes no pictures unless `--pictures`.
# Usage: bench/scale.sh [--sizes "20000 200000 1000000"] [--threads "1 2"]
#                       [--scan data/table_scene_lms400.pcd] [--locus PATH]
#                       [--pictures] [--out FILE.md]
# PCL's tools are single-threaded. pcl_normal_estimation stands in for the
# first half of PCL's normal estimation + principal curvatures (there is no
# PCL tool for the second half; bench/curvature_speed has both in process).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
sizes="20000 200000 1000000"
threads="1 2"
scan=""
pictures="--no-pictures"
locus="$root/build/bin/locus"
out=""
while [ $# -gt 0 ]; do
  case "$1" in
    --sizes) sizes="$2"; shift 2 ;;
    --threads) threads="$2"; shift 2 ;;
    --scan) scan="$2"; shift 2 ;;
    --locus) locus="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --pictures) pictures=""; shift ;;
    -h|--help) sed -n '2,17p' "$0"; exit 0 ;;
    *) echo "scale.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done
[ -x "$locus" ] || { echo "scale.sh: $locus not found (build first)" >&2; exit 1; }
peak_rss="$root/build/bench/peak_rss"
if [ ! -x "$peak_rss" ]; then
  command -v /usr/bin/time >/dev/null || { echo "scale.sh: neither $peak_rss nor /usr/bin/time found" >&2; exit 1; }
  echo "scale.sh: $peak_rss not built (-DLOCUS_BUILD_BENCHMARKS=ON): peak memory from /usr/bin/time %M, which misses locus run's peak" >&2
  peak_rss=""
fi
work="$(mktemp -d -t locus-scale.XXXXXX)"
trap 'rm -rf "$work"' EXIT
rows=()
# measure LABEL POINTS THREADS COMMAND...: one table row.
measure() {
  local label="$1" n="$2" t="$3"; shift 3
  local log="$work/time.log"
  local timer=(/usr/bin/time -f "%e %M" -o "$log")
  [ -n "$peak_rss" ] && timer=("$peak_rss" -o "$log" --)
  if ! "${timer[@]}" "$@" >/dev/null 2>"$work/err.log"; then
    rows+=("| $label | $n | $t | failed: $(tail -n 1 "$work/err.log") | | | |")
    return
  fi
  read -r secs kb _ <"$log"
  rows+=("$(awk -v l="$label" -v n="$n" -v t="$t" -v s="$secs" -v k="$kb" 'BEGIN {
    printf "| %s | %d | %s | %.2f | %.0f | %.0f | %.0f |", l, n, t, s, (s > 0 ? n / s : 0), k / 1024, k * 1024 / n }')")
}
# run_all NAME FILE POINTS H: every row for one cloud.
run_all() {
  local name="$1" in="$2" n="$3" h="$4"
  for t in $threads; do
    measure "LOCUS curvature ($name)" "$n" "$t" "$locus" curvature "$in" "$work/k.pcd" --threads "$t" -q
    measure "LOCUS outliers ($name)" "$n" "$t" "$locus" outliers "$in" "$work/o.pcd" --threads "$t" -q
    measure "LOCUS denoise ($name)" "$n" "$t" "$locus" denoise "$in" "$work/d.pcd" --threads "$t" -q
    measure "LOCUS run --until field ($name)" "$n" "$t" "$locus" run "$in" "$work/r" --until field --no-pictures --force --threads "$t" -q
    measure "LOCUS run, whole pipeline ($name)" "$n" "$t" "$locus" run "$in" "$work/r" --force --threads "$t" -q ${pictures:+"$pictures"}
  done
  local r4 r6
  r4=$(awk -v h="$h" 'BEGIN { printf "%.6g", 4 * h }')
  r6=$(awk -v h="$h" 'BEGIN { printf "%.6g", 6 * h }')
  measure "PCL normal estimation k 16 ($name)" "$n" 1 pcl_normal_estimation "$in" "$work/pn.pcd" -k 16
  measure "PCL statistical outlier removal k 16 ($name)" "$n" 1 pcl_outlier_removal "$in" "$work/ps.pcd" -method statistical -mean_k 16 -std_dev_mul 1.0
  measure "PCL MLS r 4 h ($name)" "$n" 1 pcl_mls_smoothing "$in" "$work/pm.pcd" -radius "$r4" -sqr_gauss_param "$(awk -v r="$r4" 'BEGIN { print r * r }')"
  measure "PCL greedy projection r 6 h ($name)" "$n" 1 pcl_gp3_surface "$in" "$work/pg.vtk" -radius "$r6" -mu 2.5
}
for n in $sizes; do
  base=$(( n * 100 / 105 )) # the surface points; 5% outliers on top
  "$locus" synth torus "$work/torus.pcd" --points "$base" --noise 0.25h --outliers 0.05 -q >/dev/null
  total=$("$locus" info "$work/torus.pcd" | awk '/^points:/ { print $2 }')
  h=$("$locus" info "$work/torus.pcd" | awk '/^spacing h:/ { print $3 }')
  run_all torus "$work/torus.pcd" "$total" "$h"
done
if [ -n "$scan" ]; then
  "$locus" normals "$scan" "$work/scan.pcd" -q >/dev/null
  total=$("$locus" info "$work/scan.pcd" | awk '/^points:/ { print $2 }')
  h=$("$locus" info "$work/scan.pcd" | awk '/^spacing h:/ { print $3 }')
  run_all "$(basename "$scan")" "$work/scan.pcd" "$total" "$h"
fi
{
  echo "| stage | points | threads | seconds | points/s | peak MB | bytes/point |"
  echo "|---|---|---|---|---|---|---|"
  printf '%s\n' "${rows[@]}"
} | if [ -n "$out" ]; then tee "$out"; else cat; fi
