#!/usr/bin/env bash
# A Slurm job array over the tiles of `locus tile` (docs/tiles.md): one array
# task per line of tiles.txt, each running one stage on its tile.
#   locus tile scan.las tiles --size 20
#   sbatch --array=1-$(wc -l < tiles/tiles.txt) scripts/slurm_tiles.sh tiles
#   # when every task has finished:
#   locus merge tiles/manifest.json scan_curvature.pcd --product curvature.pcd
# Change COMMAND for another stage (e.g. curvature {} {.}.out.pcd).
#SBATCH --job-name=locus-tiles
#SBATCH --cpus-per-task=2
#SBATCH --mem=8G
#SBATCH --time=01:00:00
#SBATCH --output=locus-tile-%A_%a.log
set -euo pipefail
dir="${1:?usage: sbatch --array=1-N slurm_tiles.sh TILES_DIR}"
task="${SLURM_ARRAY_TASK_ID:?run it as a Slurm job array (sbatch --array=1-N)}"
tile="$(sed -n "${task}p" "$dir/tiles.txt")"
[ -n "$tile" ] || { echo "slurm_tiles.sh: no tile $task in $dir/tiles.txt" >&2; exit 1; }
out="${tile%.pcd}.out"
exec locus run "$tile" "$out" --until field --no-pictures --force \
  --manifest "$dir/manifest.json" --threads "${SLURM_CPUS_PER_TASK:-1}" --quiet
