"""Kt recovery (guide values, random draws), saturation/transient rules, identifiability paths."""

import numpy as np
import pytest

from calibration.results import FitStatus
from calibration.runs import DynoRun
from calibration.torque_constant import fit_torque_constant
from tests.calibration import synthetic as syn

K_SE = 3.0  # "within its stated uncertainty": |error| ≤ 3 standard errors


def check(r, truth, rel=0.02):
    assert r.status is FitStatus.OK, r.reason
    assert abs(r.value - truth) <= rel * truth, (r.value, truth)
    assert abs(r.value - truth) <= K_SE * r.std_error, (r.value, truth, r.std_error)
    assert r.ci[0] < r.value < r.ci[1] and r.ci_level == 0.95


@pytest.mark.parametrize("axle", ["front", "rear"])
def test_guide_values(car, dyno, kt_fits, axle):
    m = getattr(car, axle)
    r = kt_fits[axle]
    check(r, m.kt_nm_per_a)
    assert r.diagnostics["offset_nm"] == pytest.approx(-m.friction_nm, abs=0.05)
    # saturation at the 200 A limit and the transients were excluded by the stated rules
    assert r.diagnostics["excluded"]["saturated"] > 0 and r.diagnostics["excluded"]["transient"] > 0
    i_used = r.x[r.mask]
    assert i_used.max() < m.peak_limit_a - 4.0
    assert r.n_samples == r.mask.sum() == r.residuals.size


@pytest.mark.parametrize("seed", [1, 2, 3, 4])
def test_random_draws(seed):
    rng = np.random.default_rng(seed)
    kt = rng.uniform(0.06, 0.3)
    m = syn.MotorTruth(kt_nm_per_a=kt, kt_design_nm_per_a=kt * rng.uniform(1.0, 1.3),
                       peak_limit_a=rng.uniform(150, 260), continuous_limit_a=300,
                       friction_nm=rng.uniform(0, 0.5))
    m.continuous_limit_a = m.peak_limit_a
    df = syn.dyno_run(m, seed=100 + seed, outlier_fraction=0.02)
    check(fit_torque_constant(df, kt_design_nm_per_a=m.kt_design_nm_per_a), kt)


def test_plateau_rule_without_command(car):
    df = syn.dyno_run(car.rear, seed=5).drop(columns="torque_cmd_nm")
    r = fit_torque_constant(df)
    check(r, car.rear.kt_nm_per_a)
    assert r.diagnostics["saturation"][0]["plateau_a"] == pytest.approx(200.0, abs=3)


def test_never_leaves_saturation(car):
    df = syn.dyno_run(car.rear, seed=6, currents_a=(230, 260, 300), speeds_rpm=(2000,))
    df = df[df["time_s"] < 4.5]  # no zero-current step: saturated throughout
    df = df[df["phase_current_a"] > 150]
    r = fit_torque_constant(df, kt_design_nm_per_a=car.rear.kt_design_nm_per_a)
    assert r.status is FitStatus.NOT_OBSERVED
    assert "saturated" in r.reason and np.isnan(r.value)


def test_single_current_level_not_identifiable(car):
    df = syn.dyno_run(car.rear, seed=7, currents_a=(120,), speeds_rpm=(1500, 3000), hold_s=3)
    df = df[df["phase_current_a"] > 60]
    r = fit_torque_constant(df, kt_design_nm_per_a=car.rear.kt_design_nm_per_a, min_current_a=60)
    assert r.status is FitStatus.NOT_IDENTIFIABLE
    assert "correlated" in r.reason or "span" in r.reason


def test_magnetic_saturation_is_residual_structure(car):
    df = syn.dyno_run(car.rear, seed=8).copy()
    i = df["phase_current_a"].to_numpy()
    df["shaft_torque_nm"] -= 0.0006 * np.clip(i - 90, 0, None) ** 2  # Kt droops above 90 A
    r = fit_torque_constant(df, kt_design_nm_per_a=car.rear.kt_design_nm_per_a)
    assert r.status is FitStatus.NOT_IDENTIFIABLE and "residual structure" in r.reason


def test_wheel_hub_runs(car, dyno):
    m = car.rear
    w = dyno["rear"]["wheel"]
    conf = fit_torque_constant(DynoRun(w, measured_at="wheel", gear_ratio=m.gear_ratio),
                               kt_design_nm_per_a=m.kt_design_nm_per_a)
    assert conf.status is FitStatus.NOT_IDENTIFIABLE and "confounded" in conf.reason
    assert np.isnan(conf.value)
    prod = m.kt_nm_per_a * m.transmission_efficiency
    assert conf.diagnostics["kt_times_eta_nm_per_a"] == pytest.approx(prod, rel=0.02)
    known = fit_torque_constant(DynoRun(w, measured_at="wheel", gear_ratio=m.gear_ratio,
                                        transmission_efficiency=0.85,
                                        transmission_efficiency_std=0.005),
                                kt_design_nm_per_a=m.kt_design_nm_per_a)
    check(known, m.kt_nm_per_a)
    assert known.std_error > 0.005 / 0.85 * m.kt_nm_per_a * 0.9  # η error propagated
    # mixed: the shaft run is used, the unknown-η wheel run ignored (and said so)
    mixed = fit_torque_constant([DynoRun(dyno["rear"]["shaft"]),
                                 DynoRun(w, measured_at="wheel", gear_ratio=m.gear_ratio)],
                                kt_design_nm_per_a=m.kt_design_nm_per_a)
    check(mixed, m.kt_nm_per_a)
    assert not mixed.mask[len(dyno["rear"]["shaft"]):].any()
    assert any("ignored" in n for n in mixed.diagnostics["notes"])


def test_missing_channel_not_observed(car):
    df = syn.dyno_run(car.rear, seed=9).drop(columns="shaft_torque_nm")
    r = fit_torque_constant(df)
    assert r.status is FitStatus.NOT_OBSERVED and "shaft_torque_nm" in r.reason


def test_max_current_option_and_plot(car, dyno):
    r = fit_torque_constant(dyno["rear"]["shaft"], kt_design_nm_per_a=0.217, max_current_a=150)
    assert r.x[r.mask].max() <= 150
    check(r, car.rear.kt_nm_per_a)
    ax = r.plot()
    assert ax.get_xlabel().startswith("phase current")
