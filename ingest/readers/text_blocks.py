"""The body of a long delimited text log read block by block: memory bounded by a block, not
by the session.

Reading a 4-hour 100 Hz log whole held the file's bytes, Arrow's string table of the body and
the float64 columns at once (≈ 450 MB per session hour for 50 channels,
``bench/bench_ingest_memory.py``). Here the body is read ``BLOCK_BYTES`` at a time, each block
cut at its last newline, parsed by ``arrow_body.read_body`` with the file line of its first
row, and at once reduced to float64 pieces of each column (strings are kept only for the time
column and for blocks of a column that did not cast to numbers). The pieces are joined one
column at a time at the end.

Only what ``arrow_body`` reads is read here: UTF-8 (a UTF-8 BOM allowed), LF or CRLF line ends,
no comment marker, rows as wide as the first. Anything else (another encoding, a lone
carriage return, a ragged row, a comment, a quote left in a cell) makes the caller read the
file whole, as before, which gives the same table and problems (``tests/ingest/
test_text_blocks.py`` reads every fast-path case both ways).
"""
from __future__ import annotations

import codecs
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa

from ingest.problems import Problem
from ingest.readers.arrow_body import ArrowBody, read_body, time_numbers
from ingest.readers.textcsv import numeric_columns

BLOCK_BYTES = 1 << 24  # bytes of body per block (Arrow parses a block on both cores)
HEAD_BYTES = 1 << 20  # first read for the preamble, header and units rows
MAX_HEAD_BYTES = 1 << 26  # a head this long without its lines: read the file whole
UTF8 = ("utf-8", "utf8")


@dataclass
class Head:
    """The first lines of a file as text (CRLF as LF), the encoding as the whole-file read names
    it, the file's bytes those lines came from and where they start (after a BOM)."""

    text: str
    encoding: str
    raw: bytes
    offset: int

    def line_offset(self, k: int) -> int:
        """Byte offset in the file of the start of the 0-based line ``k`` of ``text``."""
        at = self.offset
        for _ in range(k):
            at = self.raw.index(b"\n", at) + 1
        return at


def read_head(path: Path, declared: str, head_n: int) -> Head | None:
    """At least ``head_n`` + 1 lines (or the whole file) of a UTF-8 text log, or None if the file
    is not one this module reads (see the module docstring)."""
    enc_decl = declared.lower().replace("_", "-")
    if enc_decl != "auto" and enc_decl not in UTF8:
        return None
    n = HEAD_BYTES
    with open(path, "rb") as fh:
        while True:
            fh.seek(0)
            raw = fh.read(n)
            eof = len(raw) < n or not fh.read(1)
            if raw.startswith(codecs.BOM_UTF8):
                encoding, offset = "utf-8-sig", len(codecs.BOM_UTF8)
            elif enc_decl == "auto" and (raw.startswith((codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE)) or
                                         b"\x00" in raw[:4096]):
                return None  # UTF-16/32 or binary: the whole-file read detects or rejects it
            else:
                encoding, offset = ("utf-8" if enc_decl == "auto" else declared), 0
            cut = len(raw) if eof else raw.rfind(b"\n") + 1
            head = raw[offset:cut]
            if b"\r" in head:
                head = head.replace(b"\r\n", b"\n")
                if b"\r" in head:
                    return None
            try:
                text = head.decode("utf-8")
            except UnicodeDecodeError:
                return None
            if eof or text.count("\n") > head_n:
                return Head(text, encoding, raw[:cut], offset)
            if n >= MAX_HEAD_BYTES:
                return None
            n *= 4


class BlockedBody:
    """Data rows read block by block, behind ``arrow_body.ArrowBody``'s interface: per column a
    list of pieces, one per block, each (float64 values or None, Arrow strings or None)."""

    def __init__(self, names: list[str], keep_strings: set[str]):
        self._names, self._keep = list(names), set(keep_strings)
        self._pieces: dict[str, list[tuple[np.ndarray | None, pa.ChunkedArray | None]]] = {n: [] for n in names}
        self._lines: list[np.ndarray] = []
        self.problems: list[Problem] = []
        self.lines = np.zeros(0, np.int64)

    def add(self, block: ArrowBody) -> None:
        """Keep the float64 values of a block's columns; strings only where needed."""
        for name in self._names:
            v = block.values(name)
            s = block.arrow_strings(name) if (v is None or name in self._keep) else None
            self._pieces[name].append((v, s))
        self._lines.append(block.lines)
        self.problems += block.problems

    def finish(self) -> None:
        self.lines = np.concatenate(self._lines) if self._lines else np.zeros(0, np.int64)
        self._lines = []

    def __len__(self) -> int:
        return len(self.lines)

    def _arrow(self, name: str) -> pa.ChunkedArray:
        chunks = []
        for v, s in self._pieces[name]:
            if s is None:  # written back from float64 (shortest round-trip form), as ArrowBody.strings
                assert v is not None
                s = pa.chunked_array([pa.array([None if np.isnan(x) else repr(float(x)) for x in v], pa.string())])
            chunks += s.chunks
        return pa.chunked_array(chunks, pa.string())

    def strings(self, name: str) -> pd.Series:
        """The cells of one column as strings ("" for an empty cell), as the string path has them."""
        return pd.Series(self._arrow(name).to_pandas(), dtype=str).fillna("").reset_index(drop=True)

    def numbers(self, name: str, decimal: str = ".") -> np.ndarray | None:
        """``arrow_body.time_numbers`` of a column whose strings were kept in every block."""
        if any(s is None for _, s in self._pieces[name]):
            return None
        return time_numbers(self._arrow(name), decimal)

    def numeric_columns(self, names, file: str, decimal: str = ".", text_columns: str = "nan") -> tuple[dict, list]:
        """As ``ArrowBody.numeric_columns``; each column's pieces are let go once it is joined."""
        cols: dict[str, np.ndarray] = {}
        problems: list[Problem] = []
        for name in names:
            if all(v is not None for v, _ in self._pieces[name]):
                pieces = self._pieces.pop(name)
                cols[name] = (np.concatenate([v for v, _ in pieces]) if pieces else np.zeros(0))
                del pieces
                continue
            c, p = numeric_columns(pd.DataFrame({name: self.strings(name)}), [name], self.lines, file, decimal,
                                   text_columns)
            del self._pieces[name]
            cols.update(c)
            problems += p
        return cols, problems


def read_body_blocks(path: Path, start: int, first_line: int, block_bytes: int, names: list[str], file: str,
                     delimiter: str, quote: str, comment: str | None, decimal: str,
                     keep_strings: set[str]) -> BlockedBody | None:
    """The body of ``path`` from byte ``start`` (its file line ``first_line``, 1-based) read
    ``block_bytes`` at a time, or None when it needs the whole-file read."""
    out = BlockedBody(names, keep_strings)
    n_fields = None
    line = first_line
    with open(path, "rb") as fh:
        fh.seek(start)
        carry = b""
        while True:
            chunk = fh.read(block_bytes)
            data = carry + chunk if carry else chunk
            if chunk:
                cut = data.rfind(b"\n") + 1
                if cut == 0:  # a line longer than a block: read on
                    carry = data
                    continue
                block, carry = data[:cut], data[cut:]
            else:
                block, carry = data, b""
            del data
            if block:
                if b"\r" in block:
                    block = block.replace(b"\r\n", b"\n")
                    if b"\r" in block:
                        return None
                try:
                    block.decode("utf-8")  # the whole-file read would call the file cp1252
                except UnicodeDecodeError:
                    return None
                if block.strip(b"\n"):
                    body = read_body(None, names, line, file, delimiter, quote, comment, decimal, block,
                                     keep_strings=keep_strings, n_fields=n_fields)
                    if body is None:
                        return None
                    n_fields = body.n_fields
                    out.add(body)
                    del body
                line += block.count(b"\n")
            if not chunk:
                break
    out.finish()
    return out
