import pytest

from pipelines.config import load_vehicle


@pytest.fixture(scope="session")
def bare():
    """Point-mass Part A car: ideal AWD, no aero, constant mu."""
    return load_vehicle("traction_limit", ["c_df=0", "c_d=0", "load_sensitivity=0"])
