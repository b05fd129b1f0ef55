"""Sensitivity report: signs, finite differences, the guide's variable list."""

import pytest

from models.solvers.accel import run_accel
from models.studies import Variable, variables_from_config, with_params
from models.studies.sensitivity import sensitivity_table
from pipelines.config import compose_config


def test_mass_sensitivity_is_positive_and_a_finite_difference_of_run_accel(wr217e, accel):
    var = Variable("m", "mass_kg", -20.0, "kg")
    row = sensitivity_table(wr217e, [var], accel).iloc[0]
    t0 = run_accel(wr217e, max_iter=50).finish_time_s
    t1 = run_accel(with_params(wr217e, {"mass_kg": 300.0}), max_iter=50).finish_time_s
    assert row["delta_ms"] == pytest.approx((t1 - t0) * 1e3, rel=1e-9)
    assert row["delta_ms"] < 0           # lighter is quicker
    assert row["sensitivity"] > 0         # heavier -> slower [ms/kg]
    assert row["sensitivity_units"] == "ms/kg"


def test_display_units_scale_the_delta(wr217e, accel):
    cm = Variable("CG_z", "cg_height_m", -1.0, "cm", 0.01)
    row = sensitivity_table(wr217e, [cm], accel).iloc[0]
    t_low = accel(with_params(wr217e, {"cg_height_m": 0.24}))["time_s"]
    t0 = accel(wr217e)["time_s"]
    assert row["nominal"] == pytest.approx(25.0)
    assert row["delta_ms"] == pytest.approx((t_low - t0) * 1e3, rel=1e-9)
    assert row["sensitivity"] == pytest.approx(-row["delta_ms"])


def test_default_config_has_the_guides_19_variables_and_runs(wr217e, accel):
    cfg = compose_config("study", ["study=sensitivity"])
    variables = variables_from_config(cfg.study.variables)
    assert len(variables) == 19
    table = sensitivity_table(wr217e, variables, accel, symmetric=True)
    assert list(table["variable"])[:2] == ["m", "mu_long"]
    assert table["delta_ms"].notna().all()
    assert {"central_sensitivity", "curvature_ms", "guide_delta_ms", "sign_agrees"} <= set(table)
    # more grip and a lower CG are quicker: same sign as the guide
    by = table.set_index("variable")
    assert by.loc["mu_long", "delta_ms"] < 0 and by.loc["CG_z", "delta_ms"] < 0
    assert by.loc["mu_long", "sign_agrees"]


def test_energy_metric_is_reported_in_wh(wr217e, accel):
    """A lower software power limit saves terminal energy in the run: positive Wh per kW."""
    var = Variable("P_sw", "power_limit.software_limit_w", -10.0, "kW", 1e3)
    wr = with_params(wr217e, {"power_limit.software_limit_w": 80e3})
    row = sensitivity_table(wr, [var], accel, metric="energy_terminal_wh").iloc[0]
    e0 = accel(wr)["energy_terminal_wh"]
    e1 = accel(with_params(wr, {"power_limit.software_limit_w": 70e3}))["energy_terminal_wh"]
    assert row["delta_Wh"] == pytest.approx(e1 - e0, rel=1e-12) and row["delta_Wh"] < 0
    assert row["sensitivity_units"] == "Wh/kW" and row["sensitivity"] > 0
