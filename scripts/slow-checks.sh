#!/usr/bin/env bash
# The checks too long for .ci/run (docs/reliability.md), run before resolving
# an issue that touches their code:
#   1. every test under AddressSanitizer + UndefinedBehaviorSanitizer
#      (scripts/sanitize.sh; .ci/run builds only the I/O and reliability tests)
#   2. ThreadSanitizer with Archer on the OpenMP paths (scripts/tsan.sh)
#   3. each fuzz target for FUZZ_SECONDS (default 600; .ci/run gives 30), from
#      the committed corpus; FUZZ_SECONDS=0 runs until stopped
# Usage: scripts/slow-checks.sh [sanitize] [tsan] [fuzz]   (default: all three)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
steps=("$@")
[ "${#steps[@]}" -eq 0 ] && steps=(sanitize tsan fuzz)
for s in "${steps[@]}"; do
  start=$(date +%s)
  case "$s" in
    sanitize) bash "$root/scripts/sanitize.sh" ;;
    tsan) bash "$root/scripts/tsan.sh" ;;
    fuzz)
      secs="${FUZZ_SECONDS:-600}"
      if [ "$secs" -eq 0 ]; then bash "$root/scripts/fuzz.sh" --open-ended
      else bash "$root/scripts/fuzz.sh" --seconds "$secs"; fi ;;
    *) echo "slow-checks.sh: unknown step '$s' (sanitize, tsan, fuzz)" >&2; exit 2 ;;
  esac
  echo "slow-checks.sh: $s passed in $(( $(date +%s) - start )) s"
done
