"""Competition points as a study metric (models/studies/points_metric.py, study.metric=points)."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from scipy.stats import norm

from models.params import replace_paths
from models.studies import ResultCache, evaluate, with_params
from models.studies.points import competition_from_dict, event_points, load_competition
from models.studies.points_metric import (
    expected_points,
    finish_probability,
    higher_is_better,
    points_event,
    score,
)
from models.studies.power_limit_sweep import Endurance, points_optimum, points_table, power_limit_sweep
from models.track import load_track
from pipelines.config import compose_config
from pipelines.study import _objective, run_study

ROOT = Path(__file__).resolve().parents[2]
COMP_FILE = ROOT / "conf" / "competition" / "fsae_michigan.yaml"
COMP_DOC = yaml.safe_load(COMP_FILE.read_text())


def _events():
    out = {}
    for name in ("accel", "skidpad", "autocross", "endurance"):
        doc = yaml.safe_load((ROOT / "conf" / "event" / f"{name}.yaml").read_text())
        out[name] = {k: v for k, v in doc.items() if k not in ("name", "finish_limit")}
    return out


# ---- the formulas ---------------------------------------------------------------------------

@pytest.mark.parametrize(("start", "lowest", "floor", "sigma"),
                         [(1.0, 0.10, 0.05, 0.05), (1.0, 0.02, 0.05, 0.05), (0.9, 0.3, 0.05, 0.1)])
def test_finish_probability_is_the_normal_cdf_of_the_relative_margin(start, lowest, floor, sigma):
    used, avail = start - lowest, start - floor
    assert finish_probability(start, lowest, floor, sigma) == pytest.approx(
        norm.cdf((avail / used - 1.0) / sigma), rel=1e-12)
    # and it is P(used * X <= avail) with X ~ N(1, sigma)
    x = np.random.default_rng(0).normal(1.0, sigma, 200_000)
    assert finish_probability(start, lowest, floor, sigma) == pytest.approx(
        np.mean(used * x <= avail), abs=4e-3)


def test_finish_probability_limits():
    assert finish_probability(1.0, 0.10, 0.05, 0.0) == 1.0   # sigma 0: deterministic
    assert finish_probability(1.0, 0.04, 0.05, 0.0) == 0.0
    assert finish_probability(1.0, 0.05, 0.05, 0.05) == pytest.approx(0.5)  # exactly on the floor
    assert finish_probability(1.0, math.nan, 0.05, 0.05) == 0.0           # no run
    lo = [finish_probability(1.0, s, 0.05, 0.05) for s in np.linspace(0.4, -0.2, 13)]
    assert np.all(np.diff(lo) <= 0)  # the more the run takes, the less likely it finishes
    assert lo[0] > 0.999 and lo[-1] < 0.001 and 0.5 < lo[6] < 0.95  # lo[6]: 0.05 above the floor


def test_expected_points_and_score_add_up():
    assert expected_points(0.8, 300.0, 10.0) == pytest.approx(0.8 * 300 + 0.2 * 10)
    with pytest.raises(ValueError, match="p_finish"):
        expected_points(1.2, 1.0)
    comp = load_competition(COMP_FILE)
    summaries = {"accel": {"time_s": 4.1}, "skidpad": {"time_s": 5.1}, "autocross": {"time_s": 50.0},
                 "endurance": {"time_s": 1400.0, "energy_terminal_wh": 5500.0, "pack_runs_out": 1.0}}
    p = 0.7
    s = score(summaries, comp, p, dnf_points=5.0)
    clean = {**summaries, "endurance": {**summaries["endurance"], "pack_runs_out": 0.0}}
    ref = event_points(clean, comp)  # the finished car's points, scored independently
    sure = ref["accel"] + ref["skidpad"] + ref["autocross"]
    risky = ref["endurance"] + ref["efficiency"]
    assert s["points_if_finish"] == pytest.approx(ref["total"])
    assert s["points"] == pytest.approx(sure + p * risky + (1 - p) * 5.0)
    assert s["points_endurance"] + s["points_efficiency"] == pytest.approx(p * risky + (1 - p) * 5.0)
    assert s["points_efficiency_if_finish"] == pytest.approx(ref["efficiency"])
    assert higher_is_better("points") and not higher_is_better("time_s")


def test_points_event_scores_the_sub_events_and_is_cached(tmp_path, wr217e):
    ev = points_event(COMP_DOC, _events(), energy_sigma=0.05)
    cache = ResultCache(tmp_path)
    m = evaluate(ev, [wr217e], cache=cache)[0]
    summaries = {n: {k[len(n) + 1:]: v for k, v in m.items() if k.startswith(n + "_")}
                 for n in ("accel", "skidpad", "autocross", "endurance")}
    summaries["endurance"]["pack_runs_out"] = 0.0
    assert m["points_if_finish"] == pytest.approx(event_points(summaries, load_competition(COMP_FILE))["total"])
    acc = wr217e.accumulator
    assert m["p_finish"] == pytest.approx(finish_probability(acc.initial_soc, m["endurance_soc_min"],
                                                             acc.min_soc, 0.05))
    assert 0.0 < m["p_finish"] < 1.0 and np.isfinite(m["points"])
    again = evaluate(ev, [wr217e], cache=ResultCache(tmp_path))[0]
    assert again == m
    other = points_event({**COMP_DOC, "tmin_s": {**COMP_DOC["tmin_s"], "autocross": 40.0}}, _events())
    from models.studies import point_key
    assert point_key(wr217e, other) != point_key(wr217e, ev)  # references are in the key


# ---- the power-limit sweep: endurance time against the risk of not finishing -------------------

def _no_efficiency_comp(tmin_endurance_s=1150.0):
    doc = yaml.safe_load(COMP_FILE.read_text())
    doc["tmin_s"]["endurance"] = tmin_endurance_s  # faster than the car: its time scores
    doc["efficiency"].pop("reference")
    return competition_from_dict(doc)


def test_power_limit_points_optimum_is_interior_with_dnf_risk_and_rises_with_a_large_pack(wr217e):
    comp = _no_efficiency_comp()
    track = load_track("fsae_autocross")
    limits = np.arange(25e3, 60e3 + 1, 5e3)
    design = power_limit_sweep(wr217e, track, limits, Endurance())
    pt = points_table(design, wr217e, comp, None, sigma=0.05)
    opt = points_optimum(pt)
    assert not opt["at_bound"], pt[["software_limit_w", "p_finish", "points"]]
    # finishing surely, the endurance points rise with the limit (faster) ...
    assert np.all(np.diff(pt["points_endurance_if_finish"]) > 0)
    # ... and the expected points fall past the optimum because P(finish) does
    assert pt["p_finish"].iloc[-1] < 0.05 < 0.95 < pt["p_finish"].iloc[0]
    big = replace_paths(wr217e, {"accumulator.cells_parallel": 40})
    pt_big = points_table(power_limit_sweep(big, track, limits, Endurance()), big, comp, None, sigma=0.05)
    assert points_optimum(pt_big)["limit_w"] > opt["limit_w"]
    # a certain finish (sigma 0 and a pack that lasts) is the fastest limit
    assert points_optimum(pt_big)["limit_w"] == limits.max()


def test_more_energy_uncertainty_lowers_the_optimum(wr217e):
    comp = _no_efficiency_comp()
    t = power_limit_sweep(wr217e, load_track("fsae_autocross"), np.arange(30e3, 50e3 + 1, 2.5e3), Endurance())
    sure = points_optimum(points_table(t, wr217e, comp, None, sigma=0.01))["limit_w_grid"]
    unsure = points_optimum(points_table(t, wr217e, comp, None, sigma=0.15))["limit_w_grid"]
    assert unsure < sure


# ---- every study with study.metric=points on a tiny grid ---------------------------------------

def _cfg(tmp_path, *over):
    return compose_config("study", [*over, "study.metric=points", f"cache_dir={tmp_path / 'cache'}",
                                    "plots=false", "progress=false"])


def test_point_study_returns_points_and_the_objective_is_points(tmp_path):
    cfg = _cfg(tmp_path, "study=point")
    summary = run_study(cfg, tmp_path / "out")
    assert np.isfinite(summary["points"]) and 0 < summary["points"] <= 675
    assert _objective(cfg, summary) == pytest.approx(summary["points"])
    assert _objective(cfg, {**summary, "points": math.nan}) == -1e9  # a failed point must not win
    assert (tmp_path / "out" / "point.csv").exists()


def test_sensitivity_reports_d_points_per_parameter(tmp_path, wr217e):
    cfg = _cfg(tmp_path, "study=sensitivity", "study.only=[m,N_rear]")
    run_study(cfg, tmp_path / "out")
    t = pd.read_csv(tmp_path / "out" / "sensitivity.csv")
    assert set(t["variable"]) == {"m", "N_rear"} and "delta_pts" in t
    ev = points_event(COMP_DOC, _events())
    base = ev(wr217e)["points"]
    lighter = ev(with_params(wr217e, {"mass_kg": wr217e.mass_kg - 20.0}))["points"]
    row = t.set_index("variable").loc["m"]
    assert row["delta_pts"] == pytest.approx(lighter - base, abs=1e-6)
    assert row["sensitivity"] == pytest.approx((lighter - base) / -20.0, abs=1e-6)
    assert row["sensitivity_units"] == "pts/kg"


def test_gear_sweep_picks_the_most_points(tmp_path):
    cfg = _cfg(tmp_path, "study=gear_sweep", "study.mus=[1.4]", "~study.axles.front",
               "study.axles.rear.start=3.5", "study.axles.rear.stop=5.5", "study.axles.rear.num=3")
    run_study(cfg, tmp_path / "out")
    sweep = pd.read_csv(tmp_path / "out" / "gear_sweep.csv")
    optima = pd.read_csv(tmp_path / "out" / "gear_optima.csv")
    assert len(sweep) == 3 and np.isfinite(sweep["points"]).all()
    assert optima["best_points"].iloc[0] == pytest.approx(sweep["points"].max())
    assert optima["best_ratio_grid"].iloc[0] == sweep.loc[sweep["points"].idxmax(), "gear_ratio"]


def test_awd_vs_rwd_in_points(tmp_path):
    cfg = _cfg(tmp_path, "study=awd_vs_rwd", "study.mass_penalties_kg=[0,20]", "study.break_even=false")
    run_study(cfg, tmp_path / "out")
    t = pd.read_csv(tmp_path / "out" / "awd_vs_rwd.csv")
    assert np.isfinite(t[["awd_points", "rwd_points"]].to_numpy()).all()
    assert t["awd_gain_points"].to_numpy() == pytest.approx((t["awd_points"] - t["rwd_points"]).to_numpy())


def test_architecture_in_points(tmp_path):
    cfg = _cfg(tmp_path, "study=architecture")
    summary = run_study(cfg, tmp_path / "out")
    t = pd.read_csv(tmp_path / "out" / "architecture.csv")
    assert np.isfinite(t["points"]).all() and set(summary["points"]) == set(t["label"])
    assert t.loc[t["label"] == "WR-217e design", "points_gap_to_WR-217e design"].iloc[0] == 0.0


def test_power_limit_sweep_study_reports_points_per_limit_and_the_optimum(tmp_path):
    cfg = _cfg(tmp_path, "study=power_limit_sweep", "study.limits.values_w=[30000,40000,50000]",
               "competition.tmin_s.endurance=1180", "competition.efficiency.reference.tmin_s=1180")
    summary = run_study(cfg, tmp_path / "out")
    pt = pd.read_csv(tmp_path / "out" / "power_limit_points.csv")
    assert list(pt["software_limit_w"]) == [30000, 40000, 50000]
    for col in ("points_endurance", "points_efficiency", "points", "p_finish"):
        assert np.isfinite(pt[col]).all()
    assert summary["points_optimum"]["limit_w_grid"] == pt.loc[pt["points"].idxmax(), "software_limit_w"]
    assert summary["finish_limit"]["status"] in ("found", "finishes_at_upper", "not_found")
    # the other events are scored once and are the same at every limit
    assert pt["points_accel"].nunique() == 1 and pt["points_accel"].iloc[0] > 0


def test_pack_sizing_study_scores_packs(tmp_path):
    cfg = _cfg(tmp_path, "study=pack_sizing", "study.series.start=30", "study.series.stop=30",
               "study.points_extra_parallel=1")
    summary = run_study(cfg, tmp_path / "out")
    pp = pd.read_csv(tmp_path / "out" / "pack_points.csv")
    assert len(pp) >= 2 and np.isfinite(pp["points"]).all()
    # a bigger pack of the same cell finishes at least as surely
    pp = pp.sort_values("cells_parallel")
    assert np.all(np.diff(pp["p_finish"]) >= -1e-9)
    best = summary["points_best"]
    assert best["points"] >= pp["points"].max() - 0.5
    assert best["cells"] == pp.loc[pp["points"] >= pp["points"].max() - 0.5, "cells"].min()


def test_goals_refuses_points(tmp_path):
    with pytest.raises(ValueError, match="points"):
        run_study(compose_config("study", ["study=goals", "+study.metric=points", "cache_dir=null",
                                           "plots=false"]), tmp_path)


def _cli(args):
    return subprocess.run([sys.executable, "-m", "pipelines.study", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=600)


def test_optuna_maximises_points(tmp_path):
    pytest.importorskip("hydra_plugins.hydra_optuna_sweeper")
    r = _cli(["-m", "study=optimise_power_limit", "study.metric=points", "hydra/sweeper/sampler=tpe",
              "hydra.sweeper.n_trials=5", "plots=false", f"hydra.sweep.dir={tmp_path}",
              f"cache_dir={tmp_path / 'cache'}"])
    assert r.returncode == 0, r.stderr[-3000:]
    best = yaml.safe_load((tmp_path / "optimization_results.yaml").read_text())
    pts = [pd.read_csv(p)["points"].iloc[0] for p in tmp_path.glob("*/point.csv")]
    assert len(pts) == 5 and max(pts) > min(pts)  # the trials differ: one is known to be better
    assert best["best_value"] == pytest.approx(max(pts))  # the sweeper kept the most points


def test_point_multirun_in_points(tmp_path):
    r = _cli(["-m", "study=point", "study.metric=points", "vehicle.mass_kg=280,330", "plots=false",
              f"hydra.sweep.dir={tmp_path}", f"cache_dir={tmp_path / 'cache'}"])
    assert r.returncode == 0, r.stderr[-3000:]
    pts = [pd.read_csv(tmp_path / str(i) / "point.csv")["points"].iloc[0] for i in (0, 1)]
    assert np.isfinite(pts).all()


def test_sub_events_are_cached_so_a_new_reference_rescoring_does_not_resimulate(tmp_path, wr217e):
    from models.studies import EVENTS
    calls = []
    real = EVENTS["endurance"]

    def counted(vehicle, **kw):
        calls.append(1)
        return real(vehicle, **kw)

    EVENTS["endurance"] = counted
    try:
        cache = ResultCache(tmp_path)
        a = evaluate(points_event(COMP_DOC, _events()), [wr217e], cache=cache)[0]
        faster_field = {**COMP_DOC, "tmin_s": {**COMP_DOC["tmin_s"], "endurance": 1150.0}}
        b = evaluate(points_event(faster_field, _events()), [wr217e], cache=cache)[0]
    finally:
        EVENTS["endurance"] = real
    assert len(calls) == 1  # the second competition re-scored the cached endurance
    assert b["endurance_time_s"] == a["endurance_time_s"]
    assert b["points_endurance_if_finish"] < a["points_endurance_if_finish"]  # a faster field


def test_a_swept_software_limit_applies_to_the_endurance_only(wr217e):
    evs = _events()
    evs["endurance"]["software_limit_w"] = None  # the vehicle's own (swept) limit
    car = replace_paths(wr217e, {"power_limit.software_limit_w": 30_000.0})
    only = points_event(COMP_DOC, evs, software_limit_endurance_only=True)(car)
    everywhere = points_event(COMP_DOC, evs)(car)
    rule = points_event(COMP_DOC, evs)(replace_paths(wr217e, {"power_limit.software_limit_w": None}))
    assert only["endurance_peak_terminal_power_kw"] == pytest.approx(30.0, rel=1e-6)
    assert only["accel_time_s"] == rule["accel_time_s"]          # accel at the rule limit
    assert everywhere["accel_time_s"] > rule["accel_time_s"]     # not with the limit everywhere
    assert only["endurance_time_s"] == everywhere["endurance_time_s"]


def test_capacity_fit_uncertainty_widens_the_finish_risk(wr217e):
    import dataclasses

    from models.studies.points_metric import capacity_rel_std_from_provenance, combined_sigma
    cal = dataclasses.replace(wr217e, provenance={"fits": {"accumulator.cell_capacity_ah": {
        "value": 3.0, "std_error": 0.12, "applied": True, "status": "ok"}}})
    assert capacity_rel_std_from_provenance(cal) == pytest.approx(0.04)
    assert capacity_rel_std_from_provenance(wr217e) is None
    not_applied = dataclasses.replace(wr217e, provenance={"fits": {"accumulator.cell_capacity_ah": {
        "value": 3.0, "std_error": 0.12, "applied": False}}})
    assert capacity_rel_std_from_provenance(not_applied) is None
    assert combined_sigma(0.03, 0.04) == pytest.approx(0.05)
    m0 = points_event(COMP_DOC, _events(), energy_sigma=0.03)(wr217e)
    m1 = points_event(COMP_DOC, _events(), energy_sigma=0.03, capacity_rel_std=0.04)(wr217e)
    acc = wr217e.accumulator
    assert m1["p_finish"] == pytest.approx(finish_probability(acc.initial_soc, m1["endurance_soc_min"],
                                                              acc.min_soc, 0.05))
    assert m1["p_finish"] < m0["p_finish"]  # the pack ends above its floor: more spread, more risk
