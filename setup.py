"""Builds deeplsd_vk's extension with the project's CMake build (target dlsd_python), so that
`pip install --no-build-isolation .` gives the same module as `cmake --install` (docs/python.md).
Extra CMake arguments: the CMAKE_ARGS environment variable (e.g. -DCMAKE_CXX_COMPILER_LAUNCHER=ccache)."""
import os
import pathlib
import shlex
import shutil
import subprocess
import sys

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

ROOT = pathlib.Path(__file__).resolve().parent


class CMakeBuild(build_ext):
    def build_extension(self, ext):
        build = pathlib.Path(self.build_temp).resolve() / "cmake"
        args = ["-DCMAKE_BUILD_TYPE=Release", "-DDLSD_BUILD_TESTS=OFF", "-DDLSD_BUILD_BENCH=OFF",
                "-DDLSD_BUILD_CLI=OFF", "-DDLSD_BUILD_SHARED=OFF", "-DDLSD_INSTALL=OFF", "-DDLSD_BUILD_PYTHON=ON",
                f"-DPython3_EXECUTABLE={sys.executable}"]
        args += shlex.split(os.environ.get("CMAKE_ARGS", ""))
        gen = ["-G", "Ninja"] if shutil.which("ninja") else []
        subprocess.run(["cmake", "-S", str(ROOT), "-B", str(build), *gen, *args], check=True)
        jobs = os.environ.get("CMAKE_BUILD_PARALLEL_LEVEL", str(os.cpu_count() or 1))
        subprocess.run(["cmake", "--build", str(build), "--target", "dlsd_python", "-j", jobs], check=True)
        pkg = build / "python" / "deeplsd_vk"
        built = next(pkg.glob("_core*.so"))
        dest = pathlib.Path(self.get_ext_fullpath(ext.name))
        dest.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(built, dest)
        model = pkg / "share" / "deeplsd-vk" / "deeplsd.dlsd"  # found relative to _core (default_model_path)
        (dest.parent / "share" / "deeplsd-vk").mkdir(parents=True, exist_ok=True)
        shutil.copy2(model, dest.parent / "share" / "deeplsd-vk" / "deeplsd.dlsd")


setup(
    packages=["deeplsd_vk"],
    package_dir={"": "python"},
    package_data={"deeplsd_vk": ["*.pyi", "py.typed"]},
    ext_modules=[Extension("deeplsd_vk._core", sources=[])],
    cmdclass={"build_ext": CMakeBuild},
    options={"build": {"build_base": "build-pip"}},  # not build/, the CMake presets' folder
    zip_safe=False,
)
