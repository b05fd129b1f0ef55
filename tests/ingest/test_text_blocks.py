"""Block-by-block reading of a long text log (readers.text_blocks) gives exactly what reading
the file whole gives: values, file lines, problems (with the FILE line of a bad cell in the
middle of a block, never the block's line), metadata, errors, and the processed Parquet.

Every fast-path case of ``test_text_fastpath`` is read with blocks of a few bytes (a block per
row or less) and compared with the whole-file read; a longer log with faults in the middle of
blocks is checked against lines counted independently; a test day is ingested both ways.
"""
import codecs
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from ingest import ingest_testday
from ingest.problems import IngestError
from ingest.profiles import load_profile
from ingest.readers import delimited, text_blocks
from tests.ingest.conftest import dyno_entry, dyno_frame, write_testday
from tests.ingest.test_text_fastpath import CASES, _assert_same, _bodies, _case_file, profile_dir  # noqa: F401

WHOLE = 1 << 40  # a block size no test file reaches: the whole-file read


def _read(path, prof, block_bytes, monkeypatch=None):
    """(table or IngestError, whether the block path returned the table)."""
    used = []
    real = text_blocks.read_body_blocks

    def spy(*a, **k):
        r = real(*a, **k)
        used.append(r is not None)
        return r

    if monkeypatch is not None:
        monkeypatch.setattr(text_blocks, "read_body_blocks", spy)
    try:
        return delimited.read_delimited(path, prof, path.name, block_bytes=block_bytes), any(used)
    except IngestError as exc:
        return exc, any(used)
    finally:
        if monkeypatch is not None:
            monkeypatch.setattr(text_blocks, "read_body_blocks", real)


@pytest.mark.parametrize("block_bytes", [1, 7, 40])
@pytest.mark.parametrize("pname,header,case", CASES)
def test_blocks_equal_whole_file(pname, header, case, block_bytes, profile_dir, tmp_path, monkeypatch):  # noqa: F811
    path, prof = _case_file(pname, header, case, profile_dir, tmp_path)
    blocked, used = _read(path, prof, block_bytes, monkeypatch)
    whole, _ = _read(path, prof, WHOLE)
    _assert_same(blocked, whole)
    if case in ("clean", "blank_lines", "leading_blank_lines", "trailing_delimiter", "crlf", "text_column",
                "epoch", "cell 'abc'", "no_final_newline", "truncated_empty"):
        assert used, "a clean body should be read block by block"
    if case in ("extra_field", "short_row", "space_after_delimiter"):
        assert not used


def _long_log(tmp_path, n=3000, crlf=False, bom=False, bad_cell_at=None, bad_time_at=None, blank_at=()):
    """A units-row log of ``n`` rows; returns (path, file line of each data row, rows as str)."""
    nl = "\r\n" if crlf else "\n"
    head = ["Session,long", "", "t,speed,temp,mode", "s,km/h,C,"]
    out, lines, rows = list(head), [], []
    for i in range(n):
        if i in blank_at:
            out.append("")
        r = [f"{i * 0.01:.2f}", f"{50 + 10 * np.sin(i / 50):.4f}", f"{20 + i * 1e-3:.3f}", str(i % 3)]
        if i == bad_cell_at:
            r[1] = "ERR"
        if i == bad_time_at:
            r[0] = "12:00"
        out.append(",".join(r))
        lines.append(len(out))  # 1-based file line of this row
        rows.append(r)
    path = tmp_path / "long.csv"
    path.write_bytes((codecs.BOM_UTF8 if bom else b"") + (nl.join(out) + nl).encode("utf-8"))
    return path, np.array(lines), rows


@pytest.fixture(scope="module")
def units_profile(tmp_path_factory):
    d = tmp_path_factory.mktemp("profiles")
    (d / "units_row.yaml").write_text("name: units_row\nformat: csv\ntext: {units: row, header: {first_cell: t}}\n"
                                      "time: {source: t}\n", encoding="utf-8")
    return load_profile("units_row", d)


@pytest.mark.parametrize("crlf,bom", [(False, False), (True, False), (False, True)])
def test_bad_cell_mid_block_names_the_file_line(tmp_path, units_profile, crlf, bom, monkeypatch):
    n, bad = 3000, 1777
    path, lines, rows = _long_log(tmp_path, n, crlf=crlf, bom=bom, bad_cell_at=bad, blank_at=(500, 2500))
    tab, used = _read(path, units_profile, 4096, monkeypatch)
    assert used and path.stat().st_size > 10 * 4096  # many blocks, the bad row inside one of them
    whole, _ = _read(path, units_profile, WHOLE)
    _assert_same(tab, whole)
    np.testing.assert_array_equal(tab.rows, lines)
    np.testing.assert_array_equal(tab.time, [float(r[0]) for r in rows])
    expect = np.array([np.nan if i == bad else float(r[1]) for i, r in enumerate(rows)])
    np.testing.assert_array_equal(tab.columns["speed"], expect)
    (p,) = [p for p in tab.problems if p.code == "non_numeric"]
    assert (p.channel, p.row, p.row_kind, p.file) == ("speed", int(lines[bad]), "line", "long.csv")
    assert "'ERR'" in p.message
    assert tab.units["speed"] == "km/h" and tab.meta["encoding"] == ("utf-8-sig" if bom else "utf-8")


def test_bad_time_mid_block_names_the_file_line(tmp_path, units_profile, monkeypatch):
    path, lines, _ = _long_log(tmp_path, 3000, bad_time_at=2222)
    err, used = _read(path, units_profile, 4096, monkeypatch)
    assert used and isinstance(err, IngestError)
    assert (err.problem.code, err.problem.row, err.problem.channel) == ("bad_time", int(lines[2222]), "t")
    whole, _ = _read(path, units_profile, WHOLE)
    _assert_same(err, whole)


def test_ragged_row_mid_file_falls_back_to_the_whole_file(tmp_path, units_profile, monkeypatch):
    path, lines, rows = _long_log(tmp_path, 3000)
    text = path.read_text().split("\n")
    text[lines[2000] - 1] += ",9"  # an over-wide row in a late block
    path.write_text("\n".join(text))
    tab, used = _read(path, units_profile, 4096, monkeypatch)
    assert not used
    whole, _ = _read(path, units_profile, WHOLE)
    _assert_same(tab, whole)
    assert any(p.code == "extra_fields" or p.row == int(lines[2000]) for p in tab.problems)


def test_latin1_file_falls_back_to_the_whole_file(tmp_path, units_profile, monkeypatch):
    path, _, _ = _long_log(tmp_path, 3000)
    data = path.read_bytes().replace(b"temp,", "temp°,".encode("latin-1"), 1)
    path.write_bytes(data)
    tab, used = _read(path, units_profile, 4096, monkeypatch)
    assert not used and tab.meta["encoding"] == "cp1252"
    whole, _ = _read(path, units_profile, WHOLE)
    _assert_same(tab, whole)


def test_parquet_identical_between_block_and_whole_file_reads(tmp_path, monkeypatch):
    df = dyno_frame(n=4000)
    tables = []
    for block_bytes in (WHOLE, 2048):
        root = tmp_path / f"b{block_bytes}"
        day = write_testday(root / "day", [dyno_entry("dyno.csv", "dyno1")], testday="day_blocks")
        df.to_csv(day / "dyno.csv", index=False)
        monkeypatch.setattr(text_blocks, "BLOCK_BYTES", block_bytes)
        res = ingest_testday(day, root / "processed", root / "catalog.duckdb")
        assert res.ok, res.summary()
        (run,) = res.runs
        tables.append(pq.read_table(run.parquet))
    assert (day / "dyno.csv").stat().st_size > 20 * 2048
    whole, blocked = tables
    assert whole.schema.equals(blocked.schema, check_metadata=True)
    assert whole.equals(blocked)
    np.testing.assert_array_equal(blocked.column("shaft_torque_nm").to_numpy(),
                                  df["shaft_torque_nm"].to_numpy())


@pytest.mark.parametrize("first,plus_at", [("1781000000.123456789", None), ("0.000", 2500), ("1781000000.5", 2500)])
def test_time_column_across_blocks(tmp_path, units_profile, monkeypatch, first, plus_at):
    """An epoch keeps its exact digits (strings kept from the first block); a cell Arrow does not
    read ('+1.0') in a late block sends the whole column through the string parse."""
    path, lines, rows = _long_log(tmp_path, 3000)
    text = path.read_text().split("\n")
    base = float(first)
    for i, ln in enumerate(lines):
        cells = text[ln - 1].split(",")
        cells[0] = first if i == 0 else (f"+{base + i * 0.01:.2f}" if i == plus_at else f"{base + i * 0.01:.2f}")
        text[ln - 1] = ",".join(cells)
    path.write_text("\n".join(text))
    tab, used = _read(path, units_profile, 4096, monkeypatch)
    assert used
    whole, _ = _read(path, units_profile, WHOLE)
    _assert_same(tab, whole)
    if base > 1e9:
        digits = first.replace(".", "").ljust(19, "0")[:19]
        assert tab.meta["start_time_ns"] == int(digits)
        assert tab.time[0] == 0.0 and tab.meta["time_epoch_unit"] == "s"


def test_rows_shorter_than_the_first_block_grow_the_columns(tmp_path, units_profile, monkeypatch):
    """The row count is estimated from the first block; a body whose later rows are much
    shorter outgrows it and the columns are grown (values, lines as the whole-file read)."""
    path, lines, rows = _long_log(tmp_path, 4000)
    text = path.read_text().split("\n")
    for i, ln in enumerate(lines):
        cells = text[ln - 1].split(",")
        cells[1] = f"{float(cells[1]):.12f}" if i < 150 else str(i % 7)
        text[ln - 1] = ",".join(cells)
    path.write_text("\n".join(text))
    grown = []
    real = text_blocks.BlockedBody._room

    def room(self, rows):
        before = len(self._lines)
        real(self, rows)
        grown.append(before and len(self._lines) > before)

    monkeypatch.setattr(text_blocks.BlockedBody, "_room", room)
    tab, used = _read(path, units_profile, 4096, monkeypatch)
    assert used and any(grown)
    whole, _ = _read(path, units_profile, WHOLE)
    _assert_same(tab, whole)
    assert len(tab.time) == 4000


REAL = Path(__file__).resolve().parents[1] / "data"


@pytest.mark.parametrize("path,profile,profile_dir_", [
    (REAL / "real" / "aim_sfj_fuji" / "sfj_fuji_0101_excerpt.csv", "aim_csv", None),
    (REAL / "real" / "aim_rs3_fuji_sfj" / "fuji_sfj_0101_excerpt.csv", "aim_csv", None),
    (REAL / "real" / "ornl_leaf_cell_hppc" / "cell-low-current-hppc-25c-2_excerpt.csv", "bitrode_cycler_csv", None),
    (REAL / "real_mimic" / "motec_i2_beacons" / "session.csv", "motec_i2_csv", None),
    (REAL / "real_mimic" / "racechrono_v3" / "session_skidpad.csv", "racechrono_v3_csv", None),
    (REAL / "real_mimic" / "odrive_d5065_bench" / "odrive_data.csv", "odrive_bench_csv", None),
    (REAL / "real_mimic" / "parsed_datetime" / "endurance_parsed.csv", "fsae_parsed_csv",
     REAL / "real_mimic" / "parsed_datetime"),
    (REAL / "real_mimic" / "cycler_hppc" / "hppc_cell07.csv", "cycler_hppc_csv", REAL / "real_mimic" / "cycler_hppc"),
])
@pytest.mark.parametrize("block_bytes", [64, 4096])
def test_logger_exports_by_blocks(path, profile, profile_dir_, block_bytes, monkeypatch):
    """Real AiM exports (and byte-faithful mimics of MoTeC, RaceChrono, ODrive, cycler and
    date-time logs): the block path (or its fallback) gives the whole-file read's table."""
    prof = load_profile(profile, profile_dir_) if profile_dir_ else load_profile(profile)
    blocked, used = _read(path, prof, block_bytes, monkeypatch)
    whole, _ = _read(path, prof, WHOLE)
    _assert_same(blocked, whole)
    if profile in ("aim_csv", "motec_i2_csv", "racechrono_v3_csv", "fsae_parsed_csv"):
        assert used, "a clean export is read block by block"
