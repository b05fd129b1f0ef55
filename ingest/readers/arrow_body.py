"""Fast path for the data block of a delimited text log: Arrow's multi-threaded CSV parser.

``readers.textcsv`` parses every cell as a Python string (about 15 s for a 20-minute 100 Hz
session of 100 channels). A clean block (every row as wide as the first, no comment lines, no
field starting with white space) is read here by ``pyarrow.csv`` into Arrow string columns in
well under a second and each column cast to float64 in C++. A column whose cells do not all
cast to finite numbers (text, ``NA``, ``nan``, ``inf``, stray spaces) goes through
``textcsv.numeric_columns`` as before, so its problems are reported with the same codes,
messages and file lines. Anything this module is not sure of (ragged or over-wide rows, quotes
left in a cell, carriage returns, a comment marker) makes ``read_body`` return None and the
caller uses the string path for the whole block.
"""
from __future__ import annotations

import csv

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.csv as pacsv

from ingest.problems import Problem
from ingest.readers.textcsv import numeric_columns

BLOCK_SIZE = 1 << 22  # bytes per parse block (several blocks -> both cores)


class ArrowBody:
    """Data rows of a block as Arrow string columns (null = empty cell), with the file line of
    each row and the problems found (a truncated last row)."""

    def __init__(self, columns: dict[str, pa.ChunkedArray], lines: np.ndarray, problems: list[Problem],
                 cast: dict[str, np.ndarray | None], n_fields: int = 0):
        self._columns = columns
        self.n_fields = n_fields  # fields per row, a trailing delimiter's empty field included
        self._cast = cast  # name -> float64 values, None where the cell strings need the string path
        self.lines = lines
        self.problems = problems

    def __len__(self) -> int:
        return len(self.lines)

    def values(self, name: str) -> np.ndarray | None:
        """float64 values of a column whose every non-empty cell is a finite number, else None."""
        return self._cast[name]

    def arrow_strings(self, name: str) -> pa.ChunkedArray | None:
        """The Arrow string cells of a column (null = empty), None if they were let go."""
        return self._columns.get(name)

    def numbers(self, name: str, decimal: str = ".") -> np.ndarray | None:
        """:func:`time_numbers` of a column whose strings were kept."""
        col = self._columns.get(name)
        return None if col is None else time_numbers(col, decimal)

    def strings(self, name: str) -> pd.Series:
        """The cells of one column as strings ("" for an empty cell), as the string path has them.
        A numeric column whose strings were let go (``keep_strings``) is written back from its
        float64 values (shortest round-trip form)."""
        if name not in self._columns:
            v = self._cast[name]
            assert v is not None  # only a column cast to float64 lets its strings go
            return pd.Series(["" if np.isnan(x) else repr(float(x)) for x in v], dtype=str)
        return pd.Series(self._columns[name].to_pandas(), dtype=str).fillna("").reset_index(drop=True)

    def numeric_columns(self, names, file: str, decimal: str = ".", text_columns: str = "nan") -> tuple[dict, list]:
        """As ``textcsv.numeric_columns``: float64 columns, problems for non-numeric cells."""
        cols: dict[str, np.ndarray] = {}
        problems: list[Problem] = []
        for name in names:
            v = self._cast[name]
            if v is None:  # text, NA, nan, inf, ... : the string path, problems and all
                c, p = numeric_columns(pd.DataFrame({name: self.strings(name)}), [name], self.lines, file,
                                       decimal, text_columns)
                cols.update(c)
                problems += p
            else:
                cols[name] = v
        return cols, problems


def _nonempty_lines_bytes(buf: bytes, start: int, first_line: int) -> np.ndarray:
    """:func:`_nonempty_lines` of the block ``buf[start:]`` (UTF-8 bytes, never copied)."""
    size = len(buf)
    lead = start
    while lead < size and lead < start + 4096 and buf[lead] == 10:
        lead += 1
    end = size
    while end > lead and buf[end - 1] == 10:
        end -= 1
    if lead < min(size, start + 4096) and buf.find(b"\n\n", lead, end) == -1:
        n = buf.count(b"\n", lead, end) + 1 if end > lead else 0
        return first_line + (lead - start) + np.arange(n, dtype=np.int64)
    return _nonempty_lines("\n\n", memoryview(buf)[start:], first_line)  # the scan of the bytes


def _nonempty_lines(text: str, data, first_line: int) -> np.ndarray:
    """File line of every non-empty line of ``text`` (its bytes ``data``; Arrow skips empty
    lines). Without empty lines between rows (the usual case) no scan of the bytes is needed."""
    head = text[:4096]
    lead = len(head) - len(head.lstrip("\n"))  # empty lines before the first row
    end = len(text)
    while end > lead and text[end - 1] == "\n":
        end -= 1
    if lead < len(head) and text.find("\n\n", lead, end) == -1:
        return first_line + lead + np.arange(text.count("\n", lead, end) + 1 if end > lead else 0, dtype=np.int64)
    b = np.frombuffer(data, np.uint8)
    nl = np.flatnonzero(b == 10)
    starts = np.concatenate(([0], nl + 1))
    ends = np.concatenate((nl, [len(b)]))
    keep = ends > starts
    return first_line + np.flatnonzero(keep).astype(np.int64)


def _cast(col: pa.ChunkedArray, decimal: str) -> np.ndarray | None:
    """float64 values (NaN for empty cells) if every non-empty cell is a finite number, else None."""
    if decimal == ",":
        col = pc.replace_substring(col, ",", ".")
    try:
        v = pc.cast(col, pa.float64()).to_numpy()
    except (pa.ArrowInvalid, pa.ArrowNotImplementedError):
        return None
    if col.null_count:
        if not np.isfinite(v[~pc.is_null(col).to_numpy(zero_copy_only=False)]).all():
            return None
    elif not np.isfinite(v).all():
        return None
    return np.ascontiguousarray(v, dtype=np.float64)


def time_numbers(col: pa.ChunkedArray, decimal: str = ".") -> np.ndarray | None:
    """float64 of the cells of a time column, white space around them stripped, when every one
    is a plain finite number (Arrow's parse, as for the value columns), else None: the caller
    parses the strings (``text_time.parse_numeric_time``), which names the first bad cell."""
    col = pc.utf8_trim_whitespace(col)
    if decimal == ",":
        col = pc.replace_substring(col, ",", ".")
    try:
        v = pc.cast(col, pa.float64())
    except (pa.ArrowInvalid, pa.ArrowNotImplementedError):
        return None
    if v.null_count:
        return None
    out = np.ascontiguousarray(v.to_numpy(), dtype=np.float64)
    return out if np.isfinite(out).all() else None


def read_body(text: str | None, names: list[str], first_line: int, file: str, delimiter: str = ",", quote: str = '"',
              comment: str | None = None, decimal: str = ".", data=None,
              keep_strings: set[str] | None = None, data_start: int = 0,
              n_fields: int | None = None) -> ArrowBody | None:
    """The data block ``text`` (``first_line``: 1-based file line of its first line) read with
    Arrow, or None when the block needs the string path (see the module docstring). ``data``:
    the same block as UTF-8 bytes, if the caller has them (else ``text`` is encoded).
    ``keep_strings``: when given, the Arrow strings of a column that cast to float64 are let go
    as soon as it is cast (memory: a long session's string table is larger than the file),
    except for these columns (the time column, parsed from its text). ``text`` None: the block
    is ``data[data_start:]`` of the file's UTF-8 bytes ``data`` (no str copy of a long body).
    ``n_fields``: the row width of the block before this one (``readers.text_blocks``); a block
    whose first row is not as wide needs the string path, as the whole body would."""
    buf = None
    if text is None:
        buf, start = data, data_start
        if buf.find(b"\r", start) != -1 or (comment and buf.find(comment.encode("utf-8"), start) != -1):
            return None
        i = start
        while i < len(buf) and buf[i] == 10:
            i += 1
        j = buf.find(b"\n", i)
        head = buf[i:j if j != -1 else len(buf)].decode("utf-8", "replace")
        data = memoryview(buf)[start:]
        ends_with_newline = buf.endswith(b"\n") and len(buf) > start
    else:
        if "\r" in text or (comment and comment in text):
            return None
        head = text.lstrip("\n").split("\n", 1)[0]
        ends_with_newline = text.endswith("\n")
    k = len(names)
    if not head:
        return None
    n = len(next(csv.reader([head], delimiter=delimiter, quotechar=quote)))
    if n < k or (n_fields is not None and n != n_fields):
        return None
    if data is None and text is not None:
        data = text.encode("utf-8")
    raw_names = [f"c{i}" for i in range(n)]
    try:
        table = pacsv.read_csv(
            pa.py_buffer(data),
            read_options=pacsv.ReadOptions(column_names=raw_names, block_size=BLOCK_SIZE),
            parse_options=pacsv.ParseOptions(delimiter=delimiter, quote_char=quote or False, double_quote=True,
                                             newlines_in_values=False, ignore_empty_lines=True),
            convert_options=pacsv.ConvertOptions(column_types={c: pa.string() for c in raw_names},
                                                 strings_can_be_null=True, null_values=[""],
                                                 quoted_strings_can_be_null=True))
    except (pa.ArrowInvalid, pa.ArrowNotImplementedError, UnicodeError):
        return None
    if buf is not None:  # the file's own bytes (text None)
        lines = _nonempty_lines_bytes(buf, data_start, first_line)
    else:
        assert text is not None  # without the file's bytes the block is read from text
        lines = _nonempty_lines(text, data, first_line)
    if len(lines) != table.num_rows:
        return None
    for c in raw_names[k:]:  # a trailing delimiter: the extra fields must all be empty
        if table.column(c).null_count != table.num_rows:
            return None
    columns = {name: table.column(raw_names[j]) for j, name in enumerate(names)}
    del table
    cast: dict[str, np.ndarray | None] = {}
    null_of: dict[str, np.ndarray] = {}
    for name in list(columns):
        col = columns[name]
        null_of[name] = (pc.is_null(col).to_numpy(zero_copy_only=False) if col.null_count
                         else np.zeros(len(col), bool))
        cast[name] = _cast(col, decimal)
        if cast[name] is None and col.null_count != len(col):
            # cells the string path reads differently: leading white space (skipped there), quotes
            lead = pc.or_(pc.starts_with(col, " "), pc.starts_with(col, "\t"))
            if quote:
                lead = pc.or_(lead, pc.match_substring(col, quote))
            if pc.any(lead).as_py():
                return None
        if keep_strings is not None and cast[name] is not None and name not in keep_strings:
            del columns[name], col  # the float64 values stand for it from here on
    empty = np.ones(len(lines), bool)
    for m in null_of.values():
        empty &= m
    problems: list[Problem] = []
    keep = ~empty
    if not ends_with_newline and keep.any():
        last = int(np.flatnonzero(keep)[-1])
        n_empty = sum(int(m[last]) for m in null_of.values())
        if n_empty:
            problems.append(Problem("warning", "truncated", f"file ends mid-row ({k - n_empty} of {k} fields); "
                                    "the last row is dropped", file=file, row=int(lines[last]), row_kind="line"))
            keep[last] = False
    if not keep.all():
        idx = pa.array(np.flatnonzero(keep))
        columns = {name: col.take(idx) for name, col in columns.items()}
        cast = {name: (None if v is None else v[keep]) for name, v in cast.items()}
        lines = lines[keep]
    return ArrowBody(columns, lines, problems, cast, n)
