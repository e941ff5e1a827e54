#!/usr/bin/env bash
# Whole-process cost of `deeplsd detect` as a user meets it (issue 19): one image per process at
# several sizes, wall / user / system time, page faults and peak RSS (/usr/bin/time), and the warm
# per-image time measured as the marginal cost of more copies of the same image in one batch.
# With BASE=<another deeplsd binary>, the same runs with it, interleaved, and the ratios.
# COPIES=0 skips the batches (sizes whose batches take too long, e.g. 4000x3000).
#
#   bench/process/run.sh [SRC_IMAGE] [SIZES] [DETECT_ARGS...]
#   e.g. BASE=/old/build/deeplsd bench/process/run.sh assets/building.jpg "16x16 640x480 2048x1536" --device cpu
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
BIN=${BIN:-$here/../../build/deeplsd}
MAKE=${MAKE_PHOTO:-$(dirname "$BIN")/bench_make_photo}
SRC=${1:-$here/../../assets/building.jpg}
SIZES=${2:-16x16 640x480 1280x960 2048x1536 4000x3000}
shift $(( $# > 2 ? 2 : $# )) || true
ARGS=("$@")
[ ${#ARGS[@]} -gt 0 ] || ARGS=(--device cpu)
COPIES=${COPIES:-3}
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT

# One process: "wall user sys peak_kb minor_faults major_faults"; with REPEAT=N, each field is
# the median of N runs (the machine's noise: one run can be 30 % off).
REPEAT=${REPEAT:-1}
measure() {  # bin out args...
  local bin=$1 out=$2 r
  shift 2
  : >"$T/times"
  for r in $(seq "$REPEAT"); do
    rm -rf "$out"
    /usr/bin/time -f '%e %U %S %M %R %F' -o "$T/time" "$bin" detect "$@" -o "$out" -q >/dev/null 2>"$T/err" ||
      { cat "$T/err" >&2; exit 1; }
    cat "$T/time" >>"$T/times"
  done
  local f out_line=""
  for f in 1 2 3 4 5 6; do
    out_line+="$(cut -d' ' -f$f "$T/times" | sort -g | awk '{ v[NR] = $1 } END { print v[int((NR + 1) / 2)] }') "
  done
  echo "$out_line"
}

echo "# deeplsd detect, whole process; $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(nproc) threads, $(date -u '+%F %H:%M') UTC"
echo "# args: ${ARGS[*]}; warm = (batch of $((COPIES + 1)) - batch of 1) / $COPIES; medians of $REPEAT run(s)"
echo "# x_warm = wall / warm (issue 19: one image per process within start-up + 1.3x warm); batch_MB /"
echo "# batch_flt: peak memory and minor faults of the whole batch process (in-process reuse)"
printf '%-10s %-5s %8s %8s %8s %9s %10s %9s %7s %8s %9s %9s\n' size bin wall_s user_s sys_s peak_MB minflt warm_s x_warm batch_MB batch_flt vs_base
for size in $SIZES; do
  w=${size%x*} h=${size#*x}
  img=$T/p$size.jpg
  "$MAKE" "$SRC" "$w" "$h" "$img"
  mkdir -p "$T/batch$size"
  for i in $(seq 0 "$COPIES"); do cp "$img" "$T/batch$size/c$i.jpg"; done
  declare -A wall=()
  for b in ${BASE:+base} new; do
    bin=$BIN
    [ "$b" = base ] && bin=$BASE
    read -r wl us sy kb mf _ < <(measure "$bin" "$T/o.json" "$img" "${ARGS[@]}")
    # Warm: the batch of COPIES+1 minus the batch of one (same process start-up and model load).
    warm=0 bkb=0 bmf=-
    if [ "$COPIES" -gt 0 ]; then
      mkdir -p "$T/one$size" && cp "$img" "$T/one$size/c0.jpg"
      read -r w1 _ < <(measure "$bin" "$T/ob1" "$T/one$size" "${ARGS[@]}")
      read -r wn _ _ bkb bmf _ < <(measure "$bin" "$T/obn" "$T/batch$size" "${ARGS[@]}")
      warm=$(awk -v a="$wn" -v b="$w1" -v c="$COPIES" 'BEGIN { printf "%.3f", (a - b) / c }')
    fi
    wall[$b]=$wl
    ratio=""
    [ "$b" = new ] && [ -n "${BASE:-}" ] && ratio=$(awk -v n="$wl" -v o="${wall[base]}" 'BEGIN { printf "%.2fx", n / o }')
    xw=$(awk -v a="$wl" -v b="$warm" 'BEGIN { if (b > 0) printf "%.2f", a / b; else print "-" }')
    printf '%-10s %-5s %8s %8s %8s %9d %10s %9s %7s %8d %9s %9s\n' "$size" "$b" "$wl" "$us" "$sy" $((kb / 1024)) "$mf" "$warm" \
      "$xw" $((bkb / 1024)) "$bmf" "$ratio"
  done
done
