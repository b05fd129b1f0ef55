"""replace_paths: numbers into float fields by dataclasses.replace, the rest through the schema;
both validated, both the same vehicle."""

import pytest

from models.params import PowerLimitMode, VehicleConfigError, replace_paths, vehicle_to_dict


def test_fast_and_schema_paths_agree(wr217e):
    changes = {"mass_kg": 300, "rear.motor.kt_nm_per_a": 0.175,
               "power_limit.software_limit_w": 40000.0, "accumulator.cell_resistance_ohm": 0.028}
    fast = replace_paths(wr217e, changes)
    # a string value sends the same changes through the config schema
    slow = replace_paths(wr217e, {**changes, "c_d": str(wr217e.c_d)})
    assert vehicle_to_dict(fast) == vehicle_to_dict(slow)
    assert fast.mass_kg == 300.0 and isinstance(fast.mass_kg, float)
    assert fast.power_limit.software_limit_w == 40000.0  # Optional[float] that was None
    assert wr217e.mass_kg != 300.0 and wr217e.power_limit.software_limit_w is None  # a copy


def test_other_values_go_through_the_schema(wr217e):
    v = replace_paths(wr217e, {"accumulator.cells_parallel": 20, "power_limit.mode": "mechanical"})
    assert v.accumulator.cells_parallel == 20 and isinstance(v.accumulator.cells_parallel, int)
    assert v.power_limit.mode is PowerLimitMode.mechanical
    with pytest.raises(VehicleConfigError, match="cells_parallel"):
        replace_paths(wr217e, {"accumulator.cells_parallel": 20.5})


@pytest.mark.parametrize("changes, field", [
    ({"mass_kg": -1.0}, "vehicle.mass_kg"),
    ({"swd": 1.5}, "vehicle.swd"),
    ({"rear.motor.kt_nm_per_a": float("nan")}, "vehicle.rear.motor.kt_nm_per_a"),
    ({"mass_kgg": 1.0}, "vehicle.mass_kgg"),
    ({"rear.motorr.kt_nm_per_a": 1.0}, "vehicle.rear.motorr.kt_nm_per_a"),
])
def test_the_fast_path_validates_and_names_the_field(wr217e, changes, field):
    with pytest.raises(VehicleConfigError, match=field.replace(".", r"\.")):
        replace_paths(wr217e, changes)
