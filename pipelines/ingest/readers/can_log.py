"""Raw CAN logs read by python-can (candump ``.log``, Vector ``.asc`` / ``.blf``) and decoded
with a DBC by the vectorised decoder (``pipelines.ingest.candecode``)."""
from __future__ import annotations

import numpy as np

from ..candecode import compile_database, decode_frames, load_dbc
from ..problems import Problem, error
from .series import table_from_series

DEFAULT_RATE_HZ = 100.0
SUFFIXES = {".log": "candump", ".asc": "asc", ".blf": "blf"}


def _truncation(path, reader, n_frames: int, file: str) -> list[Problem]:
    """python-can stops quietly at the end of a cut-off .blf or .asc: check what the format
    itself promises (the BLF header's file size, the ASC end marker, a final newline)."""
    size = path.stat().st_size
    suffix = path.suffix.lower()
    where = {"file": file, "row": n_frames, "row_kind": "frame"}
    if suffix == ".blf":
        promised = getattr(reader, "file_size", None)
        if promised and size < promised:
            return [Problem("warning", "truncated", f"file is {size} bytes but its header says {promised}: "
                            f"truncated after {n_frames} frames; frames up to there are used", **where)]
    elif suffix == ".asc":
        with open(path, "rb") as fh:
            fh.seek(max(size - 200, 0))
            tail = fh.read()
        if b"End TriggerBlock" not in tail:
            return [Problem("warning", "truncated", f"no 'End TriggerBlock' at the end: truncated after "
                            f"{n_frames} frames? frames up to there are used", **where)]
    elif size:
        with open(path, "rb") as fh:
            fh.seek(size - 1)
            if fh.read(1) != b"\n":
                return [Problem("warning", "truncated", "the last line has no newline: the log may be cut "
                                f"off in its last frame ({n_frames} frames read)", **where)]
    return []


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
    except Exception as exc:
        raise error("corrupt_file", f"python-can cannot open it: {exc}", file=file) from None
    try:
        for msg in reader:
            if msg.is_error_frame or msg.is_remote_frame:
                continue
            ts.append(msg.timestamp)
            ids.append(msg.arbitration_id)
            ext.append(msg.is_extended_id)
            dlcs.append(len(msg.data))
            payload.append(bytes(msg.data).ljust(64, b"\0"))
    except Exception as exc:
        problems.append(Problem("warning", "truncated", f"reading stopped after {len(ts)} frames: "
                                f"{str(exc).splitlines()[0] if str(exc) else type(exc).__name__}; frames up to "
                                "there are used", file=file, row=len(ts), row_kind="frame"))
    finally:
        try:
            reader.stop()
        except Exception:
            pass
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


def _fixed_width_bytes(arr, width: int) -> np.ndarray:
    """uint8[N, width] view of an Arrow string array whose every value is ``width`` bytes."""
    import pyarrow as pa
    arr = pa.concat_arrays(arr.chunks) if isinstance(arr, pa.ChunkedArray) else arr
    offsets = np.frombuffer(arr.buffers()[1], np.int32)[arr.offset: arr.offset + len(arr) + 1]
    if not np.all(np.diff(offsets) == width):
        raise ValueError("not fixed width")
    buf = np.frombuffer(arr.buffers()[2], np.uint8)
    return buf[offsets[0]: offsets[-1]].reshape(len(arr), width)


def read_candump_vectorised(path, file: str):
    """candump ``-l`` log (``(ts) iface ID#DATA [R|T]``) parsed with Arrow/numpy array
    operations (many times python-can's per-line reader).

    Returns the same arrays as :func:`read_frames`, or None when the file holds anything this
    fast path does not handle (CAN FD ``##``, odd columns or characters): the caller then reads
    it with python-can. Remote frames and error frames are skipped, as python-can does.
    """
    import pyarrow as pa
    import pyarrow.compute as pc
    import pyarrow.csv as pacsv
    try:  # one column per line (no tabs or quotes in candump), split on spaces by Arrow
        tab = pacsv.read_csv(path, read_options=pacsv.ReadOptions(column_names=["line"]),
                             parse_options=pacsv.ParseOptions(delimiter="\t", quote_char=False),
                             convert_options=pacsv.ConvertOptions(column_types={"line": pa.string()}))
        fields = pc.split_pattern(tab.column("line"), " ")
        nf = pc.list_value_length(fields)
        if not pc.all(pc.or_(pc.equal(nf, 3), pc.equal(nf, 4))).as_py():
            return None
    except (pa.ArrowInvalid, ValueError):
        return None
    if tab.num_rows == 0:
        return None
    ts_s, frame = pc.list_element(fields, 0), pc.list_element(fields, 2)
    try:
        if not (pc.all(pc.starts_with(ts_s, "(")).as_py() and pc.all(pc.ends_with(ts_s, ")")).as_py()):
            return None
        ts = pc.cast(pc.utf8_slice_codeunits(ts_s, 1, -1), pa.float64()).to_numpy()
        parts = pc.split_pattern(frame, "#", max_splits=1)
        if not pc.all(pc.equal(pc.list_value_length(parts), 2)).as_py():
            return None
        ids_s = pc.list_element(parts, 0)
        rest = pc.list_element(parts, 1)
        if pc.any(pc.starts_with(rest, "#")).as_py() or pc.max(pc.utf8_length(ids_s)).as_py() > 8:
            return None  # CAN FD
        remote = pc.starts_with(pc.utf8_upper(rest), "R").to_numpy(zero_copy_only=False)
        rest = pc.if_else(pc.starts_with(pc.utf8_upper(rest), "R"), "", rest)
        ext = pc.greater(pc.utf8_length(ids_s), 3).to_numpy(zero_copy_only=False)
        nlen = pc.utf8_length(rest).to_numpy(zero_copy_only=False)
        if np.any(nlen % 2) or nlen.max(initial=0) > 16:
            return None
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
    data = np.zeros((len(ts), 64), np.uint8)
    data[:, :8] = (nib[:, 0::2] << 4) | nib[:, 1::2]
    dlc = (nlen // 2).astype(np.uint8)
    return ts[keep], ids[keep], ext[keep], dlc[keep], data[keep], []


def read_can_log(path, profile, file: str, dbc_path=None, dbc_file: str | None = None):
    """Decode a raw CAN log into a RawTable on a uniform grid (``profile.resample_hz``, default 100 Hz)."""
    if dbc_path is None:
        raise error("missing_dbc", "a raw CAN log needs a DBC (set 'dbc' in testday.yaml or the logger profile)",
                    file=file)
    db = load_dbc(dbc_path, dbc_file or str(dbc_path))
    fast = read_candump_vectorised(path, file) if path.suffix.lower() == ".log" else None
    if fast is not None:
        t, ids, ext, dlc, data, problems = fast
        problems = problems + _truncation(path, None, len(t), file)
    else:
        t, ids, ext, dlc, data, problems = read_frames(path, file)
    if len(t) == 0:
        raise error("no_data", "no CAN data frames", file=file)
    if np.any(np.diff(t) < 0):
        i = int(np.flatnonzero(np.diff(t) < 0)[0]) + 1
        problems.append(Problem("warning", "time_backwards", f"frame timestamps go backwards ({t[i]:.6f} s after "
                                f"{t[i - 1]:.6f} s); frames are ordered by time per message", file=file,
                                row=i, row_kind="frame"))
    dec = decode_frames(compile_database(db), t, ids, data, dlc=dlc, extended=ext, file=file)
    problems += dec.problems
    if not dec.series:
        raise error("no_data", f"none of the {len(t)} frames matched a message of the DBC", file=file)
    tab = table_from_series(dec.series, dec.units, profile, problems=problems, source_kind="can",
                            rate_hz=profile.resample_hz or DEFAULT_RATE_HZ,
                            meta={"can_frames": int(len(t)), "t0_unix_s": float(t[0]), "time_origin_s": float(t[0])})
    return tab
