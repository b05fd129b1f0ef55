"""params.yaml `simulate` knobs -> Hydra overrides of the simulate stage (`dvc exp run -S`)."""

from pathlib import Path

import pytest

from pipelines.config import compose_config
from pipelines.sim import run_event
from pipelines.simulate import load_sim_section, sim_overrides

REPO = Path(__file__).resolve().parents[2]


def test_bundled_params_file_changes_nothing():
    knobs = load_sim_section(REPO / "params.yaml")
    assert knobs, "params.yaml has a simulate section"
    for event in ("accel", "autocross", "endurance"):
        assert sim_overrides(knobs, event) == []


def test_knobs_map_to_overrides_of_their_event_only():
    knobs = {"model": "bicycle", "ds_m": 1.0,
             "endurance": {"software_limit_w": 35000, "track": "norisring", "laps": None},
             "autocross": {"track": None},
             "vehicle": {"mass_kg": 290, "rear": {"gear_ratio": 4.2, "motor": None}}}
    common = ["model=bicycle", "ds_m=1.0", "vehicle.mass_kg=290", "vehicle.rear.gear_ratio=4.2"]
    assert sorted(sim_overrides(knobs, "endurance")) == sorted(
        common + ["event.software_limit_w=35000", "track=norisring"])
    assert sorted(sim_overrides(knobs, "autocross")) == sorted(common)


@pytest.mark.parametrize("knobs, where", [
    ({"modle": "bicycle"}, "simulate.modle"),
    ({"endurance": {"software_limit": 1}}, "simulate.endurance.software_limit"),
    ({"accel": 3}, "simulate.accel"),
    ({"vehicle": [1, 2]}, "simulate.vehicle"),
])
def test_misspelt_knobs_name_the_file_and_key(knobs, where):
    with pytest.raises(ValueError, match=rf"myparams.yaml: {where}"):
        sim_overrides(knobs, "endurance", "myparams.yaml")


def test_endurance_knobs_reach_the_solver(tmp_path):
    knobs = {"endurance": {"software_limit_w": 30000, "distance_km": 2.0},
             "vehicle": {"mass_kg": 320}}
    cfg = compose_config("sim", ["vehicle=wr217e", "event=endurance", "plots=false"]
                         + sim_overrides(knobs, "endurance"))
    assert cfg.vehicle.mass_kg == 320
    summary = run_event(cfg, tmp_path / "end")
    assert summary["laps"] == 2
    assert summary["peak_elec_power_kw"] <= 30.0 * 1.01
    base = run_event(compose_config("sim", ["vehicle=wr217e", "event=endurance", "plots=false",
                                            "event.distance_km=2.0"]), tmp_path / "base")
    assert summary["time_s"] > base["time_s"]  # heavier and 10 kW less
