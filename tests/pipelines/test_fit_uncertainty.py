"""The simulate stage's uncertainty: which fits it takes, through the day chain, and what it
does with them."""

import pytest
import yaml

from pipelines.simulate import fit_sigmas, propagate_fit_uncertainty


def _car(conf, day, fits, base=None):
    p = conf / "vehicle" / "calibrated" / f"{day}.yaml"
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(yaml.safe_dump({"name": day, "provenance": {
        "test_day": day, "base_test_day": base, "fits": fits}}))


def _fit(se, applied=True, status="ok"):
    return {"std_error": se, "applied": applied, "status": status}


def test_applied_ok_fits_and_the_base_days_for_the_rest(tmp_path):
    _car(tmp_path, "day1", {"rear.motor.kt_nm_per_a": _fit(3e-5),
                            "accumulator.cell_resistance_ohm": _fit(7e-6),
                            "regen_enabled": _fit(None)})
    _car(tmp_path, "day2", {"rear.motor.kt_nm_per_a": _fit(1e-5),
                            "rear.motor.phase_current_limit_a": _fit(0.03),
                            "rear.motor.continuous_current_a": _fit(None, False, "not_observed"),
                            "rear.motor.efficiency_map": _fit(0.001, applied=False)},
         base="day1")
    assert fit_sigmas("day2", tmp_path) == {
        "rear.motor.kt_nm_per_a": 1e-5,                 # day 2's own, not day 1's
        "rear.motor.phase_current_limit_a": 0.03,
        "accumulator.cell_resistance_ohm": 7e-6}        # not fitted on day 2: day 1's
    assert fit_sigmas("nowhere", tmp_path) == {}


def test_propagation_through_the_events():
    u = propagate_fit_uncertainty("t", events=("accel",), vehicle_name="wr217e",
                                  sigmas={"mass_kg": 2.0, "front.motor.efficiency_map": 0.1})
    assert u.sigmas == {"mass_kg": 2.0}  # the map is not one vehicle field
    t = u.metrics["accel_time_s"]
    assert t.std > 0 and t.std == pytest.approx(abs(t.contributions["mass_kg"]))
    assert t.contributions["mass_kg"] > 0  # heavier is slower
    assert "autocross_time_s" not in u.metrics  # only the events asked for
