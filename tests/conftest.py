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
