"""ASAM MDF 4 (MF4) through asammdf: decoded signals, or raw CAN bus logging decoded with a
DBC by asammdf's own ``extract_bus_logging`` (vectorised per message)."""
from __future__ import annotations

import gc
import logging
import sys

import numpy as np

from ..problems import Problem, error
from .series import table_from_series

DEFAULT_CAN_RATE_HZ = 100.0


def _is_bus_logging(mdf) -> bool:
    from asammdf.blocks import v4_constants as v4c
    for g in mdf.groups:
        if g.channel_group.flags & v4c.FLAG_CG_BUS_EVENT and any(
                ch.name == "CAN_DataFrame" for ch in g.channels):
            return True
    return False


def _open(MDF, path):
    """(MDF, None) or (None, reason). asammdf leaves a half-built MDF behind when it rejects a
    file, whose ``__del__`` then fails; it is collected here, with that known noise muted."""
    try:
        return MDF(str(path)), None
    except Exception as exc:
        why = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    hook = sys.unraisablehook
    sys.unraisablehook = lambda unraisable: None
    try:
        gc.collect()
    finally:
        sys.unraisablehook = hook
    return None, why


def read_mf4(path, profile, file: str, dbc_path=None, dbc_file: str | None = None):
    """Read an MF4 file into a RawTable (s); bus-logging files need a DBC."""
    from asammdf import MDF
    logging.getLogger("asammdf").setLevel(logging.ERROR)
    problems: list[Problem] = []
    mdf, why = _open(MDF, path)
    if mdf is None:
        raise error("corrupt_file", f"not a readable MF4 file: {why}", file=file)
    meta = {"mdf_version": str(mdf.version)}
    try:
        meta["start_time"] = mdf.header.start_time.isoformat()
    except Exception:
        pass
    try:
        bus = _is_bus_logging(mdf)
        if bus:
            if dbc_path is None:
                raise error("missing_dbc", "raw CAN bus logging needs a DBC (set 'dbc' in testday.yaml "
                            "or the logger profile)", file=file)
            from ..candecode import load_dbc
            load_dbc(dbc_path, dbc_file or str(dbc_path))  # precise error for a bad DBC
            n_frames = sum(int(g.channel_group.cycles_nr) for g in mdf.groups)
            mdf = mdf.extract_bus_logging({"CAN": [(str(dbc_path), 0)]})
            meta["can_frames"] = n_frames
        series, units, seen = {}, {}, set()
        for sig in mdf.iter_channels():
            name = sig.name
            if name in seen:
                problems.append(Problem("warning", "duplicate_channel", "channel name appears in several groups; "
                                        "the first is used", file=file, channel=name))
                continue
            seen.add(name)
            s = sig.samples
            if s.dtype.kind not in "iufb" or s.ndim != 1:
                problems.append(Problem("info", "non_numeric", f"channel of dtype {s.dtype} is not numeric; "
                                        "not ingested", file=file, channel=name))
                continue
            series[name] = (np.asarray(sig.timestamps, dtype=np.float64), s.astype(np.float64))
            units[name] = sig.unit or None
    except Exception as exc:
        from ..problems import IngestError
        if isinstance(exc, IngestError):
            raise
        raise error("corrupt_file", f"cannot read signals (truncated or corrupt MF4?): "
                    f"{str(exc).splitlines()[0] if str(exc) else type(exc).__name__}", file=file) from None
    finally:
        try:
            mdf.close()
        except Exception:
            pass
    if not series:
        msg = "no CAN frame matched the DBC" if bus else "no numeric channels"
        raise error("no_data", msg, file=file)
    return table_from_series(series, units, profile, meta=meta, problems=problems,
                             source_kind="can" if bus else "mf4",
                             rate_hz=profile.resample_hz or (DEFAULT_CAN_RATE_HZ if bus else None))
