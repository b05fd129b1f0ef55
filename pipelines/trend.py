"""Trend stage: every calibrated test day's parameters side by side, and what moved between days.

    lapcal-trend [--calibrated data/calibrated] [--catalog data/catalog.duckdb]
                 [--out reports/trend] [--k-sigma 3]

Writes ``<out>/index.html``, ``trend.csv`` and ``changes.json`` (``dvc metrics``). The library
is ``reports.trend.build_trend_report``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from reports.trend import build_trend_report


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calibrated", type=Path, default=Path("data/calibrated"))
    ap.add_argument("--catalog", type=Path, default=Path("data/catalog.duckdb"))
    ap.add_argument("--out", type=Path, default=Path("reports/trend"))
    ap.add_argument("--k-sigma", type=float, default=3.0,
                    help="a change is a difference above this many combined std errors")
    a = ap.parse_args(argv)
    try:
        doc = build_trend_report(a.calibrated, a.catalog, a.out, a.k_sigma)
    except ValueError as exc:
        print(f"lapcal-trend: error: {exc}", file=sys.stderr)
        return 2
    print(f"{len(doc['testdays'])} test day(s), {doc['compared']} day-to-day comparisons, "
          f"{len(doc['changed'])} changed -> {a.out / 'index.html'}")
    for c in doc["changed"]:
        print(f"  {c['parameter']:45s} {c['between']:25s} {c['difference']:+.4g} (z = {c['z']})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
