"""Shared synthetic data (session-scoped: generated once) for the calibration tests."""

import matplotlib
import pytest

from calibration.runs import TrackVehicle
from calibration.torque_constant import fit_torque_constant
from tests.calibration import synthetic as syn

matplotlib.use("Agg")

SPEEDS = (1000, 2500, 4000, 5500)


@pytest.fixture(scope="session")
def car():
    return syn.CarTruth()


@pytest.fixture(scope="session")
def dyno(car):
    """Shaft and wheel-hub sweeps of the front and rear motors (guide reality values)."""
    out = {}
    for axle, m in (("front", car.front), ("rear", car.rear)):
        out[axle] = {"shaft": syn.dyno_run(m, seed=11, speeds_rpm=SPEEDS),
                     "wheel": syn.dyno_run(m, seed=12, speeds_rpm=SPEEDS, measured_at="wheel")}
    return out


@pytest.fixture(scope="session")
def kt_fits(car, dyno):
    return {axle: fit_torque_constant(dyno[axle]["shaft"],
                                      kt_design_nm_per_a=getattr(car, axle).kt_design_nm_per_a)
            for axle in ("front", "rear")}


@pytest.fixture(scope="session")
def track(car):
    return syn.track_log(car, seed=21, duration_s=300.0)


def track_vehicle(car, **kw):
    base = dict(mass_kg=car.mass_kg, wheel_radius_m=car.wheel_radius_m,
                gear_ratio={"front": car.front.gear_ratio, "rear": car.rear.gear_ratio},
                cd_a_m2=car.cd_a_m2, cl_a_m2=car.cl_a_m2, rho_kgpm3=car.rho_kgpm3, crr=car.crr,
                mass_std_kg=2.0, cd_a_std_m2=0.03, crr_std=0.001)
    base.update(kw)
    return TrackVehicle(**base)
