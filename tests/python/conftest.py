"""Shared fixtures: the packaged FMUs (built by scripts/build-fmus.sh before pytest runs)."""
import pathlib
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
FMUS = ROOT / "fmus"


def fmu_path(name):
    path = FMUS / f"{name}.fmu"
    if not path.exists():
        pytest.fail(f"{path} is missing: run scripts/build-fmus.sh first")
    return str(path)


@pytest.fixture(scope="session")
def plant():
    return fmu_path("FlexibleArm")


@pytest.fixture(scope="session")
def controller():
    return fmu_path("ArmController")


# The engines' native libraries (OMSimulator's, loaded through ctypes, and fmpy's logger proxy)
# can corrupt the heap while the interpreter tears them down after the last test: an abort there
# would turn a passing run into a failed one. The result is known once pytest has reported, so
# the process ends then with pytest's own exit status, without the teardown.
_EXIT_STATUS = None


def pytest_sessionfinish(session, exitstatus):
    global _EXIT_STATUS
    _EXIT_STATUS = int(exitstatus)


def pytest_unconfigure(config):
    if _EXIT_STATUS is not None and config.getoption("numprocesses", None) is None:
        import os
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(_EXIT_STATUS)
