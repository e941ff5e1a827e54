#!/usr/bin/env bash
# The README's first command: install the Debian 12 dependencies, build (release preset, into
# build/), and run detection on the bundled image with the bundled default model.
set -euo pipefail
cd "$(dirname "$0")/.."
bash .ci/deps.sh
cmake --preset release
cmake --build --preset release -j"$(nproc)"
mkdir -p out
build/deeplsd detect assets/building.jpg -o out/building.json --draw out/building.png --overwrite
echo "quickstart: segments in out/building.json, overlay in out/building.png"
