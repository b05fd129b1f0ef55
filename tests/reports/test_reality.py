"""Reality vs expectation table from simulate summaries."""
from __future__ import annotations

import pytest

from reports.reality import effects_text, endurance_verdict, load_summaries, reality_table
from tests.reports.conftest import write_summaries


@pytest.fixture(scope="module")
def rows(tmp_path_factory, design, weak, track):
    root = tmp_path_factory.mktemp("sim")
    write_summaries(root, "day1", {"design": design, "calibrated": weak}, track)
    return {r.key: r for r in reality_table(load_summaries(root, "day1"))}


def test_lower_kt_is_slower_with_less_tire_torque(rows):
    assert rows["accel_time_s"].delta > 0
    assert rows["accel_time_s"].delta_pct > 5
    assert rows["accel_peak_tire_torque_nm"].delta < 0
    assert rows["autocross_time_s"].delta > 0
    assert rows["endurance_time_s"].delta >= 0
    for r in rows.values():
        assert r.design is not None and r.calibrated is not None, r.key


def test_deltas_are_calibrated_minus_design(rows):
    for r in rows.values():
        assert r.delta == pytest.approx(r.calibrated - r.design)
        if r.key != "endurance_soc_end":  # a fraction: no percent change (test below)
            assert r.delta_pct == pytest.approx(100 * (r.calibrated - r.design) / r.design)


def test_peak_tire_torque_follows_kt_times_current(rows, design, weak):
    """At the launch the rear tires are motor-limited: T = Kt I gear eta (design has more)."""
    ax_d, ax_w = design.rear, weak.rear
    t_d = ax_d.motor.kt_nm_per_a * ax_d.motor.phase_current_limit_a * ax_d.gear_ratio \
        * ax_d.transmission_efficiency
    t_w = ax_w.motor.kt_nm_per_a * ax_w.motor.phase_current_limit_a * ax_w.gear_ratio \
        * ax_w.transmission_efficiency
    assert rows["accel_peak_tire_torque_nm"].calibrated == pytest.approx(t_w, rel=0.02)
    assert rows["accel_peak_tire_torque_nm"].design <= t_d * 1.001


def test_missing_events_give_none_and_no_effect_line(tmp_path, design, weak, track):
    write_summaries(tmp_path, "d", {"design": design, "calibrated": weak}, track,
                    events=("accel",))
    rows = {r.key: r for r in reality_table(load_summaries(tmp_path, "d"))}
    assert rows["autocross_time_s"].design is None and rows["autocross_time_s"].delta is None
    text = effects_text(list(rows.values()))
    assert any(t.startswith("Accel time (75 m) increased by") for t in text)
    assert not any("Autocross" in t for t in text)


def test_endurance_verdict_says_whether_the_pack_lasts():
    lasts = {"soc_end": 0.21, "min_soc_distance_m": None, "distance_m": 21986.0}
    short = {"soc_end": -0.04, "min_soc_distance_m": 18400.0, "distance_m": 21986.0}
    text = endurance_verdict({"design": {"endurance": lasts}, "calibrated": {"endurance": short}})
    assert text[0] == "The design car finishes the endurance on its pack (SOC at the end 0.210)."
    assert text[1].startswith("The calibrated car's pack falls below its min_soc at 18,400 m")
    assert endurance_verdict({"design": {"accel": {}}}) == []
    found = {"status": "found", "limit_w": 33_710.0, "tol_w": 250.0, "time_s": 1263.5,
             "energy_terminal_wh": 6776.7, "min_soc": 0.052}
    text = endurance_verdict({"calibrated": {"endurance": short | {"finish_limit": found}}})
    assert text[0].endswith("finish the endurance; the highest software limit it finishes at "
                            "is 33.71 kW (within 0.25 kW; endurance 1263.5 s, 6.78 kWh, lowest "
                            "SOC 0.052).")


def test_finish_limit_row(rows):
    """The short test endurance lasts at the rule limit for both cars: the row is that bound."""
    r = rows["endurance_finish_limit_kw"]
    assert r.design == r.calibrated == 80.0 and r.delta == 0.0


def test_endurance_soc_row(rows):
    r = rows["endurance_soc_end"]
    assert 0.0 < r.calibrated < 1.0 and 0.0 < r.design < 1.0
    # a fraction: the difference only, no percent change of a percentage
    assert r.delta == pytest.approx(r.calibrated - r.design) and r.delta_pct is None
