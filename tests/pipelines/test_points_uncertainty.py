"""The points rows' σ: the same propagation runs as the reality table's other metrics
(``propagate_fit_uncertainty(competition=...)``), and the simulate stage's competition knob."""
from __future__ import annotations

import pytest
import yaml

from models.parameter_sets import CONF_DIR
from models.params import vehicle_from_config
from models.studies.points import load_competition
from pipelines.config import compose_config
from pipelines.sim import simulate_event
from pipelines.simulate import propagate_fit_uncertainty, sim_overrides, simulate_testday
from reports import points_row

COMP = load_competition(CONF_DIR / "competition" / "fsae_michigan.yaml")
# a calibrated car: the design WR-217e with lower Kt (4.15 s accel, inside the scoring's
# linear range 3.90 .. 5.85 s)
WEAK = ["vehicle=wr217e", "event=accel", "vehicle.rear.motor.kt_nm_per_a=0.175",
        "vehicle.front.motor.kt_nm_per_a=0.08"]


@pytest.fixture(scope="module")
def cfgs():
    return {"accel": compose_config("sim", WEAK)}


@pytest.fixture(scope="module")
def summaries(cfgs):
    design_cfg = compose_config("sim", ["vehicle=wr217e", "event=accel"])
    out = {}
    for kind, cfg in (("design", design_cfg), ("calibrated", cfgs["accel"])):
        out[kind] = {"accel": simulate_event(cfg, vehicle_from_config(cfg.vehicle))[1]}
    return out


def _propagate(cfgs, sigma_kg):
    return propagate_fit_uncertainty("t", events=("accel",), cfgs=cfgs,
                                     sigmas={"mass_kg": sigma_kg}, competition=COMP)


def test_points_sigma_is_the_time_sigma_through_the_scoring(cfgs, summaries):
    """σ_points = |dP/dt|·σ_t for the linear accel score P = 95.5 (T_max/t − 1)/0.5 + 4.5:
    the points were scored in the same runs as the time, not by a separate formula."""
    u = _propagate(cfgs, 5.0)
    t, p = u.metrics["accel_time_s"], u.metrics["points_accel"]
    t_max = 1.5 * COMP.tmin_s["accel"]
    assert p.value == pytest.approx(95.5 * (t_max / t.value - 1) / 0.5 + 4.5)
    assert p.value == pytest.approx(points_row.car_points(summaries["calibrated"], COMP)["accel"])
    dpdt = 95.5 * t_max / (0.5 * t.value ** 2)
    assert p.std == pytest.approx(dpdt * t.std, rel=0.02)
    assert p.contributions["mass_kg"] < 0  # heavier: slower, fewer points
    assert u.metrics["points_total"].std == pytest.approx(p.std)


def test_interval_contains_the_delta_and_widens_with_the_fit_sigma(cfgs, summaries):
    narrow, wide = (
        {r.event: r for r in points_row.points_rows(
            summaries, COMP, {k: v.as_dict() for k, v in _propagate(cfgs, s).metrics.items()})}
        for s in (2.0, 8.0))
    for rows in (narrow, wide):
        a = rows["accel"]
        assert a.design == 100.0  # the design car beats the reference time: full points
        assert a.delta == pytest.approx(a.calibrated - 100.0) and a.delta < -10
        assert a.interval[0] < a.delta < a.interval[1]
        assert a.largest_contributor == "mass_kg"
    w_n = narrow["accel"].interval[1] - narrow["accel"].interval[0]
    w_w = wide["accel"].interval[1] - wide["accel"].interval[0]
    assert w_w == pytest.approx(4.0 * w_n, rel=0.05)  # first order: σ 4x, interval 4x
    assert wide["total"].delta_std == pytest.approx(wide["accel"].delta_std)


def test_no_competition_no_points_metrics(cfgs):
    u = propagate_fit_uncertainty("t", events=("accel",), cfgs=cfgs, sigmas={"mass_kg": 2.0})
    assert not any(k.startswith("points_") for k in u.metrics)


def test_the_competition_knob(tmp_path):
    assert sim_overrides({"competition": "fs_germany", "model": "bicycle"}, "accel") == \
        ["model=bicycle"]  # chooses the scoring, not a Hydra override
    car = tmp_path / "vehicle" / "calibrated" / "d.yaml"
    car.parent.mkdir(parents=True)
    car.write_text(yaml.safe_dump({"name": "d", "provenance": {"design_vehicle": "wr217e"}}))
    (tmp_path / "competition").mkdir()
    with pytest.raises(FileNotFoundError, match=r"competition/nope\.yaml: no such competition"):
        simulate_testday("d", tmp_path / "out", conf_dir=tmp_path, knobs={"competition": "nope"})
    assert not (tmp_path / "out").exists()  # failed before any run
