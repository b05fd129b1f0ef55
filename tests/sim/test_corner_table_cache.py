"""The lap solver's corner-speed table cache (models/solvers/lap.py ``_corner_table``): reused for
the same car, model, voltage and size; recomputed when any of them changes; never changes a lap."""

import math

import numpy as np
import pytest

from models.kernel import MODEL_CODES, pack
from models.params import replace_path
from models.solvers import lap
from models.solvers.lap import (
    clear_corner_table_cache,
    corner_speed_table,
    corner_table_cache_info,
    corner_table_key,
    run_laps,
)
from models.track import circle, load_track
from pipelines.config import load_vehicle


@pytest.fixture(scope="module")
def car():
    return load_vehicle("wr217e")


@pytest.fixture(autouse=True)
def _empty_cache():
    clear_corner_table_cache()
    yield
    clear_corner_table_cache()


def _fresh_table(p, model, v_dc, points):
    """The table computed directly by the compiled bisection (no cache)."""
    kappas = np.geomspace(lap.KAPPA_MIN_1PM, 0.5, points)
    v = np.empty(points)
    corner_speed_table(p, model, kappas, v_dc, v)
    return np.log(kappas), np.log(np.maximum(np.minimum(v, lap.V_CEILING_MPS), 1e-3))


def test_a_second_lap_of_the_same_car_reuses_the_table_and_is_identical(car):
    track = circle(20.0)
    first = run_laps(car, track, standing_start=False)
    assert corner_table_cache_info()["misses"] == 1 and corner_table_cache_info()["hits"] == 0
    second = run_laps(load_vehicle("wr217e"), track, standing_start=False)  # an equal, new object
    assert corner_table_cache_info()["hits"] == 1 and corner_table_cache_info()["misses"] == 1
    for name, col in first.columns.items():
        np.testing.assert_array_equal(second.columns[name], col, err_msg=name)


def test_the_table_does_not_depend_on_the_track(car):
    run_laps(car, circle(20.0), standing_start=False)
    run_laps(car, circle(9.125), standing_start=False)
    assert corner_table_cache_info() == {"hits": 1, "misses": 1, "size": 1}


@pytest.mark.parametrize("path, value", [("mu_lat", 1.2), ("mass_kg", 260.0), ("c_df", 2.0),
                                         ("load_sensitivity", 0.1),
                                         ("rear.motor.kt_nm_per_a", 0.15),
                                         ("accumulator.cells_series", 120)])
def test_any_vehicle_change_is_a_new_table(car, path, value):
    track = circle(20.0)
    run_laps(car, track, standing_start=False)
    other = replace_path(car, path, value)
    res = run_laps(other, track, standing_start=False)
    assert corner_table_cache_info()["misses"] == 2, path
    # and the lap equals the one solved with its own table, computed without the cache
    p = pack(other.validate())
    logk, logv = lap._corner_table(p, MODEL_CODES["two_track"], _ocv(other), 160)
    fk, fv = _fresh_table(p, MODEL_CODES["two_track"], _ocv(other), 160)
    np.testing.assert_array_equal(logk, fk)
    np.testing.assert_array_equal(logv, fv)
    assert np.isfinite(res.time_s)


def _ocv(vehicle):
    from models.accumulator import ocv_v
    p = pack(vehicle.validate())
    return float(ocv_v(p.ocv_soc, p.ocv_cell, p.n_series, p.soc0))


def test_key_covers_voltage_model_size_and_the_ocv_table(car):
    p = pack(car.validate())
    k = corner_table_key(p, 2, 500.0, 160)
    assert k == corner_table_key(pack(load_vehicle("wr217e").validate()), 2, 500.0, 160)
    assert k != corner_table_key(p, 1, 500.0, 160)
    assert k != corner_table_key(p, 2, 499.0, 160)
    assert k != corner_table_key(p, 2, 500.0, 161)
    q = p._replace(ocv_cell=p.ocv_cell + 0.01)
    assert k != corner_table_key(q, 2, 500.0, 160)
    hash(k)


def test_initial_soc_changes_the_voltage_and_so_the_table(car):
    track = circle(20.0)
    run_laps(car, track, standing_start=False)
    run_laps(replace_path(car, "accumulator.initial_soc", 0.5), track, standing_start=False)
    assert corner_table_cache_info()["misses"] == 2


def test_cached_tables_are_copies_callers_cannot_corrupt(car):
    p = pack(car.validate())
    a = lap._corner_table(p, 2, 500.0, 160)
    a[1][:] = 0.0
    b = lap._corner_table(p, 2, 500.0, 160)
    assert corner_table_cache_info()["hits"] == 1
    np.testing.assert_array_equal(b[1], _fresh_table(p, 2, 500.0, 160)[1])


def test_cache_is_bounded():
    p = pack(load_vehicle("traction_limit").validate())
    for i in range(lap.CORNER_CACHE_SIZE + 5):
        lap._corner_table(p, 2, 400.0 + i, 8)
    assert corner_table_cache_info()["size"] == lap.CORNER_CACHE_SIZE


def test_autocross_lap_is_unchanged_by_a_warm_cache(car):
    track = load_track("fsae_autocross", ds_m=0.5)
    cold = run_laps(car, track)
    warm = run_laps(car, track)
    assert corner_table_cache_info()["hits"] == 1
    assert warm.time_s == cold.time_s and math.isfinite(cold.time_s)
    np.testing.assert_array_equal(warm["speed_mps"], cold["speed_mps"])


def test_backward_pass_is_shared_by_an_endurances_profiles_and_changes_nothing(car):
    from models.params import replace_paths
    from models.solvers.lap import backward_pass_cache_info, backward_profile, speed_profile

    track = load_track("fsae_autocross", ds_m=0.5)
    endu = replace_paths(car, {"power_limit.software_limit_w": 40e3})
    res = run_laps(endu, track, n_laps=4)
    info = backward_pass_cache_info()
    assert res.profiles_computed >= 3  # standing + the flying profiles the OCV band needs
    assert info["misses"] == 1 and info["hits"] >= 1
    # the split passes give what the one-call speed_profile gives, to the bit
    p = pack(endu.validate())
    n = track.curvature_1pm.size
    kappa, grade = track.curvature_1pm.astype(float), track.grade_rad.astype(float)
    logk, logv = lap._corner_table(p, 2, _ocv(endu), 160)
    ilim = np.tile(np.array(p.i_max), (n, 1))
    v1, vc1, fx1, full1 = np.empty(n), np.empty(n), np.zeros((n, 4)), np.zeros(n)
    bad1 = speed_profile(p, 2, kappa, grade, track.ds_m, True, 0.0, logk, logv, 0.9, True, 1e-6, 50,
                         0.02, 20, ilim, v1, vc1, fx1, full1)
    vc2, bwd = np.empty(n), np.empty(n)
    bad_b, i0 = backward_profile(p, 2, kappa, grade, track.ds_m, True, logk, logv, 1e-6, 50, vc2,
                                 bwd)
    v2, fx2, full2 = np.empty(n), np.zeros((n, 4)), np.zeros(n)
    bad2 = lap.forward_profile(p, 2, kappa, grade, track.ds_m, True, 0.0, i0, bad_b, bwd, vc2, 0.9,
                               True, 1e-6, 50, 0.02, 20, ilim, v2, fx2, full2)
    assert bad1 == bad2
    for a, b in ((v1, v2), (vc1, vc2), (fx1, fx2), (full1, full2)):
        np.testing.assert_array_equal(a, b)


def test_backward_pass_key_covers_the_track(car):
    from models.solvers.lap import backward_pass_cache_info

    run_laps(car, circle(20.0), standing_start=False)
    run_laps(car, circle(25.0), standing_start=False)
    run_laps(car, circle(20.0), standing_start=False)
    assert backward_pass_cache_info() == {"hits": 1, "misses": 2, "size": 2}
