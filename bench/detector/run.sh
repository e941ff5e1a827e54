#!/usr/bin/env bash
# The CPU stages of `deeplsd detect` (everything after the network; default fits, no --refine)
# on one thread, per image: this build against a baseline binary in the same run, then
# bench_cpu_stages (median of repeated lines() calls, and the full-size planes allocated).
#
#   BASE=/work/main/build/deeplsd bench/detector/run.sh [IMAGES...]
# Default images: the first 5 of ../shared/data/yorkurban-val (640x480).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
BIN=${BIN:-$here/../../build/deeplsd}
BENCH=${BENCH:-$(dirname "$BIN")/bench_cpu_stages}
REPS=${REPS:-9}
if [ $# -gt 0 ]; then IMGS=("$@"); else
  mapfile -t IMGS < <(ls "$here"/../../../shared/data/yorkurban-val/images/*.jpg | head -5)
fi
# CPU stages of one `detect --timings` run: gradient + lsd + filter (= "lines") + df-fit + grad-fit.
cpu_ms() {  # bin image
  "$1" detect "$2" -o "$T/o.json" --device cpu --threads 1 --timings --overwrite -q 2>&1 |
    awk '{ for (i = 1; i < NF; ++i) { if ($i == "lines" || $i == "df-fit" || $i == "grad-fit") s += $(i + 1);
                                       if ($i == "gradient") g = $(i + 1); if ($i == "lsd") l = $(i + 1) } }
         END { printf "%.1f %.1f %.1f\n", s, g, l }'
}
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
echo "# $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(date -u '+%F %H:%M') UTC, load $(cut -d' ' -f1 /proc/loadavg)"
if [ -n "${BASE:-}" ]; then
  printf '%-16s %10s %10s %8s %10s %10s %8s %7s\n' image base_cpu base_grad base_lsd new_cpu new_grad new_lsd ratio
  for img in "${IMGS[@]}"; do
    read -r bc bg bl < <(cpu_ms "$BASE" "$img")
    read -r nc ng nl < <(cpu_ms "$BIN" "$img")
    printf '%-16s %10s %10s %8s %10s %10s %8s %7s\n' "$(basename "$img")" "$bc" "$bg" "$bl" "$nc" "$ng" "$nl" \
      "$(awk -v a="$nc" -v b="$bc" 'BEGIN { printf "%.2fx", a / b }')"
  done
fi
"$BENCH" --reps "$REPS" "${IMGS[@]}"
