"""Event registry, the fast accel metric path, and the parameter setter."""

import dataclasses
import math

import pytest

from models.events import accel_summary
from models.params import VehicleConfigError, replace_path
from models.solvers.accel import run_accel
from models.studies import EVENTS, Event, make_event, register_event, with_params
from models.studies.parameters import get_param


@pytest.mark.parametrize("name", ["wr217e", "tl80", "tl"])
def test_accel_metrics_equal_run_accel_and_summary(name, request):
    car = request.getfixturevalue(name)
    m = make_event("accel", max_iter=50)(car)
    res = run_accel(car, max_iter=50)
    s = accel_summary(res, car)
    assert m["time_s"] == res.finish_time_s
    assert m["final_speed_mps"] == res.finish_speed_mps
    assert m["peak_accel_g"] == s["peak_accel_g"]
    assert m["peak_mech_power_kw"] == s["peak_mech_power_kw"]
    if s["energy_terminal_wh"] is None:
        assert math.isnan(m["energy_terminal_wh"])
    else:
        assert m["energy_terminal_wh"] == pytest.approx(s["energy_terminal_wh"], rel=1e-12)


def test_accel_metrics_do_not_depend_on_the_previous_run(wr217e, tl, accel):
    first = accel(wr217e)
    accel(tl)  # the trace buffer is reused
    assert accel(wr217e) == first


def test_car_that_cannot_finish_reports_nan_not_an_exception(wr217e):
    short = make_event("accel", max_time_s=1.0, max_iter=50)
    m = short(wr217e)
    assert math.isnan(m["time_s"]) and "failed" in m


def test_unknown_event_is_rejected():
    with pytest.raises(ValueError, match="accel"):
        Event("no_such_event")


def test_registered_event_is_callable_with_its_settings(wr217e):
    @register_event("_test_mass_event")
    def mass_event(vehicle, factor=1.0):
        return {"weight_n": vehicle.mass_kg * 9.80665 * factor}

    try:
        ev = make_event("_test_mass_event", factor=2.0)
        assert ev(wr217e)["weight_n"] == pytest.approx(320 * 9.80665 * 2)
        assert ev.key() == {"event": "_test_mass_event", "factor": 2.0}
    finally:
        EVENTS.pop("_test_mass_event")


def test_with_params_matches_replace_path_and_leaves_original(wr217e):
    a = with_params(wr217e, {"rear.gear_ratio": 4.0, "mu_long": 1.6})
    b = replace_path(replace_path(wr217e, "rear.gear_ratio", 4.0), "mu_long", 1.6)
    assert dataclasses.asdict(a) == dataclasses.asdict(b)
    assert wr217e.rear.gear_ratio == 4.5 and wr217e.mu_long == 1.4


def test_with_params_keeps_integers_and_rejects_fractions(wr217e):
    v = with_params(wr217e, {"accumulator.cells_series": 31.0})
    assert v.accumulator.cells_series == 31 and isinstance(v.accumulator.cells_series, int)
    with pytest.raises(VehicleConfigError, match="integer"):
        with_params(wr217e, {"accumulator.cells_series": 30.5})


def test_with_params_validates_and_names_bad_paths(wr217e):
    with pytest.raises(VehicleConfigError, match="swd"):
        with_params(wr217e, {"swd": 1.2})
    with pytest.raises(VehicleConfigError, match="rear.gear_ration"):
        with_params(wr217e, {"rear.gear_ration": 4.0})


def test_peak_torque_sets_phase_current_through_kt(wr217e):
    v = with_params(wr217e, {"front.motor.kt_nm_per_a": 0.12, "front.motor.peak_torque_nm": 30.0})
    assert v.front.motor.phase_current_limit_a == pytest.approx(30.0 / 0.12)
    assert get_param(v, "front.motor.peak_torque_nm") == pytest.approx(30.0)


def test_kt_at_fixed_torque_moves_current_not_torque(wr217e):
    v = with_params(wr217e, {"rear.motor.kt_fixed_torque_nm_per_a": 0.197})
    assert v.rear.motor.kt_nm_per_a == 0.197
    assert v.rear.motor.peak_torque_nm == pytest.approx(wr217e.rear.motor.peak_torque_nm)
    assert v.rear.motor.phase_current_limit_a > wr217e.rear.motor.phase_current_limit_a
    assert get_param(wr217e, "rear.motor.kt_fixed_torque_nm_per_a") == 0.217


def test_lower_rear_kt_at_fixed_torque_raises_top_speed_and_is_quicker(wr217e, accel):
    """The rear motors hit their back-EMF speed before 75 m: a lower ke lets them run on."""
    base = accel(wr217e)
    low = accel(with_params(wr217e, {"rear.motor.kt_fixed_torque_nm_per_a": 0.197}))
    assert low["final_speed_mps"] > base["final_speed_mps"]
    assert low["time_s"] < base["time_s"]
