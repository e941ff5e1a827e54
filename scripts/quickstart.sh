#!/usr/bin/env bash
# The README's first command: install the Debian 12 dependencies, build (release preset, into
# build/), and run detection on the bundled image with the bundled default model.
set -euo pipefail
cd "$(dirname "$0")/.."
bash .ci/deps.sh
cmake --preset release
cmake --build --preset release -j"$(nproc)"
mkdir -p out
if build/deeplsd --help 2>/dev/null | grep -q '^ *detect'; then
  build/deeplsd detect assets/building.jpg -o out/building.json --draw out/building.png --overwrite
  echo "quickstart: segments in out/building.json, overlay in out/building.png"
else
  # Until the detection pipeline lands, show the plain LSD result so the build is exercised.
  build/deeplsd lsd assets/building.jpg -o out/building_lsd.json --overwrite
  echo "quickstart: 'deeplsd detect' is not built yet; LSD segments in out/building_lsd.json"
fi
