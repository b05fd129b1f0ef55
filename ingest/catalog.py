"""The DuckDB catalog (``data/catalog.duckdb``): test days, runs, files, channels, laps,
problems, and views over the processed Parquet files.

Updates are atomic: the catalog is copied to a temporary file beside it, changed inside one
transaction, checkpointed and moved over the original with ``os.replace``; any failure leaves
the original untouched. A lock file (``<catalog>.lock``) serialises concurrent ingests: a second writer waits up to
``LAPCAL_CATALOG_LOCK_TIMEOUT_S`` (default 600 s), then fails with :class:`CatalogBusy` naming
the lock file; another program holding the catalog open read-write (DuckDB's own lock) is
waited for the same way and never overwritten. Every value from a log or
a manifest (channel names, notes) reaches SQL as a bound parameter; the few identifiers built
into view SQL are quoted with :func:`quote_ident`.

An update that changes no content (:func:`content_digest`: the schema, the views and every
row, timestamps of when it was written left out) leaves the catalog file as it was, byte for
byte: an unchanged ingest changes no pipeline output. :func:`export_slice` writes one test
day's rows as deterministic JSON (``<processed>/<day>/catalog.json``: what a day's report
stage depends on, instead of the whole catalog); :func:`connect_readonly` opens such a slice
like a catalog.
"""
from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import os
import shutil
import time
from pathlib import Path

import duckdb

from ingest.schema import CORNER_SPECS, CORNERS

SCHEMA_VERSION = 1
VIEWS_VERSION = 1  # bump when the SQL of refresh_views changes (the stamp then differs: views rebuilt)

DDL = [
    """CREATE TABLE IF NOT EXISTS testdays (
        testday VARCHAR, date VARCHAR, venue VARCHAR, vehicle VARCHAR, ambient_temp_c DOUBLE,
        air_density_kgpm3 DOUBLE, notes VARCHAR, raw_dir VARCHAR, manifest_sha256 VARCHAR,
        attributes JSON, ingested_at TIMESTAMPTZ)""",
    """CREATE TABLE IF NOT EXISTS runs (
        testday VARCHAR, run VARCHAR, kind VARCHAR, motor VARCHAR, corner VARCHAR, measured_at VARCHAR,
        gear_ratio DOUBLE, session VARCHAR, n_samples BIGINT, duration_s DOUBLE, sample_rate_hz DOUBLE,
        parquet_path VARCHAR, parquet_abspath VARCHAR, content_sha256 VARCHAR, ingested_at TIMESTAMPTZ,
        metadata JSON)""",
    """CREATE TABLE IF NOT EXISTS files (
        testday VARCHAR, run VARCHAR, path VARCHAR, logger VARCHAR, format VARCHAR, dbc VARCHAR,
        sha256 VARCHAR, size_bytes BIGINT)""",
    """CREATE TABLE IF NOT EXISTS channels (
        testday VARCHAR, run VARCHAR, channel VARCHAR, unit VARCHAR, source_file VARCHAR, source_name VARCHAR,
        source_unit VARCHAR, conversion VARCHAR, canonical BOOLEAN, n_samples BIGINT, n_valid BIGINT,
        min DOUBLE, max DOUBLE, mean DOUBLE)""",
    """CREATE TABLE IF NOT EXISTS laps (
        testday VARCHAR, run VARCHAR, lap INTEGER, t_start_s DOUBLE, t_end_s DOUBLE, lap_time_s DOUBLE,
        is_out_lap BOOLEAN, is_in_lap BOOLEAN, method VARCHAR, included BOOLEAN, exclusion_reason VARCHAR)""",
    # one row per log file with a header block (AiM / MoTeC exports): see docs/data-schema.md
    """CREATE TABLE IF NOT EXISTS logger_metadata (
        testday VARCHAR, run VARCHAR, file VARCHAR, format VARCHAR, session VARCHAR, vehicle VARCHAR,
        driver VARCHAR, venue VARCHAR, championship VARCHAR, comment VARCHAR, device VARCHAR, started_at VARCHAR,
        sample_rate_hz DOUBLE, duration_s DOUBLE, beacon_markers_s JSON, segment_times_s JSON, header JSON)""",
    """CREATE TABLE IF NOT EXISTS problems (
        testday VARCHAR, run VARCHAR, file VARCHAR, channel VARCHAR, "row" BIGINT, row_kind VARCHAR,
        severity VARCHAR, code VARCHAR, message VARCHAR, recorded_at TIMESTAMPTZ)""",
    """CREATE TABLE IF NOT EXISTS catalog_info (key VARCHAR, value VARCHAR)""",
]
RUN_TABLES = ("runs", "files", "channels", "laps", "problems", "logger_metadata")
# columns added after a table was first created: (table, column, type), added to older catalogs
MIGRATIONS = [
    ("runs", "start_time_ns", "BIGINT"),  # absolute time of time_s = 0, ns since epoch
    ("runs", "start_time_utc", "VARCHAR"),  # the same as ISO-8601 UTC
    ("laps", "included", "BOOLEAN"),
    ("laps", "exclusion_reason", "VARCHAR"),
]
LOGGER_METADATA_COLUMNS = ("file", "format", "session", "vehicle", "driver", "venue", "championship", "comment",
                           "device", "started_at", "sample_rate_hz", "duration_s")


# when a row was written, not what it says: left out of content_digest and of slices
VOLATILE_COLUMNS = frozenset({"ingested_at", "recorded_at"})
# machine-specific (absolute paths of this checkout): left out of slices
LOCAL_PATH_COLUMNS = frozenset({"raw_dir", "parquet_abspath"})
SLICE_TABLES = ("testdays", "runs", "files", "channels", "laps", "logger_metadata", "problems")
SLICE_FORMAT = "lapcal-catalog-slice"
SLICE_VERSION = 1
SLICE_NAME = "catalog.json"  # <processed_root>/<testday>/catalog.json


def quote_ident(name: str) -> str:
    """A DuckDB identifier in double quotes (embedded quotes doubled)."""
    return '"' + str(name).replace('"', '""') + '"'


def quote_literal(value: str) -> str:
    """A SQL string literal (only used where DuckDB takes no parameters: view definitions)."""
    return "'" + str(value).replace("'", "''") + "'"


class Catalog:
    """An open catalog transaction; use :func:`open_for_update` or :func:`connect_readonly`."""

    def __init__(self, con: duckdb.DuckDBPyConnection):
        self.con = con

    # --- reads -------------------------------------------------------------------------
    def run_hash(self, testday: str, run: str) -> tuple[str | None, str | None]:
        row = self.con.execute("SELECT content_sha256, parquet_abspath FROM runs WHERE testday = ? AND run = ?",
                               [testday, run]).fetchone()
        return (row[0], row[1]) if row else (None, None)

    def raw_dir_of(self, testday: str) -> str | None:
        """The folder a test day was ingested from, if it is catalogued."""
        row = self.con.execute("SELECT raw_dir FROM testdays WHERE testday = ?", [testday]).fetchone()
        return row[0] if row else None

    def problems_of(self, testday: str, run: str):
        """Problems recorded for a run (to report an unchanged run's earlier findings)."""
        from ingest.problems import Problem
        rows = self.con.execute('SELECT severity, code, message, file, channel, "row", row_kind, run FROM problems '
                                "WHERE testday = ? AND run = ?", [testday, run]).fetchall()
        return [Problem(*r) for r in rows]

    def run_files_of(self, testday: str) -> dict[str, str]:
        """run -> the Parquet file its catalog row names (``parquet_abspath``)."""
        return {r: p for r, p in self.con.execute("SELECT run, parquet_abspath FROM runs WHERE testday = ?",
                                                  [testday]).fetchall() if p}

    def runs_of(self, testday: str) -> list[str]:
        return [r[0] for r in self.con.execute("SELECT run FROM runs WHERE testday = ? "
                                               "UNION SELECT run FROM problems WHERE testday = ? AND run IS NOT NULL",
                                               [testday, testday]).fetchall()]

    # --- writes ------------------------------------------------------------------------
    def upsert_testday(self, attrs: dict, raw_dir: str, manifest_sha256: str | None) -> None:
        self.con.execute("DELETE FROM testdays WHERE testday = ?", [attrs["testday"]])
        self.con.execute(
            "INSERT INTO testdays VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, now())",
            [attrs["testday"], attrs.get("date"), attrs.get("venue"), attrs.get("vehicle"),
             attrs.get("ambient_temp_c"), attrs.get("air_density_kgpm3"), attrs.get("notes"), raw_dir,
             manifest_sha256, json.dumps(attrs, default=str)])

    def delete_run(self, testday: str, run: str) -> None:
        for t in RUN_TABLES:
            self.con.execute(f"DELETE FROM {t} WHERE testday = ? AND run = ?", [testday, run])

    def delete_testday_problems(self, testday: str) -> None:
        self.con.execute("DELETE FROM problems WHERE testday = ? AND run IS NULL", [testday])

    def delete_problems_from(self, testday: str, code: str, file: str) -> None:
        """Drop ``code`` problems recorded under ``testday`` for ``file`` (a record that is
        replaced, not added, each time: a clashing folder's ``testday_clash``)."""
        self.con.execute("DELETE FROM problems WHERE testday = ? AND code = ? AND file = ?", [testday, code, file])

    def insert_run(self, testday: str, rec: dict) -> None:
        a = rec["attributes"]
        self.con.execute(
            "INSERT INTO runs (testday, run, kind, motor, corner, measured_at, gear_ratio, session, n_samples, "
            "duration_s, sample_rate_hz, parquet_path, parquet_abspath, content_sha256, ingested_at, metadata) "
            "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, now(), ?)",
            [testday, a["run"], a["kind"], a.get("motor"), a.get("corner"), a.get("measured_at"), a.get("gear_ratio"),
             a.get("session"), rec["n_samples"], rec["duration_s"], rec["sample_rate_hz"], rec["parquet_path"],
             rec["parquet_abspath"], rec["content_sha256"], json.dumps(rec["metadata"], default=str)])
        if rec.get("start_time_ns") is not None:
            self.con.execute("UPDATE runs SET start_time_ns = ?, start_time_utc = ? WHERE testday = ? AND run = ?",
                             [rec["start_time_ns"], rec.get("start_time_utc"), testday, a["run"]])
        self.con.executemany("INSERT INTO files VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                             [[testday, a["run"], f["path"], f["logger"], f["format"], f.get("dbc"), f["sha256"],
                               f["size_bytes"]] for f in rec["files"]])
        self.con.executemany("INSERT INTO channels VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                             [[testday, a["run"], c["channel"], c.get("unit"), c.get("source_file"),
                               c.get("source_name"), c.get("source_unit"), c.get("conversion"), c["canonical"],
                               c["n_samples"], c["n_valid"], c["min"], c["max"], c["mean"]] for c in rec["channels"]])
        if rec["laps"]:
            self.con.executemany("INSERT INTO laps (testday, run, lap, t_start_s, t_end_s, lap_time_s, is_out_lap, "
                                 "is_in_lap, method, included, exclusion_reason) "
                                 "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                                 [[testday, a["run"], lp["lap"], lp["t_start_s"], lp["t_end_s"], lp["lap_time_s"],
                                   lp["is_out_lap"], lp["is_in_lap"], lp["method"], lp.get("included", True),
                                   lp.get("exclusion_reason")] for lp in rec["laps"]])
        if rec.get("logger_metadata"):
            cols = ", ".join(("testday", "run") + LOGGER_METADATA_COLUMNS
                             + ("beacon_markers_s", "segment_times_s", "header"))
            self.con.executemany(
                f"INSERT INTO logger_metadata ({cols}) "
                f"VALUES ({', '.join(['?'] * (len(LOGGER_METADATA_COLUMNS) + 5))})",
                [[testday, a["run"]] + [md.get(c) for c in LOGGER_METADATA_COLUMNS]
                 + [json.dumps(md.get("beacon_markers_s") or []), json.dumps(md.get("segment_times_s") or []),
                    json.dumps(md.get("header") or {}, default=str)] for md in rec["logger_metadata"]])

    def insert_problems(self, testday: str, problems) -> None:
        if problems:
            self.con.executemany(
                "INSERT INTO problems VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, now())",
                [[testday, p.run, p.file, p.channel, p.row, p.row_kind, p.severity, p.code, p.message]
                 for p in problems])

    def refresh_views(self) -> None:
        """(Re)create the views over every catalogued Parquet file.

        ``samples``: every sample of every run with its run attributes (columns by name; a
        channel a run lacks is NULL). ``corner_samples``: per-corner motor channels in long
        form (corner, phase_current_a, motor_speed_rpm, torque_cmd_nm), track runs from their
        ``_<corner>`` channels and dyno runs from their corner attribute, so e.g.
        ``SELECT * FROM corner_samples WHERE corner = 'rl' AND phase_current_a > 150``.
        """
        con = self.con
        paths = [r[0] for r in con.execute("SELECT parquet_abspath FROM runs ORDER BY testday, run").fetchall()]
        paths = [p for p in paths if p and os.path.exists(p)]
        have = {r[0] for r in con.execute("SELECT DISTINCT channel FROM channels").fetchall()}
        # the views bind every Parquet file's schema when created (a read of each footer): skip
        # that when the files and channels they were made from are the same (a failed or an
        # unchanged day), so a commit does not cost O(all runs ever catalogued)
        stamp = hashlib.sha256(json.dumps([VIEWS_VERSION, paths, sorted(have)]).encode()).hexdigest()
        row = con.execute("SELECT value FROM catalog_info WHERE key = 'views_stamp'").fetchone()
        views = {r[0] for r in con.execute("SELECT view_name FROM duckdb_views() WHERE NOT internal").fetchall()}
        if row is not None and row[0] == stamp and "lap_summary" in views and (not paths or "samples" in views):
            return
        con.execute("DELETE FROM catalog_info WHERE key = 'views_stamp'")
        con.execute("INSERT INTO catalog_info VALUES ('views_stamp', ?)", [stamp])
        for v in ("corner_samples", "samples", "lap_summary"):
            con.execute(f"DROP VIEW IF EXISTS {v}")
        con.execute("""CREATE VIEW lap_summary AS
            SELECT l.*, r.session, t.date, t.venue FROM laps l
            JOIN runs r USING (testday, run) JOIN testdays t USING (testday)""")
        if not paths:
            return
        plist = "[" + ", ".join(quote_literal(p) for p in paths) + "]"
        con.execute(f"""CREATE VIEW samples AS
            SELECT r.testday, r.run, r.kind, r.motor, r.corner AS run_corner, r.session, p.* EXCLUDE (filename)
            FROM read_parquet({plist}, union_by_name = true, filename = true) p
            JOIN runs r ON p.filename = r.parquet_abspath""")
        bases = list(CORNER_SPECS)
        parts = []
        for c in CORNERS:
            cols = ", ".join((quote_ident(f"{b}_{c}") if f"{b}_{c}" in have else "CAST(NULL AS DOUBLE)")
                             + f" AS {quote_ident(b)}" for b in bases)
            parts.append(f"SELECT testday, run, kind, session, {quote_literal(c)} AS corner, time_s, {cols} "
                         f"FROM samples WHERE kind = 'track'")
        cols = ", ".join((quote_ident(b) if b in have else "CAST(NULL AS DOUBLE)") + f" AS {quote_ident(b)}"
                         for b in bases)
        parts.append(f"SELECT testday, run, kind, session, run_corner AS corner, time_s, {cols} "
                     f"FROM samples WHERE kind = 'dyno'")
        con.execute("CREATE VIEW corner_samples AS " + " UNION ALL ".join(parts))


def _table_columns(con) -> dict[str, list[tuple[str, str]]]:
    """{base table: [(column, type), ...]} in column order."""
    tables = [r[0] for r in con.execute("SELECT table_name FROM information_schema.tables WHERE table_schema = "
                                        "'main' AND table_type = 'BASE TABLE' ORDER BY table_name").fetchall()]
    cols: dict[str, list[tuple[str, str]]] = {t: [] for t in tables}
    for t, c, typ in con.execute("SELECT table_name, column_name, data_type FROM information_schema.columns "
                                 "WHERE table_schema = 'main' ORDER BY table_name, ordinal_position").fetchall():
        if t in cols:
            cols[t].append((c, typ))
    return cols


def content_digest(con) -> str:
    """SHA-256 over what a catalog says: its tables' columns and types, its views' SQL, and each
    table's row count and order-free sum of row hashes (DuckDB ``hash``, so only comparable
    within one DuckDB version: used to compare a catalog before and after one update), the
    :data:`VOLATILE_COLUMNS` (when rows were written) left out."""
    cols = _table_columns(con)
    views = con.execute("SELECT view_name, sql FROM duckdb_views() WHERE NOT internal ORDER BY view_name").fetchall()
    parts: list = [sorted(cols.items()), views]
    for t, tcols in sorted(cols.items()):
        keep = [quote_ident(c) for c, _ in tcols if c not in VOLATILE_COLUMNS]
        if not keep:
            continue
        row = con.execute(f"SELECT count(*), sum(hash({', '.join(keep)})::HUGEINT) FROM {quote_ident(t)}").fetchone()
        parts.append([t, row[0], str(row[1])])
    return hashlib.sha256(json.dumps(parts, default=str).encode()).hexdigest()


def slice_document(con, testday: str) -> dict:
    """One test day's rows of every :data:`SLICE_TABLES` table, sorted, as a JSON-ready dict
    (columns with their DuckDB types; the :data:`VOLATILE_COLUMNS` and the
    :data:`LOCAL_PATH_COLUMNS` left out, so the same content gives the same bytes anywhere)."""
    cols = _table_columns(con)
    tables = {}
    for t in SLICE_TABLES:
        if t not in cols:
            continue
        keep = [(c, typ) for c, typ in cols[t] if c not in VOLATILE_COLUMNS | LOCAL_PATH_COLUMNS]
        sel = ", ".join(quote_ident(c) for c, _ in keep)
        rows = con.execute(f"SELECT {sel} FROM {quote_ident(t)} WHERE testday = ? ORDER BY ALL",
                           [testday]).fetchall()
        tables[t] = {"columns": [[c, typ] for c, typ in keep], "rows": [list(r) for r in rows]}
    return {"format": SLICE_FORMAT, "version": SLICE_VERSION, "schema_version": SCHEMA_VERSION,
            "testday": testday, "tables": tables}


def export_slice(catalog_path: Path | str, testday: str, out_path: Path | str) -> bool:
    """Write ``testday``'s :func:`slice_document` to ``out_path`` (JSON, sorted keys, one
    table row a line), atomically and only when its bytes differ; returns whether it wrote."""
    con = connect_readonly(catalog_path)
    try:
        doc = slice_document(con, testday)
    finally:
        con.close()
    text = _slice_text(doc)
    out = Path(out_path)
    if out.is_file() and out.read_text(encoding="utf-8") == text:
        return False
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp-{os.getpid()}")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, out)
    return True


def _slice_text(doc: dict) -> str:
    """Deterministic JSON: keys sorted, each table row on its own line (diffable)."""
    head = {k: v for k, v in doc.items() if k != "tables"}
    lines = ["{"]
    lines += [f"{json.dumps(k)}: {json.dumps(v, sort_keys=True, default=str)}," for k, v in sorted(head.items())]
    lines.append('"tables": {')
    names = sorted(doc["tables"])
    for i, name in enumerate(names):
        tab = doc["tables"][name]
        lines.append(f"{json.dumps(name)}: {{\"columns\": {json.dumps(tab['columns'])}, \"rows\": [")
        rows = [json.dumps(r, default=str) for r in tab["rows"]]
        lines += [r + ("," if j < len(rows) - 1 else "") for j, r in enumerate(rows)]
        lines.append("]}" + ("," if i < len(names) - 1 else ""))
    lines += ["}", "}"]
    return "\n".join(lines) + "\n"


def _connect_slice(path: Path) -> duckdb.DuckDBPyConnection:
    """An in-memory DuckDB holding a slice's tables (see :func:`slice_document`)."""
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ValueError(f"{path}: not a readable catalog slice ({exc})") from exc
    if not isinstance(doc, dict) or doc.get("format") != SLICE_FORMAT or not isinstance(doc.get("tables"), dict):
        raise ValueError(f"{path}: not a lapcal catalog slice (expected format {SLICE_FORMAT!r})")
    if doc.get("version") != SLICE_VERSION:
        raise ValueError(f"{path}: catalog slice version {doc.get('version')!r}, expected {SLICE_VERSION}")
    con = duckdb.connect(":memory:")
    for name, tab in doc["tables"].items():
        cols = tab["columns"]
        con.execute(f"CREATE TABLE {quote_ident(name)} ("
                    + ", ".join(f"{quote_ident(c)} {typ}" for c, typ in cols) + ")")
        if tab["rows"]:
            con.executemany(f"INSERT INTO {quote_ident(name)} VALUES ({', '.join(['?'] * len(cols))})", tab["rows"])
    return con


def _ensure_schema(con) -> None:
    for stmt in DDL:
        con.execute(stmt)
    for table, column, typ in MIGRATIONS:
        con.execute(f"ALTER TABLE {table} ADD COLUMN IF NOT EXISTS {column} {typ}")
    con.execute("DELETE FROM catalog_info WHERE key = 'schema_version'")
    con.execute("INSERT INTO catalog_info VALUES ('schema_version', ?)", [str(SCHEMA_VERSION)])


class CatalogBusy(RuntimeError):
    """The catalog stayed locked by another writer for the whole lock timeout."""


LOCK_TIMEOUT_ENV = "LAPCAL_CATALOG_LOCK_TIMEOUT_S"
LOCK_POLL_S = 0.1


def lock_timeout_s() -> float:
    """How long a writer waits for the catalog (``LAPCAL_CATALOG_LOCK_TIMEOUT_S``, default 600 s)."""
    try:
        return max(0.0, float(os.environ.get(LOCK_TIMEOUT_ENV, "600")))
    except ValueError:
        return 600.0


def _acquire(lock, lock_path: Path, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return
        except BlockingIOError:
            if time.monotonic() >= deadline:
                raise CatalogBusy(f"catalog lock {lock_path} is held by another ingest; waited {timeout_s:g} s "
                                  f"(set {LOCK_TIMEOUT_ENV} to wait longer)") from None
            time.sleep(LOCK_POLL_S)


def _hold_duckdb_lock(path: Path, timeout_s: float):
    """A read-write connection to the catalog itself, so no other program writes it while we
    work on the copy (DuckDB's file lock); waits up to ``timeout_s`` for one that has it open."""
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            return duckdb.connect(str(path))
        except duckdb.IOException as exc:
            if "lock" not in str(exc).lower():
                raise
            if time.monotonic() >= deadline:
                raise CatalogBusy(f"catalog {path} is open read-write in another program (DuckDB lock: {exc}); "
                                  f"waited {timeout_s:g} s. Close it (read-only connections are fine) and "
                                  "ingest again") from None
            time.sleep(LOCK_POLL_S)


def remove_stale_temporaries(path: Path) -> list[Path]:
    """Remove ``<catalog>.tmp-<pid>`` copies (+ ``.wal``) of writers that died. Call only
    while holding the lock: a live writer's copy exists only while it holds it."""
    gone = []
    for p in path.parent.glob(path.name + ".tmp-*"):  # our own pid's too: it is left from before
        with contextlib.suppress(FileNotFoundError):
            p.unlink()
        gone.append(p)
    return gone


@contextlib.contextmanager
def open_for_update(path: Path | str, timeout_s: float | None = None):
    """Yield a Catalog on a temporary copy inside a transaction; on success the copy replaces
    ``path`` atomically, on any exception the original stays as it was. Waits up to
    ``timeout_s`` (default :func:`lock_timeout_s`) for another writer, then raises
    :class:`CatalogBusy`."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    lock_path = path.with_name(path.name + ".lock")
    tmp = path.with_name(f"{path.name}.tmp-{os.getpid()}")
    timeout_s = lock_timeout_s() if timeout_s is None else timeout_s
    guard = None
    with open(lock_path, "a") as lock:
        _acquire(lock, lock_path, timeout_s)
        try:
            remove_stale_temporaries(path)
            before, unchanged = None, False
            if path.exists():
                guard = _hold_duckdb_lock(path, timeout_s)
                guard.execute("CHECKPOINT")  # fold a leftover WAL into the main file first
                before = content_digest(guard)
                shutil.copy2(path, tmp)
            con = duckdb.connect(str(tmp))
            try:
                _ensure_schema(con)
                con.execute("BEGIN TRANSACTION")
                cat = Catalog(con)
                try:
                    yield cat
                    cat.refresh_views()
                    unchanged = before is not None and content_digest(con) == before
                    con.execute("ROLLBACK" if unchanged else "COMMIT")
                except BaseException:
                    con.execute("ROLLBACK")
                    raise
                if not unchanged:
                    con.execute("CHECKPOINT")
            finally:
                con.close()
            if guard is not None:
                guard.close()
                guard = None
            if not unchanged:  # same content: the original file stays, byte for byte
                os.replace(tmp, path)
        finally:
            if guard is not None:
                guard.close()
            _cleanup(tmp)
            fcntl.flock(lock, fcntl.LOCK_UN)


def _cleanup(tmp: Path) -> None:
    for p in (tmp, Path(str(tmp) + ".wal")):
        with contextlib.suppress(FileNotFoundError):
            p.unlink()


def connect_readonly(path: Path | str) -> duckdb.DuckDBPyConnection:
    """A read-only connection to the catalog (for calibration and reports); a ``.json`` path
    is a test day's slice (:func:`export_slice`), opened as an in-memory DuckDB with its tables
    (no views, no timestamps, no absolute paths)."""
    if Path(path).suffix == ".json":
        return _connect_slice(Path(path))
    return duckdb.connect(str(path), read_only=True)
