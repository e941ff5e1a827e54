#!/usr/bin/env bash
# Issue 11 faults of `deeplsd detect` (docs/reliability.md): an output folder that cannot be
# written, an interrupted batch that resumes without redoing finished images, a Vulkan device
# that cannot be created, and an input too large for the device. Every case checks the exit
# code and the message. Usage: faults_cli_test.sh DEEPLSD SOURCE_DIR
source "$(dirname "$0")/../cli_common.sh"
IMG=$SRC/assets/building.jpg
FAST=(--device cpu --max-side 160 -q)
mkdir -p "$T/batch"
for n in a b c d e f; do cp "$IMG" "$T/batch/$n.jpg"; done

echo "== output folder that is not writable"
touch "$T/file"
expect 2 "'$T/file/sub' does not exist or is not a folder" -- "$BIN" detect "$IMG" -o "$T/file/sub/a.json" "${FAST[@]}"
expect 2 "cannot create the output folder '$T/file/sub'" -- "$BIN" detect "$T/batch" -o "$T/file/sub" "${FAST[@]}"
expect 2 "--draw $T/file/d" -- "$BIN" detect "$T/batch" -o "$T/o1" --draw "$T/file/d" "${FAST[@]}"
[ -z "$(ls -A "$T/o1" 2>/dev/null)" ] || bad "the batch ran although its --draw folder is unusable"
mkdir -p "$T/ro"
chmod 0555 "$T/ro"
AS=()  # root ignores chmod: run this case as nobody when that is possible
RO_BIN=$BIN RO_IMG=$IMG
if touch "$T/ro/probe" 2>/dev/null; then
  rm -f "$T/ro/probe"
  # Nobody may not reach the checkout (a clone inside a mode-700 folder): it runs copies of the
  # binary, the bundled model (found at BIN/../models) and the image from the test's own folder.
  mkdir -p "$T/nobody/bin" "$T/nobody/models"
  cp "$BIN" "$T/nobody/bin/deeplsd"
  cp "$SRC/models/deeplsd.dlsd" "$T/nobody/models/"
  cp "$IMG" "$T/nobody/building.jpg"
  RO_BIN=$T/nobody/bin/deeplsd RO_IMG=$T/nobody/building.jpg
  chmod 0755 "$T"
  chmod -R a+rX "$T/batch" "$T/nobody"
  if command -v setpriv >/dev/null && setpriv --reuid=65534 --regid=65534 --clear-groups "$RO_BIN" --version >/dev/null 2>&1; then
    AS=(setpriv --reuid=65534 --regid=65534 --clear-groups)
  fi
fi
if [ ${#AS[@]} -gt 0 ] || ! touch "$T/ro/probe" 2>/dev/null; then
  expect 2 "the output folder '$T/ro' is not writable: Permission denied" -- "${AS[@]}" "$RO_BIN" detect "$T/batch" -o "$T/ro" "${FAST[@]}"
  expect 2 "the output folder '$T/ro' is not writable: Permission denied" -- "${AS[@]}" "$RO_BIN" detect "$RO_IMG" -o "$T/ro/a.json" "${FAST[@]}"
else
  rm -f "$T/ro/probe"
  echo "skip: chmod 0555 does not block writes here (root without setpriv); covered by the paths under a file"
fi

echo "== a batch that resumes without redoing finished images"
expect 0 "" -- "$BIN" detect "$T/batch" -o "$T/ref" "${FAST[@]}"
for n in a b c d e f; do [ -s "$T/ref/$n.json" ] || bad "first run: no $n.json"; done
mkdir -p "$T/res"
cp -p "$T/ref/a.json" "$T/ref/b.json" "$T/ref/c.json" "$T/res/"
touch -d '2001-02-03 04:05:06' "$T/res/a.json" "$T/res/b.json" "$T/res/c.json"
printf '{"trunc' > "$T/res/.d.partial.json"  # what an interrupted write leaves behind
expect 0 "" -- "$BIN" detect "$T/batch" -o "$T/res" "${FAST[@]}"
for n in a b c; do
  [ "$(stat -c %Y "$T/res/$n.json")" = "$(date -d '2001-02-03 04:05:06' +%s)" ] || bad "finished $n.json was rewritten"
done
for n in a b c d e f; do cmp -s "$T/ref/$n.json" "$T/res/$n.json" || bad "resumed $n.json differs from a full run"; done
[ -z "$(find "$T/res" -name '.*partial*' -newer "$T/ref/f.json")" ] || bad "a temporary file was left behind"

echo "== SIGINT in the middle of a batch, then resume"
mkdir -p "$T/big"
for n in 0 1 2 3 4 5; do cp "$IMG" "$T/big/$n.jpg"; done
SLOW=(--device cpu --max-side 320 -q --threads 1)
set -m  # a background job of a script ignores SIGINT unless job control is on
"$BIN" detect "$T/big" -o "$T/int" "${SLOW[@]}" >"$T/int.log" 2>&1 &
pid=$!
set +m
for _ in $(seq 1 600); do  # up to 60 s for the first finished image
  [ -n "$(ls "$T/int"/*.json 2>/dev/null)" ] && break
  kill -0 $pid 2>/dev/null || break
  sleep 0.1
done
kill -INT $pid 2>/dev/null
wait $pid
rc=$?
done_before=$(ls "$T/int"/*.json 2>/dev/null | wc -l)
echo "interrupted with exit $rc after $done_before of 6 images"
if [ "$done_before" -lt 6 ] && [ "$rc" -lt 128 ]; then bad "SIGINT mid-batch: exit $rc (want death by signal)"; fi
for f in "$T/int"/*.json; do
  [ -e "$f" ] || continue
  grep -q '"lines"' "$f" && [ "$(tail -c 2 "$f" | tr -d '\n')" = "}" ] || bad "interrupted batch left a truncated $f"
  touch -d '2001-02-03 04:05:06' "$f"
done
expect 0 "" -- "$BIN" detect "$T/big" -o "$T/int" "${SLOW[@]}"
[ "$(ls "$T/int"/*.json | wc -l)" = 6 ] || bad "resumed batch: not all 6 outputs"
old=$(find "$T/int" -name '*.json' ! -newermt '2002-01-01' | wc -l)
[ "$old" = "$done_before" ] || bad "resume redid finished images ($old of $done_before untouched)"

echo "== a Vulkan device that cannot be created"
NOVK=(env VK_ICD_FILENAMES=$T/nonexistent.json VK_DRIVER_FILES=$T/nonexistent.json)
expect 3 "Vulkan" -- "${NOVK[@]}" "$BIN" detect "$IMG" -o "$T/v.json" --device vulkan --max-side 160
[ ! -e "$T/v.json" ] || bad "a failed device left an output"
expect 3 "Vulkan" -- "${NOVK[@]}" "$BIN" detect "$T/batch" -o "$T/vb" --device vulkan --max-side 160
expect 0 "using the CPU engine" -- "${NOVK[@]}" "$BIN" detect "$IMG" -o "$T/auto.json" --device auto --max-side 160
grep -q '"lines"' "$T/auto.json" 2>/dev/null || bad "--device auto without Vulkan wrote no lines"
if "$BIN" devices >/dev/null 2>&1; then
  expect 3 "does not exist" -- "$BIN" detect "$IMG" -o "$T/v9.json" --device vulkan:99 --max-side 160

  echo "== an image larger than the memory limit runs in tiles"
  # 40 MiB holds a 288x288 tile of the bundled model on lavapipe, not the 320x240 image (issue 19).
  out=$("$BIN" fields "$IMG" --df "$T/tiled_df.pfm" --device vulkan --max-side 320 --memory-limit 40M 2>&1)
  grep -qE "[0-9]+ tiles" <<<"$out" || bad "--memory-limit 40M on vulkan did not tile: $out"
  expect 0 "" -- "$BIN" fields "$IMG" --df "$T/whole_df.pfm" --device vulkan --max-side 320
  # Tiles sample with the whole image's geometry: the stitched DF equals the untiled one.
  cmp -s "$T/tiled_df.pfm" "$T/whole_df.pfm" || bad "tiled vulkan DF differs from the untiled one"
  expect 1 "smallest limit that works" -- "$BIN" detect "$IMG" -o "$T/tiny_limit.json" --device vulkan \
    --max-side 320 --memory-limit 4M
  [ ! -e "$T/tiny_limit.json" ] || bad "a too small --memory-limit left an output"
else
  echo "skip: no Vulkan device for the device-memory case"
fi
exit $fail
