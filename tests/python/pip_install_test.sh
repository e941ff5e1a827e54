#!/usr/bin/env bash
# `pip install --no-build-isolation --no-index .` into a fresh venv (offline, Debian's numpy via
# --system-site-packages), then the installed module detects on the bundled image (slow: a
# second CMake build of the module's libraries). Usage: pip_install_test.sh PYTHON SOURCE_DIR
set -euo pipefail
PY=$1
SRC=$2
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
"$PY" -m venv --system-site-packages "$TMP/venv"
(cd "$SRC" && "$TMP/venv/bin/pip" install --no-build-isolation --no-index --no-deps -q .)
cd "$TMP"
env -u DLSD_MODEL -u PYTHONPATH "$TMP/venv/bin/python" -c "
import deeplsd_vk as d
assert d.__file__.startswith('$TMP/venv'), d.__file__
r = d.Detector(device='cpu').detect(d.imread('$SRC/assets/building.jpg'))
assert len(r.lines) > 100, len(r.lines)
print('pip-installed deeplsd_vk:', len(r.lines), 'segments')"
