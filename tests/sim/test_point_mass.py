"""Step 1 of the guide: Parts A, B and C against their closed forms."""

import math

import numpy as np
import pytest

from models.params import G_MPS2, Motor, replace_path
from models.solvers.accel import run_accel


def test_part_a_velocity_is_mu_g_t(bare):
    res = run_accel(bare, model="point_mass")
    t, v = res["time_s"], res["speed_mps"]
    np.testing.assert_allclose(res["accel_mps2"], bare.mu_long * G_MPS2, rtol=1e-12)
    np.testing.assert_allclose(v, bare.mu_long * G_MPS2 * t, rtol=1e-9, atol=1e-12)
    # position is quadratic: 75 m at t = sqrt(2 x / (mu g)) up to the O(dt) Euler offset
    t_exact = math.sqrt(2 * 75.0 / (bare.mu_long * G_MPS2))
    assert abs(res.finish_time_s - t_exact) < 1e-3


def test_part_a_mass_cancels(bare):
    heavy = replace_path(bare, "mass_kg", 500.0)
    assert run_accel(heavy, model="point_mass").finish_time_s == pytest.approx(
        run_accel(bare, model="point_mass").finish_time_s, abs=1e-12)


def _part_b_speed(t, alpha, beta):
    """Closed form of dv/dt = alpha + beta v^2, v(0) = 0."""
    if beta > 0:
        return math.sqrt(alpha / beta) * math.tan(math.sqrt(alpha * beta) * t)
    b = -beta
    return math.sqrt(alpha / b) * math.tanh(math.sqrt(alpha * b) * t)


@pytest.mark.parametrize("c_df,c_d", [(3.0, 1.5), (0.0, 1.5), (1.0, 3.0)])
def test_part_b_matches_closed_form(bare, c_df, c_d):
    car = replace_path(replace_path(bare, "c_df", c_df), "c_d", c_d)
    alpha = car.mu_long * G_MPS2
    beta = 0.5 * car.air_density_kgpm3 * car.frontal_area_m2 * (car.mu_long * c_df - c_d) / car.mass_kg
    errs = []
    for dt in (2e-3, 1e-3, 5e-4):
        res = run_accel(car, model="point_mass", dt_s=dt)
        t_end = res["time_s"][-1]
        exact = _part_b_speed(t_end, alpha, beta)
        errs.append(abs(res["speed_mps"][-1] - exact) / exact)
    assert errs[1] < 1e-3  # relative speed error at the finish with the guide's dt
    assert errs[2] < errs[1] < errs[0]  # converges as dt -> 0
    assert errs[1] / errs[2] == pytest.approx(2.0, rel=0.2)  # first order, as Euler must be


def test_part_c_motor_and_power_limits(bare):
    motor = Motor(name="m", kt_nm_per_a=0.2, phase_current_limit_a=200.0, peak_power_w=15000.0,
                  max_speed_rpm=1e6, ke_v_per_radps=1e-6)
    car = bare
    for axle in ("front", "rear"):
        car = replace_path(car, f"{axle}.motor", motor)
        car = replace_path(car, f"{axle}.gear_ratio", 4.0)
        car = replace_path(car, f"{axle}.transmission_efficiency", 1.0)
    res = run_accel(car, model="point_mass")
    v = res["speed_mps"]
    f_torque = 4 * 0.2 * 200.0 * 4.0 / car.tire_radius_m  # 4 motors, T N / r
    v_corner = 4 * 15000.0 / f_torque
    low = (v > 0.1) & (v < 0.95 * v_corner)
    high = v > 1.05 * v_corner
    assert low.any() and high.any()
    force = res["accel_mps2"] * car.mass_kg
    np.testing.assert_allclose(force[low], f_torque, rtol=1e-9)
    np.testing.assert_allclose(force[high] * v[high], 4 * 15000.0, rtol=1e-9)
    assert f_torque < car.mu_long * car.mass_kg * G_MPS2  # motor, not grip, limits
