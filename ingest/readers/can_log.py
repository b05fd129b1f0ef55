"""Raw CAN logs (candump ``.log``, Vector ``.asc`` / ``.blf`` via python-can, CSV/TSV frame
tables via ``can_csv``) decoded with one or several DBCs by the vectorised decoder
(``ingest.candecode``)."""
from __future__ import annotations

import contextlib

import numpy as np

from ingest.candbc import load_dbcs
from ingest.candecode import decode_frames
from ingest.canframes import clean_frames
from ingest.problems import Problem, error
from ingest.readers.can_csv import EPOCH_MIN_S, read_csv_frames
from ingest.readers.series import table_from_series

DEFAULT_RATE_HZ = 100.0
SUFFIXES = {".log": "candump", ".asc": "asc", ".blf": "blf"}
CSV_SUFFIXES = (".csv", ".tsv", ".txt")


def _truncation(path, reader, n_frames: int, file: str) -> list[Problem]:
    """python-can stops quietly at the end of a cut-off .blf or .asc: check what the format
    itself promises (the BLF header's file size, the ASC end marker, a final newline)."""
    size = path.stat().st_size
    suffix = path.suffix.lower()
    if suffix == ".blf":
        promised = getattr(reader, "file_size", None)
        if promised and size < promised:
            return [Problem("warning", "truncated", f"file is {size} bytes but its header says {promised}: "
                            f"truncated after {n_frames} frames; frames up to there are used", file=file,
                            row=n_frames, row_kind="frame")]
    elif suffix == ".asc":
        with open(path, "rb") as fh:
            fh.seek(max(size - 200, 0))
            tail = fh.read()
        if b"End TriggerBlock" not in tail:
            return [Problem("warning", "truncated", f"no 'End TriggerBlock' at the end: truncated after "
                            f"{n_frames} frames? frames up to there are used", file=file, row=n_frames,
                            row_kind="frame")]
    elif size:
        with open(path, "rb") as fh:
            fh.seek(size - 1)
            if fh.read(1) != b"\n":
                return [Problem("warning", "truncated", "the last line has no newline: the log may be cut "
                                f"off in its last frame ({n_frames} frames read)", file=file, row=n_frames,
                                row_kind="frame")]
    return []


MAX_BAD_RECORDS = 10_000  # more bad records than this in one log: stop reading (the rest is garbage)


def _skipped_problem(n: int, row: int, why: str, row_kind: str, file: str) -> Problem:
    return Problem("warning", "can_records_skipped", f"{n} unreadable record(s) skipped, reading resumed after "
                   f"each (first at {row_kind} {row}: {why})", file=file, row=row, row_kind=row_kind)


def _resume(reader, suffix: str) -> bool:
    """Position ``reader`` after a bad record; False when it cannot go on. Text readers already
    stand on the next line; a BLF reader is moved to the next object signature ('LOBJ')."""
    if suffix != ".blf":
        return True
    fh = reader.file
    reader._tail, reader._pos = b"", 0
    pos, carry = fh.tell(), b""  # pos: file offset of carry[0]
    while True:
        chunk = fh.read(1 << 16)
        if not chunk:
            return False
        window = carry + chunk
        j = window.find(b"LOBJ")
        if j >= 0:
            fh.seek(pos + j)
            return True
        pos += len(window) - 3
        carry = window[-3:]


def read_frames(path, file: str):
    """All data frames of a log as arrays (t_s, id, extended, dlc, data uint8[N,64]) and problems.

    A file that breaks off (truncated, corrupt record) keeps the frames read so far and
    reports the frame index where reading stopped."""
    import can
    suffix = path.suffix.lower()
    if suffix not in SUFFIXES:
        raise error("wrong_format", f"unknown CAN log type {suffix!r}; expected one of {sorted(SUFFIXES)}", file=file)
    problems: list[Problem] = []
    ts, ids, ext, dlcs, payload = [], [], [], [], []
    try:
        reader = can.LogReader(str(path))
    except Exception as exc:  # noqa: BLE001 - any failure to open is this file's problem
        raise error("corrupt_file", f"python-can cannot open it: {exc}", file=file) from None
    skipped, first_bad = 0, None
    try:
        while True:  # a bad record is skipped and reading resumes after it (text: next line, BLF: next object)
            try:
                for msg in reader:
                    if msg.is_error_frame or msg.is_remote_frame:
                        continue
                    ts.append(msg.timestamp)
                    ids.append(msg.arbitration_id)
                    ext.append(msg.is_extended_id)
                    dlcs.append(len(msg.data))
                    payload.append(bytes(msg.data).ljust(64, b"\0"))
                break
            except Exception as exc:  # noqa: BLE001 - one corrupt record is skipped, not the rest of the log
                skipped += 1
                if first_bad is None:
                    first_bad = (len(ts), str(exc).splitlines()[0] if str(exc) else type(exc).__name__)
                if skipped > MAX_BAD_RECORDS or not _resume(reader, suffix):
                    problems.append(Problem("warning", "truncated", f"reading stopped after {len(ts)} frames "
                                            f"({skipped} bad record(s)); frames up to there are used",
                                            file=file, row=len(ts), row_kind="frame"))
                    break
    finally:
        with contextlib.suppress(Exception):
            reader.stop()
    if skipped and first_bad is not None:  # the first bad record is kept with the count
        problems.append(_skipped_problem(skipped, first_bad[0], first_bad[1], "frame", file))
    if suffix == ".asc":  # python-can passes over lines it cannot parse: count them (asc_audit.py)
        from ingest.readers.asc_audit import asc_bad_lines
        n_bad, line, why = asc_bad_lines(path)
        if n_bad and line is not None:  # the first bad line comes with the count
            problems.append(_skipped_problem(n_bad, line, why, "line", file))
    n = len(ts)
    problems += _truncation(path, reader, n, file)
    data = np.frombuffer(b"".join(payload), np.uint8).reshape(n, 64) if n else np.zeros((0, 64), np.uint8)
    return (np.asarray(ts, np.float64), np.asarray(ids, np.uint32), np.asarray(ext, bool),
            np.asarray(dlcs, np.uint8), data, problems)


_HEX = np.full(256, 255, np.uint8)
for _i, _c in enumerate(b"0123456789ABCDEF"):
    _HEX[_c] = _i
for _i, _c in enumerate(b"abcdef"):
    _HEX[_c] = 10 + _i
CAN_ERR_FLAG = 0x20000000
# one classic candump -l line: (seconds) interface ID#DATA (hex byte pairs, or R[dlc]) [R|T]
_CANDUMP_LINE = r"^\([0-9]+(\.[0-9]+)?\) \S+ [0-9A-Fa-f]{1,8}#(([0-9A-Fa-f]{2}){0,8}|[Rr][0-9]?)( [RTrt])?$"


def _fixed_width_bytes(arr, width: int) -> np.ndarray:
    """uint8[N, width] view of an Arrow string array whose every value is ``width`` bytes."""
    import pyarrow as pa
    arr = pa.concat_arrays(arr.chunks) if isinstance(arr, pa.ChunkedArray) else arr
    offsets = np.frombuffer(arr.buffers()[1], np.int32)[arr.offset: arr.offset + len(arr) + 1]
    if not np.all(np.diff(offsets) == width):
        raise ValueError("not fixed width")
    buf = np.frombuffer(arr.buffers()[2], np.uint8)
    return buf[offsets[0]: offsets[-1]].reshape(len(arr), width)


CANDUMP_BATCH_BYTES = 1 << 23  # lines parsed per block: the text's intermediates stay bounded by this


def read_candump_vectorised(path, file: str):
    """candump ``-l`` log (``(ts) iface ID#DATA [R|T]``) parsed with Arrow/numpy array
    operations (many times python-can's per-line reader), block by block (``CANDUMP_BATCH_BYTES``
    of text at a time: memory grows with the frames kept, 78 bytes each, not with the text).

    Returns the same arrays as :func:`read_frames` (the payload 8 bytes wide: classic CAN), or
    None when the file holds anything this
    fast path does not handle (CAN FD ``##``, odd columns or characters): the caller then reads
    it with python-can. Remote frames and error frames are skipped, as python-can does.
    """
    import pyarrow as pa
    import pyarrow.csv as pacsv
    try:  # one column per line (no tabs or quotes in candump), split on spaces by Arrow
        reader = pacsv.open_csv(path, read_options=pacsv.ReadOptions(column_names=["line"],
                                                                     block_size=CANDUMP_BATCH_BYTES),
                                parse_options=pacsv.ParseOptions(delimiter="\t", quote_char=False),
                                convert_options=pacsv.ConvertOptions(column_types={"line": pa.string()}))
    except (pa.ArrowInvalid, ValueError):
        return None
    parts, n_lines, n_bad, first_bad = [], 0, 0, None
    try:
        for batch in reader:
            out = _candump_block(batch.column(0))
            if out is None:
                return None
            arrays, bad, bad_text = out
            if len(bad):
                n_bad += len(bad)
                if first_bad is None:
                    first_bad = (n_lines + int(bad[0]) + 1, bad_text)
            n_lines += batch.num_rows
            parts.append(arrays)
    except (pa.ArrowInvalid, ValueError):
        return None
    finally:
        reader.close()
    if n_lines == 0 or not parts:
        return None
    problems = []
    if n_bad and first_bad is not None:  # a bad line is skipped and recorded; the lines after it are read
        problems.append(_skipped_problem(n_bad, first_bad[0], f"not a candump frame: {first_bad[1]!r}", "line",
                                         file))
    ts, ids, ext, dlc, data = (np.concatenate([p[k] for p in parts]) for k in range(5))
    if len(ts) == 0:
        return None
    # classic frames only here: 8 payload bytes a frame, not 64 (the decoder pads what it reads)
    return ts, ids, ext, dlc, data, problems


def _candump_block(lines):
    """One block of candump lines -> ((t, id, ext, dlc, data uint8[n, 8]) of its data frames,
    indices of its bad lines, the first bad line's text), or None (the fast path cannot read it)."""
    import pyarrow as pa
    import pyarrow.compute as pc
    if pc.any(pc.match_substring_regex(lines, r"^\([0-9.]+\) \S+ [0-9A-Fa-f]{1,8}##")).as_py():
        return None  # CAN FD: python-can reads it
    good = pc.match_substring_regex(lines, _CANDUMP_LINE)
    ok = good.to_numpy(zero_copy_only=False)
    bad = np.flatnonzero(~ok)
    bad_text = str(lines[int(bad[0])].as_py())[:60] if len(bad) else ""
    if len(bad):
        lines = pc.filter(lines, good)
    empty = (np.zeros(0), np.zeros(0, np.uint32), np.zeros(0, bool), np.zeros(0, np.uint8), np.zeros((0, 8), np.uint8))
    if len(lines) == 0:
        return empty, bad, bad_text
    fields = pc.split_pattern(lines, " ")
    ts_s, frame = pc.list_element(fields, 0), pc.list_element(fields, 2)
    try:
        ts = pc.cast(pc.utf8_slice_codeunits(ts_s, 1, -1), pa.float64()).to_numpy()
        parts = pc.split_pattern(frame, "#", max_splits=1)
        ids_s = pc.list_element(parts, 0)
        rest = pc.list_element(parts, 1)
        remote = pc.starts_with(pc.utf8_upper(rest), "R").to_numpy(zero_copy_only=False)
        rest = pc.if_else(pc.starts_with(pc.utf8_upper(rest), "R"), "", rest)
        ext = pc.greater(pc.utf8_length(ids_s), 3).to_numpy(zero_copy_only=False)
        nlen = pc.utf8_length(rest).to_numpy(zero_copy_only=False)
        idn = _HEX[_fixed_width_bytes(pc.utf8_lpad(ids_s, 8, "0"), 8)]
        nib = _HEX[_fixed_width_bytes(pc.utf8_rpad(rest, 16, "0"), 16)]
    except (pa.ArrowInvalid, ValueError):
        return None
    if (idn == 255).any() or (nib == 255).any():
        return None
    ids = np.zeros(len(ts), np.uint64)
    for k in range(8):
        ids = (ids << np.uint64(4)) | idn[:, k].astype(np.uint64)
    ids = ids.astype(np.uint32)
    keep = ~remote & ((ids & CAN_ERR_FLAG) == 0)
    data8 = ((nib[:, 0::2] << 4) | nib[:, 1::2]).astype(np.uint8)
    dlc = (nlen // 2).astype(np.uint8)
    return (ts[keep], ids[keep], ext[keep], dlc[keep], data8[keep]), bad, bad_text


def dbc_list(dbc_path, dbc_file) -> tuple[list, list[str]]:
    """(paths, labels) of the DBCs given as one path or a list (labels default to the paths)."""
    if dbc_path is None:
        return [], []
    paths = list(dbc_path) if isinstance(dbc_path, (list, tuple)) else [dbc_path]
    labels = list(dbc_file) if isinstance(dbc_file, (list, tuple)) else ([dbc_file] if dbc_file else [])
    # labels padded with None past the paths, then cut to the paths' length: truncation is the point
    labels = [lab or str(p) for lab, p in zip(labels + [None] * len(paths), paths, strict=False)]
    return paths, labels


def start_time_ns_candump(path) -> int | None:
    """Exact absolute time (ns since the Unix epoch) of a candump log's first frame, from its
    text; None if the log's clock is not absolute (``candump -t z``/``-t d``)."""
    with open(path, "rb") as fh:
        for raw in fh:
            line = raw.strip()
            if line.startswith(b"(") and b")" in line:
                ts = line[1:line.index(b")")].decode("ascii", "replace")
                ip, _, frac = ts.partition(".")
                if not ip.isdigit() or (frac and not frac.isdigit()):
                    return None
                ns = int(ip) * 10**9 + int((frac + "0" * 9)[:9] or 0)
                return ns if ns >= EPOCH_MIN_S * 10**9 else None
    return None


def read_can_log(path, profile, file: str, dbc_path=None, dbc_file=None):
    """Decode a raw CAN log into a RawTable on a uniform grid (``profile.resample_hz``, default 100 Hz).

    ``dbc_path``/``dbc_file``: one DBC or a list, merged in order (first wins on an id clash,
    see ``ingest.candbc``). CSV/TSV frame logs are read as the profile's ``frames``
    block says; candump ``.log``, Vector ``.asc``/``.blf`` with python-can (candump through a
    vectorised fast path). ``meta['start_time_ns']`` is the absolute time of the first frame
    (the run's time origin) when the log has one.
    """
    paths, labels = dbc_list(dbc_path, dbc_file)
    if not paths:
        raise error("missing_dbc", "a raw CAN log needs a DBC (set 'dbc' in testday.yaml or the logger profile)",
                    file=file)
    dbcs = load_dbcs(paths, labels, file=file)
    suffix = path.suffix.lower()
    layout = getattr(profile, "frames", None)
    start_ns = None
    if layout is not None or suffix in CSV_SUFFIXES:
        if layout is None:
            raise error("bad_profile", f"a CAN frame table ({suffix}) needs a 'frames' block in the logger profile "
                        "(columns of time, id, dlc and data: see docs/data-schema.md, 'CAN frame logs: profile "
                        "options')", file=file)
        t, ids, ext, dlc, data, problems, extra = read_csv_frames(path, layout, file)
        problems = problems + _truncation(path, None, len(t), file)
        start_ns, origin = extra["start_time_ns"], 0.0
    else:
        fast = read_candump_vectorised(path, file) if suffix == ".log" else None
        if fast is not None:
            t, ids, ext, dlc, data, problems = fast
            problems = problems + _truncation(path, None, len(t), file)
        else:
            t, ids, ext, dlc, data, problems = read_frames(path, file)
        origin = float(t[0]) if len(t) else 0.0
        if len(t) and suffix == ".log":
            start_ns = start_time_ns_candump(path)
        elif len(t) and t[0] >= EPOCH_MIN_S:  # .blf / .asc with absolute timestamps (python-can floats: µs)
            start_ns = round(float(t[0]) * 1e6) * 1000
    if len(t) == 0:
        raise error("no_data", "no CAN data frames", file=file)
    first_t = float(t[0])
    t, ids, ext, dlc, data, cleaned = clean_frames(t, ids, ext, dlc, data, file)
    problems = problems + cleaned
    if layout is None and suffix not in CSV_SUFFIXES and float(t[0]) != first_t:
        # the first frame was an implausible time: the time origin is the first kept frame
        origin = float(t[0])
        start_ns = round(origin * 1e6) * 1000 if start_ns is not None and origin >= EPOCH_MIN_S else None
    if np.any(np.diff(t) < 0):
        back = np.flatnonzero(np.diff(t) < 0)
        i = int(back[0]) + 1
        problems.append(Problem("warning", "time_backwards", f"frame timestamps go backwards {len(back)} time(s) "
                                f"(first: {t[i]:.6f} s after {t[i - 1]:.6f} s); frames are ordered by time per "
                                "message", file=file, row=i, row_kind="frame"))
    dec = decode_frames(dbcs.plans, t, ids, data, dlc=dlc, extended=ext, file=file)
    problems = dbcs.problems + problems + dec.problems
    if not dec.series:
        raise error("no_data", f"none of the {len(t)} frames matched a message of the DBC(s) "
                    f"{', '.join(labels)}", file=file)
    meta = {"can_frames": len(t), "t0_unix_s": start_ns / 1e9 if start_ns is not None else float(t[0]),
            "time_origin_s": origin, "start_time_ns": start_ns, "dbc_files": labels,
            "unit_origin": {k: f"DBC {v}" for k, v in dbcs.signal_origin.items()}}
    del t, ids, ext, dlc, data  # the frames are decoded: let them go before the grid columns are built
    tab = table_from_series(dec.series, dec.units, profile, problems=problems, source_kind="can", file=file,
                            consume=True,
                            rate_hz=profile.resample_hz or DEFAULT_RATE_HZ, meta=meta)
    return tab
