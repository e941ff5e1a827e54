#!/usr/bin/env bash
# The package as a consumer sees it (docs/install.md), run by .ci/run after the test suite:
#   tests/install/install_check.sh BUILD_DIR [--delete-build]
# installs BUILD_DIR into a temporary prefix, deletes the build tree when asked (so nothing can
# lean on it), then builds examples/ as a separate CMake project against the prefix and once
# through pkg-config, runs them, runs the installed deeplsd and imports the installed Python
# module; finally configures a parent project that add_subdirectory()s this one.
set -euo pipefail
SRC=$(cd "$(dirname "$0")/../.." && pwd)
BUILD=$(cd "$1" && pwd)
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
P=$TMP/prefix
# The Python the module was built for (read before the build tree may be deleted).
PY=$(sed -n 's/^Python3_EXECUTABLE:FILEPATH=//p' "$BUILD/CMakeCache.txt")
PY=${PY:-python3}
HAVE_PY=0
if [ -d "$BUILD/python/deeplsd_vk" ]; then HAVE_PY=1; fi
step() { echo "== install_check: $*"; }
bad() { echo "install_check: FAIL: $*" >&2; exit 1; }

step "cmake --install $BUILD --prefix $P"
cmake --install "$BUILD" --prefix "$P" > "$TMP/install.log"
LIBDIR=$(sed -n 's/^libdir=\${prefix}\///p' "$P"/lib*/pkgconfig/deeplsd-vk.pc 2>/dev/null || true)
[ -n "$LIBDIR" ] || bad "no deeplsd-vk.pc"
for f in bin/deeplsd include/dlsd/detector/detector.hpp include/dlsd/io/image_io.hpp include/dlsd/log.hpp share/deeplsd-vk/deeplsd.dlsd \
  "$LIBDIR/libdeeplsd-vk.so" "$LIBDIR/cmake/DeepLSDVK/DeepLSDVKConfig.cmake" \
  "$LIBDIR/cmake/DeepLSDVK/DeepLSDVKConfigVersion.cmake" "$LIBDIR/pkgconfig/deeplsd-vk.pc"; do
  [ -e "$P/$f" ] || bad "$f not installed"
done
if [ "${2:-}" = "--delete-build" ]; then
  step "deleting the build tree $BUILD"
  rm -rf "$BUILD"
fi
# The examples' sources are copied away from the source tree, which must not be needed either.
cp -r "$SRC/examples" "$TMP/examples"
cp "$SRC/assets/building.jpg" "$TMP/img.jpg"

step "the facade pulls in no OpenCV, Ceres, Eigen or Vulkan header"
c++ -std=c++20 -fsyntax-only -H -I"$P/include" "$TMP/examples/detect_lines.cpp" 2> "$TMP/includes.txt"
if grep -E "opencv|ceres|eigen|vulkan|glog" "$TMP/includes.txt"; then bad "engine headers in the public API"; fi

step "examples/ as its own CMake project (find_package(DeepLSDVK CONFIG))"
cmake -S "$TMP/examples" -B "$TMP/ex-build" -G Ninja -DCMAKE_PREFIX_PATH="$P" -DCMAKE_BUILD_TYPE=Release > "$TMP/ex.log"
cmake --build "$TMP/ex-build" > "$TMP/ex-build.log" || { cat "$TMP/ex-build.log"; bad "examples do not build"; }
"$TMP/ex-build/example_detect_lines" "$TMP/img.jpg" > "$TMP/ex1.txt"
head -1 "$TMP/ex1.txt"
"$TMP/ex-build/example_detect_threads" "$TMP/img.jpg" "$TMP/img.jpg"
[ "$(sort -u <("$TMP/ex-build/example_detect_threads" "$TMP/img.jpg" "$TMP/img.jpg" | cut -d: -f2) | wc -l)" = 1 ] ||
  bad "two threads on one model disagree"

step "the same example through pkg-config"
export PKG_CONFIG_PATH="$P/$LIBDIR/pkgconfig"
# shellcheck disable=SC2046
c++ -O1 -o "$TMP/ex-pc" "$TMP/examples/detect_lines.cpp" $(pkg-config --cflags --libs deeplsd-vk)
LD_LIBRARY_PATH="$P/$LIBDIR" "$TMP/ex-pc" "$TMP/img.jpg" > "$TMP/ex2.txt"
cmp "$TMP/ex1.txt" "$TMP/ex2.txt" || bad "pkg-config build differs from the CMake build"

step "the installed deeplsd finds its model relative to itself"
env -u DLSD_MODEL "$P/bin/deeplsd" detect "$TMP/img.jpg" -o "$TMP/out.json" -q
grep -q '"lines"' "$TMP/out.json" || bad "no lines from the installed deeplsd"

PYDIR=$("$PY" -c "import os, sysconfig; print(os.path.relpath(sysconfig.get_path('platlib', 'posix_prefix', vars={'platbase': '/p', 'base': '/p'}), '/p'))")
if [ "$HAVE_PY" = 1 ]; then
  [ -d "$P/$PYDIR/deeplsd_vk" ] || bad "deeplsd_vk not installed in $P/$PYDIR"
  step "the installed Python module (PYTHONPATH=$P/$PYDIR)"
  (cd "$TMP" && env -u DLSD_MODEL PYTHONPATH="$P/$PYDIR" "$PY" -c "
import deeplsd_vk as d
r = d.Detector(device='cpu').detect(d.imread('img.jpg'))
assert d.__file__.startswith('$P'), d.__file__
print(len(r.lines), 'segments from', d.__file__)")
fi

step "add_subdirectory from a parent project (configure only)"
cmake -S "$SRC/tests/install/parent" -B "$TMP/parent" -G Ninja -DDLSD_SOURCE="$SRC" -DCMAKE_BUILD_TYPE=Debug \
  > "$TMP/parent.log" || { tail -20 "$TMP/parent.log"; bad "add_subdirectory fails"; }
grep -q "^CMAKE_BUILD_TYPE:STRING=Debug$" "$TMP/parent/CMakeCache.txt" || bad "the parent's build type was overridden"
cmake -S "$SRC/tests/install/parent" -B "$TMP/parent2" -G Ninja -DDLSD_SOURCE="$SRC" > "$TMP/parent2.log"
if grep -q "^CMAKE_BUILD_TYPE:STRING=Release$" "$TMP/parent2/CMakeCache.txt"; then bad "a build type was forced on the parent"; fi
echo "install_check: OK"
