"""The simulate stage's pool and reuse change how the propagation runs, never what it gives."""
import multiprocessing
from concurrent.futures import ProcessPoolExecutor

import pytest

from models.params import vehicle_from_config
from pipelines.config import compose_config
from pipelines.sim import simulate_event
from pipelines.simulate import default_workers, propagate_fit_uncertainty

SIGMAS = {"mass_kg": 2.0, "rear.motor.kt_nm_per_a": 0.002, "front.motor.efficiency_map": 0.1}
EVENTS = ("accel", "autocross")


def _cfgs():
    return {ev: compose_config("sim", ["vehicle=wr217e", f"event={ev}"]) for ev in EVENTS}


def test_pool_and_nominal_reuse_give_the_serial_result():
    cfgs = _cfgs()
    serial = propagate_fit_uncertainty("t", EVENTS, vehicle_name="wr217e", sigmas=SIGMAS, cfgs=cfgs)
    car = vehicle_from_config(cfgs["accel"].vehicle)
    nominal = {ev: simulate_event(cfg, car)[1] for ev, cfg in cfgs.items()}
    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("fork")) as pool:
        pooled = propagate_fit_uncertainty("t", EVENTS, vehicle_name="wr217e", sigmas=SIGMAS, cfgs=cfgs,
                                           nominal=nominal, pool=pool)
    assert pooled.as_dict() == serial.as_dict()
    assert serial.evaluations == 1 + 2 * 2 and serial.metrics["accel_time_s"].std > 0


def test_the_nominal_runs_are_read_not_solved_again():
    cfgs = _cfgs()
    car = vehicle_from_config(cfgs["accel"].vehicle)
    nominal = {ev: simulate_event(cfg, car)[1] for ev, cfg in cfgs.items()}
    nominal["accel"] = {**nominal["accel"], "time_s": nominal["accel"]["time_s"] + 1.0}
    u = propagate_fit_uncertainty("t", EVENTS, vehicle_name="wr217e", sigmas={"mass_kg": 2.0}, cfgs=cfgs,
                                  nominal=nominal)
    assert u.metrics["accel_time_s"].value == pytest.approx(nominal["accel"]["time_s"])
    # a nominal run that misses an event is not used
    u = propagate_fit_uncertainty("t", EVENTS, vehicle_name="wr217e", sigmas={"mass_kg": 2.0}, cfgs=cfgs,
                                  nominal={"accel": nominal["accel"]})
    assert u.metrics["accel_time_s"].value == pytest.approx(nominal["accel"]["time_s"] - 1.0)


def test_workers_from_the_environment(monkeypatch):
    monkeypatch.setenv("LAPCAL_SIM_WORKERS", "3")
    assert default_workers() == 3
    monkeypatch.setenv("LAPCAL_SIM_WORKERS", "many")
    with pytest.raises(ValueError, match="LAPCAL_SIM_WORKERS"):
        default_workers()
    monkeypatch.delenv("LAPCAL_SIM_WORKERS")
    assert default_workers() >= 1
