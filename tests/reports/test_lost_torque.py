"""Torque-speed envelopes: design, calibrated and measured."""
from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd
import pytest

from reports.lost_torque import binned_quantile, envelope_from_run, motor_envelope_nm


def test_motor_envelope_is_kt_imax_below_base_speed_and_zero_past_max(design):
    m = design.rear.motor
    t = motor_envelope_nm(m, [0.0, 100.0, m.max_speed_rpm + 1], 600.0)
    assert t[0] == pytest.approx(m.kt_nm_per_a * m.phase_current_limit_a)
    assert t[1] == pytest.approx(t[0])
    assert t[2] == 0.0


def test_binned_quantile():
    rng = np.random.default_rng(1)
    s = rng.uniform(0, 1000, 20000)
    t = np.where(s < 500, 50.0, 25.0) * rng.uniform(0, 1, s.size)
    c, q, n = binned_quantile(s, t, bin_rpm=100, quantile=0.99, min_samples=20)
    assert c.tolist() == [50 + 100 * i for i in range(10)]
    np.testing.assert_allclose(q[:5], 50 * 0.99, rtol=0.01)
    np.testing.assert_allclose(q[5:], 25 * 0.99, rtol=0.01)
    assert n.sum() == s.size
    c, _, _ = binned_quantile(s[:100], t[:100], bin_rpm=100, min_samples=20)
    assert c.size < 10  # sparse bins are dropped


def _dyno(motor, gear, eta, v_dc=118.0, n=4000, seed=0):
    """A sweep at full current (the controller's limit) over speed; torque measured at the place
    given by gear/eta (gear = 1, eta = 1: the shaft)."""
    rng = np.random.default_rng(seed)
    rpm = rng.uniform(0, 0.95 * motor.max_speed_rpm, n)
    t_motor = motor_envelope_nm(motor, rpm, v_dc) * rng.uniform(0.2, 1.0, n)
    t_motor[: n // 3] = motor_envelope_nm(motor, rpm[: n // 3], v_dc)  # the envelope is driven
    return pd.DataFrame({"time_s": np.arange(n) * 0.01, "motor_speed_rpm": rpm,
                         "shaft_torque_nm": t_motor * gear * eta,
                         "dc_voltage_v": np.full(n, v_dc)})


def test_measured_envelope_matches_the_calibrated_car_and_shows_the_loss(design, weak):
    m = weak.rear.motor
    df = _dyno(m, 1.0, 1.0)
    env = envelope_from_run(df, {"motor": "rear", "measured_at": "shaft", "run": "r"},
                            design, weak)
    assert env.where == "shaft"
    lo = env.speed_rpm < 0.5 * m.max_speed_rpm
    np.testing.assert_allclose(env.measured_nm[lo], env.calibrated_nm[lo], rtol=0.01)
    expect = 1 - (m.kt_nm_per_a * m.phase_current_limit_a) / design.rear.motor.peak_torque_nm
    assert env.lost_pct == pytest.approx(100 * expect, abs=1.0)
    assert env.dc_voltage_v == pytest.approx(118.0)


def test_wheel_envelope_includes_gear_and_efficiency(design, weak):
    eta = 0.85
    w = dataclasses.replace(weak, rear=dataclasses.replace(weak.rear,
                                                           transmission_efficiency=eta))
    df = _dyno(w.rear.motor, w.rear.gear_ratio, eta)
    env = envelope_from_run(df, {"motor": "rear", "measured_at": "wheel", "run": "rw",
                                 "gear_ratio": w.rear.gear_ratio}, design, w)
    assert env.where == "wheel"
    assert env.peak_design_nm == pytest.approx(design.rear.motor.peak_torque_nm
                                               * design.rear.gear_ratio
                                               * design.rear.transmission_efficiency)
    assert env.peak_measured_nm == pytest.approx(env.peak_calibrated_nm, rel=0.01)
    # wheel speed axis: motor speed / gear
    assert env.curve_speed_rpm.max() == pytest.approx(
        max(design.rear.motor.max_speed_rpm, w.rear.motor.max_speed_rpm) / w.rear.gear_ratio,
        rel=0.01)
