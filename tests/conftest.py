"""Vehicles shared by the test folders (composed once per session)."""

import pytest

from pipelines.config import load_vehicle


@pytest.fixture(scope="session")
def wr217e():
    return load_vehicle("wr217e")


@pytest.fixture(scope="session")
def tl80():
    return load_vehicle("traction_limit_80kw")


@pytest.fixture(scope="session")
def tl():
    return load_vehicle("traction_limit")


# --- numba: compile the solvers side by side when the cache is cold (tests/numba_warm.py) ---------

def pytest_configure(config):
    """pytest-xdist controller (``-n``): warm both solvers before the workers start, so that they
    load the kernels instead of each compiling them."""
    if not hasattr(config, "workerinput") and (config.getoption("numprocesses", None) or 0):
        from tests.numba_warm import warm
        warm()


def pytest_collection_finish(session):
    """One process: when the collected test modules import both solvers and both are cold,
    compile them side by side before the first test runs (an ingest test file imports neither)."""
    import sys

    config = session.config
    if hasattr(config, "workerinput") or (config.getoption("numprocesses", None) or 0) or not session.items:
        return
    wanted = tuple(name for name, mod in (("accel", "models.solvers.accel"), ("lap", "models.solvers.lap"))
                   if mod in sys.modules)
    if wanted:
        from tests.numba_warm import warm
        warm(wanted, min_cold=2)
