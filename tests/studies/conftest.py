import pytest

from models.studies import make_event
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


@pytest.fixture(scope="session")
def accel():
    return make_event("accel", max_iter=50)
