#!/usr/bin/env bash
# deeplsd detect: documented exit codes and messages for bad input, and a working batch that
# survives a corrupt file (issue 7). Usage: detect_cli_test.sh DEEPLSD SOURCE_DIR
set -u
BIN=$1
SRC=$2
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
fail=0
expect() {  # expect CODE NEEDLE -- command...
  local code=$1 needle=$2
  shift 3
  local out rc
  out=$("$@" 2>&1)
  rc=$?
  if [ "$rc" != "$code" ] || ! grep -qF -- "$needle" <<<"$out"; then
    echo "FAIL: '$*' gave $rc (want $code), output: $out"
    fail=1
  else
    echo "ok: exit $rc: $needle"
  fi
}
IMG=$SRC/assets/building.jpg
printf 'P5\n4 4\n255\n0123456789abcdef' > "$T/tiny.pgm"
printf 'not an image' > "$T/corrupt.jpg"
mkdir -p "$T/empty" "$T/batch"
cp "$IMG" "$T/batch/good.jpg"
cp "$T/corrupt.jpg" "$T/batch/bad.jpg"
printf 'junk' > "$T/bad.dlsd"
expect 2 "input not found" -- "$BIN" detect "$T/missing.jpg" -o "$T/a.json"
expect 2 "cannot decode image" -- "$BIN" detect "$T/corrupt.jpg" -o "$T/a.json"
expect 2 "smaller than the network's 8x8 minimum" -- "$BIN" detect "$T/tiny.pgm" -o "$T/a.json"
expect 2 "no images found" -- "$BIN" detect "$T/empty" -o "$T/out"
expect 2 "wrong magic" -- "$BIN" detect "$IMG" -o "$T/a.json" --weights "$T/bad.dlsd"
expect 1 "grad_thresh must be in" -- "$BIN" detect "$IMG" -o "$T/a.json" --grad-thresh nan
expect 1 "unknown filtering" -- "$BIN" detect "$IMG" -o "$T/a.json" --filtering lenient
expect 0 "->" -- "$BIN" detect "$IMG" -o "$T/a.json" --max-side 256 --draw "$T/a.png"
grep -q '"lines"' "$T/a.json" || { echo "FAIL: no lines array in a.json"; fail=1; }
[ -s "$T/a.png" ] || { echo "FAIL: no overlay"; fail=1; }
expect 1 "pass --overwrite" -- "$BIN" detect "$IMG" -o "$T/a.json" --max-side 256
expect 2 "1 of 2 images failed" -- "$BIN" detect "$T/batch" -o "$T/bout" --max-side 256 --format csv
[ -s "$T/bout/good.csv" ] || { echo "FAIL: the good image of the batch has no output"; fail=1; }
exit $fail
