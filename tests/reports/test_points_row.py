"""The reality table's points rows: design vs calibrated car scored for a competition, the
delta's ± 1σ from the fits' propagation, events not simulated, DNFs."""
from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
import yaml

from models.parameter_sets import CONF_DIR
from models.studies.points import event_points, load_competition
from reports import points_row
from reports.reality import load_summaries
from tests.reports.conftest import write_summaries

DAY = "pts_day"
MICHIGAN = CONF_DIR / "competition" / "fsae_michigan.yaml"


@pytest.fixture(scope="module")
def sim_root(tmp_path_factory, design, weak, track):
    root = tmp_path_factory.mktemp("sim")
    write_summaries(root, DAY, {"design": design, "calibrated": weak}, track)
    return root


def _raw(root: Path, kind: str) -> dict[str, dict]:
    """The summary.json files as written, read without lapcal."""
    base = root / DAY / "sim" / kind
    return {p.parent.name: json.loads(p.read_text()) for p in base.glob("*/summary.json")}


def _inputs_from_file(s: dict) -> dict:
    """What event_points reads, taken from the file's own fields by hand: Wh from the file's
    kWh (lap events) or Wh (accel), a DNF where the file says the SOC fell below min_soc."""
    wh = s["energy_terminal_kwh"] * 1000.0 if "energy_terminal_kwh" in s else s["energy_terminal_wh"]
    return {"time_s": s["time_s"], "energy_terminal_wh": wh,
            "pack_runs_out": 0.0 if s.get("min_soc_distance_m") is None else 1.0}


def test_rows_equal_event_points_of_the_stored_summaries(sim_root):
    comp = load_competition(MICHIGAN)
    rows = {r.event: r for r in points_row.points_rows(load_summaries(sim_root, DAY), comp)}
    for kind in ("design", "calibrated"):
        raw = _raw(sim_root, kind)
        expected = event_points({ev: _inputs_from_file(s) for ev, s in raw.items()}, comp)
        assert set(expected) == {"accel", "autocross", "endurance", "efficiency", "total"}
        for ev, pts in expected.items():
            assert getattr(rows[ev], kind) == pytest.approx(pts, abs=1e-9), (kind, ev)
        # the accel row by the rule's formula itself (FSAE 2026 D.9), from the file's time
        t = raw["accel"]["time_s"]
        t_min = min(3.90, t)
        want = 95.5 * (1.5 * t_min / t - 1.0) / 0.5 + 4.5 if t < 1.5 * t_min else 4.5
        assert getattr(rows["accel"], kind) == pytest.approx(want, rel=1e-12)
    assert rows["skidpad"].design is None and rows["skidpad"].delta is None  # not simulated
    for ev in ("accel", "autocross", "endurance", "efficiency", "total"):
        assert rows[ev].delta == pytest.approx(rows[ev].calibrated - rows[ev].design)
    assert rows["accel"].delta < 0 and rows["autocross"].delta < 0  # the weak car is slower
    assert rows["total"].design == pytest.approx(sum(
        rows[e].design for e in ("accel", "autocross", "endurance", "efficiency")))


def test_an_event_not_simulated_is_not_zero(sim_root, tmp_path, design, weak, track):
    write_summaries(tmp_path, DAY, {"design": design, "calibrated": weak}, track,
                    events=("accel",))
    rows = {r.event: r for r in points_row.points_rows(load_summaries(tmp_path, DAY),
                                                       load_competition(MICHIGAN))}
    for ev in ("skidpad", "autocross", "endurance"):
        assert rows[ev].design is None and rows[ev].calibrated is None and rows[ev].delta is None
        assert rows[ev].design_status == "not simulated"
    assert rows["efficiency"].design is None
    assert rows["efficiency"].design_status == "not simulated (no endurance)"
    assert rows["total"].design == pytest.approx(rows["accel"].design)
    assert rows["total"].design_status == "sum of accel"


def test_a_competition_without_efficiency_reference_says_so(sim_root):
    comp = load_competition(CONF_DIR / "competition" / "fs_germany.yaml")
    rows = {r.event: r for r in points_row.points_rows(load_summaries(sim_root, DAY), comp)}
    assert rows["efficiency"].design is None
    assert "no efficiency reference" in rows["efficiency"].design_status
    assert rows["total"].design_status == "sum of accel, autocross, endurance"


def _endurance(time_s, kwh, empty_at=None, failed=None):
    s = {"event": "endurance", "time_s": time_s, "energy_terminal_kwh": kwh,
         "distance_m": 22000.0, "min_soc_distance_m": empty_at}
    if failed:
        s["failed"] = failed
    return s


def test_a_calibrated_car_that_does_not_finish_scores_the_dnf_rule():
    """The pack falls below min_soc before the flag: points.py's DNF rule (0 endurance and 0
    efficiency points), stated in the row; the design car scores its time."""
    comp = load_competition(MICHIGAN)
    sums = {"design": {"endurance": _endurance(1300.0, 6.0)},
            "calibrated": {"endurance": _endurance(1320.0, 7.6, empty_at=19400.0)}}
    rows = {r.event: r for r in points_row.points_rows(sums, comp)}
    e = rows["endurance"]
    t_max = 1.45 * 1300.0 / 1.0  # the design car is faster than T_min 1350 s: its own best
    assert e.design == pytest.approx(250.0 * (t_max / 1300.0 - 1) / 0.45 + 25.0)
    assert e.calibrated == 0.0 and e.delta == pytest.approx(-e.design)
    assert e.calibrated_status.startswith("DNF (endurance: pack below min_soc at 19,400 m of 22,000 m")
    assert "a DNF scores 0" in e.calibrated_status and e.design_status == "scored"
    assert rows["efficiency"].calibrated == 0.0
    assert rows["efficiency"].calibrated_status.startswith("DNF")
    # the same car finishing gets points: the 0 is the DNF, not its time
    fin = points_row.car_points({"endurance": _endurance(1320.0, 7.6)}, comp)
    assert fin["endurance"] > 25.0
    assert "total_at_finish_limit" not in rows  # no finish limit searched: no such row
    # with the finish-limit search (pipelines.sim): the total at the highest limit it lasts at
    sums["calibrated"]["endurance"]["finish_limit"] = {
        "status": "found", "limit_w": 33_700.0, "time_s": 1380.0, "energy_terminal_wh": 6200.0}
    rows = {r.event: r for r in points_row.points_rows(sums, comp)}
    lim = rows["total_at_finish_limit"]
    want = event_points({"endurance": {"time_s": 1380.0, "energy_terminal_wh": 6200.0}}, comp)
    assert want["endurance"] > 25.0 and lim.calibrated == pytest.approx(want["total"])
    assert lim.design == pytest.approx(rows["total"].design)
    assert lim.delta == pytest.approx(lim.calibrated - lim.design) and lim.delta_std is None
    assert lim.calibrated_status.startswith("endurance at 33.70 kW")
    assert rows["total"].calibrated == 0.0  # the table's own total stays the DNF
    failed = points_row.points_rows(
        {"design": sums["design"], "calibrated": {"endurance": _endurance(
            None, None, failed="covered only 10 km")}}, comp)
    f = {r.event: r for r in failed}["endurance"]
    assert f.calibrated == 0.0 and f.calibrated_status.startswith("DNF (endurance failed")


def test_sigma_comes_from_the_uncertainty_metrics_and_brackets_the_delta():
    comp = load_competition(MICHIGAN)
    sums = {"design": {"accel": {"time_s": 3.8}}, "calibrated": {"accel": {"time_s": 4.9}}}
    unc = {"points_accel": {"value": 1.0, "std": 0.8,
                            "contributions": {"mass_kg": -0.7, "c_d": 0.3}},
           "points_total": {"value": 1.0, "std": 0.8, "contributions": {"mass_kg": -0.7}}}
    rows = {r.event: r for r in points_row.points_rows(sums, comp, unc)}
    a = rows["accel"]
    assert a.delta_std == 0.8 and a.largest_contributor == "mass_kg"
    assert a.interval == pytest.approx((a.delta - 0.8, a.delta + 0.8))
    assert a.interval[0] < a.delta < a.interval[1]
    no_sigma = {r.event: r for r in points_row.points_rows(sums, comp)}["accel"]
    assert no_sigma.interval is None and "σ not propagated" in no_sigma.note


def test_points_section_renders_the_competition_of_points_json(sim_root, tmp_path):
    root = tmp_path / "sim"
    write = root / DAY / "sim"
    write.mkdir(parents=True)
    sums = load_summaries(sim_root, DAY)
    html, rec = points_row.points_section(root, DAY, sums, {})
    assert rec["competition"] == "fsae_michigan" and "the default" in html
    (write / "points.json").write_text(json.dumps({"competition": "fs_germany"}))
    html, rec = points_row.points_section(root, DAY, sums, {})
    assert rec["competition"] == "fs_germany" and "Points: fs_germany" in html
    assert rec["rows"]["skidpad"]["design_status"] == "not simulated"
    assert "not simulated" in html
    json.dumps(rec)  # metrics.json-ready
    (write / "points.json").write_text(json.dumps({"competition": "no_such_comp"}))
    html, rec = points_row.points_section(root, DAY, sums, {})
    assert "Not available: points rows" in html and "no_such_comp" in rec["missing"]


def test_competition_names_are_checked(tmp_path):
    with pytest.raises(ValueError, match="not a competition name"):
        points_row.competition_file("../vehicle/wr217e")
    (tmp_path / "competition").mkdir()
    (tmp_path / "competition" / "mine.yaml").write_text(yaml.safe_dump(
        yaml.safe_load(MICHIGAN.read_text())))
    with pytest.raises(FileNotFoundError, match=r"expected one of \['mine'\]"):
        points_row.competition_file("fsae_michigan", tmp_path)
    assert points_row.resolve_competition("mine", tmp_path).name == "fsae_michigan"


def test_scoring_inputs_map_the_stage_summary():
    s = {"time_s": 1200.0, "energy_terminal_kwh": 6.5, "min_soc_distance_m": None}
    assert points_row.scoring_inputs(s) == {"time_s": 1200.0, "energy_terminal_wh": 6500.0,
                                            "pack_runs_out": 0.0}
    acc = points_row.scoring_inputs({"time_s": 4.0, "energy_terminal_wh": 60.0})
    assert acc["energy_terminal_wh"] == 60.0 and acc["pack_runs_out"] == 0.0
    assert points_row.scoring_inputs({"time_s": None, "energy_terminal_kwh": None})[
        "energy_terminal_wh"] is None
    assert not math.isnan(points_row.car_points({"accel": {"time_s": 4.0}},
                                                load_competition(MICHIGAN))["accel"])


def test_a_simulated_skidpad_is_loaded_and_scored(tmp_path, design, weak, track):
    """``--events ... skidpad``: the summaries load it and the row scores it (D.10.4's
    squared ratio), though the metric table has no skidpad row."""
    write_summaries(tmp_path, DAY, {"design": design, "calibrated": weak}, track,
                    events=("accel",))
    for kind, t in (("design", 4.7), ("calibrated", 5.2)):
        d = tmp_path / DAY / "sim" / kind / "skidpad"
        d.mkdir(parents=True)
        (d / "summary.json").write_text(json.dumps({"event": "skidpad", "time_s": t,
                                                    "min_soc_distance_m": None}))
    sums = load_summaries(tmp_path, DAY)
    assert set(sums["design"]) == {"accel", "skidpad"}
    sk = {r.event: r for r in points_row.points_rows(sums, load_competition(MICHIGAN))}["skidpad"]
    assert sk.design == pytest.approx(75.0)  # faster than the 4.90 s reference: its own best
    # each car against the field's reference, not against the other car
    assert sk.calibrated == pytest.approx(71.5 * ((1.25 * 4.90 / 5.2) ** 2 - 1)
                                          / (1.25 ** 2 - 1) + 3.5)


def test_the_reality_section_carries_the_points_rows(sim_root, tmp_path):
    """section_reality renders the points table and puts its record in metrics.json, with the
    σ of the simulate stage's uncertainty.json."""
    from reports.testday_inputs import ReportInputs
    from reports.testday_sections import section_reality

    unc = {"metrics": {"points_accel": {"value": 1.0, "std": 1.5,
                                        "contributions": {"rear.motor.kt_nm_per_a": 1.5}}}}
    cal = sim_root / DAY / "sim" / "calibrated" / "uncertainty.json"
    cal.write_text(json.dumps(unc))
    try:
        inp = ReportInputs(DAY, tmp_path, tmp_path / "c.duckdb", tmp_path, sim_root, tmp_path)
        body, metrics = section_reality(inp, load_summaries(sim_root, DAY))
    finally:
        cal.unlink()
    rows = metrics["points"]["rows"]
    assert metrics["points"]["competition"] == "fsae_michigan"
    assert rows["accel"]["delta_std"] == 1.5 and rows["accel"]["interval"] == pytest.approx(
        [rows["accel"]["delta"] - 1.5, rows["accel"]["delta"] + 1.5])
    assert rows["autocross"]["delta_std"] is None  # not in this uncertainty.json
    assert rows["skidpad"]["design"] is None
    assert "<h3>Points: fsae_michigan" in body and "Skidpad points" in body
    assert "rear.motor.kt_nm_per_a" in body
    json.dumps(metrics)


def test_a_simulated_pack_that_runs_out_is_a_dnf(tmp_path, design, weak, track):
    """The lap solver's own "pack runs out" (a small pack over 3 endurance laps) reaches the
    row as points.py's DNF; the same car with the design pack finishes and scores."""
    from models.params import replace_paths

    small = replace_paths(weak, {"name": "small_pack", "accumulator.cell_capacity_ah": 0.2})
    write_summaries(tmp_path, DAY, {"design": design, "calibrated": small}, track,
                    events=("endurance",))
    sums = load_summaries(tmp_path, DAY)
    assert sums["calibrated"]["endurance"]["min_soc_distance_m"] is not None
    assert sums["design"]["endurance"]["min_soc_distance_m"] is None
    rows = {r.event: r for r in points_row.points_rows(sums, load_competition(MICHIGAN))}
    assert rows["endurance"].calibrated == 0.0 and rows["efficiency"].calibrated == 0.0
    assert rows["endurance"].calibrated_status.startswith("DNF (endurance: pack below min_soc")
    assert rows["endurance"].design >= 25.0 and rows["endurance"].design_status == "scored"
    # the finish-limit search (pipelines.sim) found a limit the small pack lasts at
    fl = sums["calibrated"]["endurance"]["finish_limit"]
    assert fl["status"] == "found"
    lim = rows["total_at_finish_limit"]
    want = event_points({"endurance": {"time_s": fl["time_s"],
                                       "energy_terminal_wh": fl["energy_terminal_wh"]}},
                        load_competition(MICHIGAN))["total"]
    assert lim.calibrated == pytest.approx(want) and lim.calibrated > 0.0
    assert lim.calibrated_status.startswith(f"endurance at {fl['limit_w'] / 1e3:.2f} kW")
