"""CSV and Parquet files already in canonical channel names (e.g. a dyno DAQ export)."""
from __future__ import annotations

import csv
import io

import numpy as np
import pyarrow.parquet as pq

from ..problems import error
from .base import RawTable
from .textcsv import parse_numeric_body, read_text


def read_canonical_csv(path, profile, file: str) -> RawTable:
    """Header row of channel names, then numeric rows; units are those the names carry."""
    text = read_text(path, file)
    head, sep, body = text.partition("\n")
    names = [n.strip() for n in next(csv.reader(io.StringIO(head)))] if head.strip() else []
    if not names or not sep:
        raise error("corrupt_file", "no header row of channel names", file=file, row=1, row_kind="line")
    _check_names(names, file)
    cols, lines, problems = parse_numeric_body(body, names, 2, file)
    tname = profile.time_source or "time_s"
    if tname not in cols:
        raise error("missing_channel", f"time channel {tname!r} not found (columns: {', '.join(names)})",
                    file=file, channel=tname)
    t = cols.pop(tname)
    return RawTable(time=t, time_name=tname, time_unit=profile.time_unit or "s", columns=cols,
                    units={k: None for k in cols}, rows=lines, row_kind="line", problems=problems)


def read_canonical_parquet(path, profile, file: str) -> RawTable:
    """Parquet with canonical column names; numeric columns only (others reported)."""
    try:
        table = pq.read_table(path)
    except Exception as exc:
        raise error("corrupt_file", f"not a readable Parquet file: {exc}", file=file) from None
    tname = profile.time_source or "time_s"
    if tname not in table.column_names:
        raise error("missing_channel", f"time channel {tname!r} not found (columns: {', '.join(table.column_names)})",
                    file=file, channel=tname)
    cols, units = {}, {}
    from ..problems import Problem
    problems = []
    for name in table.column_names:
        col = table.column(name)
        try:
            arr = col.to_numpy(zero_copy_only=False).astype(np.float64)
        except (TypeError, ValueError):
            problems.append(Problem("warning", "non_numeric", f"column of type {col.type} is not numeric; not ingested",
                                    file=file, channel=name))
            continue
        cols[name] = arr
        field = table.schema.field(name)
        md = field.metadata or {}
        units[name] = md.get(b"unit", b"").decode() or None
    t = cols.pop(tname)
    units.pop(tname, None)
    return RawTable(time=t, time_name=tname, time_unit=profile.time_unit or "s", columns=cols, units=units,
                    rows=np.arange(len(t), dtype=np.int64), row_kind="sample", problems=problems)


def _check_names(names: list[str], file: str) -> None:
    seen = set()
    for n in names:
        if not n:
            raise error("corrupt_file", "empty channel name in the header row", file=file, row=1, row_kind="line")
        if n in seen:
            raise error("corrupt_file", f"channel name {n!r} appears twice in the header row", file=file,
                        channel=n, row=1, row_kind="line")
        seen.add(n)
