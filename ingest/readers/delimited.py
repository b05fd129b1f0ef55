"""Delimited text logs as loggers write them, laid out by the profile's ``text`` options
(``ingest.text_options``): preamble, metadata block, header row, units row, duplicate
or empty column names, any delimiter, decimal commas, encodings, and the time column in any of
the ways ``readers.text_time`` reads. ``canonical_csv``, ``aim_csv`` and ``motec_csv`` are
presets of this reader."""
from __future__ import annotations

import csv
import re

import numpy as np
import pandas as pd

from ingest.problems import IngestError, Problem, error
from ingest.readers import text_blocks, text_time
from ingest.readers.arrow_body import ArrowBody, read_body
from ingest.readers.base import RawTable
from ingest.readers.text_decode import decode_text
from ingest.readers.textcsv import numeric_columns, parse_fields_body
from ingest.text_options import PRESETS, TimeOptions, resolve_column

MAX_HEADER_LINES = 500
UNIT_IN_NAME_RE = re.compile(r"^(.*?)\s*[\(\[]([^()\[\]]*)[\)\]]\s*$")


def _cells(line: str, delimiter: str, quote: str) -> list[str]:
    return [c.strip() for c in next(csv.reader([line], delimiter=delimiter, quotechar=quote,
                                               skipinitialspace=True), [])]


def sniff_delimiter(line: str) -> str:
    """The delimiter of a header row: the most frequent of , ; TAB | outside quotes."""
    counts = {d: 0 for d in (",", ";", "\t", "|")}
    inq = False
    for ch in line:
        if ch == '"':
            inq = not inq
        elif not inq and ch in counts:
            counts[ch] += 1
    best = max(counts, key=lambda d: counts[d])
    return best if counts[best] else ","


def header_block(cells_rows: list[tuple[int, list[str]]], style: str) -> tuple[dict, dict]:
    """Rows above the header -> (key -> str | list[str], key -> unit). ``key_values`` (AiM):
    first cell the key, the others its values (one -> str, several -> list). ``pairs`` (MoTeC):
    several key/value[/unit] groups per row, separated by empty cells."""
    meta: dict = {}
    units: dict = {}
    for _, cells in cells_rows:
        while cells and cells[-1] == "":
            cells = cells[:-1]
        if not cells or not cells[0]:
            continue
        if style == "key_values":
            vals = cells[1:]
            meta[cells[0]] = vals[0] if len(vals) == 1 else ("" if not vals else vals)
            continue
        groups: list[list[str]] = []
        cur: list[str] = []
        for c in cells:  # pairs: a run of empty cells ends a group
            if c == "":
                if cur:
                    groups.append(cur)
                cur = []
            else:
                cur.append(c)
        if cur:
            groups.append(cur)
        for g in groups:
            key, vals = g[0], g[1:]
            if len(vals) == 2 and not _is_number(vals[1]):
                meta[key], units[key] = vals[0], vals[1]
            else:
                meta[key] = vals[0] if len(vals) == 1 else ("" if not vals else vals)
    return meta, units


def _is_number(s: str) -> bool:
    try:
        float(s)
        return True
    except ValueError:
        return False


def unique_names(raw: list[str], file: str, line: int) -> tuple[list[str], list[Problem]]:
    """Trailing empty names dropped (a trailing delimiter); an empty name inside becomes ``#N``
    (its position); a repeated name ``X`` becomes ``X.1``, ``X.2`` … in file order."""
    names = list(raw)
    while names and names[-1] == "":
        names.pop()
    problems: list[Problem] = []
    seen: set[str] = {n for n in names if n}
    out: list[str] = []
    dups: dict[str, list[str]] = {}
    for pos, n in enumerate(names, 1):
        if n == "":
            n = f"#{pos}"
            problems.append(Problem("warning", "empty_name", f"column {pos} has no name in the header row; it is "
                                    f"addressable as '#{pos}'", file=file, row=line, row_kind="line"))
        elif n in out:
            k = 1
            while f"{n}.{k}" in seen or f"{n}.{k}" in out:
                k += 1
            dups.setdefault(n, []).append(f"{n}.{k}")
            n = f"{n}.{k}"
        out.append(n)
    for n, renamed in dups.items():
        problems.append(Problem("info", "duplicate_name", f"column name {n!r} appears {len(renamed) + 1} times; "
                                f"the later ones are {', '.join(repr(r) for r in renamed)} (or address them by "
                                "position, '#N')", file=file, channel=n, row=line, row_kind="line"))
    return out, problems


def _find_header(lines: list[str], opts, start: int, tname: str | None, delim: str, file: str) -> int:
    """0-based index of the header row."""
    if opts.header_row is not None:
        h = opts.header_row - 1
        if h >= len(lines):
            raise error("corrupt_file", f"header row {opts.header_row} (text.header.row) is past the end of the "
                        f"file ({len(lines)} lines)", file=file)
        return h
    search = start
    named = tname if tname and not tname.startswith("#") else None
    first_cell = opts.header_first_cell or (named if opts.metadata != "none" else None)
    if opts.metadata != "none":
        # the metadata block runs to its first blank line; the header is searched after it
        i = start
        while i < len(lines) and not lines[i].strip():
            i += 1
        while i < len(lines) and lines[i].strip():
            i += 1
        search = i
    if first_cell is None:
        for i in range(search, min(len(lines), search + MAX_HEADER_LINES)):
            if lines[i].strip():
                return i
        raise error("corrupt_file", "no header row: the file has no non-blank line", file=file)
    for lo in dict.fromkeys((search, start)):  # after the metadata block; else anywhere (no blank line)
        for i in range(lo, min(len(lines), lo + MAX_HEADER_LINES)):
            if lines[i].strip():
                cells = _cells(lines[i], delim, opts.quote)
                if cells and cells[0] == first_cell:
                    return i
    raise error("corrupt_file", f"no header row whose first cell is {first_cell!r} in lines {start + 1}-"
                f"{min(len(lines), search + MAX_HEADER_LINES)} (set text.header in the logger profile)", file=file)


def _next_nonblank(lines: list[str], i: int) -> int:
    while i < len(lines) and not lines[i].strip():
        i += 1
    return i


def read_delimited(path, profile, file: str, block_bytes: int | None = None) -> RawTable:
    """Read one delimited text log as its profile lays it out (see module docstring). A file
    larger than ``block_bytes`` (default ``text_blocks.BLOCK_BYTES``) whose body suits the fast
    path is read block by block (``readers.text_blocks``: memory bounded by a block, not the
    session), with the same result as reading it whole."""
    opts = getattr(profile, "text", None) or PRESETS[profile.format]
    topts: TimeOptions = getattr(profile, "time", None) or TimeOptions(sources=(profile.time_source,)
                                                                        if profile.time_source else ())
    block_bytes = text_blocks.BLOCK_BYTES if block_bytes is None else block_bytes
    try:
        size = path.stat().st_size
    except OSError:
        size = 0  # the whole-file read below names the error
    if size > block_bytes:
        tab = _read_by_blocks(path, profile, file, opts, topts, block_bytes)
        if tab is not None:
            return tab
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise error("unreadable", f"cannot read: {exc.strerror}", file=file) from None
    text, encoding = decode_text(raw, opts.encoding, file)
    if "\r\n" in text:  # CRLF -> LF once (line numbers unchanged); the bytes no longer match the text
        text = text.replace("\r\n", "\n")
        encoding_bytes_match = False
    else:
        encoding_bytes_match = encoding == "utf-8"
    # only the head of the file is split into lines (preamble, header, units): a list of every
    # line of a long session cost more memory than the file itself (bench/bench_ingest_memory.py)
    lines, more = _head_lines(text, opts)
    ends_with_newline = text.endswith("\n")
    if "\r" in text:
        lines = [ln.removesuffix("\r") for ln in lines]
    head = _parse_head(lines, more, opts, topts, profile, file, encoding)
    body_start = head.body_start
    body_bytes, body_at = None, 0
    body = None
    if body_start < len(lines) and "\r" not in text:  # the same string, sliced: no join of every line
        at = sum(len(ln) + 1 for ln in lines[:body_start])
        if encoding_bytes_match:  # the fast path reads the file's own bytes: no str copy of the body
            body_bytes, body_at = raw, len(text[:at].encode("utf-8"))
        else:
            body = text[at:]
    else:  # lone CRs kept inside lines (or no body): every line, as before
        every = [ln.removesuffix("\r") for ln in text.split("\n")]
        if every and every[-1] == "":
            every.pop()
        body = "\n".join(every[body_start:]) + ("\n" if ends_with_newline else "")
        del every
    del text  # the body is its own string (or the file's bytes) now
    if body_bytes is None:
        del raw
    names = head.names
    arrow = read_body(body, names, body_start + 1, file, head.delim, opts.quote, opts.comment, opts.decimal,
                      body_bytes, keep_strings=_time_columns(topts, names), data_start=body_at)
    block: ArrowBody | _StringBlock
    if arrow is None:  # the string path: ragged rows, comments, stray spaces or quotes, ...
        if body is None:
            assert body_bytes is not None  # no body string only when the file's own bytes are the body
            body = body_bytes[body_at:].decode("utf-8")
        df, rowlines, bprob = parse_fields_body(body, names, body_start + 1, file, head.delim, opts.quote,
                                                opts.comment)
        block = _StringBlock(df, rowlines, bprob)
    else:
        block = arrow
    del body, body_bytes
    return _table(block, head, opts, topts, profile, file)


class _Head:
    """What the rows above the data say: delimiter, column names and units, metadata, the
    0-based index of the first body line, problems found."""

    def __init__(self, delim: str, names: list[str], units: list[str], meta: dict, problems: list[Problem],
                 body_start: int):
        self.delim, self.names, self.units, self.meta = delim, names, units, meta
        self.problems, self.body_start = problems, body_start


def _head_lines(text: str, opts) -> tuple[list[str], bool]:
    """The first lines of ``text`` (preamble, header, units) and whether more follow."""
    head_n = opts.skip_rows + 2 * MAX_HEADER_LINES + 16
    lines = text.split("\n", head_n)
    more = len(lines) > head_n
    if more or (lines and lines[-1] == ""):  # the unsplit rest, or the empty string after the last newline
        lines.pop()
    return lines, more


def _time_column(topts: TimeOptions, names: list[str]) -> str | None:
    """The time column (the first of the profile's sources the header has), None if none."""
    if topts.none:
        return None
    return next((c for c in (resolve_column(s, names) for s in (topts.sources or ("#1",))) if c is not None), None)


def _time_columns(topts: TimeOptions, names: list[str]) -> set[str]:
    """Columns whose cells are kept as text (the time column, parsed from its strings)."""
    tcol = _time_column(topts, names)
    return set() if tcol is None else {tcol}


def _time_scale(topts: TimeOptions, tcol: str | None, head: _Head, file: str) -> float | None:
    """Seconds per unit of a numeric time column that may not be an epoch (its strings can be
    let go once the first row shows it is none); None: keep the strings."""
    if tcol is None or topts.format != "number" or topts.epoch == "true":
        return None
    unit = topts.unit or dict(zip(head.names, head.units, strict=True)).get(tcol) or "s"
    try:
        return text_time._to_seconds_scale(unit, file, tcol)
    except IngestError:  # the whole table's parse reports it, in its order
        return None


def _parse_head(lines: list[str], more: bool, opts, topts: TimeOptions, profile, file: str, encoding: str) -> _Head:
    head_n = opts.skip_rows + 2 * MAX_HEADER_LINES + 16
    start = min(opts.skip_rows, len(lines))
    first = _next_nonblank(lines, start)
    if first >= len(lines) and more:
        raise error("corrupt_file", f"no non-blank line in the first {head_n} lines", file=file)
    if first >= len(lines):
        raise error("no_data", "the file is empty" + (f" after the {opts.skip_rows} skipped rows" if start else ""),
                    file=file)
    delim = opts.delimiter or sniff_delimiter(lines[first])
    problems: list[Problem] = []
    if opts.marker:
        cells = _cells(lines[first], delim, opts.quote)
        got = [c.lower() for c in cells[: len(opts.marker)]]
        if got != [m.lower() for m in opts.marker]:
            shown = ",".join(f'"{m}"' for m in opts.marker)
            raise error("wrong_format", f"not the export profile {profile.name!r} reads: its first row should start "
                        f"with {shown}, found {lines[first][:60]!r}", file=file, row=first + 1, row_kind="line")
    tname = None if topts.none else topts.source
    h = _find_header(lines, opts, start, tname, delim, file)
    preamble = [(i + 1, _cells(lines[i], delim, opts.quote)) for i in range(start, h) if lines[i].strip()]
    meta: dict = {"encoding": encoding, "delimiter": delim,
                  "preamble": [lines[i] for i in range(start, h) if lines[i].strip()][:MAX_HEADER_LINES]}
    if opts.metadata != "none":
        meta["header"], hunits = header_block(preamble, opts.metadata)
        if hunits:
            meta["header_units"] = hunits
    names, nprob = unique_names(_cells(lines[h], delim, opts.quote), file, h + 1)
    problems += nprob
    if not names:
        raise error("corrupt_file", "the header row has no column names", file=file, row=h + 1, row_kind="line")
    units = [""] * len(names)
    j = h + 1
    if opts.units == "row":
        j = _next_nonblank(lines, j)
        if j >= len(lines):
            raise error("truncated", "file ends after the channel-name row (no units row, no data)", file=file,
                        row=h + 1, row_kind="line")
        units = (_cells(lines[j], delim, opts.quote) + [""] * len(names))[: len(names)]
        j += 1
    elif opts.units == "in_names":
        for k, n in enumerate(names):
            m = UNIT_IN_NAME_RE.match(n)
            if m and m.group(2).strip():
                units[k] = m.group(2).strip()
    for _ in range(opts.skip_after_header):
        j = _next_nonblank(lines, j) + 1
    return _Head(delim, names, units, meta, problems, j)


def _read_by_blocks(path, profile, file: str, opts, topts: TimeOptions, block_bytes: int) -> RawTable | None:
    """The file read block by block (``readers.text_blocks``), or None when it needs the
    whole-file read (not UTF-8, lone carriage returns, comments, ragged rows, a header that
    does not fit the head, ...): that read gives the same table and the same problems."""
    try:
        got = text_blocks.read_head(path, opts.encoding, opts.skip_rows + 2 * MAX_HEADER_LINES + 16)
    except OSError:
        return None
    if got is None:
        return None
    lines, more = _head_lines(got.text, opts)
    try:
        head = _parse_head(lines, more, opts, topts, profile, file, got.encoding)
    except IngestError:  # reported by the whole-file read (which also decides the file's encoding)
        return None
    if head.body_start >= len(lines):
        return None
    tcol = _time_column(topts, head.names)
    try:
        block = text_blocks.read_body_blocks(path, got.line_offset(head.body_start), head.body_start + 1,
                                             block_bytes, head.names, file, head.delim, opts.quote, opts.comment,
                                             opts.decimal, _time_columns(topts, head.names), tcol,
                                             _time_scale(topts, tcol, head, file))
    except OSError:
        return None
    if block is None:
        return None
    return _table(block, head, opts, topts, profile, file)


def _table(block, head: _Head, opts, topts: TimeOptions, profile, file: str) -> RawTable:
    """The data rows of ``block`` (string, Arrow or blocked body) as the reader's table."""
    names, meta, problems = head.names, head.meta, list(head.problems)
    rowlines = block.lines
    problems += block.problems
    unit_of = dict(zip(names, head.units, strict=True))
    meta["columns"] = list(names)
    if len(block) == 0:  # ingest reports "no samples"; the reasons found (rows skipped) are kept
        problems.append(Problem("warning", "no_data_rows", "no usable data row after the header", file=file,
                                row=head.body_start, row_kind="line"))
        empty = np.zeros(0)
        return RawTable(time=empty, time_name="time", time_unit="s", columns={n: empty for n in names},
                        units={n: unit_of.get(n) or None for n in names}, rows=np.zeros(0, np.int64),
                        row_kind="line", meta=meta, problems=problems)
    # time
    if topts.none:
        tcol = None
        tname_out = "row"
        t = np.arange(len(block), dtype=np.float64)
        meta["time_base"] = "row_index"
        note = "row number (no time column: time.source none)"
        tunit = "s"
    else:
        cands = topts.sources or ("#1",)
        tcol = next((c for c in (resolve_column(s, names) for s in cands) if c is not None), None)
        if tcol is None:
            raise error("missing_channel", f"time column {' or '.join(repr(s) for s in cands)} not found (profile "
                        f"{profile.name!r}, {profile.path}; columns: {', '.join(names)})", file=file,
                        channel=cands[0])
        tname_out = tcol
        numbers = getattr(block, "numbers", None)
        tres = _parse_time(lambda: block.strings(tcol), rowlines, topts, unit_of.get(tcol) or None, opts.decimal,
                           profile, file, tcol, numbers(tcol, opts.decimal) if numbers else None)
        t, note, tunit = tres.seconds, tres.note, "s"
        meta.update(tres.meta)
        problems += tres.problems
        meta.setdefault("time_base", "time")
    rest = [n for n in names if n != tcol]
    cols, cprob = block.numeric_columns(rest, file, opts.decimal, text_columns="drop")
    problems += cprob
    notes = {tname_out: note} if note else {}
    return RawTable(time=t, time_name=tname_out, time_unit=tunit, columns=cols,
                    units={k: (unit_of.get(k) or None) for k in cols}, rows=rowlines, row_kind="line",
                    meta=meta, notes=notes, problems=problems)


class _StringBlock:
    """The string path's data rows behind the same interface as ``arrow_body.ArrowBody``."""

    def __init__(self, df: pd.DataFrame, lines: np.ndarray, problems: list[Problem]):
        self.df, self.lines, self.problems = df, lines, problems

    def __len__(self) -> int:
        return len(self.df)

    def strings(self, name: str) -> pd.Series:
        return self.df[name]

    def numeric_columns(self, names, file: str, decimal: str = ".", text_columns: str = "nan"):
        return numeric_columns(self.df, names, self.lines, file, decimal, text_columns)


def _parse_time(strings, lines, topts: TimeOptions, file_unit: str | None, decimal: str, profile,
                file: str, channel: str, numbers: np.ndarray | None = None) -> text_time.TimeColumn:
    """``strings``: a function giving the time cells as strings (called only when needed);
    ``numbers``: the cells as float64 if they are all plain finite numbers (else None)."""
    if topts.format == "number":
        unit = topts.unit or file_unit or "s"
        res = text_time.parse_numeric_time(strings, lines, unit, topts.epoch, decimal, file, channel, numbers)
        if not (topts.unit or file_unit):
            res.problems.append(Problem("info", "time_unit_assumed", "time unit not given (units row or time.unit): "
                                        "seconds assumed", file=file, channel=channel))
    else:
        res = text_time.parse_datetime_time(strings(), lines, topts.format, topts.timezone, file, channel)
    if topts.restarts == "accumulate":
        res.seconds, m, p = text_time.accumulate_restarts(res.seconds, lines, file, channel)
        res.meta.update(m)
        res.problems += p
        if m.get("clock_restarts_s"):
            restarts = f"clock restarts accumulated ({len(m['clock_restarts_s'])})"
            res.note = "; ".join(x for x in (res.note, restarts) if x)
    else:
        res.problems += text_time.restart_hint(res.seconds, lines, profile, file, channel)
    return res
