"""CAN frame logs written as CSV/TSV by a team's own logger (one frame per row), parsed with
Arrow/numpy array operations: no Python loop over frames.

The layout is the logger profile's ``frames`` block (documented in docs/data-schema.md,
"CAN frame logs: profile options")::

    frames:
      delimiter: ","                       # "\\t" for TSV
      time: {column: time, unit: ms, epoch: auto}
      id: {column: msg.id, base: 16}
      dlc: {column: msg.len}
      data: {column: data}                 # or {columns: [d0, ..., d7], base: 16}

Times are parsed from their text into integer nanoseconds, so an absolute (epoch) start time
is kept exactly; frame times are returned relative to the first frame (s).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ingest.problems import Problem, error

TIME_UNIT_NS = {"s": 10**9, "ms": 10**6, "us": 10**3, "µs": 10**3, "ns": 1}
EPOCH_MIN_S = 946_684_800  # 2000-01-01 UTC: 'epoch: auto' calls later first timestamps absolute
MAX_DATA_BYTES = 64  # CAN FD
FRAME_KEYS = {"delimiter", "skip_rows", "header", "time", "id", "extended", "dlc", "data", "data_pad"}

_HEX = np.full(256, 255, np.uint8)
for _i, _c in enumerate(b"0123456789ABCDEF"):
    _HEX[_c] = _i
for _i, _c in enumerate(b"abcdef"):
    _HEX[_c] = 10 + _i


@dataclass(frozen=True)
class FrameLayout:
    """A parsed ``frames`` block. Columns are header names, or 0-based positions when the file
    has no header row."""

    delimiter: str = ","
    skip_rows: int = 0
    header: bool = True
    time_column: str | int = "time"
    time_unit: str = "s"
    epoch: str = "auto"  # "auto" | "true" | "false"
    id_column: str | int = "id"
    id_base: int = 16
    extended: str | int = "auto"  # "auto" or the column of an IDE flag
    dlc_column: str | int | None = None
    data_column: str | int | None = "data"
    data_columns: tuple = ()
    data_base: int = 16
    data_pad: str = "none"  # "none" | "left"


def _col(v, what: str, where: str):
    if isinstance(v, bool) or not isinstance(v, (str, int)) or (isinstance(v, int) and v < 0):
        raise error("bad_profile", f"frames.{what} must be a column name or a 0-based position, got {v!r}", file=where)
    return v


def parse_layout(doc, where: str) -> FrameLayout:
    """Check a profile's ``frames`` mapping; errors name the profile file and the key."""
    if not isinstance(doc, dict):
        raise error("bad_profile", f"'frames' must be a mapping, got {doc!r}", file=where)
    unknown = set(map(str, doc)) - FRAME_KEYS
    if unknown:
        raise error("bad_profile", f"frames: unknown key(s) {sorted(unknown)}; allowed: {sorted(FRAME_KEYS)}",
                    file=where)

    def sub(key, default_col):
        v = doc.get(key, {} if default_col is not None else None)
        if v is None:
            return None
        if isinstance(v, (str, int)) and not isinstance(v, bool):
            v = {"column": v}
        if not isinstance(v, dict):
            raise error("bad_profile", f"frames.{key} must be a column name or a mapping, got {v!r}", file=where)
        return v

    kw: dict = {}
    delim = doc.get("delimiter", ",")
    if delim in ("tab", "\\t"):
        delim = "\t"
    if not isinstance(delim, str) or len(delim) != 1:
        raise error("bad_profile", f"frames.delimiter must be one character (or 'tab'), got {delim!r}", file=where)
    kw["delimiter"] = delim
    skip = doc.get("skip_rows", 0)
    if isinstance(skip, bool) or not isinstance(skip, int) or skip < 0:
        raise error("bad_profile", f"frames.skip_rows must be a whole number >= 0, got {skip!r}", file=where)
    kw["skip_rows"] = skip
    header = doc.get("header", True)
    if not isinstance(header, bool):
        raise error("bad_profile", f"frames.header must be true or false, got {header!r}", file=where)
    kw["header"] = header
    t = sub("time", "time")
    if set(t) - {"column", "unit", "epoch"}:
        raise error("bad_profile", f"frames.time takes column, unit, epoch; got {sorted(t)}", file=where)
    kw["time_column"] = _col(t.get("column", "time"), "time.column", where)
    unit = str(t.get("unit", "s"))
    if unit not in TIME_UNIT_NS:
        raise error("bad_profile", f"frames.time.unit must be one of {sorted(TIME_UNIT_NS)}, got {unit!r}", file=where)
    kw["time_unit"] = unit
    ep = t.get("epoch", "auto")
    ep = {True: "true", False: "false"}.get(ep, ep)
    if ep not in ("auto", "true", "false"):
        raise error("bad_profile", f"frames.time.epoch must be true, false or auto, got {ep!r}", file=where)
    kw["epoch"] = ep
    i = sub("id", "id")
    if set(i) - {"column", "base"}:
        raise error("bad_profile", f"frames.id takes column, base; got {sorted(i)}", file=where)
    kw["id_column"] = _col(i.get("column", "id"), "id.column", where)
    kw["id_base"] = i.get("base", 16)
    ext = doc.get("extended", "auto")
    kw["extended"] = ext if ext == "auto" else _col(ext, "extended", where)
    d = sub("dlc", None)
    if d is not None:
        if set(d) - {"column"}:
            raise error("bad_profile", f"frames.dlc takes column; got {sorted(d)}", file=where)
        kw["dlc_column"] = _col(d.get("column"), "dlc.column", where)
    data = sub("data", "data")
    if set(data) - {"column", "columns", "base"} or ("column" in data and "columns" in data):
        raise error("bad_profile", "frames.data takes either column (one hex string) or columns (one per byte), "
                    f"and base; got {sorted(data)}", file=where)
    if "columns" in data:
        cols = data["columns"]
        if not isinstance(cols, list) or not cols or len(cols) > MAX_DATA_BYTES:
            raise error("bad_profile", f"frames.data.columns must be a list of 1..{MAX_DATA_BYTES} byte columns, "
                        f"got {cols!r}", file=where)
        kw["data_columns"] = tuple(_col(c, "data.columns", where) for c in cols)
        kw["data_column"] = None
    else:
        kw["data_column"] = _col(data.get("column", "data"), "data.column", where)
    kw["data_base"] = data.get("base", 16)
    for k in ("id_base", "data_base"):
        if kw[k] not in (10, 16):
            raise error("bad_profile", f"frames.{k.replace('_', '.')} must be 16 or 10, got {kw[k]!r}", file=where)
    if kw["data_column"] is not None and kw["data_base"] != 16:
        raise error("bad_profile", "frames.data.base 10 needs byte columns (data.columns)", file=where)
    pad = doc.get("data_pad", "none")
    if pad not in ("none", "left"):
        raise error("bad_profile", f"frames.data_pad must be none or left, got {pad!r}", file=where)
    kw["data_pad"] = pad
    return FrameLayout(**kw)


# ---------------------------------------------------------------------------------------------
# vectorised text -> numbers

def _fixed(arr, width: int) -> np.ndarray:
    """uint8[N, width] of an Arrow string array whose every value is ``width`` bytes."""
    import pyarrow as pa
    arr = pa.concat_arrays(arr.chunks) if isinstance(arr, pa.ChunkedArray) else arr
    if len(arr) == 0:
        return np.zeros((0, width), np.uint8)
    offsets = np.frombuffer(arr.buffers()[1], np.int32)[arr.offset: arr.offset + len(arr) + 1]
    buf = np.frombuffer(arr.buffers()[2], np.uint8)
    return buf[offsets[0]: offsets[-1]].reshape(len(arr), width)


def _hex_values(s, max_digits: int) -> tuple[np.ndarray, np.ndarray]:
    """Unsigned values of hex strings (no prefix), and a mask of the invalid ones."""
    import pyarrow.compute as pc
    n = len(s)
    ln = pc.utf8_length(s).to_numpy(zero_copy_only=False)
    bad = (ln == 0) | (ln > max_digits)
    s = pc.if_else(pc.greater(pc.utf8_length(s), max_digits), "0", s)
    nib = _HEX[_fixed(pc.utf8_lpad(s, max_digits, "0"), max_digits)]
    bad |= (nib == 255).any(axis=1)
    nib = np.where(nib == 255, 0, nib).astype(np.uint64)
    v = np.zeros(n, np.uint64)
    for k in range(max_digits):
        v = (v << np.uint64(4)) | nib[:, k]
    return v, bad


def _dec_values(s, max_digits: int = 19) -> tuple[np.ndarray, np.ndarray]:
    """Unsigned values of decimal digit strings, and a mask of the invalid ones."""
    import pyarrow as pa
    import pyarrow.compute as pc
    ok = pc.fill_null(pc.match_substring_regex(s, f"^[0-9]{{1,{max_digits}}}$"), False)
    clean = pc.if_else(ok, s, "0")
    return pc.cast(clean, pa.uint64()).to_numpy(zero_copy_only=False), ~ok.to_numpy(zero_copy_only=False)


def _chars(col) -> np.ndarray:
    """The bytes of all the values of a string column (a view, for cheap 'is X anywhere' tests)."""
    import pyarrow as pa
    arr = pa.concat_arrays(col.chunks) if isinstance(col, pa.ChunkedArray) else col
    if len(arr) == 0 or arr.buffers()[2] is None:
        return np.zeros(0, np.uint8)
    offsets = np.frombuffer(arr.buffers()[1], np.int32)[arr.offset: arr.offset + len(arr) + 1]
    return np.frombuffer(arr.buffers()[2], np.uint8)[offsets[0]: offsets[-1]]


def _has(col, chars: bytes) -> bool:
    table = np.zeros(256, bool)
    table[np.frombuffer(chars, np.uint8)] = True
    return bool(table[_chars(col)].any())


def _strip(col):
    """Values without surrounding white space (nulls as ''); a no-op pass when there is none."""
    import pyarrow as pa
    import pyarrow.compute as pc
    col = pa.concat_arrays(col.chunks) if isinstance(col, pa.ChunkedArray) else col
    if col.null_count:
        col = pc.fill_null(col, "")
    return pc.utf8_trim_whitespace(col) if _has(col, b" \t\r") else col


def _time_ns(col, unit: str) -> tuple[np.ndarray, np.ndarray, bool]:
    """Integer ns of time strings in ``unit``: exact for plain decimals; other numbers
    (exponent notation) through float64. Returns (ns, invalid mask, all exact)."""
    import pyarrow as pa
    import pyarrow.compute as pc
    scale = TIME_UNIT_NS[unit]
    s = _strip(col)
    if not _has(s, b".eE+-"):  # whole numbers only (ms/us/ns epochs): one cast
        try:
            ip = pc.cast(s, pa.int64()).to_numpy(zero_copy_only=False)
            if ip.max(initial=0) <= (2**63 - 1) // scale:
                return ip * np.int64(scale), np.zeros(len(ip), bool), True
        except (pa.ArrowInvalid, OverflowError):
            pass
    plain = pc.fill_null(pc.match_substring_regex(s, r"^[0-9]{1,19}(\.[0-9]*)?$"), False)
    intpart = pc.replace_substring_regex(s, r"\..*$", "")
    # 19 digits may exceed int64, and the integer part times the unit must fit too
    limit = str((2**63 - 1) // scale)
    fits = pc.or_(pc.less(pc.utf8_length(intpart), len(limit)),
                  pc.and_(pc.equal(pc.utf8_length(intpart), len(limit)), pc.less_equal(intpart, limit)))
    plain = pc.and_(plain, pc.fill_null(fits, False))
    s0 = pc.if_else(plain, s, "0")
    ip = pc.cast(pc.replace_substring_regex(s0, r"\..*$", ""), pa.int64()).to_numpy(zero_copy_only=False)
    frac = pc.replace_substring_regex(s0, r"^[0-9]*\.?", "")  # fraction digits ('' if none)
    f9 = pc.cast(pc.utf8_rpad(pc.utf8_slice_codeunits(frac, 0, 9), 9, "0"), pa.int64()).to_numpy(zero_copy_only=False)
    ns = ip * np.int64(scale) + (f9 * np.int64(scale)) // np.int64(10**9)
    plain = plain.to_numpy(zero_copy_only=False)
    bad = ~plain
    exact = True
    if bad.any():  # e.g. 1.6981872e12: float, not exact
        idx = np.flatnonzero(bad)
        sub = pc.take(s, pa.array(idx))
        ok = pc.fill_null(pc.match_substring_regex(sub, r"^[+]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?$"),
                          False).to_numpy(zero_copy_only=False)
        if ok.any():
            vals = pc.cast(pc.take(sub, pa.array(np.flatnonzero(ok))), pa.float64()).to_numpy(zero_copy_only=False)
            fit = np.abs(vals) < 2.0**63 / scale  # 1e300 s is a bad time, not int64's wrap-around
            where = idx[ok][fit]
            ns[where] = np.round(vals[fit] * scale).astype(np.int64)
            bad[where] = False
            exact = False
    return ns, bad, exact


# ---------------------------------------------------------------------------------------------

def _frame_table_encoding(path, file: str) -> str:
    """The text encoding of a frame table for Arrow's reader: a BOM or UTF-16 NUL pattern
    (text_decode.detect_encoding), else UTF-8; binary content is a ``corrupt_file`` error."""
    from ingest.readers.text_decode import detect_encoding
    with open(path, "rb") as fh:
        head = fh.read(4096)
    enc = detect_encoding(head)
    if enc == "binary":
        raise error("corrupt_file", "binary content (NUL bytes) in a CAN frame table, and not UTF-16 either",
                    file=file)
    return {"utf-8-sig": "utf-8", "cp1252": "utf-8", "latin-1": "utf-8"}.get(enc, enc)


def read_csv_frames(path, layout: FrameLayout, file: str):
    """All frames of a CAN CSV/TSV log.

    Returns ``(t_s, ids, extended, dlc, data uint8[N, W], problems, meta)``: ``t_s`` relative
    to the first frame when the log has absolute (epoch) time, else the logger's own clock;
    ``meta['start_time_ns']`` the first frame's absolute time (integer ns since the Unix epoch,
    exact when the file writes plain decimals), or None for a relative clock. Rows that cannot
    be read (bad time, id, length or data) are dropped and reported with their line numbers.
    """
    import pyarrow as pa
    import pyarrow.compute as pc
    import pyarrow.csv as pacsv
    problems: list[Problem] = []
    skipped: list[int | None] = []

    def on_invalid(row):
        skipped.append(row.number)
        return "skip"

    cols = [layout.time_column, layout.id_column, layout.dlc_column, layout.data_column,
            *layout.data_columns, None if layout.extended == "auto" else layout.extended]
    cols = [c for c in cols if c is not None]
    names = None
    if not layout.header:
        width = max(c for c in cols if isinstance(c, int)) + 1 if any(isinstance(c, int) for c in cols) else 1
        names = [f"f{i}" for i in range(width)]
    enc = _frame_table_encoding(path, file)
    try:
        ro = pacsv.ReadOptions(skip_rows=layout.skip_rows, column_names=names, block_size=1 << 24, encoding=enc)
        if names is None:  # header row: read its names first to check the profile's columns
            probe = pacsv.ReadOptions(skip_rows=layout.skip_rows, block_size=1 << 16, encoding=enc)
            head = pacsv.open_csv(path, read_options=probe, parse_options=pacsv.ParseOptions(
                delimiter=layout.delimiter, invalid_row_handler=lambda row: "skip"))
            header = [f.name for f in head.schema]
            head.close()
        else:
            header = names
        missing = [c for c in cols if (c not in header if isinstance(c, str) else c >= len(header))]
        if missing and names is None:
            raise error("missing_channel", f"column(s) {missing} named in the profile's 'frames' block are not in "
                        f"the header row (found {header[:12]}{' …' if len(header) > 12 else ''})", file=file)
        keep = [c if isinstance(c, str) and names is None else (header[c] if isinstance(c, int) else c) for c in cols]
        tab = pacsv.read_csv(
            path, read_options=ro,
            parse_options=pacsv.ParseOptions(delimiter=layout.delimiter, invalid_row_handler=on_invalid),
            convert_options=pacsv.ConvertOptions(column_types={c: pa.string() for c in keep},
                                                 include_columns=list(dict.fromkeys(keep)),
                                                 strings_can_be_null=False))
    except pa.ArrowInvalid as exc:
        raise error("bad_file", f"not a readable CAN frame table ({layout.delimiter!r}-delimited): "
                    f"{str(exc).splitlines()[0]}", file=file) from None
    except UnicodeDecodeError as exc:
        raise error("bad_encoding", f"CAN frame table is not valid {enc} text ({exc.reason} at byte {exc.start}); "
                    "a frame log is ASCII, UTF-8 or UTF-16/32 with a BOM", file=file) from None

    def get(c):
        return tab.column(header[c] if isinstance(c, int) else c)

    n = tab.num_rows
    first_line = layout.skip_rows + (2 if layout.header else 1)  # 1-based text line of row 0
    if skipped:
        where = [x for x in skipped if x is not None]
        problems.append(Problem("warning", "bad_row", f"{len(skipped)} row(s) with the wrong number of fields "
                                "dropped" + (f" (first at line {min(where)})" if where else ""), file=file,
                                row=min(where) if where else None, row_kind="line"))
    if n == 0:
        raise error("no_data", "no CAN frames (no data rows)", file=file)
    bad = np.zeros(n, bool)
    why: dict[str, np.ndarray] = {}

    ns, b, exact = _time_ns(get(layout.time_column), layout.time_unit)
    why["time"] = b
    # id: optional 0x prefix; a trailing 'x' (Vector style) marks an extended id
    s = _strip(get(layout.id_column))
    marks = _has(s, b"xXhH")
    ext_mark = None
    if marks:
        s = pc.replace_substring_regex(s, "^0[xX]", "")
    if layout.id_base == 16:
        if marks:
            ext_mark = pc.ends_with(pc.utf8_lower(s), "x").to_numpy(zero_copy_only=False)
            s = pc.replace_substring_regex(s, "[xXhH]$", "")
        ids, b = _hex_values(s, 8)
    else:
        ids, b = _dec_values(s, 10)
    b |= ids > 0xFFFFFFFF
    why["id"] = b
    eff = (ids & np.uint64(0x80000000)) != 0  # SocketCAN-style EFF flag in bit 31
    ids = (ids & np.uint64(0x1FFFFFFF)).astype(np.uint32)
    if layout.extended == "auto":
        ext = eff | (ids > 0x7FF) | (ext_mark if ext_mark is not None else False)
    else:
        e = pc.utf8_lower(_strip(get(layout.extended)))
        ext = pc.is_in(e, pa.array(["1", "true", "x", "e", "ext", "extended", "yes"])).to_numpy(zero_copy_only=False)
        ext |= eff
    # data
    if layout.data_column is not None:
        d = _strip(get(layout.data_column))
        if _has(d, b" \t:.-"):
            d = pc.replace_substring_regex(d, r"[\s:.\-]", "")
        ln = pc.utf8_length(d).to_numpy(zero_copy_only=False)
        nbytes = (ln + 1) // 2
        b = (ln > 2 * MAX_DATA_BYTES)
        if layout.data_pad == "none":
            b |= (ln % 2) == 1
        width = int(min(max(ln.max(initial=0), 2), 2 * MAX_DATA_BYTES))
        width += width % 2
        d = pc.if_else(pa.array(b), "", d)
        nib = _HEX[_fixed(pc.utf8_rpad(d, width, "0"), width)]
        b |= (nib == 255).any(axis=1)
        nib = np.where(nib == 255, 0, nib)
        data = ((nib[:, 0::2] << 4) | nib[:, 1::2]).astype(np.uint8)
        data_chars = ln
    else:
        nb = len(layout.data_columns)
        data = np.zeros((n, nb), np.uint8)
        b = np.zeros(n, bool)
        present = np.zeros((n, nb), bool)
        for k, c in enumerate(layout.data_columns):
            v = _strip(get(c))
            v = pc.replace_substring_regex(v, "^0[xX]", "")
            present[:, k] = pc.greater(pc.utf8_length(v), 0).to_numpy(zero_copy_only=False)
            vals, bk = (_hex_values(v, 2) if layout.data_base == 16 else _dec_values(v, 3))
            bk &= present[:, k]
            b |= bk | (vals > 255)
            data[:, k] = np.where(present[:, k], vals, 0).astype(np.uint8)
        # bytes present up to the first empty column
        nbytes = np.where(present.all(axis=1), nb, np.argmin(present, axis=1))
        data_chars = None
    why["data"] = b
    # dlc: the frame's number of data bytes
    if layout.dlc_column is not None:
        dv, b = _dec_values(_strip(get(layout.dlc_column)), 2)
        b |= dv > MAX_DATA_BYTES
        why["dlc"] = b
        dlc = np.minimum(dv, MAX_DATA_BYTES).astype(np.int64)
        short = (nbytes < dlc) & ~b & ~why["data"]
        if dlc.max(initial=0) > data.shape[1]:
            data = np.pad(data, ((0, 0), (0, int(dlc.max()) - data.shape[1])))
        if layout.data_column is not None and layout.data_pad == "left" and short.any():
            # the logger printed the payload as a number: leading zero nibbles are missing
            data, fixed = _left_pad(data, data_chars, dlc, short)
            short &= ~fixed
        why["dlc_data"] = short
    else:
        dlc = nbytes.astype(np.int64)
    for m in why.values():
        bad |= m
    if bad.any():
        labels = {"time": "time not a number", "id": "bad id", "data": "bad data", "dlc": "bad length",
                  "dlc_data": "fewer data bytes than the length column says"}
        parts = [f"{int(m.sum())} {labels[k]}" for k, m in why.items() if m.any()]
        i = int(np.flatnonzero(bad)[0])
        problems.append(Problem("warning", "bad_frame", f"{int(bad.sum())} of {n} frame row(s) dropped "
                                f"({', '.join(parts)}); first at line {first_line + i}", file=file,
                                row=first_line + i, row_kind="line"))
        ok = ~bad
        ns, ids, ext, dlc, data = ns[ok], ids[ok], ext[ok], dlc[ok], data[ok]
    if len(ns) == 0:
        raise error("no_data", f"none of the {n} rows is a readable CAN frame", file=file)
    epoch = layout.epoch == "true" or (layout.epoch == "auto" and ns[0] >= EPOCH_MIN_S * 10**9)
    meta = {"can_frames": len(ns), "time_exact": exact, "start_time_ns": int(ns[0]) if epoch else None,
            "time_origin_s": 0.0}
    t = (ns - ns[0]).astype(np.float64) / 1e9 if epoch else ns.astype(np.float64) / 1e9
    if data.shape[1] < 8:
        data = np.pad(data, ((0, 0), (0, 8 - data.shape[1])))
    return t, ids, np.asarray(ext, bool), dlc.astype(np.uint8), data, problems, meta


def _left_pad(data: np.ndarray, chars: np.ndarray, dlc: np.ndarray, rows: np.ndarray):
    """Re-align payloads whose hex text lost leading zeros: the text's nibbles are moved right
    so that it ends at byte ``dlc``. Returns (data, rows fixed)."""
    out = data.copy()
    fixed = np.zeros(len(data), bool)
    for d in np.unique(dlc[rows]):
        sel = rows & (dlc == d)
        if d == 0:
            continue
        for c in np.unique(chars[sel]):
            r = np.flatnonzero(sel & (chars == c))
            # nibble string of the text (c nibbles), right-aligned into 2*d nibbles
            nib = np.empty((len(r), 2 * out.shape[1]), np.uint8)
            nib[:, 0::2], nib[:, 1::2] = data[r] >> 4, data[r] & 0x0F
            text = nib[:, :c]
            full = np.zeros((len(r), 2 * int(d)), np.uint8)
            full[:, 2 * int(d) - c:] = text
            padded = np.zeros((len(r), out.shape[1]), np.uint8)
            padded[:, :int(d)] = (full[:, 0::2] << 4) | full[:, 1::2]
            out[r] = padded
            fixed[r] = True
    return out, fixed
