#!/usr/bin/env bash
# deeplsd detect: documented exit codes and messages for bad input, and a working batch that
# survives a corrupt file (issue 7). Usage: detect_cli_test.sh DEEPLSD SOURCE_DIR
source "$(dirname "$0")/../cli_common.sh"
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
expect 1 "--grad-thresh must be in" -- "$BIN" detect "$IMG" -o "$T/a.json" --grad-thresh nan
expect 1 "--nfa-sigma must be in" -- "$BIN" detect "$IMG" -o "$T/a.json" --nfa-sigma -1
expect 1 "unknown filtering" -- "$BIN" detect "$IMG" -o "$T/a.json" --filtering lenient
expect 0 "->" -- "$BIN" detect "$IMG" -o "$T/a.json" --max-side 256 --draw "$T/a.png"
grep -q '"lines"' "$T/a.json" || bad "no lines array in a.json"
[ -s "$T/a.png" ] || bad "no overlay"
expect 1 "pass --overwrite" -- "$BIN" detect "$IMG" -o "$T/a.json" --max-side 256
expect 2 "1 of 2 images failed" -- "$BIN" detect "$T/batch" -o "$T/bout" --max-side 256 --format csv
[ -s "$T/bout/good.csv" ] || bad "the good image of the batch has no output"
# The sub-pixel fits and the end extension move segments but never add, drop or reorder them: the
# same rows, the coordinates differ, and by little on average: under 1 input px (building.jpg is
# 868 px wide, so 0.3 px at --max-side 256; the fits reject moves over 1 px at the centre). The
# score is measured at the final segment, so a row that did not move keeps its score. With
# --faint-min-score 0: by default a short faint candidate under that score is judged at its final
# segment, so the fits decide which of those stay (docs/detect.md "Judged at the final segment").
"$BIN" detect "$IMG" -o "$T/fit.csv" --max-side 256 --faint-min-score 0 -q 2>/dev/null
"$BIN" detect "$IMG" -o "$T/dfonly.csv" --max-side 256 --faint-min-score 0 --no-grad-fit -q 2>/dev/null
"$BIN" detect "$IMG" -o "$T/nofit.csv" --max-side 256 --faint-min-score 0 --no-grad-fit --no-df-fit -q 2>/dev/null
"$BIN" detect "$IMG" -o "$T/noext.csv" --max-side 256 --faint-min-score 0 --no-grad-fit --no-df-fit --no-extend -q \
  2>/dev/null
# By default those judged segments are added to the others: a few more rows.
"$BIN" detect "$IMG" -o "$T/default.csv" --max-side 256 -q 2>/dev/null
n_def0=$(($(wc -l <"$T/default.csv") - 1)) n_off0=$(($(wc -l <"$T/fit.csv") - 1))
[ "$n_def0" -ge "$n_off0" ] && [ "$n_def0" -le $((n_off0 + n_off0 / 10)) ] ||
  bad "--faint-min-score 30 gave $n_def0 rows, 0 gave $n_off0"
compare() {  # compare A B: same rows, coordinates differ, mean |d| < 1 px, unmoved rows keep their score
  paste -d, "$1" "$2" | awk -F, -v what="$1 vs $2" 'NR > 1 {
      n++; m = 0
      for (i = 1; i <= 4; i++) { d = $i - $(i + 5); s += d < 0 ? -d : d; if (d != 0) { moved++; m = 1 } }
      if (!m && $5 != $10) bad++ }
    END { if (n < 10 || bad || moved == 0 || s / (4 * n) >= 1.0) {
            printf "FAIL: %s: %d rows, scores differ %d, moved %d, mean |d| %.3f\n", what, n, bad, moved, s / (4 * n); exit 1 }
          printf "ok: %s: %d rows, %d coordinates moved, mean |d| %.3f px\n", what, n, moved, s / (4 * n) }' || fail=1
  [ "$(wc -l <"$1")" = "$(wc -l <"$2")" ] || bad "$1 and $2 differ in rows"
}
# --nfa-sigma reaches the validation: a 10 px blur flattens the image gradient below LSD's rho,
# so almost nothing is validated (building.jpg at 256 px: 146 segments by default, 3 at 10 px).
"$BIN" detect "$IMG" -o "$T/blur10.csv" --max-side 256 --nfa-sigma 10 -q 2>/dev/null
n_def=$(($(wc -l <"$T/fit.csv") - 1)) n_b10=$(($(wc -l <"$T/blur10.csv") - 1))
if [ "$n_def" -ge 50 ] && [ "$n_b10" -le $((n_def / 10)) ]; then echo "ok: --nfa-sigma 10: $n_b10 of $n_def"
else bad "--nfa-sigma 10 gave $n_b10 segments, the default $n_def"; fi
compare "$T/fit.csv" "$T/dfonly.csv"
compare "$T/dfonly.csv" "$T/nofit.csv"
compare "$T/nofit.csv" "$T/noext.csv"
# The extension moves ends along the segment only: each extended one is as long or longer.
paste -d, "$T/nofit.csv" "$T/noext.csv" | awk -F, 'NR > 1 {
    la = sqrt(($3 - $1) ^ 2 + ($4 - $2) ^ 2); lb = sqrt(($8 - $6) ^ 2 + ($9 - $7) ^ 2)
    if (la < lb - 1e-6) shorter++; if (la > lb + 1e-6) longer++ }
  END { if (shorter || !longer) { printf "FAIL: --no-extend: %d shorter, %d longer\n", shorter, longer; exit 1 }
        printf "ok: the extension lengthened %d segments\n", longer }' || fail=1
# --reference-pipeline is the nine flags, the reference's filter included: that filter drops
# segments whose direction only the image gradient confirmed (building.jpg at 512 px: 273 -> 267).
expect 1 "excludes" -- "$BIN" detect "$IMG" -o "$T/r.csv" --reference-pipeline --nfa-sigma 0.8
expect 1 "excludes" -- "$BIN" detect "$IMG" -o "$T/r.csv" --reference-pipeline --faint-min-length 0
expect 1 "faint-min-length must be >= 0 px" -- "$BIN" detect "$IMG" -o "$T/r.csv" --faint-min-length -1
expect 1 "excludes" -- "$BIN" detect "$IMG" -o "$T/r.csv" --reference-pipeline --no-extend
expect 1 "faint-min-score must be >= 0" -- "$BIN" detect "$IMG" -o "$T/r.csv" --faint-min-score -1
expect 1 "valley-max-df must be in [0, r" -- "$BIN" detect "$IMG" -o "$T/r.csv" --valley-max-df -1
expect 1 "excludes" -- "$BIN" detect "$IMG" -o "$T/r.csv" --reference-pipeline --valley-max-df 1
ref5=(--max-side 512 --no-df-fit --no-grad-fit --no-extend --nfa-sigma 0 --grad-thresh 3 --faint-min-length 0
  --faint-min-score 0 --valley-max-df 0)
"$BIN" detect "$IMG" -o "$T/ref4.csv" "${ref5[@]}" -q 2>/dev/null
"$BIN" detect "$IMG" -o "$T/ref5.csv" "${ref5[@]}" --reference-filter -q 2>/dev/null
"$BIN" detect "$IMG" -o "$T/refp.csv" --max-side 512 --reference-pipeline -q 2>/dev/null
cmp -s "$T/ref5.csv" "$T/refp.csv" || bad "--reference-pipeline differs from its nine flags"
if [ "$(wc -l <"$T/ref5.csv")" -lt "$(wc -l <"$T/ref4.csv")" ]; then echo "ok: --reference-filter drops segments"
else bad "--reference-filter changed nothing ($(wc -l <"$T/ref4.csv") rows)"; fi
# Issue 24: the pipelined batch (the default) writes the same files, byte for byte, as
# --no-pipeline, over images of several sizes with a corrupt one among them, on the CPU engine
# and (when the machine has a Vulkan device, e.g. lavapipe) on Vulkan.
mkdir -p "$T/pbatch"
cp "$IMG" "$T/pbatch/a.jpg"
cp "$T/corrupt.jpg" "$T/pbatch/b.jpg"
for wh in "97 61" "130 88" "97 61"; do
  f="$T/pbatch/n${wh% *}x${wh#* }_$RANDOM.pgm"
  printf 'P5\n%s\n255\n' "$wh" > "$f"
  head -c $((${wh% *} * ${wh#* })) /dev/urandom >> "$f"
done
devices=cpu
"$BIN" devices >/dev/null 2>&1 && devices="cpu vulkan"
for dev in $devices; do
  for mode in pipe seq; do
    flag=$([ $mode = seq ] && echo --no-pipeline)
    expect 2 "1 of 5 images failed" -- "$BIN" detect "$T/pbatch" -o "$T/p_${dev}_$mode" --device $dev \
      --max-side 200 --format csv --draw "$T/d_${dev}_$mode" $flag
  done
  if diff -r "$T/p_${dev}_pipe" "$T/p_${dev}_seq" >/dev/null && diff -r "$T/d_${dev}_pipe" "$T/d_${dev}_seq" >/dev/null &&
    [ "$(ls "$T/p_${dev}_pipe" | wc -l)" = 4 ]; then
    echo "ok: $dev: the pipelined batch wrote the files of --no-pipeline"
  else
    bad "$dev: the pipelined batch and --no-pipeline differ: $(ls "$T/p_${dev}_pipe" "$T/p_${dev}_seq")"
  fi
done
exit $fail
