"""The plausible time span of a log: one bad timestamp (a frame +1e5 s past the rest, a CSV row
+1e6 s ahead) must not stretch a run's time base.

The sorted timestamps are split where consecutive samples are more than ``max(MIN_BREAK_S,
BREAK_FACTOR x median sample step)`` apart; the segment holding most samples is the log's span
and samples outside it are rejected (the caller reports them). A real logger does not fall
silent for ten minutes inside one file and then resume; a gap that long is a clock fault or a
second session, and either way it is not one run.
"""
from __future__ import annotations

import numpy as np

MIN_BREAK_S = 600.0  # a silence longer than this inside one log is a break (s)
BREAK_FACTOR = 1e4  # ... or longer than this many median sample steps, if that is longer


def plausible_mask(t) -> tuple[np.ndarray, str]:
    """(keep mask in the order of ``t``, description of the kept span). Non-finite times are
    never kept. All True (and "") when the log has no break."""
    t = np.asarray(t, dtype=np.float64)
    keep = np.isfinite(t)
    if keep.sum() < 2:
        return keep, ""
    if keep.all() and not (t[1:] < t[:-1]).any():  # already in order (the usual log): no sort, no copy
        o, ts = None, t
    else:
        idx = np.flatnonzero(keep)
        o = idx[np.argsort(t[idx], kind="stable")]
        ts = t[o]
    dt = np.diff(ts)
    pos = dt[dt > 0]
    step = float(np.median(pos)) if len(pos) else 0.0
    del pos
    limit = max(MIN_BREAK_S, BREAK_FACTOR * step)
    cuts = np.flatnonzero(dt > limit)
    if len(cuts) == 0:
        if keep.all():
            return keep, ""
        return keep, "non-finite"
    bounds = np.concatenate([[0], cuts + 1, [len(ts)]])
    sizes = np.diff(bounds)
    j = int(np.argmax(sizes))
    lo, hi = int(bounds[j]), int(bounds[j + 1])
    out = np.zeros(len(t), bool)
    out[slice(lo, hi) if o is None else o[lo:hi]] = True
    return out, (f"kept {ts[lo]:.6f}..{ts[hi - 1]:.6f} s; a gap over {limit:.6g} s separates the rest")
