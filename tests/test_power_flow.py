"""Accel power-flow breakdown (guide, "Accumulator Energy Determination"): the curves are ordered
along the chain, each gap is the loss the model says it is, and the energy adds up."""

import json

import numpy as np
import pytest

from models.solvers.accel import run_accel
from pipelines.config import load_vehicle
from reports.power_flow import power_flow, power_flow_summary, write_power_flow_plot


@pytest.fixture(scope="module", params=["wr217e", "wr217e_lossy_inverter"])
def case(request):
    overrides = ["power_limit.split=optimal"]
    if request.param == "wr217e_lossy_inverter":
        overrides += ["front.motor.inverter_efficiency=0.96", "rear.motor.inverter_efficiency=0.97",
                      "front.transmission_efficiency=0.9"]
    vehicle = load_vehicle("wr217e", overrides)
    return vehicle, run_accel(vehicle)


def test_curves_are_ordered(case):
    vehicle, res = case
    pf = power_flow(res, vehicle)
    tol = 1e-6 * np.max(pf["cells_w"])
    assert np.all(pf["cells_w"] >= pf["terminal_w"] - tol)
    assert np.all(pf["terminal_w"] >= pf["mech_w"] - tol)  # mechanical = shafts x eta
    assert np.all(pf["mech_w"] >= pf["net_w"] - tol)
    moving = pf["speed_mps"] > 1.0
    assert np.all(pf["cells_w"][moving] > pf["terminal_w"][moving])  # the pack always loses some
    assert np.all(pf["terminal_w"][moving] > pf["mech_w"][moving])


def test_gaps_are_the_modelled_losses(case):
    vehicle, res = case
    pf = power_flow(res, vehicle)
    scale = np.max(pf["cells_w"])
    np.testing.assert_allclose(pf["cells_w"] - pf["pack_loss_w"], pf["terminal_w"],
                               atol=1e-9 * scale)
    np.testing.assert_allclose(
        pf["terminal_w"] - pf["motor_loss_w"] - pf["transmission_loss_w"], pf["mech_w"],
        atol=1e-9 * scale)
    # the pack loss is I^2 R of the pack current
    r_pack = vehicle.accumulator.resistance_ohm
    np.testing.assert_allclose(pf["pack_loss_w"], res["pack_current_a"] ** 2 * r_pack,
                               rtol=1e-9, atol=1e-9)


def test_energy_is_consistent(case):
    vehicle, res = case
    s = power_flow_summary(res, vehicle)
    chain = (s.energy_pack_loss_j + s.energy_motor_loss_j + s.energy_transmission_loss_j
             + s.energy_drag_j + s.energy_rolling_j + s.kinetic_energy_at_finish_j)
    # the semi-implicit Euler step is first order: 0.1 % of the 75 m energy budget
    assert chain == pytest.approx(s.energy_cells_j, rel=1e-3)
    assert s.energy_mech_j - s.energy_drag_j - s.energy_rolling_j == pytest.approx(
        s.kinetic_energy_at_finish_j, rel=1e-3)
    assert s.energy_terminal_j == pytest.approx(s.energy_cells_j - s.energy_pack_loss_j,
                                                rel=1e-12)


def test_summary_at_the_power_limit(case):
    vehicle, res = case
    s = power_flow_summary(res, vehicle)
    assert s.peak_terminal_w == pytest.approx(vehicle.power_limit.effective_limit_w, rel=1e-6)
    # battery efficiency at the cells' peak is the terminal/cell ratio there, below 1
    assert 0.5 < s.battery_efficiency_at_peak < 1.0
    assert s.pack_loss_at_peak_w == pytest.approx(
        s.peak_cells_w * (1.0 - s.battery_efficiency_at_peak), rel=1e-9)
    v = res.finish_speed_mps
    drag = 0.5 * vehicle.air_density_kgpm3 * vehicle.c_d * vehicle.frontal_area_m2 * v ** 3
    assert s.drag_power_at_finish_w == pytest.approx(drag, rel=2e-3)


def test_plot_and_json_written(case, tmp_path):
    vehicle, res = case
    png, js = write_power_flow_plot(res, vehicle, tmp_path / "pf")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    data = json.loads(js.read_text())
    assert data["battery_efficiency_at_peak"] == pytest.approx(
        power_flow_summary(res, vehicle).battery_efficiency_at_peak)


def test_no_electrical_model_is_refused():
    vehicle = load_vehicle("traction_limit_80kw")
    res = run_accel(vehicle)
    with pytest.raises(ValueError, match="no electrical model"):
        power_flow(res, vehicle)
