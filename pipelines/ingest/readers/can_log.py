"""Raw CAN logs read by python-can (candump ``.log``, Vector ``.asc`` / ``.blf``) and decoded
with a DBC by the vectorised decoder (``pipelines.ingest.candecode``)."""
from __future__ import annotations

import numpy as np

from ..candecode import compile_database, decode_frames, load_dbc
from ..problems import Problem, error
from .series import table_from_series

DEFAULT_RATE_HZ = 100.0
SUFFIXES = {".log": "candump", ".asc": "asc", ".blf": "blf"}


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
    data = np.frombuffer(b"".join(payload), np.uint8).reshape(n, 64) if n else np.zeros((0, 64), np.uint8)
    return (np.asarray(ts, np.float64), np.asarray(ids, np.uint32), np.asarray(ext, bool),
            np.asarray(dlcs, np.uint8), data, problems)


def read_can_log(path, profile, file: str, dbc_path=None, dbc_file: str | None = None):
    """Decode a raw CAN log into a RawTable on a uniform grid (``profile.resample_hz``, default 100 Hz)."""
    if dbc_path is None:
        raise error("missing_dbc", "a raw CAN log needs a DBC (set 'dbc' in testday.yaml or the logger profile)",
                    file=file)
    db = load_dbc(dbc_path, dbc_file or str(dbc_path))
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
