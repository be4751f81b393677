"""The bbw Python package for pip, built by the project's CMake (docs/python.md):

    python3 -m venv --system-site-packages ~/bbw-env      # Debian's numpy stays visible
    ~/bbw-env/bin/pip install --no-build-isolation --no-index ./python

--no-build-isolation uses the setuptools and wheel already installed (Debian's), so nothing
is downloaded; the extension is CMake's `_bbw` target (the same build as `cmake --build`),
compiled for the interpreter running pip. Environment: BBW_CMAKE_ARGS adds CMake arguments
(e.g. "-DCMAKE_CXX_COMPILER_LAUNCHER=ccache"), BBW_BUILD_JOBS the parallel jobs."""
import glob
import os
import re
import shlex
import shutil
import subprocess
import sys

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def version():
    with open(os.path.join(ROOT, "CMakeLists.txt")) as f:
        return re.search(r"project\(bbw VERSION ([0-9.]+)", f.read()).group(1)


class CMakeBuild(build_ext):
    def build_extension(self, ext):
        build = os.path.abspath(os.path.join(self.build_temp, "cmake"))
        cfg = ["cmake", "-S", ROOT, "-B", build, "-DCMAKE_BUILD_TYPE=Release",
               "-DBBW_BUILD_TESTS=OFF", "-DBBW_SANITIZE=OFF",
               f"-DPython3_EXECUTABLE={sys.executable}"]
        if shutil.which("ninja"):
            cfg += ["-G", "Ninja"]
        cfg += shlex.split(os.environ.get("BBW_CMAKE_ARGS", ""))
        subprocess.check_call(cfg)
        jobs = os.environ.get("BBW_BUILD_JOBS", str(os.cpu_count() or 1))
        subprocess.check_call(["cmake", "--build", build, "--target", "_bbw", "-j", jobs])
        built = glob.glob(os.path.join(build, "python", "bbw", "_bbw*.so"))
        if len(built) != 1:
            raise RuntimeError(f"CMake built {built!r}, expected one _bbw module")
        dest = self.get_ext_fullpath(ext.name)
        os.makedirs(os.path.dirname(dest), exist_ok=True)
        shutil.copyfile(built[0], dest)


setup(
    name="bbw",
    version=version(),
    description="Bounded biharmonic weights (Jacobson et al. 2011): the bbw library from Python",
    packages=["bbw"],
    package_dir={"bbw": "bbw"},
    ext_modules=[Extension("bbw._bbw", sources=[])],
    cmdclass={"build_ext": CMakeBuild},
    install_requires=["numpy"],
    python_requires=">=3.9",
    zip_safe=False,
)
