"""Numeric CSV body parsing shared by the CSV readers: line numbers, bad cells, truncation."""
from __future__ import annotations

import io
import warnings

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
    k = len(names)
    try:
        df, lines, n_bad = _read_fields(text, k, first_line)
    except Exception as exc:  # pandas raises several types on corrupt text
        raise error("corrupt_file", f"cannot parse the data block: {exc}", file=file) from None
    if n_bad:
        first_bad, count = n_bad
        problems.append(Problem("warning", "bad_row", f"{count} data row(s) have more fields than the {k} "
                                "channels and were skipped", file=file, row=first_bad, row_kind="line"))
    df.columns = names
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


def _read_fields(text: str, k: int, first_line: int):
    """Rows of ``text`` as ``k`` string columns, their file lines, and (first line, count) of
    rows with extra non-empty fields (skipped). Extra empty fields (a trailing delimiter) are
    dropped; short rows are padded with "". The C parser reads regular files; rows of uneven
    width go through the csv module, so no field is ever lost silently."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", pd.errors.ParserWarning)
            raw = pd.read_csv(io.StringIO(text), header=None, dtype=str, skip_blank_lines=False,
                              keep_default_na=False, index_col=False, skipinitialspace=True, engine="c")
        raw = raw.fillna("")
        lines = first_line + np.arange(len(raw), dtype=np.int64)
        if raw.shape[1] > k:
            extra = (raw.iloc[:, k:] != "").any(axis=1).to_numpy()
            n_bad = (int(lines[extra][0]), int(extra.sum())) if extra.any() else None
            raw, lines = raw.loc[~extra].iloc[:, :k], lines[~extra]
        else:
            n_bad = None
            for j in range(raw.shape[1], k):
                raw[j] = ""
        return raw.reset_index(drop=True), lines, n_bad
    except (pd.errors.ParserError, pd.errors.ParserWarning, pd.errors.EmptyDataError):
        pass
    import csv
    rows, lines, bad = [], [], []
    for i, fields in enumerate(csv.reader(io.StringIO(text), skipinitialspace=True)):
        if len(fields) > k and any(f.strip() for f in fields[k:]):
            bad.append(first_line + i)
            continue
        rows.append((fields + [""] * k)[:k])
        lines.append(first_line + i)
    return (pd.DataFrame(rows, columns=range(k), dtype=str), np.asarray(lines, np.int64),
            (bad[0], len(bad)) if bad else None)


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
