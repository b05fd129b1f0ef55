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
import ctypes
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa

from ingest.problems import Problem
from ingest.readers.arrow_body import ArrowBody, read_body, time_numbers
from ingest.readers.text_time import EPOCH_MIN_S
from ingest.readers.textcsv import numeric_columns

BLOCK_BYTES = 1 << 22  # bytes of body per block: larger blocks raised the peak (bench), not the speed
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
    """Data rows read block by block, behind ``arrow_body.ArrowBody``'s interface. Columns that
    cast to float64 in every block are filled into one array each, allocated once for the rows
    the file's size predicts (grown if needed): many small pieces joined at the end left the
    heap fragmented, RSS well above the data. A column with a block that did not cast keeps
    its pieces, one per block (float64 values or None, Arrow strings or None)."""

    def __init__(self, names: list[str], keep_strings: set[str], body_bytes: int, time_col: str | None = None,
                 time_scale: float | None = None, decimal: str = "."):
        self._names, self._keep, self._body_bytes = list(names), set(keep_strings), body_bytes
        # the time column: float64 per block (arrow_body.time_numbers) while every block casts;
        # its strings are let go once the first row shows it is no epoch (``time_scale``: its
        # unit's seconds, None = keep them: date-times, a declared epoch, an unknown unit)
        self._time_col, self._time_scale, self._decimal = time_col, time_scale, decimal
        self._time_ok = time_col is not None
        self._need_strings = True
        self._filled: dict[str, np.ndarray] = {}  # column -> values of the rows so far (and room)
        self._pieces: dict[str, list[tuple[np.ndarray | None, pa.ChunkedArray | None]]] = {}
        self._lines = np.zeros(0, np.int64)
        self._n = 0
        self._seen_bytes = 0
        self.problems: list[Problem] = []
        self.lines = self._lines

    def _room(self, rows: int) -> None:
        """Capacity for ``rows`` more rows: the rows per byte seen so far times the bytes left."""
        need = self._n + rows
        if need <= len(self._lines):
            return
        per_byte = need / max(self._seen_bytes, 1)
        cap = max(need, int(per_byte * self._body_bytes * 1.02) + 16, int(len(self._lines) * 1.25))
        for name, v in [("", self._lines), *self._filled.items()]:
            grown = np.empty(cap, v.dtype)
            grown[:self._n] = v[:self._n]
            if name:
                self._filled[name] = grown
            else:
                self._lines = grown
            del v, grown

    def add(self, block: ArrowBody, nbytes: int) -> None:
        """Copy a block's float64 columns into place; strings only where needed. ``nbytes``:
        the block's size in the file."""
        k, a = len(block), self._n
        self._seen_bytes += nbytes
        self._room(k)
        self._lines[a:a + k] = block.lines
        for name in self._names:
            if name == self._time_col:
                self._add_time(block, name)
                continue
            v = block.values(name)
            s = block.arrow_strings(name) if (v is None or name in self._keep) else None
            if name in self._pieces:
                self._pieces[name].append((v, s))
            elif v is not None and s is None:
                if name not in self._filled:  # the first block (every block has every column)
                    self._filled[name] = np.empty(len(self._lines))
                self._filled[name][a:a + k] = v
            else:  # strings needed: this column keeps a piece per block from here on
                first = self._filled.pop(name, None)
                self._pieces[name] = ([(first[:a].copy(), None)] if first is not None and a else []) + [(v, s)]
                del first
        self._n += k
        self.problems += block.problems

    def _add_time(self, block: ArrowBody, name: str) -> None:
        s = block.arrow_strings(name)
        assert s is not None  # the time column keeps its strings in every block
        nums = time_numbers(s, self._decimal) if self._time_ok else None
        if nums is None:
            self._time_ok, self._need_strings = False, True
        elif self._n == 0 and self._time_scale is not None and len(nums):
            self._need_strings = bool(abs(nums[0] * self._time_scale) >= EPOCH_MIN_S)  # text_time's epoch test
        self._pieces.setdefault(name, []).append((nums, s if self._need_strings else None))

    def finish(self) -> None:
        """Cut the columns to the rows read (a copy only if much room was left)."""
        n = self._n
        waste = len(self._lines) > 1.1 * n + 1024
        self._lines = self._lines[:n].copy() if waste else self._lines[:n]
        self.lines = self._lines
        for name in list(self._filled):
            v = self._filled.pop(name)
            self._filled[name] = v[:n].copy() if waste else v[:n]
            del v
        for name in self._names:
            if name not in self._filled and name not in self._pieces:
                self._filled[name] = np.zeros(0)

    def __len__(self) -> int:
        return self._n

    def _arrow(self, name: str) -> pa.ChunkedArray:
        if name in self._filled:
            return pa.chunked_array([pa.array([None if np.isnan(x) else repr(float(x)) for x in self._filled[name]],
                                              pa.string())])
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
        if name == self._time_col and name in self._pieces:
            if any(v is None for v, _ in self._pieces[name]):
                return None
            return np.concatenate([v for v, _ in self._pieces[name]])
        if name in self._filled or any(s is None for _, s in self._pieces[name]):
            return None
        return time_numbers(self._arrow(name), decimal)

    def numeric_columns(self, names, file: str, decimal: str = ".", text_columns: str = "nan") -> tuple[dict, list]:
        """As ``ArrowBody.numeric_columns``; each column's pieces are let go once it is joined."""
        cols: dict[str, np.ndarray] = {}
        problems: list[Problem] = []
        for name in names:
            if name in self._filled:
                cols[name] = self._filled.pop(name)
                continue
            if all(v is not None for v, _ in self._pieces[name]):
                pieces = self._pieces.pop(name)
                cols[name] = np.concatenate([v for v, _ in pieces])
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
                     keep_strings: set[str], time_col: str | None = None,
                     time_scale: float | None = None) -> BlockedBody | None:
    """The body of ``path`` from byte ``start`` (its file line ``first_line``, 1-based) read
    ``block_bytes`` at a time, or None when it needs the whole-file read. ``time_col``,
    ``time_scale``: see ``BlockedBody``."""
    n_fields = None
    line = first_line
    with open(path, "rb") as fh:
        fh.seek(0, 2)
        out = BlockedBody(names, keep_strings, max(fh.tell() - start, 0), time_col, time_scale, decimal)
        fh.seek(start)
        carry = b""
        while True:
            chunk = fh.read(block_bytes)
            nbytes = len(chunk) + len(carry)
            data = carry + chunk if carry else chunk
            if chunk:
                cut = data.rfind(b"\n") + 1
                if cut == 0:  # a line longer than a block: read on
                    carry = data
                    continue
                block, carry = data[:cut], data[cut:]
                nbytes = cut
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
                    out.add(body, nbytes)
                    del body
                line += block.count(b"\n")
            if not chunk:
                break
    out.finish()
    release_unused_memory()
    return out


def release_unused_memory() -> None:
    """Give the memory freed while reading back to the OS (Arrow's pool, glibc's heap): the
    columns of a long session are held from here on, and the heap's freed block buffers would
    count in the peak RSS until the process ends."""
    pa.default_memory_pool().release_unused()
    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):  # not glibc: nothing to do
        pass
