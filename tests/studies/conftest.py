import pytest

from models.studies import make_event


@pytest.fixture(scope="session")
def accel():
    return make_event("accel", max_iter=50)
