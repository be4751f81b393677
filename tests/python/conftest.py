"""Fixtures of the bbw module's tests: the CLI (BBW_CLI) and the shared data (BBW_SHARED_DATA),
set by ctest (python/bbw.cmake). Tests that need shared data skip, saying so, without it."""
import os
import subprocess

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.environ.get("BBW_SHARED_DATA", os.path.join(HERE, "..", "..", "..", "shared", "data"))


@pytest.fixture
def data():
    def path(rel):
        p = os.path.join(DATA, rel)
        if not os.path.exists(p):
            pytest.skip(f"shared data absent: {p}")
        return p
    return path


@pytest.fixture
def cli():
    exe = os.environ.get("BBW_CLI")
    if not exe or not os.path.exists(exe):
        pytest.skip("BBW_CLI (the bbw binary) not set; ctest sets it")

    def run(*args):
        r = subprocess.run([exe, *map(str, args)], capture_output=True, text=True)
        assert r.returncode == 0, f"bbw {' '.join(map(str, args))}: {r.stderr}"
        return r
    return run
