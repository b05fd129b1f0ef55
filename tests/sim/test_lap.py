"""Distance-domain lap solver against analytic cases and the accel solver."""

import math

import numpy as np
import pytest

from models.params import G_MPS2, replace_path, replace_paths
from models.solvers.accel import run_accel
from models.solvers.lap import LapError, run_laps
from models.track import circle, load_track, straight
from pipelines.config import load_vehicle


@pytest.fixture(scope="module")
def flat():
    """Constant mu, no aero: the skidpad speed is sqrt(mu_lat g R)."""
    return load_vehicle("traction_limit", ["c_df=0", "c_d=0", "load_sensitivity=0"])


def test_skidpad_speed_is_sqrt_mu_g_r(flat):
    r_m = 9.125
    res = run_laps(flat, circle(r_m), standing_start=False)
    v = math.sqrt(flat.mu_lat * G_MPS2 * r_m)
    np.testing.assert_allclose(res["speed_mps"], v, rtol=1e-4)
    assert res.time_s == pytest.approx(2 * math.pi * r_m / v, rel=1e-4)


def test_skidpad_with_downforce_matches_closed_form(flat):
    car = replace_path(flat, "c_df", 3.0)
    r_m = 9.125
    q = 0.5 * car.air_density_kgpm3 * car.frontal_area_m2 * car.c_df
    v = math.sqrt(car.mu_lat * G_MPS2 * r_m / (1 - car.mu_lat * q * r_m / car.mass_kg))
    res = run_laps(car, circle(r_m), standing_start=False)
    np.testing.assert_allclose(res["speed_mps"], v, rtol=1e-4)


def test_load_sensitivity_and_cg_height_slow_the_skidpad(flat):
    base = run_laps(replace_path(flat, "load_sensitivity", 0.2), circle(9.125),
                    standing_start=False).time_s
    high = run_laps(replace_path(replace_path(flat, "load_sensitivity", 0.2), "cg_height_m", 0.4),
                    circle(9.125), standing_start=False).time_s
    lin = run_laps(flat, circle(9.125), standing_start=False).time_s
    assert lin < base < high  # lateral load transfer costs grip only with load sensitivity


def test_point_mass_skidpad_closed_form_with_load_sensitivity(flat):
    """One lumped contact (guide, Step 1): m v²/R = μ_lat Σ μ(F_z) F_z with F_z = (m g + q v²)/4
    at every tire, μ(F_z) = (F_z / F_ref)^−s, whatever the static weight distribution (the
    lateral force is shared like the load); the point mass is then the fastest of the three
    models, since load transfer costs grip under load sensitivity."""
    from models.solvers.lap import LapSettings
    car = replace_paths(flat, {"c_df": 3.0, "load_sensitivity": 0.2, "swd": 0.6})
    r_m = 9.125
    q = 0.5 * car.air_density_kgpm3 * car.frontal_area_m2 * car.c_df
    v = 10.0
    for _ in range(200):  # fixed point of the closed form
        fz = (car.mass_kg * G_MPS2 + q * v * v) / 4
        f_lat = 4 * car.mu_lat * fz * (fz / car.reference_load_n) ** -car.load_sensitivity
        v = math.sqrt(f_lat * r_m / car.mass_kg)
    times = {m: run_laps(car, circle(r_m), standing_start=False,
                         settings=LapSettings(model=m)) for m in ("point_mass", "bicycle",
                                                                  "two_track")}
    np.testing.assert_allclose(times["point_mass"]["speed_mps"], v, rtol=1e-4)
    assert times["point_mass"].time_s < times["bicycle"].time_s < times["two_track"].time_s


@pytest.mark.parametrize("name", ["wr217e", "traction_limit_80kw"])
def test_straight_equals_the_accel_event(name):
    car = load_vehicle(name)
    t_accel = run_accel(car).finish_time_s
    errs = [abs(run_laps(car, straight(75.0, ds_m=ds)).time_s - t_accel) for ds in (0.5, 0.1)]
    assert errs[1] < 0.005 * t_accel
    assert errs[1] < errs[0]  # converges on the accel solver as ds -> 0


def test_autocross_lap_is_consistent():
    car = load_vehicle("wr217e")
    track = load_track("fsae_autocross")
    res = run_laps(car, track)
    v = res["speed_mps"]
    assert np.all(v <= res["v_corner_mps"] + 1e-6)
    fly = run_laps(car, track, standing_start=False)
    # the lap's time is the integral of ds / v; a standing lap runs on into the flying one
    ds = track.ds_m
    v_next = np.append(v[1:], fly["speed_mps"][0])
    assert res.time_s == pytest.approx(np.sum(2 * ds / (v + v_next)), rel=1e-9)
    assert res["p_terminal_w"].max() <= 80e3 * 1.01
    assert res.max_drive_deficit_n < 0.05 * car.mass_kg * G_MPS2
    assert fly.time_s < res.time_s  # flying lap faster than the standing one
    np.testing.assert_allclose(fly["speed_mps"][-50:], res["speed_mps"][-50:], rtol=1e-3)


def test_endurance_energy_falls_with_software_limit():
    car = load_vehicle("wr217e")
    track = load_track("fsae_autocross")
    runs = {}
    for kw in (80, 40):
        c = replace_path(car, "power_limit.software_limit_w", kw * 1e3)
        runs[kw] = run_laps(c, track, n_laps=3)
    assert runs[40].time_s > runs[80].time_s
    assert sum(runs[40].lap_energy_terminal_wh) < sum(runs[80].lap_energy_terminal_wh)
    assert runs[40]["p_terminal_w"].max() <= 40e3 * 1.01


def test_pack_running_out_warns():
    car = load_vehicle("wr217e", ["accumulator.cell_capacity_ah=0.3"])
    res = run_laps(car, load_track("fsae_autocross"), n_laps=5)
    assert any("runs out" in w for w in res.warnings)
    # the distance where it ran out is where the SOC trace crosses min_soc, within the lap run
    d = res.min_soc_distance_m
    assert d is not None and 0.0 < d < res["distance_m"][-1]
    soc = res["soc"]
    j = int(np.searchsorted(res["distance_m"], d))
    assert soc[j] < car.accumulator.min_soc <= soc[j - 1]
    assert run_laps(load_vehicle("wr217e"), load_track("fsae_autocross")).min_soc_distance_m is None


def test_pack_that_cannot_supply_the_limit_is_rejected():
    car = load_vehicle("wr217e", ["accumulator.cell_resistance_ohm=0.5"])
    with pytest.raises(LapError, match="cannot supply the power limit"):
        run_laps(car, load_track("fsae_autocross"))


def test_reused_endurance_profiles_change_little():
    """Reusing a flying lap's profile while the OCV stays within 2 V (the default) moves the
    result by far less than the effects the pipeline reports; the energy pass stays exact."""
    from models.solvers.lap import LapSettings
    car = load_vehicle("wr217e", ["power_limit.software_limit_w=40000", "accumulator.initial_soc=0.7"])
    track = load_track("fsae_autocross")
    exact = run_laps(car, track, n_laps=6, settings=LapSettings(profile_ocv_tol_v=0.0))
    reuse = run_laps(car, track, n_laps=6)
    assert reuse.profiles_computed < exact.profiles_computed
    assert reuse.time_s == pytest.approx(exact.time_s, rel=1e-3)
    assert sum(reuse.lap_energy_terminal_wh) == pytest.approx(sum(exact.lap_energy_terminal_wh),
                                                              rel=2e-3)
