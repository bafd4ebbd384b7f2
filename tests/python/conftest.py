"""Shared pieces of the Python module's tests (run by ctest, tests/python/CMakeLists.txt).

Environment: QCAR (the qcar binary), QCAR_SOURCE_DIR, PYTHONPATH with the
built package (build/python). Every test that compares the module with the
command line runs both on the same inputs.
"""
import json
import os
import subprocess

import pytest

SOURCE = os.environ.get("QCAR_SOURCE_DIR", os.path.normpath(os.path.join(os.path.dirname(__file__), "..", "..")))
QCAR = os.environ.get("QCAR", os.path.join(SOURCE, "build", "qcar"))
SPRING = os.path.join(SOURCE, "experiments", "examples", "spring_rig.csv")


def run_qcar(*args, check=True):
    result = subprocess.run([QCAR, *map(str, args)], capture_output=True, text=True, timeout=300,
                            stdin=subprocess.DEVNULL)
    if check:
        assert result.returncode == 0, f"qcar {' '.join(map(str, args))}:\n{result.stdout}\n{result.stderr}"
    return result


def read_json(path):
    with open(path) as f:
        return json.load(f)


@pytest.fixture
def qcar_cli():
    return run_qcar
