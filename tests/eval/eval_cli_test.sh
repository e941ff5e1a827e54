#!/usr/bin/env bash
# deeplsd eval: the DeepLSD variants of the detector registry run and report (one synthetic pair
# of the bundled image). Oracles: the gradient fit moves segments, and adds or drops only short
# faint ones judged at their final segment (docs/detect.md "Judged at the final segment"), so
# deeplsd and deeplsd-dfonly report lines/image within 2 % and different orthogonal LE; the
# reference's gradient threshold (deeplsd-gt3) and pipeline (deeplsd-nofit) reach the detector,
# so they report other line counts than the default; the gradient fit on the validation's blur
# (deeplsd-fit08) keeps the default's lines (within 2 %) and moves them differently. The variants share each
# image's network fields (cmd_eval.cpp, SharedFields): a variant run alone reports the very
# numbers it reports after another variant. Usage: eval_cli_test.sh DEEPLSD SOURCE_DIR
source "$(dirname "$0")/../cli_common.sh"
mkdir -p "$T/images"
cp "$SRC/assets/building.jpg" "$T/images/"
"$BIN" eval "$T/images" --detectors deeplsd,deeplsd-dfonly,deeplsd-gt3,deeplsd-nofit,deeplsd-nognfa,deeplsd-fit08 \
  --variants clean --device cpu --seed 0 -o "$T/out" --quiet >"$T/log" 2>&1 || {
  echo "FAIL: eval exited $?"; cat "$T/log"; exit 1; }
md=$T/out/eval.md
row() { grep -F "| $1 " "$md" | head -1; }
echo "$(row metric)"; echo "$(row 'lines/image')"; echo "$(row 'Orth-LE@50')"
[ "$(row metric)" = "| metric | deeplsd | deeplsd-dfonly | deeplsd-gt3 | deeplsd-nofit | deeplsd-nognfa | deeplsd-fit08 |" ] ||
  bad "header"
near() { awk -v a="$1" -v b="$2" 'BEGIN { d = a - b; if (d < 0) d = -d; exit !(a + 0 > 0 && d <= 0.02 * a) }'; }
col() { row 'lines/image' | awk -F'|' -v c="$1" '{ print $c }'; }
near "$(col 3)" "$(col 4)" && row 'lines/image' | awk -F'|' '{ if (!($5 + 0 > 0 && $6 + 0 > 0 && $7 + 0 > 0)) exit 1 }' ||
  bad "lines/image should agree for deeplsd and deeplsd-dfonly (2 %) and be > 0"
row 'lines/image' | awk -F'|' '{ if ($3 == $5 || $3 == $6) exit 1 }' ||
  bad "the reference's threshold / pipeline gave the default's line count"
row 'Orth-LE@50' | awk -F'|' '{ if ($3 == $4) exit 1 }' ||
  bad "the gradient fit did not change the localization error"
near "$(col 3)" "$(col 8)" || bad "deeplsd-fit08 changed the line count by more than 2 %"
# Moved lines show in some localization or repeatability metric (which one, at three decimals,
# depends on the image and the CPU's rounding).
same=0
for m in 'Orth-LE@50' 'Struct-LE@50' 'Orth-Rep@1' 'Struct-Rep@1'; do
  row "$m" | awk -F'|' '{ if ($3 == $8) exit 1 }' || same=$((same + 1))
done
[ "$same" -lt 4 ] || bad "deeplsd-fit08 moved no line"
# Shared fields: deeplsd-dfonly and deeplsd-fit08 alone report what they reported after deeplsd,
# and on one thread what they reported on all.
"$BIN" eval "$T/images" --detectors deeplsd-dfonly,deeplsd-fit08 --variants clean --device cpu --seed 0 --threads 1 \
  -o "$T/alone" --quiet >"$T/log2" 2>&1 || { echo "FAIL: eval exited $?"; cat "$T/log2"; exit 1; }
for m in 'lines/image' 'Orth-LE@50' 'Orth-Rep@3' 'Struct-Rep@3'; do
  both=$(row "$m" | awk -F'|' '{ print $4, $8 }')
  alone=$(grep -F "| $m " "$T/alone/eval.md" | head -1 | awk -F'|' '{ print $3, $4 }')
  [ -n "$both" ] && [ "$both" = "$alone" ] || bad "$m: after deeplsd '$both', alone '$alone'"
done
# An unknown variant is a usage error (exit 1) naming it.
out=$("$BIN" eval "$T/images" --detectors deeplsd-nope -o "$T/out2" 2>&1)
rc=$?
if [ "$rc" != 1 ] || ! grep -qF "deeplsd-nope" <<<"$out"; then
  bad "unknown detector gave $rc: $out"
fi
# An image list file is a dataset named after its stem (bench/dev/run.sh); lsd is enough here.
echo "images/building.jpg" >"$T/dev.txt"
"$BIN" eval "$T/dev.txt" --detectors lsd --variants clean --hest none -q >"$T/list.md" 2>&1 ||
  bad "eval on a list file exited $?: $(cat "$T/list.md")"
grep -qF "dev / clean (1 pairs)" "$T/list.md" || grep -qF "### dev / clean" "$T/list.md" ||
  bad "no 'dev / clean' table for the list file: $(head -5 "$T/list.md")"
# --variants none on a folder that is not York Urban prints no pair table.
"$BIN" eval "$T/images" --detectors lsd --variants none -q >"$T/none.md" 2>&1 || bad "--variants none exited $?"
! grep -q "Orth-LE" "$T/none.md" || bad "--variants none still ran synthetic pairs"
# The VP search flags parse (a folder that is not York Urban runs no VP search); an out-of-range
# length weight is a usage error naming the flag.
"$BIN" eval "$T/images" --detectors lsd --variants none --vp-merge-duplicates --vp-length-weight 0 -q \
  >"$T/vpflags.md" 2>&1 || bad "the VP flags were rejected: $(cat "$T/vpflags.md")"
out=$("$BIN" eval "$T/images" --detectors lsd --variants none --vp-length-weight 5 2>&1)
rc=$?
if [ "$rc" != 1 ] || ! grep -qF -- "--vp-length-weight" <<<"$out"; then
  bad "--vp-length-weight 5 gave $rc: $out"
fi
exit $fail
