#!/usr/bin/env bash
# The development benchmark (issue 23): `deeplsd eval`'s synthetic-pair tables (Orth/Struct Rep
# and LE, clean and dark + noise) for our LSD and DeepLSD on the fixed development split
# bench/dev/split.txt of the training pool, which `deeplsd train --exclude bench/dev/split.txt`
# keeps out of training. Select checkpoints and pipeline settings here, not on yorkurban-val.
#
#   bench/dev/run.sh OUT [EVAL_ARGS...]
#   e.g. SEEDS="0 1 2" EVERY=2 bench/dev/run.sh /tmp/dev --detectors lsd,deeplsd --weights m.dlsd
#
# OUT/list.txt holds the images used (absolute paths; every EVERY-th of the split, default all),
# OUT/seed<S>/eval.md the tables of seed S. EVAL_ARGS replace the default detectors
# (--detectors lsd,deeplsd) and add to the defaults --variants clean,dark-noisy --hest none
# --device cpu. POOL (default ../shared/data/train) is the training pool root.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
BIN=${BIN:-$here/../../build/deeplsd}
POOL=${POOL:-$here/../../../shared/data/train}
SEEDS=${SEEDS:-0}
EVERY=${EVERY:-1}
[ $# -ge 1 ] || { sed -n '2,14p' "$0"; exit 1; }
OUT=$1
shift
[ -d "$POOL" ] || { echo "bench/dev/run.sh: training pool '$POOL' not found (set POOL)" >&2; exit 2; }
POOL=$(cd "$POOL" && pwd)
ARGS=("$@")
printf '%s\n' "${ARGS[@]}" | grep -q -- '^--detectors' || ARGS=(--detectors lsd,deeplsd "${ARGS[@]}")
mkdir -p "$OUT"
grep -v '^#' "$here/split.txt" | grep -v '^$' | awk -v k="$EVERY" '(NR - 1) % k == 0' |
  sed "s|^|$POOL/|" >"$OUT/dev.txt"
n=$(wc -l <"$OUT/dev.txt")
echo "bench/dev/run.sh: $n development images, seeds $SEEDS" >&2
for s in $SEEDS; do
  "$BIN" eval "$OUT/dev.txt" --variants clean,dark-noisy --hest none --device cpu --seed "$s" \
    -o "$OUT/seed$s" --overwrite -q "${ARGS[@]}"
done
