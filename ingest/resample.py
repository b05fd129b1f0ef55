"""Bringing series with their own timestamps onto one time base (s).

``hold`` is what a logger does with a CAN value (last received, until it is stale);
``linear`` interpolates continuous signals; ``event`` maps pulses (lap beacon) to the
nearest sample. Beyond ``timeout_s`` from a source sample the result is NaN, so a lost
message shows as a gap instead of a frozen value.
"""
from __future__ import annotations

import numpy as np


def uniform_grid(t_start_s: float, t_end_s: float, rate_hz: float) -> np.ndarray:
    """Uniform time base from start to end (inclusive where it lands), s."""
    n = int(np.floor((t_end_s - t_start_s) * rate_hz + 1e-9)) + 1
    return t_start_s + np.arange(max(n, 0)) / rate_hz


def default_timeout(t_src: np.ndarray, grid_step_s: float) -> float:
    """Stale after 5 typical source periods (at least 1.5 grid steps), s."""
    if len(t_src) < 2:
        return 1.5 * grid_step_s
    return max(5.0 * float(np.median(np.diff(t_src))), 1.5 * grid_step_s)


def hold(t_src, v_src, grid, timeout_s: float) -> np.ndarray:
    """Zero-order hold of (t_src, v_src) at ``grid``; NaN before the first sample or when stale.
    Memory: the result and two temporaries of the grid's length, updated in place."""
    if not len(t_src):
        return np.full(len(grid), np.nan)
    idx = np.searchsorted(t_src, grid, side="right")
    idx -= 1
    ok = idx >= 0
    np.maximum(idx, 0, out=idx)
    out = np.asarray(v_src, dtype=np.float64)[idx]
    age = np.asarray(t_src, dtype=np.float64)[idx]
    del idx
    np.subtract(grid, age, out=age)  # grid - time of the held sample
    ok &= age <= timeout_s
    del age
    out[~ok] = np.nan
    return out


def linear(t_src, v_src, grid, timeout_s: float) -> np.ndarray:
    """Linear interpolation; NaN outside the source span or across source gaps > timeout."""
    if len(t_src) == 0:
        return np.full(len(grid), np.nan)
    v = np.asarray(v_src, dtype=np.float64)
    out = np.interp(grid, t_src, v)
    hi = np.searchsorted(t_src, grid, side="left")
    lo = np.clip(hi - 1, 0, len(t_src) - 1)
    hi_c = np.clip(hi, 0, len(t_src) - 1)
    gap = t_src[hi_c] - t_src[lo]
    bad = (grid < t_src[0] - 1e-12) | (grid > t_src[-1] + 1e-12) | (gap > timeout_s)
    # exact hits have hi pointing at the sample itself: never a gap
    exact = (t_src[hi_c] == grid)
    out[bad & ~exact] = np.nan
    # NaN in the source spreads to its neighbours through interp: keep it explicit
    return out


def event(t_src, v_src, grid) -> np.ndarray:
    """1 at the grid sample nearest each source sample with value > 0.5, else 0."""
    out = np.zeros(len(grid))
    if len(t_src) == 0 or len(grid) == 0:
        return out
    hits = np.asarray(t_src)[np.asarray(v_src, dtype=np.float64) > 0.5]
    if len(hits):
        j = np.clip(np.searchsorted(grid, hits), 1, len(grid) - 1)
        j = np.where(np.abs(grid[j - 1] - hits) <= np.abs(grid[j] - hits), j - 1, j)
        inside = (hits >= grid[0] - 1e-9) & (hits <= grid[-1] + 1e-9)
        out[j[inside]] = 1.0
    return out


def align(t_src, v_src, grid, mode: str, timeout_s: float) -> np.ndarray:
    """Dispatch on ``mode`` ('linear' | 'hold' | 'event')."""
    if mode == "hold":
        return hold(t_src, v_src, grid, timeout_s)
    if mode == "event":
        return event(t_src, v_src, grid)
    return linear(t_src, v_src, grid, timeout_s)
