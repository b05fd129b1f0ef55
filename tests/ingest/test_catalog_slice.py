"""An unchanged ingest changes no output bytes; each day's catalog slice holds its rows only
(what the pipeline's per-day stages depend on instead of the whole catalog)."""
import hashlib
import json

import duckdb
import yaml

from ingest.catalog import SLICE_NAME, connect_readonly
from pipelines.ingest_cli import main
from reports import testday_inputs as ti
from tests.ingest.conftest import dyno_entry, dyno_frame, write_testday


def _day(raw, name, bad=False, seed=0):
    root = raw / name
    (root / "dyno").mkdir(parents=True)
    df = dyno_frame(seed=seed)
    if bad:  # a run that fails: its problems are re-recorded on every ingest
        df = df.drop(columns=["phase_current_a"])
    df.to_csv(root / "dyno" / "a.csv", index=False)
    dyno_frame(seed=seed + 1).to_csv(root / "dyno" / "b.csv", index=False)
    write_testday(root, [dyno_entry("dyno/a.csv", "a"), dyno_entry("dyno/b.csv", "b")])
    return root


def _digests(*roots):
    """{relative path: sha256} of every file under the roots (the outputs' bytes)."""
    out = {}
    for root in roots:
        files = [root] if root.is_file() else sorted(p for p in root.rglob("*") if p.is_file())
        for p in files:
            out[str(p.relative_to(root.parent))] = hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def _ingest(tmp_path, *args):
    return main([*args, "--processed", str(tmp_path / "processed"), "--catalog", str(tmp_path / "catalog.duckdb"),
                 "-q", "--keep-going"])


def test_unchanged_ingest_leaves_every_output_byte_identical(tmp_path):
    raw = tmp_path / "raw"
    _day(raw, "d1")
    _day(raw, "d2", bad=True, seed=5)
    assert _ingest(tmp_path, "--all", str(raw)) == 0
    before = _digests(tmp_path / "catalog.duckdb", tmp_path / "processed")
    assert "processed/d1/catalog.json" in before and "processed/d2/catalog.json" in before
    assert _ingest(tmp_path, "--all", str(raw)) == 0  # the same raw days again
    assert _digests(tmp_path / "catalog.duckdb", tmp_path / "processed") == before
    assert _ingest(tmp_path, str(raw / "d1"), "--force") == 0  # re-processed, same content
    assert _digests(tmp_path / "catalog.duckdb", tmp_path / "processed") == before


def test_a_changed_day_changes_its_slice_and_no_other(tmp_path):
    raw = tmp_path / "raw"
    _day(raw, "d1")
    _day(raw, "d2", seed=5)
    _ingest(tmp_path, "--all", str(raw))
    before = _digests(tmp_path / "catalog.duckdb", tmp_path / "processed")
    doc = yaml.safe_load((raw / "d2" / "testday.yaml").read_text())
    doc["notes"] = "second session after the reflash"
    (raw / "d2" / "testday.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    _ingest(tmp_path, "--all", str(raw))
    after = _digests(tmp_path / "catalog.duckdb", tmp_path / "processed")
    changed = {k for k in before.keys() | after.keys() if before.get(k) != after.get(k)}
    assert "catalog.duckdb" in changed and "processed/d2/catalog.json" in changed
    assert not any(k.startswith("processed/d1/") or "/d1/" in k for k in changed), changed
    # a third day adds its own files; d1's and d2's stay as they were
    _day(raw, "d3", seed=9)
    _ingest(tmp_path, "--all", str(raw))
    third = _digests(tmp_path / "catalog.duckdb", tmp_path / "processed")
    moved = {k for k in after.keys() | third.keys() if after.get(k) != third.get(k)}
    assert "processed/d3/catalog.json" in moved
    assert moved <= {"catalog.duckdb"} | {k for k in third if "d3" in k.split("/")}, moved


def test_slice_answers_the_reports_queries_like_the_catalog(tmp_path):
    raw = tmp_path / "raw"
    _day(raw, "d1")
    _day(raw, "d2", bad=True, seed=5)
    _ingest(tmp_path, "--all", str(raw))
    cat = tmp_path / "catalog.duckdb"
    for day in ("d1", "d2"):
        sl = tmp_path / "processed" / day / SLICE_NAME
        full = ti.ReportInputs(day, tmp_path / "processed", cat, tmp_path, tmp_path, tmp_path)
        part = ti.ReportInputs(day, tmp_path / "processed", sl, tmp_path, tmp_path, tmp_path)
        assert ti.ingest_tables(part) == ti.ingest_tables(full)
        assert ti.testday_attributes(part) == ti.testday_attributes(full)
    d2 = ti.ingest_tables(ti.ReportInputs("d2", tmp_path / "processed", tmp_path / "processed" / "d2" / SLICE_NAME,
                                    tmp_path, tmp_path, tmp_path))
    assert [r[0] for r in d2.runs] == ["b"]  # run a failed: its problem is there, its rows are not
    assert any(p[2] == "a" and p[4] == "phase_current_a" for p in d2.problems)


def test_slice_holds_one_day_without_timestamps_or_local_paths(tmp_path):
    raw = tmp_path / "raw"
    _day(raw, "d1")
    _day(raw, "d2", seed=5)
    _ingest(tmp_path, "--all", str(raw))
    text = (tmp_path / "processed" / "d1" / SLICE_NAME).read_text()
    assert str(tmp_path) not in text  # no absolute path of this checkout
    doc = json.loads(text)
    for name, tab in doc["tables"].items():
        cols = [c for c, _ in tab["columns"]]
        assert "ingested_at" not in cols and "recorded_at" not in cols and "parquet_abspath" not in cols
        assert all(r[cols.index("testday")] == "d1" for r in tab["rows"]), name
    con = duckdb.connect(str(tmp_path / "catalog.duckdb"), read_only=True)
    n_channels = con.execute("SELECT count(*) FROM channels WHERE testday = 'd1'").fetchone()[0]
    con.close()
    assert len(doc["tables"]["channels"]["rows"]) == n_channels > 0
    con = connect_readonly(tmp_path / "processed" / "d1" / SLICE_NAME)
    assert con.execute("SELECT count(*) FROM channels").fetchone()[0] == n_channels
    con.close()


def test_a_file_that_is_not_a_slice_is_refused_by_name(tmp_path):
    p = tmp_path / "catalog.json"
    p.write_text('{"tables": {}}')
    try:
        connect_readonly(p)
    except ValueError as exc:
        assert str(p) in str(exc) and "catalog slice" in str(exc)
    else:
        raise AssertionError("a JSON that is not a slice was opened")
