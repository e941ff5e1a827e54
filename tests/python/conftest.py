# Shared fixtures of the Python suite: paths from ctest's environment (python/CMakeLists.txt).
import importlib.util
import os
import pathlib
import subprocess
import sys

import pytest

SOURCE = pathlib.Path(os.environ.get("DLSD_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))
BINARY = pathlib.Path(os.environ.get("DLSD_TEST_BINARY_DIR", SOURCE / "build"))
SHARED = SOURCE.parent / "shared" / "data"


def load_tool(name):
    """tools/NAME.py as a module, and a function running it as a script (CompletedProcess)."""
    path = SOURCE / "tools" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)

    def run(*args):
        return subprocess.run([sys.executable, str(path), *map(str, args)], capture_output=True, text=True)

    return mod, run


@pytest.fixture(scope="session")
def deeplsd_bin():
    exe = BINARY / "deeplsd"
    if not exe.exists():
        pytest.skip("no deeplsd executable in the build tree")
    return exe


@pytest.fixture(scope="session")
def building():
    import deeplsd_vk
    return deeplsd_vk.imread(SOURCE / "assets" / "building.jpg")


def write_pgm(path, gray):
    h, w = gray.shape
    with open(path, "wb") as f:
        f.write(b"P5\n%d %d\n255\n" % (w, h))
        f.write(gray.tobytes())
