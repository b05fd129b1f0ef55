"""A mechanical power limit with the optimal split: the limit holds, and the split shares the
force it allows front/rear with no more DC power than the proportional split (the optimal
branch used to enforce only the pack's limit, so a mechanical cap on a car with motors and a
pack was ignored: 82 kW at an 80 kW limit, 82 kW in an endurance at 40 kW)."""

import pytest

from models.params import replace_paths
from models.solvers.accel import run_accel
from models.solvers.lap import run_laps
from models.track import load_track


@pytest.fixture(scope="module")
def mech(wr217e):
    return {split: replace_paths(wr217e, {"power_limit.mode": "mechanical",
                                          "power_limit.split": split})
            for split in ("optimal", "proportional")}


def test_accel_holds_the_mechanical_limit(mech):
    for split, car in mech.items():
        res = run_accel(car)
        assert res["p_mech_w"].max() == pytest.approx(80e3, rel=1e-9), split
    opt, prop = run_accel(mech["optimal"]), run_accel(mech["proportional"])
    # the same mechanical power at the limit, with less from the pack
    assert opt.finish_time_s == pytest.approx(prop.finish_time_s, abs=5e-3)
    assert opt["p_terminal_w"].max() <= prop["p_terminal_w"].max() + 1.0


def test_endurance_software_limit_holds_with_the_optimal_split(mech):
    track = load_track("fsae_autocross", ds_m=0.5)
    out = {}
    for split, car in mech.items():
        car = replace_paths(car, {"power_limit.software_limit_w": 40e3})
        res = run_laps(car, track, n_laps=2, standing_start=True)
        assert res["p_mech_w"].max() <= 40e3 * (1 + 1e-9), split
        out[split] = res
    e = {k: sum(r.lap_energy_terminal_wh) for k, r in out.items()}
    assert e["optimal"] < e["proportional"]
    assert out["optimal"].time_s == pytest.approx(out["proportional"].time_s, rel=1e-3)
