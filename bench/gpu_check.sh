#!/usr/bin/env bash
# One-command check of the Vulkan backend on a machine with a GPU (docs/vknet.md "GPU check"),
# under 5 minutes there:
#   1. the device list with each device's default precision and tuning (deeplsd devices -v),
#   2. the runtime, vknet and detector tests on the loader's default device (the test binaries
#      directly, so the ctest ICD choice -DDLSD_TEST_VK_ICD does not apply; VK_ICD_FILENAMES does),
#   3. the tuner (deeplsd tune) at the benchmark sizes into a temporary cache,
#   4. bench_vknet, full and tiny widths, fp32 and fp16 (when the device has 16-bit storage), at
#      512x512 and 1024x768, tuned, against PyTorch fp32 on CUDA when torch and CUDA are there
#      (else PyTorch CPU, else none),
# then prints one table. Exit status 1 when any step failed.
#   bash bench/gpu_check.sh [BUILD_DIR]            (default build/; build with the release or ci preset)
#   bash bench/gpu_check.sh --dry-run [BUILD_DIR]  the same steps at 32x24, test subsets: what CI
#                                                  runs on lavapipe (ctest gpu_check_dry_run) so
#                                                  the script cannot rot
set -uo pipefail
dry=0
if [[ "${1:-}" == "--dry-run" ]]; then
  dry=1
  shift
fi
build=${1:-build}
root=$(cd "$(dirname "$0")/.." && pwd)
tune_weights=()
for b in deeplsd bench_vknet test_runtime test_vknet test_detector; do
  [[ -x "$build/$b" ]] || { echo "gpu_check: $build/$b is missing (cmake --preset ci && cmake --build build)" >&2; exit 2; }
done
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
if ((dry)); then
  # The tiled GPU kernels are 100x slower than lavapipe's own (barriers): tune fp32 only, of the
  # micro test network at 16x16, and let the benchmark use the cache without timing (--tune auto
  # on a CPU device).
  sizes=16x16 widths=tiny repeats=1 tune_precisions=fp32 bench_tune=auto
  tune_weights=(--weights "$root/tests/fixtures/net/micro_fp16.dlsd")
  f_runtime='VkCopy.*:VkTest.ChainOfDependentDispatches*'
  f_vknet='VkNet.SizesChange*:VkNet.StagedUploads*:TileConfig.*:TuningCache.*'
  f_detector='Detector.BadOptionsAreUsageErrors:Detector.EmptyImageIsInputError'
else
  sizes=512x512,1024x768 widths=full,tiny repeats=3 tune_precisions= bench_tune=cached
  f_runtime='*' f_vknet='*' f_detector='*'
fi
rows=()
failed=0
# step NAME COMMAND...: runs it with its output in $work/NAME.log, records ok/FAIL and seconds.
step() {
  local name=$1 t0 t1 r
  shift
  t0=$(date +%s%N)
  if "$@" >"$work/$name.log" 2>&1; then r=ok; else r=FAIL failed=1; fi
  t1=$(date +%s%N)
  rows+=("$(printf '%-22s %-5s %7.1f s' "$name" "$r" "$(((t1 - t0) / 1000000))e-3")")
  if [[ $r == FAIL ]]; then
    echo "gpu_check: $name failed; last lines of its log:" >&2
    tail -n 15 "$work/$name.log" >&2
  fi
}

step devices "$build/deeplsd" devices --verbose --cache "$work/cache"
device=$(sed -n 's/^chosen: \[[0-9]*\] //p' "$work/devices.log" | sed 's/ (default order)$//; s/ (--device .*)$//')
precisions=fp32
grep -F -A6 "] $device" "$work/devices.log" | grep -q "16-bit storage: yes" && precisions="fp32 fp16"
step test_runtime "$build/test_runtime" --gtest_filter="$f_runtime"
step test_vknet "$build/test_vknet" --gtest_filter="$f_vknet"
step test_detector "$build/test_detector" --gtest_filter="$f_detector"
for p in ${tune_precisions:-$precisions}; do
  step "tune_$p" "$build/deeplsd" tune --sizes "$sizes" --precision "$p" --cache "$work/cache" "${tune_weights[@]}"
done
torch=cpu
python3 -c 'import torch; assert torch.cuda.is_available()' 2>/dev/null && torch=cuda
python3 -c 'import torch' 2>/dev/null || torch=
for p in $precisions; do
  step "bench_$p" "$build/bench_vknet" --sizes "$sizes" --widths "$widths" --repeats "$repeats" \
    --precision "$p" --tune "$bench_tune" --cache "$work/cache" ${torch:+--torch --torch-device $torch}
done

echo
echo "gpu_check on: ${device:-?}$( ((dry)) && echo ' (dry run)')"
printf '%s\n' "${rows[@]}"
echo
printf '%-5s %-9s %-5s %11s %11s %-6s %s\n' net size prec vulkan_ms torch_ms torch "torch/vulkan"
for p in $precisions; do
  awk '$1 == "full" || $1 == "tiny" { printf "%-5s %-9s %-5s %11s %11s %-6s %s\n", $1, $2, $10, $3, $7, $11, $8 }' \
    "$work/bench_$p.log"
done
echo "(torch/vulkan > 1: Vulkan is faster; PyTorch runs fp32; goal on a GPU: full 512x512 within 2x of CUDA)"
exit $failed
