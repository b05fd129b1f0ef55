"""Numeric CSV body parsing shared by the CSV readers: line numbers, bad cells, truncation."""
from __future__ import annotations

import io

import numpy as np
import pandas as pd

from ..problems import Problem, error


def parse_numeric_body(text: str, names: list[str], first_line: int, file: str) -> tuple[dict, np.ndarray, list]:
    """Parse CSV data lines (no header) into float64 columns.

    ``first_line`` is the 1-based file line of the first line of ``text``. Returns columns,
    the file line of each row, and problems: non-numeric cells (set to NaN, reported with line
    and channel), a truncated last line, rows with too many fields.
    """
    problems: list[Problem] = []
    bad_lines: list[int] = []

    def on_bad(fields):
        bad_lines.append(len(fields))
        return None

    try:
        df = pd.read_csv(io.StringIO(text), header=None, names=names, dtype=str, skip_blank_lines=False,
                         keep_default_na=False, engine="python", on_bad_lines=on_bad, skipinitialspace=True)
    except Exception as exc:  # pandas raises several types on corrupt text
        raise error("corrupt_file", f"cannot parse the data block: {exc}", file=file) from None
    if bad_lines:
        problems.append(Problem("warning", "bad_row", f"{len(bad_lines)} data row(s) have more fields than the "
                                f"{len(names)} channels and were skipped", file=file))
    lines = first_line + np.arange(len(df), dtype=np.int64)
    if bad_lines:  # line numbers are unreliable after skipped rows; recount from the raw text
        lines = _line_numbers(text, len(names), first_line)[: len(df)]
    df = df.fillna("")
    blank = (df == "").all(axis=1).to_numpy()
    df = df.loc[~blank]
    lines = lines[~blank]
    cols: dict[str, np.ndarray] = {}
    for name in names:
        s = df[name]
        v = pd.to_numeric(s, errors="coerce").to_numpy(dtype=np.float64)
        bad = np.isnan(v) & (s != "").to_numpy() & ~s.str.lower().isin(["nan", "na", "null"]).to_numpy()
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            problems.append(Problem("warning", "non_numeric",
                                    f"{int(bad.sum())} non-numeric value(s), first {s.iloc[i]!r}; set to NaN",
                                    file=file, channel=name, row=int(lines[i]), row_kind="line"))
        cols[name] = v
    if len(df) and not text.endswith("\n"):
        last = df.iloc[-1]
        n_empty = int((last == "").sum())
        if n_empty:
            problems.append(Problem("warning", "truncated", f"file ends mid-row ({len(names) - n_empty} of "
                                    f"{len(names)} fields); the last row is dropped", file=file,
                                    row=int(lines[-1]), row_kind="line"))
            cols = {k: v[:-1] for k, v in cols.items()}
            lines = lines[:-1]
    return cols, lines, problems


def _line_numbers(text: str, n_fields: int, first_line: int) -> np.ndarray:
    out = []
    for i, line in enumerate(text.split("\n")):
        if line.count(",") + 1 <= n_fields:
            out.append(first_line + i)
    return np.asarray(out, dtype=np.int64)


def read_text(path, file: str) -> str:
    """Read a text log (UTF-8, Latin-1 fallback for degree signs); errors name the file."""
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise error("unreadable", f"cannot read: {exc.strerror}", file=file) from None
    if b"\x00" in raw[:4096]:
        raise error("corrupt_file", "binary content (NUL bytes) in a text log", file=file)
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        return raw.decode("latin-1")
