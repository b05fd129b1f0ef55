"""Cell capacity from the coulomb count over the BMS SOC drop."""

import math

import numpy as np
import pandas as pd
import pytest

from calibration.pack_capacity import fit_cell_capacity
from calibration.results import FitStatus


def test_recovers_the_cell_capacity(car, track):
    fit = fit_cell_capacity(track, cells_parallel=car.pack.cells_parallel)
    assert fit.status is FitStatus.OK
    assert fit.value == pytest.approx(car.pack.cell_capacity_ah, rel=0.02)
    assert fit.ci[0] <= car.pack.cell_capacity_ah <= fit.ci[1]
    assert "BMS SOC" in fit.method and fit.n_samples == len(track)


def test_exact_on_a_noise_free_constant_current_run():
    t = np.arange(0.0, 1000.0, 0.5)
    q_pack = 80.0  # Ah, 4 cells in parallel -> 20 Ah each
    i = np.full(t.size, 60.0)
    soc = 0.9 - np.concatenate([[0.0], np.cumsum(0.5 * (i[1:] + i[:-1]) * np.diff(t))]) \
        / (3600 * q_pack)
    fit = fit_cell_capacity(pd.DataFrame({"time_s": t, "pack_current_a": i, "soc": soc}),
                            cells_parallel=4, current_gain_rel_std=0.01)
    assert fit.value == pytest.approx(20.0, rel=1e-9)
    assert fit.std_error == pytest.approx(20.0 * 0.01, rel=1e-3)  # the gain error dominates


def test_small_soc_drop_is_not_observed(car, track):
    short = track.iloc[:200]
    fit = fit_cell_capacity(short, cells_parallel=car.pack.cells_parallel)
    assert fit.status is FitStatus.NOT_OBSERVED and "fell by only" in fit.reason
    assert math.isnan(fit.value)


def test_missing_soc_channel_is_named(track):
    fit = fit_cell_capacity(track.drop(columns=["soc"]), cells_parallel=4)
    assert fit.status is FitStatus.NOT_OBSERVED and "soc" in fit.reason


def test_noisy_bms_is_not_identifiable(car, track):
    noisy = track.copy()
    noisy["soc"] = noisy["soc"] + np.random.default_rng(1).normal(0, 0.05, len(noisy))
    fit = fit_cell_capacity(noisy, cells_parallel=car.pack.cells_parallel)
    assert fit.status is FitStatus.NOT_IDENTIFIABLE and "relative std error" in fit.reason


def test_soc_clipped_at_zero_is_cut_not_counted(car, track):
    """A BMS that reports 0 once the pack is empty: the charge drawn after that is not counted,
    so the estimate is unchanged instead of biased high."""
    ref = fit_cell_capacity(track, cells_parallel=car.pack.cells_parallel)
    clipped = track.copy()
    floor = float(np.quantile(clipped["soc"], 0.3))  # pretend the pack emptied there
    clipped["soc"] = (clipped["soc"] - floor).clip(lower=0.0) + 0.0
    fit = fit_cell_capacity(clipped, cells_parallel=car.pack.cells_parallel)
    assert fit.status is FitStatus.OK
    assert fit.value == pytest.approx(ref.value, rel=0.03)
    assert fit.diagnostics["per_run"][0]["soc_empty_from_s"] is not None
    assert fit.n_samples < 0.8 * len(track)
