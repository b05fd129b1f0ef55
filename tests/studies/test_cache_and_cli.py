"""Per-point cache, and the lapcal-study CLI writing its files (single run and multirun)."""

import json
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
import yaml

from models.studies import EVENTS, ResultCache, evaluate, make_event, point_key, with_params
from models.studies.events import accel_metrics
from pipelines.config import compose_config
from pipelines.study import run_study

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def counting_event():
    calls = []

    def counted(vehicle, **kw):
        calls.append(vehicle.mass_kg)
        return accel_metrics(vehicle, **kw)

    EVENTS["_counted_accel"] = counted
    yield make_event("_counted_accel", max_iter=50), calls
    EVENTS.pop("_counted_accel")


def test_cache_hit_returns_identical_results_without_rerunning(tmp_path, wr217e, counting_event):
    event, calls = counting_event
    cars = [with_params(wr217e, {"mass_kg": m}) for m in (300.0, 320.0)]
    cache = ResultCache(tmp_path)
    first = evaluate(event, cars, cache=cache)
    assert len(calls) == 2 and cache.misses == 2
    again = ResultCache(tmp_path)  # a new process would see only the files
    second = evaluate(event, cars, cache=again)
    assert len(calls) == 2 and again.hits == 2
    assert second == first


def test_cache_key_changes_with_vehicle_and_event_settings(wr217e):
    e1 = make_event("accel", max_iter=50)
    e2 = make_event("accel", max_iter=50, distance_m=100.0)
    k = point_key(wr217e, e1)
    assert k == point_key(with_params(wr217e, {}), e1)
    assert k != point_key(with_params(wr217e, {"mass_kg": 320.5}), e1)
    assert k != point_key(wr217e, e2)


def test_corrupt_cache_file_is_a_miss_and_gets_rewritten(tmp_path, wr217e, counting_event):
    event, calls = counting_event
    cache = ResultCache(tmp_path)
    evaluate(event, [wr217e], cache=cache)
    path = next(tmp_path.rglob("*.json"))
    path.write_text("{not json")
    res = evaluate(event, [wr217e], cache=ResultCache(tmp_path))
    assert len(calls) == 2 and res[0]["time_s"] > 0
    assert json.loads(path.read_text())["metrics"]["time_s"] == res[0]["time_s"]


def test_run_study_writes_tables_figures_and_its_config(tmp_path):
    cfg = compose_config("study", ["study=sensitivity", f"cache_dir={tmp_path / 'cache'}",
                                   "progress=false"])
    out = tmp_path / "out"
    run_study(cfg, out)
    for f in ("sensitivity.csv", "sensitivity.md", "sensitivity.png", "config.yaml",
              "provenance.json"):
        assert (out / f).stat().st_size > 0, f
    table = pd.read_csv(out / "sensitivity.csv")
    assert len(table) == 19
    written = yaml.safe_load((out / "config.yaml").read_text())
    assert written["vehicle"]["name"] == "wr217e" and written["study"]["name"] == "sensitivity"
    assert len(written["study"]["variables"]) == 19
    prov = json.loads((out / "provenance.json").read_text())
    assert prov["cache"]["misses"] == 20
    run_study(cfg, tmp_path / "again")  # rerun: everything from the cache
    prov2 = json.loads((tmp_path / "again" / "provenance.json").read_text())
    assert prov2["cache"] == {**prov["cache"], "hits": 20, "misses": 0}
    assert pd.read_csv(tmp_path / "again" / "sensitivity.csv").equals(table)


def test_sensitivity_subset_and_unknown_name(tmp_path):
    cfg = compose_config("study", ["study=sensitivity", "study.only=[m,N_rear]", "cache_dir=null",
                                   "plots=false", "progress=false"])
    run_study(cfg, tmp_path)
    assert list(pd.read_csv(tmp_path / "sensitivity.csv")["variable"]) == ["m", "N_rear"]
    bad = compose_config("study", ["study=sensitivity", "study.only=[mass]", "cache_dir=null"])
    with pytest.raises(ValueError, match="mass"):
        run_study(bad, tmp_path / "bad")


def test_architecture_study_loads_the_named_cars(tmp_path):
    cfg = compose_config("study", ["study=architecture", "cache_dir=null", "plots=false"])
    summary = run_study(cfg, tmp_path)
    t = summary["time_s"]
    assert t["traction limit"] < t["WR-217e design"] < t["RWD competitor (UPenn-like)"]
    assert (tmp_path / "architecture.md").exists() and (tmp_path / "traces.csv").exists()


def _cli(args, cwd):
    return subprocess.run([sys.executable, "-m", "pipelines.study", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=240)


def test_two_point_multirun_through_the_basic_launcher(tmp_path):
    r = _cli(["-m", "study=point", "vehicle.rear.gear_ratio=4.0,5.0", "plots=false",
              f"hydra.sweep.dir={tmp_path}", "cache_dir=null"], ROOT)
    assert r.returncode == 0, r.stderr[-2000:]
    t = [pd.read_csv(tmp_path / str(i) / "point.csv")["time_s"].iloc[0] for i in (0, 1)]
    ratios = [yaml.safe_load((tmp_path / str(i) / "config.yaml").read_text())["vehicle"]["rear"]
              ["gear_ratio"] for i in (0, 1)]
    assert sorted(ratios) == [4.0, 5.0] and t[0] != t[1]


def test_optuna_sweeper_finds_a_point_no_worse_than_its_trials(tmp_path):
    pytest.importorskip("hydra_plugins.hydra_optuna_sweeper")
    r = _cli(["-m", "study=optimise_gears", "hydra.sweeper.n_trials=4", "plots=false",
              f"hydra.sweep.dir={tmp_path}", "cache_dir=null"], ROOT)
    assert r.returncode == 0, r.stderr[-2000:]
    best = yaml.safe_load((tmp_path / "optimization_results.yaml").read_text())
    times = [pd.read_csv(p)["time_s"].iloc[0] for p in tmp_path.glob("*/point.csv")]
    assert len(times) == 4
    assert best["best_value"] == pytest.approx(min(times))
    assert 3.0 <= best["best_params"]["vehicle.rear.gear_ratio"] <= 6.0
