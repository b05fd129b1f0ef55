"""``lapcal-ingest``: ingest test-day folders into Parquet runs and the DuckDB catalog.

    lapcal-ingest data/raw/<test-day> [more test days...] [--processed data/processed]
                  [--catalog data/catalog.duckdb] [--profiles conf/logger] [--force] [--strict]
                  [--json ingest_report.json]
    lapcal-ingest --all data/raw        # every folder under data/raw with a testday.yaml

Exit status: 0 when every run of every test day ingested or was unchanged (warnings are
recorded in the catalog and printed, they never fail the command); 1 when any run failed or a
test day could not be ingested at all (unusable testday.yaml, a test-day id clash); with
``--strict`` also 1 for an error problem of any kind, test-day level included; with
``--keep-going`` 0 despite failed runs (they are still printed, in the JSON report, the catalog's
problems and the test-day report): the ``ingest`` stage of ``dvc.yaml`` uses it, so one
unreadable log does not stop every later stage of every test day; 2 on bad arguments.

After each test day, its rows of the catalog are written to ``<processed>/<day>/catalog.json``
(``ingest.catalog.export_slice``: deterministic bytes, rewritten only when they change; the
day's report stage depends on it instead of the whole catalog); ``--no-slices`` skips that. An
ingest that changes nothing leaves the catalog and every slice byte-identical. ``--json``
records what this ingest did (statuses, ``elapsed_s``): it differs from one ingest to the next.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ingest import ingest_testday
from ingest.catalog import SLICE_NAME, export_slice
from ingest.testday import ID_RE


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="lapcal-ingest", description="Ingest test-day logs (see docs/data-schema.md)")
    ap.add_argument("testdays", nargs="*", type=Path, help="test-day folders (each with testday.yaml)")
    ap.add_argument("--all", type=Path, default=None, metavar="RAW_ROOT",
                    help="ingest every sub-folder of RAW_ROOT that has a testday.yaml")
    ap.add_argument("--processed", type=Path, default=Path("data/processed"))
    ap.add_argument("--catalog", type=Path, default=Path("data/catalog.duckdb"))
    ap.add_argument("--profiles", type=Path, default=None, help="logger profile folder (default conf/logger)")
    ap.add_argument("--force", action="store_true", help="re-ingest runs even if their inputs are unchanged")
    ap.add_argument("--strict", action="store_true",
                    help="exit 1 if any error problem was recorded (by default only a failed run or test day fails)")
    ap.add_argument("--keep-going", action="store_true",
                    help="exit 0 even when runs failed (they are recorded and printed): for pipelines")
    ap.add_argument("-q", "--quiet", action="store_true", help="print one line per test day")
    ap.add_argument("--json", type=Path, default=None, metavar="PATH",
                    help="also write the reports (runs, problems) as JSON to PATH")
    ap.add_argument("--no-slices", action="store_true",
                    help=f"do not write <processed>/<day>/{SLICE_NAME} (the day's catalog rows)")
    a = ap.parse_args(argv)
    days = list(a.testdays)
    if a.all is not None:
        days += sorted(p for p in a.all.iterdir() if (p / "testday.yaml").is_file())
    if not days:
        ap.print_usage(sys.stderr)
        print("lapcal-ingest: give test-day folders or --all RAW_ROOT", file=sys.stderr)
        return 2
    any_error = any_failed = False
    reports = []
    for d in days:
        if not d.is_dir():
            print(f"lapcal-ingest: {d}: not a folder", file=sys.stderr)
            return 2
        try:
            rep = ingest_testday(d, a.processed, a.catalog, profile_dir=a.profiles, force=a.force)
        except Exception as exc:  # noqa: BLE001 - one test day never stops the others
            print(f"lapcal-ingest: {d}: not ingested: {type(exc).__name__}: {exc}", file=sys.stderr)
            any_error = any_failed = True
            reports.append({"testday": d.name, "raw_dir": str(d), "ok": False,
                            "error": f"{type(exc).__name__}: {exc}"})
            continue
        any_error |= not rep.ok
        any_failed |= bool(rep.by_status("failed")) or (not rep.runs and not rep.ok)
        reports.append(rep.as_dict())
        if not a.no_slices:
            any_failed |= not _write_slice(a.catalog, a.processed, rep.testday)
        print(rep.summary().splitlines()[0] if a.quiet else rep.summary())
    if a.json is not None:
        a.json.parent.mkdir(parents=True, exist_ok=True)
        a.json.write_text(json.dumps({"testdays": reports}, indent=1, default=str), encoding="utf-8")
    if any_failed and a.keep_going:
        print("lapcal-ingest: some runs failed (see above and the catalog's problems); --keep-going: exit 0",
              file=sys.stderr)
        return 0
    return 1 if any_failed or (a.strict and any_error) else 0


def _write_slice(catalog: Path, processed: Path, testday: str) -> bool:
    """``<processed>/<testday>/catalog.json`` from the catalog; False (printed) when it cannot."""
    if not ID_RE.match(testday or "") or not catalog.is_file():
        return True  # nothing catalogued under a usable id: no slice to write
    try:
        export_slice(catalog, testday, processed / testday / SLICE_NAME)
    except Exception as exc:  # noqa: BLE001 - one test day never stops the others
        print(f"lapcal-ingest: {testday}: catalog slice not written: {type(exc).__name__}: {exc}",
              file=sys.stderr)
        return False
    return True


if __name__ == "__main__":
    sys.exit(main())
