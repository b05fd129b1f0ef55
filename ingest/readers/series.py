"""Turning per-signal series (CAN messages, MF4 channel groups) into one RawTable."""
from __future__ import annotations

import numpy as np

from ingest import resample
from ingest.problems import Problem
from ingest.readers.base import RawTable
from ingest.schema import spec_for
from ingest.timespan import plausible_mask


def _plausible_series(series: dict, problems: list, file, consume: bool = False) -> dict:
    """Samples of a series outside its plausible time span (``ingest.timespan``) are
    dropped and reported, so one bad timestamp never stretches the resampling grid.
    ``consume``: ``series`` is emptied (the new dict holds the only references)."""
    out = {}
    for name in list(series):
        t, v = series.pop(name) if consume else series[name]
        keep, why = plausible_mask(t)
        if not keep.all():
            bad = np.flatnonzero(~keep)
            problems.append(Problem("warning", "implausible_time", f"{len(bad)} sample(s) outside the channel's "
                                    f"plausible time span ({why}) are dropped: {float(np.asarray(t)[bad[0]]):.6f} s"
                                    f"{' …' if len(bad) > 1 else ''}", file=file, channel=name,
                                    row=int(bad[0]), row_kind="sample"))
            t, v = np.asarray(t)[keep], np.asarray(v)[keep]
        out[name] = (t, v)
    return out


def table_from_series(series: dict, units: dict, profile, *, grid=None, meta=None, problems=None,
                      source_kind: str = "series", rate_hz: float | None = None, file: str | None = None,
                      consume: bool = False) -> RawTable:
    """Align ``series`` (name -> (t_s, values)) onto ``grid`` or a grid at ``profile.resample_hz``
    (default: the timestamps of the longest series). Interpolation per channel follows the
    canonical target's spec (hold for counters, event for beacons, linear otherwise; integer
    CAN values from DBC-decoded logs are held). ``consume``: ``series`` is emptied and each
    series let go once it is aligned (memory: a long log's series and grid columns are never
    all held at once)."""
    problems = list(problems or [])
    series = _plausible_series(series, problems, file, consume)
    nonempty = {k: v for k, v in series.items() if len(v[0])}
    rate_hz = rate_hz or profile.resample_hz
    if grid is None:
        if rate_hz:
            # start when every mapped channel has had a value (a logger's start-up), else at the first
            mapped = [v for k, v in nonempty.items() if profile.target_of(k) is not None] or list(nonempty.values())
            t0 = max(float(v[0][0]) for v in mapped)
            t1 = max(float(v[0][-1]) for v in nonempty.values())
            grid = resample.uniform_grid(t0, t1, rate_hz)
            del mapped
        else:
            grid = max(nonempty.values(), key=lambda v: len(v[0]))[0]
    del nonempty
    step = float(np.median(np.diff(grid))) if len(grid) > 1 else 1.0
    cols, notes = {}, {}
    for name in list(series):
        t, v = series.pop(name)  # this function's own dict: each series is let go once aligned
        t = np.asarray(t, dtype=np.float64)
        cm = profile.target_of(name)
        spec = spec_for(cm.name if cm else name)
        mode = spec.interp if spec is not None and spec.interp != "linear" else (
            "hold" if source_kind == "can" else "linear")
        if len(t) > 1 and np.any(np.diff(t) < 0):
            o = np.argsort(t, kind="stable")
            t, v = t[o], np.asarray(v)[o]
        timeout = profile.hold_timeout_s or resample.default_timeout(t, step)
        same = len(t) == len(grid) and np.array_equal(t, grid)
        cols[name] = np.asarray(v, dtype=np.float64) if same else resample.align(t, v, grid, mode, timeout)
        if not same:
            rate = f"{1.0 / step:.6g} Hz" if rate_hz else "the longest group's timestamps"
            notes[name] = f"{mode} onto {rate} (stale after {timeout:.3g} s)"
    return RawTable(time=np.asarray(grid, dtype=np.float64), time_name="time", time_unit="s", columns=cols,
                    units=dict(units), rows=np.arange(len(grid), dtype=np.int64), row_kind="sample",
                    meta=meta or {}, notes=notes, problems=problems)
