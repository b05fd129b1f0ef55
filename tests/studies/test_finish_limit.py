"""The highest endurance power limit the pack lasts at: the bracket the bisection claims, the
trend with pack size, and the two ends (lasts at the rule limit / never lasts). Short endurances
(3 laps) with small cells, so the pack is what limits."""

import numpy as np
import pytest

from models.params import replace_paths
from models.solvers.lap import run_laps
from models.studies.finish_limit import FINISHES, FOUND, NOT_FOUND, describe, finish_limit
from models.studies.power_limit_sweep import Endurance
from models.track import load_track

SHORT = Endurance(laps=3)


@pytest.fixture(scope="module")
def track():
    return load_track("fsae_autocross", ds_m=0.5)


def _lowest_soc(vehicle, track, limit_w):
    v = replace_paths(vehicle, {"power_limit.software_limit_w": limit_w})
    return float(np.min(run_laps(v, track, n_laps=3, standing_start=True).columns["soc"]))


def test_the_limit_lasts_and_one_tolerance_above_does_not(wr217e, track):
    small = replace_paths(wr217e, {"accumulator.cell_capacity_ah": 0.35})
    fl = finish_limit(small, track, SHORT, tol_w=250.0)
    assert fl.status == FOUND and 5e3 < fl.limit_w < 80e3
    floor = small.accumulator.min_soc
    assert fl.soc_floor == floor and fl.min_soc >= floor
    assert fl.min_soc == pytest.approx(_lowest_soc(small, track, fl.limit_w))
    assert _lowest_soc(small, track, fl.limit_w + 250.0) < floor  # the bracket's other end
    assert fl.solves <= 2 + int(np.ceil(np.log2(75e3 / 250.0)))
    assert f"{fl.limit_w / 1e3:.2f} kW" in describe(fl)


def test_a_bigger_pack_lasts_at_a_higher_limit_and_a_margin_lowers_it(wr217e, track):
    limits = [finish_limit(replace_paths(wr217e, {"accumulator.cell_capacity_ah": c}), track,
                           SHORT, tol_w=500.0).limit_w for c in (0.3, 0.35, 0.4)]
    assert limits[0] < limits[1] < limits[2]
    small = replace_paths(wr217e, {"accumulator.cell_capacity_ah": 0.35})
    assert finish_limit(small, track, SHORT, tol_w=500.0, soc_margin=0.05).limit_w < limits[1]


def test_the_ends(wr217e, track):
    fl = finish_limit(wr217e, track, SHORT)  # 3 Ah cells: 3 laps at 80 kW are no problem
    assert fl.status == FINISHES and fl.limit_w == 80e3 and fl.solves == 1
    assert "lasts even at 80 kW" in describe(fl)
    tiny = replace_paths(wr217e, {"accumulator.cell_capacity_ah": 0.05})
    fl = finish_limit(tiny, track, SHORT, lower_w=10e3)
    assert fl.status == NOT_FOUND and fl.limit_w is None and fl.time_s is None
    assert "runs out even at 10 kW" in describe(fl)


def test_bad_settings(wr217e, track):
    with pytest.raises(ValueError, match="electrical"):
        finish_limit(replace_paths(wr217e, {"power_limit.mode": "mechanical"}), track, SHORT)
    with pytest.raises(ValueError, match="lower_w"):
        finish_limit(wr217e, track, SHORT, lower_w=90e3)
