"""CAN frame logs as teams write them (CSV/TSV), several DBCs per file, DBC unit spellings,
and the exact absolute start time. Expected values come from the files themselves, read here
with the csv module and decoded frame by frame with cantools (not with lapcal's decoder)."""
from __future__ import annotations

import csv
import shutil
from pathlib import Path

import cantools
import numpy as np
import pytest

from ingest import ingest_testday
from ingest.candbc import load_dbcs
from ingest.candecode import decode_frames
from ingest.readers.can_csv import parse_layout, read_csv_frames
from ingest.store import load_run
from tests.ingest.conftest import write_testday

MIMIC = Path(__file__).parents[1] / "data" / "real_mimic" / "fsae_can_csv"
LOG = "MDY_06-14-2026_HMS_10-10-00.CSV"
DBCS = ["inverter.dbc", "bms.dbc", "vcu.dbc"]
KSU_LAYOUT = {"time": {"column": "time", "unit": "ms", "epoch": True}, "id": {"column": "msg.id", "base": 16},
              "dlc": {"column": "msg.len"}, "data": {"column": "data"}}


def _rows(path: Path):
    """(time_ms int, id int, payload bytes) of every data row, read with the csv module."""
    with open(path, newline="") as fh:
        r = csv.reader(fh)
        assert next(r) == ["time", "msg.id", "msg.len", "data"]
        out = [(int(t), int(i, 16), bytes.fromhex(d)) for t, i, n, d in r]
    assert all(len(p) in (7, 8) for _, _, p in out)
    return out


def _cantools_db(paths):
    """The DBCs merged the way the docs say: first listed wins an id."""
    db = cantools.database.can.Database(strict=False)
    seen = set()
    for p in paths:
        for m in cantools.database.load_file(str(p), strict=False).messages:
            if m.frame_id not in seen:
                seen.add(m.frame_id)
                db.messages.append(m)
    db.refresh()
    return db


def _day(tmp_path: Path, dbc_text: dict | None = None) -> Path:
    root = tmp_path / "day"
    (root / "car").mkdir(parents=True)
    shutil.copy(MIMIC / LOG, root / "car" / LOG)
    for d in DBCS:
        text = (MIMIC / d).read_text()
        (root / "car" / d).write_text((dbc_text or {}).get(d, lambda s: s)(text))
    write_testday(root, [{"file": f"car/{LOG}", "run": "pull1", "kind": "dyno", "motor": "rear", "corner": "rl",
                          "measured_at": "shaft", "logger": "fsae_can_csv", "dbc": [f"car/{d}" for d in DBCS]}],
                  # a ~375 V car, not the WR-217e: generic plausibility limits (its pack would be flagged)
                  {"vehicle": None})
    return root


def test_reader_and_decoder_agree_with_cantools_frame_by_frame():
    rows = _rows(MIMIC / LOG)
    layout = parse_layout(KSU_LAYOUT, "profile")
    t, ids, ext, dlc, data, problems, meta = read_csv_frames(MIMIC / LOG, layout, LOG)
    assert len(t) == len(rows) and not problems
    assert meta["start_time_ns"] == rows[0][0] * 10**6  # exact integer ns of the first frame
    np.testing.assert_array_equal(t, [(r[0] - rows[0][0]) / 1000 for r in rows])
    assert ids.tolist() == [r[1] for r in rows]
    assert ext.tolist() == [r[1] > 0x7FF for r in rows]
    assert dlc.tolist() == [len(r[2]) for r in rows]
    dbcs = load_dbcs([MIMIC / d for d in DBCS], DBCS, file=LOG)
    dec = decode_frames(dbcs.plans, t, ids, data, dlc=dlc, extended=ext, file=LOG)
    db = _cantools_db([MIMIC / d for d in DBCS])
    n_checked = 0
    for msg in db.messages:
        mine = [(r[0], msg.decode(r[2], decode_choices=False)) for r in rows if r[1] == msg.frame_id]
        assert mine, msg.name
        for sig in msg.signals:
            key = sig.name
            _ts, vs = dec.series[key]
            assert len(vs) == len(mine), key  # one sample per frame of the message
            np.testing.assert_allclose(vs, [m[1][key] for m in mine], rtol=1e-12, atol=1e-9, err_msg=key)
            n_checked += len(vs)
    in_dbc = {m.frame_id: len(m.signals) for m in db.messages}
    assert n_checked == sum(in_dbc.get(r[1], 0) for r in rows) > 3000
    # the clash: 0xC0 decoded with the inverter DBC's layout (listed first), not the VCU's
    assert "INV_Torque_Command" in dec.series and "TORQUE_REQUEST" not in dec.series
    (clash,) = [p for p in dbcs.problems if p.code == "can_id_clash"]
    assert clash.severity == "warning" and "0xC0" in clash.message
    assert "inverter.dbc" in clash.message and "vcu.dbc" in clash.message
    # the device no DBC describes is reported, not decoded
    (unk,) = [p for p in dec.problems if p.code == "unknown_can_id"]
    assert "0x1839F380" in unk.message and str(sum(r[1] == 0x1839F380 for r in rows)) in unk.message


def test_can_csv_with_three_dbcs_ingests_as_a_dyno_run(tmp_path, outputs):
    import duckdb
    root = _day(tmp_path)
    rep = ingest_testday(root, *outputs, profile_dir=MIMIC / "profiles")
    assert rep.by_status("ingested") == ["pull1"], rep.summary()
    codes = {p.code: p for p in rep.problems}
    assert codes["can_id_clash"].severity == "warning" and "car/inverter.dbc" in codes["can_id_clash"].message
    assert codes["time_backwards"].severity == "warning"  # the logger's clock quirk, reported
    df, meta = load_run(outputs[0], "day", "pull1")
    rows = _rows(MIMIC / LOG)
    t0_ms = rows[0][0]
    assert meta["start_time_ns"] == t0_ms * 10**6
    assert meta["start_time_utc"] == "2026-06-14T10:10:00.626000000Z"
    con = duckdb.connect(str(outputs[1]), read_only=True)
    assert con.execute("SELECT start_time_ns, start_time_utc FROM runs WHERE run = 'pull1'").fetchone() == (
        t0_ms * 10**6, "2026-06-14T10:10:00.626000000Z")
    assert con.execute("SELECT dbc FROM files WHERE run = 'pull1'").fetchone()[0] == \
        "car/inverter.dbc, car/bms.dbc, car/vcu.dbc"
    con.close()
    # sample count: 100 Hz from the moment every mapped message has been seen to the last decoded frame
    db = _cantools_db([MIMIC / d for d in DBCS])
    rel = {}
    for tm, fid, _ in rows:
        rel.setdefault(fid, []).append((tm - t0_ms) / 1000)
    mapped_ids = {0xA5, 0xAC, 0xA6, 0xA7, 0xA2, 0x6B1, 0x6B2, 0x6B3}
    start = max(min(rel[i]) for i in mapped_ids)
    end = max(max(v) for i, v in rel.items() if i in {m.frame_id for m in db.messages})
    assert len(df) == int(np.floor((end - start) * 100 + 1e-9)) + 1
    assert df["time_s"].iloc[0] == pytest.approx(start, abs=1e-12)
    # held values at grid times against the last frame at or before them, decoded by cantools
    expect = {
        "motor_speed_rpm": (0xA5, "INV_Motor_Speed", 1.0, 0.0),
        "pack_current_a": (0x6B2, "Pack_Current", 1.0, 0.0),
        "pack_voltage_v": (0x6B2, "Pack_Inst_Voltage", 1.0, 0.0),
        "soc": (0x6B3, "Pack_SOC", 0.01, 0.0),
        "cell_temp_max_c": (0x6B1, "High_Temperature", 1.0, 0.0),
        "motor_temp_c": (0xA2, "INV_Motor_Temp", 1.0, 0.0),
        "shaft_torque_nm": (0xAC, "INV_Torque_Feedback", 1.0, 0.0),
    }
    for name, (fid, sig, scale, off) in expect.items():
        frames = [(tm, k, p) for k, (tm, i, p) in enumerate(rows) if i == fid]
        for g in df["time_s"].to_numpy()[df["time_s"].to_numpy() > 1.0][::20]:
            before = [(tm, k, p) for tm, k, p in frames if (tm - t0_ms) / 1000 <= g + 1e-12]
            tm, _k, p = max(before, key=lambda x: (x[0], x[1]))
            want = db.get_message_by_frame_id(fid).decode(p, decode_choices=False)[sig] * scale + off
            got = df.loc[df["time_s"] == g, name].iloc[0]
            assert got == pytest.approx(want, rel=1e-9, abs=1e-9), (name, g)
    # BMS units as the DBC writes them: Amps, Volts, Percent, Celsius
    prov = meta["channels"]
    assert prov["pack_current_a"]["source_unit"] == "Amps" and prov["soc"]["source_unit"] == "Percent"
    assert prov["pack_voltage_v"]["source_unit"] == "Volts" and prov["cell_temp_max_c"]["source_unit"] == "Celsius"
    # unmapped signals pass through under their DBC names; the clashing VCU layout does not appear
    assert "INV_Torque_Command" in df.columns and "TORQUE_REQUEST" not in df.columns


def test_unknown_dbc_unit_drops_only_that_channel(tmp_path, outputs):
    root = _day(tmp_path, {"bms.dbc": lambda s: s.replace('"Celsius"', '"Celcius"')})
    rep = ingest_testday(root, *outputs, profile_dir=MIMIC / "profiles")
    assert rep.by_status("ingested") == ["pull1"], rep.summary()
    (p,) = [p for p in rep.problems if p.code == "unknown_unit"]
    assert p.severity == "warning" and p.channel == "cell_temp_max_c"
    assert "'Celcius'" in p.message and "car/bms.dbc" in p.message and "High_Temperature" in p.message
    df, _ = load_run(outputs[0], "day", "pull1")
    assert "cell_temp_max_c" not in df.columns
    assert {"pack_current_a", "pack_voltage_v", "soc", "motor_speed_rpm", "shaft_torque_nm"} <= set(df.columns)


def test_unknown_unit_of_a_required_channel_fails_the_run(tmp_path, outputs):
    root = _day(tmp_path, {"inverter.dbc": lambda s: s.replace('16|16@1- (1,0) [-32768|32767] "rpm"',
                                                               '16|16@1- (1,0) [-32768|32767] "revs"')})
    rep = ingest_testday(root, *outputs, profile_dir=MIMIC / "profiles")
    assert rep.by_status("failed") == ["pull1"]
    (u,) = [p for p in rep.problems if p.code == "unknown_unit"]
    (m,) = [p for p in rep.problems if p.code == "missing_channel"]
    assert u.severity == "warning" and m.severity == "error" and u.channel == m.channel == "motor_speed_rpm"


# ------------------------------------------------------------------------------------------
# layout options, each written from known frames and read back

FRAMES = [(0.0, 0x6B2, b"\x0d\x00\x00\x0f\xd1\x0e\x3a\x94"), (0.0015, 0xC3, b"\x10\x10\x09\x78\x00\x00\x00"),
          (0.0101, 0x18FF50E5, b"\x01\x02"), (0.02, 0x0A5, b"\x00\x00\x00\x00\x00\x00\x00\x00"),
          (0.0301, 0x7FF, b"")]
EPOCH_NS = 1_781_431_800_626_123_456


def _write(path: Path, lines: list[str]) -> Path:
    path.write_text("\n".join(lines) + "\n")
    return path


def _check(res, frames=FRAMES, t_tol=0.0):
    t, ids, ext, dlc, data, problems, meta = res
    assert not problems
    assert ids.tolist() == [f[1] for f in frames]
    assert ext.tolist() == [f[1] > 0x7FF for f in frames]
    assert dlc.tolist() == [len(f[2]) for f in frames]
    for k, f in enumerate(frames):
        assert bytes(data[k, :len(f[2])]) == f[2] and not data[k, len(f[2]):].any()
    np.testing.assert_allclose(t, [f[0] for f in frames], atol=t_tol + 1e-12)
    return meta


def test_tsv_relative_seconds_0x_ids_spaced_hex(tmp_path):
    lines = ["Timestamp\tID\tDLC\tData"] + [
        f"{f[0]:.4f}\t0x{f[1]:X}\t{len(f[2])}\t{' '.join(f'{b:02x}' for b in f[2])}" for f in FRAMES]
    p = _write(tmp_path / "bus.tsv", lines)
    layout = parse_layout({"delimiter": "tab", "time": {"column": "Timestamp", "unit": "s"},
                           "id": {"column": "ID"}, "dlc": "DLC", "data": "Data"}, "p")
    meta = _check(read_csv_frames(p, layout, p.name))
    assert meta["start_time_ns"] is None  # a relative clock has no absolute start


def test_byte_columns_hex_and_us_epoch(tmp_path):
    lines = ["ts_us;id;len;D1;D2;D3;D4;D5;D6;D7;D8"]
    for f in FRAMES:
        us = (EPOCH_NS // 1000) + round(f[0] * 1e6)
        cells = [f"{b:02X}" for b in f[2]] + [""] * (8 - len(f[2]))
        lines.append(";".join([str(us), f"{f[1]:X}", str(len(f[2])), *cells]))
    p = _write(tmp_path / "bus.csv", lines)
    layout = parse_layout({"delimiter": ";", "time": {"column": "ts_us", "unit": "us"}, "id": "id", "dlc": "len",
                           "data": {"columns": [f"D{i}" for i in range(1, 9)]}}, "p")
    meta = _check(read_csv_frames(p, layout, p.name))
    assert meta["start_time_ns"] == (EPOCH_NS // 1000) * 1000


def test_decimal_bytes_decimal_ids_ns_time_no_header_extended_column(tmp_path):
    lines = ["# exported by logger fw 2.1"]
    for f in FRAMES:
        ns = EPOCH_NS + round(f[0] * 1e9)
        cells = [str(b) for b in f[2]] + [""] * (8 - len(f[2]))
        lines.append(",".join([str(ns), str(f[1]), "1" if f[1] > 0x7FF else "0", *cells]))
    p = _write(tmp_path / "bus.csv", lines)
    layout = parse_layout({"skip_rows": 1, "header": False, "time": {"column": 0, "unit": "ns"},
                           "id": {"column": 1, "base": 10}, "extended": 2,
                           "data": {"columns": list(range(3, 11)), "base": 10}}, "p")
    meta = _check(read_csv_frames(p, layout, p.name))
    assert meta["start_time_ns"] == EPOCH_NS  # exact to the nanosecond


def test_fractional_epoch_seconds_keep_exact_ns_and_left_padded_data(tmp_path):
    # a logger that prints the payload as a number loses leading zeros: 000102 -> 102
    lines = ["time,id,len,data", "1781431800.626123456,6B2,3,102", "1781431800.636123456,6B2,3,0A0B0C"]
    p = _write(tmp_path / "bus.csv", lines)
    layout = parse_layout({"time": {"column": "time", "unit": "s"}, "id": "id", "dlc": "len", "data": "data",
                           "data_pad": "left"}, "p")
    t, _ids, _ext, _dlc, data, problems, meta = read_csv_frames(p, layout, p.name)
    assert meta["start_time_ns"] == 1_781_431_800_626_123_456 and t.tolist() == [0.0, 0.01]
    assert bytes(data[0, :3]) == b"\x00\x01\x02" and bytes(data[1, :3]) == b"\x0a\x0b\x0c" and not problems


def test_bad_rows_are_dropped_with_their_line(tmp_path):
    lines = ["time,msg.id,msg.len,data", "1781431800626,6B2,8,0D00000FD10E3A94", "1781431800627,ZZ,8,0D00000FD10E3A94",
             "1781431800628,6B2,8,0D00", "1781431800629,6B2,8,0D00000FD10E3A94", "oops,6B2,8,0D00000FD10E3A94",
             "1781431800631,6B2,8,0D00000FD10E3A94,extra"]
    p = _write(tmp_path / "bus.csv", lines)
    t, _ids, *_, problems, _meta = read_csv_frames(p, parse_layout(KSU_LAYOUT, "p"), p.name)
    assert len(t) == 2 and t.tolist() == [0.0, 0.003]
    bad = [x for x in problems if x.code == "bad_frame"]
    assert len(bad) == 1 and bad[0].row == 3 and bad[0].row_kind == "line"
    assert "3 of 5" in bad[0].message and "1 bad id" in bad[0].message and "1 time not a number" in bad[0].message
    assert any(x.code == "bad_row" for x in problems)  # the row with an extra field


def test_profile_lists_several_dbcs_and_a_missing_frames_block_is_named(tmp_path):
    from ingest.profiles import load_profile
    pdir = tmp_path / "profiles"
    pdir.mkdir()
    for d in DBCS:
        shutil.copy(MIMIC / d, pdir / d)
    (pdir / "p.yaml").write_text((MIMIC / "profiles" / "fsae_can_csv.yaml").read_text()
                                 + "dbc: [inverter.dbc, bms.dbc, vcu.dbc]\n")
    prof = load_profile("p", pdir)
    assert [d.name for d in prof.dbc_paths] == DBCS and prof.dbc == prof.dbc_paths[0]
    assert prof.frames.time_unit == "ms" and prof.frames.id_column == "msg.id"
    (pdir / "q.yaml").write_text("name: q\nformat: can_log\nframes: {time: {unit: minutes}}\n")
    from ingest.problems import IngestError
    with pytest.raises(IngestError, match="frames.time.unit"):
        load_profile("q", pdir)


@pytest.mark.parametrize("suffix", [".log", ".blf", ".asc", ".mf4"])
def test_absolute_start_time_of_binary_and_candump_logs(tmp_path, suffix):
    import datetime as dt

    from ingest.profiles import load_profile
    from ingest.readers import read_file
    from ingest.testday import FileSpec
    from pipelines.demo_testday import DBC_TEXT, TESTDAY_DATE, write_can_mf4
    from tests.ingest.test_readers import _can_frames, _write_can_log
    t, ids, data, _ = _can_frames(0.5)
    path = tmp_path / f"bus{suffix}"
    t0 = 1_781_000_000.25
    if suffix == ".mf4":
        write_can_mf4(t, ids.astype(np.uint32), np.pad(data, ((0, 0), (0, 8 - data.shape[1]))), path)
        d = TESTDAY_DATE
        want = int(dt.datetime(d.year, d.month, d.day, 10, 0, tzinfo=dt.UTC).timestamp()) * 10**9
    else:
        _write_can_log(path, t, ids, data, t0=t0)
        want = round((t0 + t[0]) * 1e6) * 1000
    (tmp_path / "car.dbc").write_text(DBC_TEXT)
    prof = load_profile("wr217e_can")
    tab = read_file(FileSpec(path=path.name, abspath=path, logger=prof.name, dbc="car.dbc"), prof,
                    tmp_path / "car.dbc")
    if suffix == ".asc":  # ASC: times relative to a 'Begin Triggerblock' date without a zone: no UTC start
        assert tab.meta["start_time_ns"] is None
    else:
        assert tab.meta["start_time_ns"] == want
    if suffix == ".log":  # the candump text itself: exact to its microseconds
        first = path.read_text().splitlines()[0]
        sec, frac = first[1:first.index(")")].split(".")
        assert tab.meta["start_time_ns"] == int(sec) * 10**9 + int(frac.ljust(9, "0"))


def test_an_old_catalog_gains_the_start_time_columns(tmp_path):
    import duckdb

    from ingest import catalog
    path = tmp_path / "catalog.duckdb"
    con = duckdb.connect(str(path))
    con.execute(catalog.DDL[1])  # the runs table as catalogs were written before start_time_ns
    con.execute("INSERT INTO runs (testday, run) VALUES ('d', 'r')")
    con.close()
    with catalog.open_for_update(path):
        pass
    con = duckdb.connect(str(path), read_only=True)
    cols = [r[0] for r in con.execute("DESCRIBE runs").fetchall()]
    assert cols[-2:] == ["start_time_ns", "start_time_utc"]
    assert con.execute("SELECT run, start_time_ns FROM runs").fetchall() == [("r", None)]
    con.close()


def test_mf4_bus_logging_with_two_dbcs_first_wins(tmp_path):
    from ingest.profiles import load_profile
    from ingest.readers import read_file
    from ingest.testday import FileSpec
    from pipelines.demo_testday import DBC_TEXT, write_can_mf4
    from tests.ingest.test_readers import _can_frames
    t, ids, data, _ = _can_frames(1.0)
    path = tmp_path / "bus.mf4"
    write_can_mf4(t, ids.astype(np.uint32), np.pad(data, ((0, 0), (0, 8 - data.shape[1]))), path)
    db = cantools.database.load_string(DBC_TEXT, database_format="dbc")
    inv = cantools.database.can.Database(messages=[m for m in db.messages if m.name.startswith("INV")])
    bms = [m for m in db.messages if m.name == "BMS_PACK"]
    # the second DBC: the BMS message, and a different layout for INV_RL's id (must lose)
    clash = cantools.database.can.Message(frame_id=259, name="OTHER_RL", length=8, signals=[
        cantools.database.can.Signal("Other_Speed", start=0, length=8)])
    (tmp_path / "inv.dbc").write_text(inv.as_dbc_string())
    (tmp_path / "bms.dbc").write_text(cantools.database.can.Database(messages=bms + [clash]).as_dbc_string())
    prof = load_profile("wr217e_can")
    spec = FileSpec(path="bus.mf4", abspath=path, logger=prof.name, dbcs=("inv.dbc", "bms.dbc"))
    tab = read_file(spec, prof, [tmp_path / "inv.dbc", tmp_path / "bms.dbc"])
    assert {"MotorSpeed_RL", "PackCurrent", "SOC"} <= set(tab.columns) and "Other_Speed" not in tab.columns
    (c,) = [p for p in tab.problems if p.code == "can_id_clash"]
    assert "0x103" in c.message and "inv.dbc" in c.message and "bms.dbc" in c.message
    assert tab.meta["unit_origin"]["SOC"] == "DBC bms.dbc"
    k = np.searchsorted(tab.time, 0.5)
    assert tab.columns["MotorSpeed_RL"][k] == pytest.approx(1050, abs=2.0)


def test_a_time_too_large_for_int64_ns_is_a_bad_time_not_a_wrapped_number():
    """'1e300' (s) matches the float pattern but times 1e9 ns overflows int64: it must be a bad
    time (the row dropped with the others), never the cast's wrap-around value."""
    import warnings

    import pyarrow as pa

    from ingest.readers.can_csv import _time_ns

    col = pa.array(["1.5", "1.6e0", "1e300", "-1e300", "2.25"])
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # the old cast warned "invalid value"
        ns, bad, exact = _time_ns(col, "s")
    assert bad.tolist() == [False, False, True, True, False]
    assert ns[[0, 1, 4]].tolist() == [1_500_000_000, 1_600_000_000, 2_250_000_000]
    assert not exact
