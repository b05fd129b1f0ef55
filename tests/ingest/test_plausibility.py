"""Plausibility rules on one file's channels (ingest/plausibility.py): each rule
flags what it should, names channel, rows, value and rule, and leaves clean data alone."""
import numpy as np
import pandas as pd
import pytest

from ingest import ingest_testday, load_run
from ingest import plausibility as qc
from ingest.mapping import MappedFile
from ingest.problems import IngestError
from models.params import G_MPS2
from tests.ingest.conftest import dyno_entry, dyno_frame, write_testday


@pytest.fixture(scope="module")
def limits_wr217e(wr217e):
    return qc.build_limits(wr217e, {"kind": "track"}, None, "wr217e")


def _file(n=6000, rate_hz=100.0, **cols):
    """A moving car's file: speed 20 +- 5 m/s, noisy IMU; extra columns as given."""
    rng = np.random.default_rng(1)
    t = np.arange(n) / rate_hz
    base = {"speed_mps": 20 + 5 * np.sin(t / 3) + rng.normal(0, 0.05, n),
            "accel_long_mps2": rng.normal(0, 1.0, n), "yaw_rate_radps": rng.normal(0, 0.1, n)}
    base.update(cols)
    return MappedFile(file="car/log.csv", time_s=t, columns={k: np.asarray(v, float) for k, v in base.items()},
                      provenance={}, rows=np.arange(n) + 2, row_kind="line")


def _codes(m, channel=None):
    return [p.code for p in m.problems if channel is None or p.channel == channel]


def test_clean_file_has_no_finding(limits_wr217e):
    m = _file()
    qc.check_file(m, limits_wr217e)
    assert m.problems == [] and m.meta["qc"] == {}


def test_vehicle_limits_follow_the_vehicle(limits_wr217e, wr217e):
    acc = wr217e.accumulator
    assert limits_wr217e.rules_for("pack_voltage_v")["min"] == pytest.approx(30 * 3.0 * 0.8)
    assert limits_wr217e.rules_for("pack_voltage_v")["max"] == pytest.approx(30 * 4.2 * 1.1)
    # no cell discharge rating in the vehicle: the 80 kW electrical limit at the lowest voltage
    assert limits_wr217e.rules_for("pack_current_a")["max"] == pytest.approx(80000 / 72.0 * 1.25)
    assert limits_wr217e.rules_for("pack_current_a")["min"] == pytest.approx(-acc.cells_parallel * 6.0 * 1.25)
    assert limits_wr217e.rules_for("motor_speed_rpm_fl")["max"] == pytest.approx(20000 * 1.2)
    assert limits_wr217e.rules_for("motor_speed_rpm_rr")["max"] == pytest.approx(12000 * 1.2)
    assert limits_wr217e.rules_for("phase_current_a_rl")["max"] == pytest.approx(280 * 1.25)
    assert limits_wr217e.source_of("pack_current_a", "max") == "vehicle wr217e"
    # dyno run of the front motor at the wheel hub: the front motor's limits, torque x gear ratio
    dyno = qc.build_limits(wr217e, {"kind": "dyno", "motor": "front", "measured_at": "wheel", "gear_ratio": 6.0},
                           None, "wr217e")
    assert dyno.rules_for("motor_speed_rpm")["max"] == pytest.approx(24000)
    assert dyno.rules_for("shaft_torque_nm")["max"] == pytest.approx(0.1 * 280 * 1.5 * 6.0)
    # a cell rating in the config's vehicles section replaces the power-based bound
    cfg = qc.base_config()
    cfg = {**cfg, "vehicles": {"wr217e": {"cell_max_discharge_current_a": 20.0,
                                          "channels": {"soc": {"max": 0.99}}}}}
    rated = qc.build_limits(wr217e, {}, None, "wr217e", config=cfg)
    assert rated.rules_for("pack_current_a")["max"] == pytest.approx(24 * 20.0 * 1.25)
    assert rated.rules_for("soc")["max"] == 0.99
    generic = qc.build_limits(None, {}, None, None)
    assert generic.rules_for("pack_current_a")["max"] == 2000.0


@pytest.mark.parametrize("channel,value,code", [
    ("pack_current_a", 3000.0, "qc_range"), ("pack_current_a", -3000.0, "qc_range"),
    ("pack_voltage_v", 5700.0, "qc_range"), ("pack_voltage_v", 0.0, "qc_range"),
    ("gps_lat_deg", 200.0, "qc_range"), ("motor_speed_rpm_rl", 1e7, "qc_range"),
    ("pack_current_a", np.inf, "qc_non_finite"), ("pack_current_a", 1e308, "qc_non_finite"),
    ("pack_current_a", -1e308, "qc_non_finite"), ("CellVoltMin", np.inf, "qc_non_finite"),
])
def test_impossible_value_is_flagged_with_its_row(limits_wr217e, channel, value, code):
    n = 3000
    clean = {"pack_current_a": np.full(n, 100.0) + np.arange(n) % 7, "pack_voltage_v": 110.0 - np.arange(n) % 5,
             "gps_lat_deg": 40.85 + 1e-6 * np.arange(n), "motor_speed_rpm_rl": 5000.0 + np.arange(n) % 11,
             "CellVoltMin": 3.9 - 1e-5 * np.arange(n)}
    clean[channel] = clean[channel].copy()
    clean[channel][1234] = value
    m = _file(n, **clean)
    qc.check_file(m, limits_wr217e)
    found = [p for p in m.problems if p.channel == channel]
    assert [p.code for p in found] == [code]
    p = found[0]
    assert p.severity == "warning" and p.row == 1236 and p.row_kind == "line" and p.file == "car/log.csv"
    assert "lines 1236" in p.message and f"{value:.6g}" in p.message and "rule:" in p.message
    mask = m.meta["qc"][channel]
    assert np.flatnonzero(mask).tolist() == [1234]
    assert mask[1234] == qc.QC_BITS[code.removeprefix("qc_")]
    assert set(m.meta["qc"]) == {channel}  # nothing else flagged


def test_speed_step_of_150_mps_and_a_smaller_spike(limits_wr217e):
    m = _file()
    v = m.columns["speed_mps"]
    v[2000] += 150.0  # out of range as well: range wins, the rate rule sees only in-range samples
    v[4000] += 45.0   # in range, but 45 m/s in 10 ms
    qc.check_file(m, limits_wr217e)
    assert sorted(_codes(m, "speed_mps")) == ["qc_range", "qc_rate"]
    assert np.flatnonzero(m.meta["qc"]["speed_mps"]).tolist() == [2000, 4000]
    rate = next(p for p in m.problems if p.code == "qc_rate")
    assert rate.row == 4002 and "1 sample(s)" in rate.message
    # a real hard braking (1.5 g for 2 s) is not a step
    m2 = _file()
    tt = m2.time_s
    brake = 30 - 1.5 * G_MPS2 * np.clip(tt - 10.0, 0.0, 1.5)  # 30 -> 7.9 m/s from 10 s on
    m2.columns["speed_mps"] = brake + np.random.default_rng(2).normal(0, 0.05, len(tt))
    qc.check_file(m2, limits_wr217e)
    assert "qc_rate" not in _codes(m2)


def test_time_gap_of_12_s_in_a_100_hz_log(limits_wr217e):
    m = _file()
    m.time_s[3000:] += 12.0
    qc.check_file(m, limits_wr217e)
    gaps = [p for p in m.problems if p.code == "qc_time_gap"]
    assert len(gaps) == 1 and gaps[0].channel == "time_s" and gaps[0].row == 3001
    assert "12" in gaps[0].message and "lines 3001-3002" in gaps[0].message
    assert m.meta["qc"] == {}  # the samples themselves are valid


def test_frozen_channel_only_while_moving_and_not_at_zero(limits_wr217e):
    m = _file()
    m.columns["accel_long_mps2"][1000:4500] = 0.37  # 35 s stuck while the car moves
    m.columns["yaw_rate_radps"][1000:5000] = 0.0    # zero: indistinguishable from rest, not flagged
    qc.check_file(m, limits_wr217e)
    assert _codes(m) == ["qc_frozen"]
    assert np.flatnonzero(m.meta["qc"]["accel_long_mps2"]).tolist() == list(range(1000, 4500))
    # the same stuck value while parked is not a finding
    m2 = _file()
    m2.columns["speed_mps"][:] = 0.0
    m2.columns["accel_long_mps2"][1000:4500] = 0.37
    qc.check_file(m2, limits_wr217e)
    assert m2.problems == []
    # a short hold (a held CAN value, a 1 s straight) is not frozen
    m3 = _file()
    m3.columns["accel_long_mps2"][1000:1500] = 0.37
    qc.check_file(m3, limits_wr217e)
    assert m3.problems == []


def test_cell_channels_and_module_size(wr217e):
    n = 600
    m = MappedFile(
        file="cell.csv",
        time_s=np.arange(n, dtype=float),
        rows=np.arange(n) + 2,
        row_kind="line",
        provenance={},
        columns={"cell_voltage_v": np.linspace(3.0, 4.2, n), "cell_current_a": np.full(n, 3.0)},
    )
    m.columns["cell_voltage_v"][100] = 6.0
    m.columns["cell_current_a"][200] = 5000.0
    qc.check_file(m, qc.build_limits(wr217e, {"kind": "cell"}, None, "wr217e"))
    assert sorted((p.channel, p.row) for p in m.problems) == [("cell_current_a", 202), ("cell_voltage_v", 102)]
    # a 4s module: 6 V is plausible for the module, 30 V is not
    m = MappedFile(file="mod.csv", time_s=np.arange(n, dtype=float), rows=np.arange(n) + 2, row_kind="line",
                   provenance={}, columns={"cell_voltage_v": np.full(n, 14.0) + np.arange(n) * 1e-3})
    m.columns["cell_voltage_v"][100] = 6.0
    m.columns["cell_voltage_v"][300] = 30.0
    qc.check_file(m, qc.build_limits(wr217e, {"kind": "cell", "cells_series": 4}, None, "wr217e"))
    assert [(p.channel, p.row) for p in m.problems] == [("cell_voltage_v", 302)]


def test_row_index_time_base_checks_values_only(limits_wr217e):
    n = 50
    m = MappedFile(file="bench.csv", time_s=np.arange(n, dtype=float), rows=np.arange(n) + 4, row_kind="line",
                   provenance={}, columns={"motor_speed_rpm": np.repeat([1000.0, 9000.0], 25),
                                           "dc_voltage_v": np.full(n, 120.0)}, meta={"time_base": "row_index"})
    m.columns["dc_voltage_v"][10] = 5700.0
    qc.check_file(m, limits_wr217e)
    assert [(p.code, p.channel, p.row) for p in m.problems] == [("qc_range", "dc_voltage_v", 14)]


def test_profile_section_overrides_and_is_validated(tmp_path, wr217e):
    good = tmp_path / "mylogger.yaml"
    good.write_text("name: mylogger\nformat: canonical_csv\nplausibility:\n  sentinels: [-9999]\n"
                    "  channels: {speed_mps: {max: 50.0}}\n  time_gap: {factor: 100}\n")
    prof = type("P", (), {"path": good})()
    lim = qc.build_limits(wr217e, {}, prof, "wr217e")
    assert lim.rules_for("speed_mps")["max"] == 50.0 and lim.rules_for("speed_mps")["step"] == 10.0
    assert lim.sentinels == (-9999.0,) and lim.gap_factor == 100.0
    m = _file()
    m.columns["speed_mps"][10] = 60.0
    m.columns["accel_long_mps2"][20] = -9999.0
    qc.check_file(m, lim)
    got = sorted((p.code, p.channel) for p in m.problems)
    assert got == [("qc_non_finite", "accel_long_mps2"), ("qc_range", "speed_mps")]
    assert "conf/logger/mylogger.yaml" in next(p.message for p in m.problems if p.code == "qc_range")
    bad = tmp_path / "badlogger.yaml"
    bad.write_text("name: badlogger\nformat: canonical_csv\nplausibility:\n  channels: {speed_mps: {maxi: 50}}\n")
    with pytest.raises(IngestError, match="badlogger.yaml"):
        qc.build_limits(wr217e, {}, type("P", (), {"path": bad})(), "wr217e")
    bad2 = tmp_path / "badlogger2.yaml"
    bad2.write_text("name: badlogger2\nformat: canonical_csv\nplausibility:\n  sentinels: [none]\n")
    with pytest.raises(IngestError, match="sentinels"):
        qc.build_limits(wr217e, {}, type("P", (), {"path": bad2})(), "wr217e")


def test_run_mask_of_a_second_file_follows_its_samples():
    t1 = np.arange(100) * 0.01
    a = MappedFile("a.csv", t1, {"speed_mps": np.ones(100)}, {}, np.arange(100), "sample")
    t2 = np.arange(20) * 0.05 + 0.002
    mk = np.zeros(20, np.uint8)
    mk[5] = qc.QC_BITS["range"]  # t = 0.252 s
    b = MappedFile("b.csv", t2, {"pack_current_a": np.ones(20)}, {}, np.arange(20), "sample",
                   meta={"qc": {"pack_current_a": mk}})
    a.meta["qc"] = {}
    masks = qc.run_masks([a, b], t1, {"speed_mps": 0, "pack_current_a": 0})
    flagged = t1[masks["pack_current_a"] != 0]
    # every merged sample interpolated from the flagged one (0.202 < t < 0.302 s), and no other
    np.testing.assert_allclose(flagged, np.arange(21, 31) * 0.01)


def test_apply_mask_modes():
    df = pd.DataFrame({"time_s": [0.0, 1.0, 2.0], "pack_current_a": [1.0, 3000.0, 2.0],
                       "qc__pack_current_a": np.array([0, 2, 0], np.uint8)})
    masked = qc.apply_mask(df.copy(), "mask")
    assert list(masked.columns) == ["time_s", "pack_current_a"] and np.isnan(masked["pack_current_a"][1])
    raw = qc.apply_mask(df.copy(), "raw")
    assert raw["pack_current_a"][1] == 3000.0 and "qc__pack_current_a" in raw.columns
    with pytest.raises(ValueError, match="quality"):
        qc.apply_mask(df, "clean")


def test_text_inf_and_1e308_in_a_csv_ingest_flagged(tmp_path, outputs):
    """inf and 1e308 written as text by a logger: flagged per channel, kept raw in the Parquet."""
    df = dyno_frame(n=400)
    text = df.to_csv(index=False).splitlines()
    head = text[0].split(",")
    ci, vi = head.index("dc_current_a"), head.index("dc_voltage_v")
    row = text[101].split(",")
    row[ci] = "inf"
    text[101] = ",".join(row)
    row = text[201].split(",")
    row[vi] = "1e308"
    text[201] = ",".join(row)
    root = tmp_path / "day"
    (root / "dyno").mkdir(parents=True)
    (root / "dyno" / "d.csv").write_text("\n".join(text) + "\n")
    write_testday(root, [dyno_entry("dyno/d.csv", "d")])
    rep = ingest_testday(root, *outputs)
    assert rep.ok, rep.summary()
    got = sorted((p.code, p.channel, p.row) for p in rep.problems if p.code.startswith("qc_"))
    assert got == [("qc_non_finite", "dc_current_a", 102), ("qc_non_finite", "dc_voltage_v", 202)]
    raw, meta = load_run(outputs[0], "day", "d", quality="raw")
    assert np.isinf(raw["dc_current_a"][100]) and raw["dc_voltage_v"][200] == 1e308
    assert raw["qc__dc_current_a"][100] == qc.QC_BITS["non_finite"]
    masked, _ = load_run(outputs[0], "day", "d")
    assert np.isnan(masked["dc_current_a"][100]) and np.isnan(masked["dc_voltage_v"][200])
    assert masked["dc_current_a"].drop(index=100).equals(raw["dc_current_a"].drop(index=100))
    assert meta["quality"]["n_flagged"] == {"dc_current_a": 1, "dc_voltage_v": 1}


def test_a_calibrated_vehicle_is_checked_against_its_design(tmp_path, monkeypatch):
    (tmp_path / "calibrated").mkdir()
    (tmp_path / "mycar.yaml").write_text("name: mycar\n")
    (tmp_path / "calibrated" / "day1.yaml").write_text("name: mycar\nprovenance: {design_vehicle: mycar}\n")
    (tmp_path / "calibrated" / "day2.yaml").write_text("name: mycar\nprovenance: {design_vehicle: calibrated/day1}\n")
    monkeypatch.setattr(qc, "VEHICLE_DIR", tmp_path)
    assert qc.design_vehicle_name("calibrated/day2") == "mycar"
    assert qc.design_vehicle_name("calibrated/day3") is None
    vehicle, problem = qc.vehicle_or_problem("calibrated/day3")  # not calibrated yet
    assert vehicle is None and problem.severity == "info" and "generic" in problem.message


def test_a_day_on_a_not_yet_calibrated_car_gets_its_base_days_design_limits(tmp_path, monkeypatch):
    """A fresh clone ingests every day before any is calibrated: a day whose vehicle is
    ``calibrated/<day1>`` takes the design car of <day1>'s own testday.yaml, so its checks (and its
    content hash) are the same before and after <day1>'s calibrated config exists."""
    vdir, raw = tmp_path / "vehicle", tmp_path / "raw"
    (vdir / "calibrated").mkdir(parents=True)
    (vdir / "wr217e.yaml").write_text("name: wr217e\n")
    for day, car in (("day1", "wr217e"), ("day2", "calibrated/day1"), ("loop", "calibrated/loop")):
        (raw / day).mkdir(parents=True)
        (raw / day / "testday.yaml").write_text(f"testday: {day}\nvehicle: {car}\nfiles:\n"
                                                "- {file: a.csv, logger: canonical_csv, run: r, kind: track}\n")
    monkeypatch.setattr(qc, "VEHICLE_DIR", vdir)
    assert qc.design_vehicle_name("calibrated/day1") is None  # without the raw days: unknown
    assert qc.design_vehicle_name("calibrated/day1", raw) == "wr217e"
    assert qc.design_vehicle_name("calibrated/day2", raw) == "wr217e"  # through two days
    assert qc.design_vehicle_name("calibrated/loop", raw) is None  # a day naming itself
    assert qc.design_vehicle_name("calibrated/absent", raw) is None
    before = qc.config_sha256("calibrated/day1", raw_root=raw)
    (vdir / "calibrated" / "day1.yaml").write_text("name: wr217e\nprovenance: {design_vehicle: wr217e}\n")
    assert qc.design_vehicle_name("calibrated/day1", raw) == "wr217e"
    assert qc.config_sha256("calibrated/day1", raw_root=raw) == before  # no re-ingest once calibrated


def test_every_physical_canonical_channel_has_a_range():
    """Found by the fuzz test: -1e12 in an AiM VerticalAcc column (accel_vert_mps2) was ingested
    silently, the channel having no range in conf/plausibility.yaml. Counters and ids
    (dimension count) are exempt."""
    import yaml as _yaml

    from ingest.plausibility import CONFIG_PATH
    from ingest.schema import _SPECS
    ranged = _yaml.safe_load(CONFIG_PATH.read_text())["channels"]
    physical = {s.name for s in _SPECS if s.dimension != "count" and s.name != "time_s"}
    missing = sorted(n for n in physical if not (n in ranged and ranged[n].get("min") is not None
                                                  and ranged[n].get("max") is not None))
    assert not missing, missing
