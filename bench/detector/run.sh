#!/usr/bin/env bash
# The CPU stages of detection (everything after the network; default fits, no --refine) on one
# thread per 640x480 York Urban image, and the full-size planes they allocate: bench_cpu_stages
# of this build and, with BASE_BENCH, of a baseline build (the same source builds against the
# old detector, e.g. a checkout of main), run in the same command, alternately.
#
#   BASE_BENCH=/path/to/main/build/bench_cpu_stages bench/detector/run.sh [IMAGES...]
# Default images: the first 5 of ../shared/data/yorkurban-val. REPS (default 9) lines() calls
# per image, median.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
BENCH=${BENCH:-$here/../../build/bench_cpu_stages}
REPS=${REPS:-9}
if [ $# -gt 0 ]; then IMGS=("$@"); else
  mapfile -t IMGS < <(ls "$here"/../../../shared/data/yorkurban-val/images/*.jpg | head -5)
fi
echo "# $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(date -u '+%F %H:%M') UTC, load $(cut -d' ' -f1 /proc/loadavg)"
for round in 1 2; do
  if [ -n "${BASE_BENCH:-}" ]; then
    echo "## base (round $round): $BASE_BENCH"
    "$BASE_BENCH" --reps "$REPS" "${IMGS[@]}"
  fi
  echo "## new (round $round): $BENCH"
  "$BENCH" --reps "$REPS" "${IMGS[@]}"
  [ -n "${BASE_BENCH:-}" ] || break
done
