#!/usr/bin/env bash
# The Strecha VP development set (issue 23): the Strecha scenes of the training pool at 768 px
# wide with vanishing-point ground truth from their ground-truth cameras, in the York Urban
# layout, so that `deeplsd eval OUT --variants none` prints the VP table on real photographs
# without touching yorkurban-val (held out). See strecha_vps.py for the fit.
#
#   bench/vpdev/make.sh OUT        (POOL = ../shared/data/train by default; about 10 min on 2 cores)
#   build/deeplsd eval OUT --detectors lsd,deeplsd --variants none --device cpu --seed 0
#
# The directions are fitted on the pooled segments of our LSD and of the default deeplsd, so
# that the ground truth favours neither; OUT/lines/{lsd,deeplsd} keep them (pass them to
# `deeplsd eval OUT --lines NAME=DIR` to score the VP stage alone).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
BIN=${BIN:-$here/../../build/deeplsd}
POOL=${POOL:-$here/../../../shared/data/train}
PY=${PY:-/usr/bin/python3}
[ $# -eq 1 ] || { sed -n '2,13p' "$0"; exit 1; }
OUT=$1
[ -d "$POOL/strecha" ] || { echo "bench/vpdev/make.sh: '$POOL/strecha' not found (set POOL)" >&2; exit 2; }
[ ! -e "$OUT/camera.txt" ] || { echo "bench/vpdev/make.sh: $OUT already holds a set" >&2; exit 1; }
"$PY" "$here/strecha_vps.py" resize "$POOL/strecha" "$OUT"
mkdir -p "$OUT/lines/lsd" "$OUT/lines/deeplsd"
"$BIN" lsd --classic "$OUT/images" -o "$OUT/lines/lsd" -q
"$BIN" detect "$OUT/images" -o "$OUT/lines/deeplsd" --device cpu -q
"$PY" "$here/strecha_vps.py" fit "$OUT" "$OUT/lines/lsd" "$OUT/lines/deeplsd"
