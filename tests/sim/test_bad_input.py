"""Bad vehicle input gives an error naming the field; never a silently wrong run."""

import pytest

from models.params import VehicleConfigError, vehicle_from_config
from pipelines.config import compose_config, load_vehicle


def _cfg(**changes):
    cfg = compose_config("sim", ["vehicle=wr217e"]).vehicle
    for k, v in changes.items():
        cfg[k] = v
    return cfg


@pytest.mark.parametrize("key,value,field", [
    ("mass_kg", -10.0, "vehicle.mass_kg"),
    ("swd", 1.2, "vehicle.swd"),
    ("cp", -0.1, "vehicle.cp"),
    ("mu_long", 0.0, "vehicle.mu_long"),
    ("load_sensitivity", 1.5, "vehicle.load_sensitivity"),
])
def test_impossible_values_name_the_field(key, value, field):
    with pytest.raises(VehicleConfigError, match=field.replace(".", r"\.")):
        vehicle_from_config(_cfg(**{key: value}))


def test_unknown_parameter_is_rejected():
    d = dict(compose_config("sim", ["vehicle=wr217e"]).vehicle)
    d["mass_kgs"] = 300.0
    with pytest.raises(VehicleConfigError, match="mass_kgs"):
        vehicle_from_config(d)


def test_missing_parameter_is_named():
    from omegaconf import OmegaConf
    d = OmegaConf.to_container(compose_config("sim", ["vehicle=wr217e"]).vehicle)
    del d["wheelbase_m"]
    del d["rear"]["motor"]["kt_nm_per_a"]
    with pytest.raises(VehicleConfigError) as err:
        vehicle_from_config(d)
    assert "vehicle.wheelbase_m" in str(err.value)
    assert "vehicle.rear.motor.kt_nm_per_a" in str(err.value)


def test_wrong_type_is_named():
    with pytest.raises(VehicleConfigError, match="mass_kg"):
        vehicle_from_config(_cfg(mass_kg="heavy"))


def test_motor_current_and_efficiency_checked():
    with pytest.raises(VehicleConfigError, match=r"vehicle\.rear\.transmission_efficiency"):
        load_vehicle("wr217e", ["rear.transmission_efficiency=1.5"])
    with pytest.raises(VehicleConfigError, match=r"vehicle\.front\.motor\.phase_current_limit_a"):
        load_vehicle("wr217e", ["front.motor.phase_current_limit_a=0"])


def test_electrical_limit_needs_motors_and_pack():
    with pytest.raises(VehicleConfigError, match="motor"):
        load_vehicle("traction_limit", ["power_limit.mode=electrical"])
    with pytest.raises(VehicleConfigError, match="accumulator"):
        load_vehicle("wr217e", ["accumulator=null"])


def test_no_propulsion_is_rejected():
    with pytest.raises(VehicleConfigError, match="no propulsion"):
        load_vehicle("wr217e", ["front.driven=false", "rear.driven=false"])
