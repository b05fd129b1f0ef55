"""Gear-ratio sweeps for several friction coefficients (guide, "Gear Ratio Optimization").

The optimum of a ratio sweep is the grid minimum refined by a parabola through it and its two
neighbours; the "flat range" is the span of ratios whose event time is within ``flat_tol_s`` of
the optimum (the guide calls 6:1-9.5:1 front "no significant difference").
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from models.params import Vehicle
from models.studies.events import Event
from models.studies.runner import ResultCache
from models.studies.sweep import Values, grid_sweep

AXLES = ("front", "rear")


def gear_sweep(vehicle: Vehicle, axle: str, ratios: Values, mus: Values,
               event: Event, cache: ResultCache | None = None,
               progress: bool = False) -> pd.DataFrame:
    """Event metrics for every (mu_long, <axle>.gear_ratio); columns ``axle``, ``mu_long``,
    ``gear_ratio`` then the metrics."""
    if axle not in AXLES:
        raise ValueError(f"axle = {axle!r}: expected one of {AXLES}")
    ax = getattr(vehicle, axle)
    if not ax.driven:
        raise ValueError(f"vehicle {vehicle.name!r}: the {axle} axle is not driven")
    if ax.motor is None:
        raise ValueError(f"vehicle {vehicle.name!r}: the {axle} axle has no motor model (ideal "
                         "traction-limit drive), so its gear ratio has no effect")
    path = f"{axle}.gear_ratio"
    df = grid_sweep(vehicle, {"mu_long": mus, path: ratios}, event, cache=cache,
                    progress=progress, desc=f"{axle} gear sweep")
    df = df.rename(columns={path: "gear_ratio"})
    df.insert(0, "axle", axle)
    return df


def _parabola_min(x: np.ndarray, y: np.ndarray, i: int) -> tuple[float, float]:
    if i == 0 or i == len(x) - 1:
        return float(x[i]), float(y[i])
    xs, ys = x[i - 1:i + 2], y[i - 1:i + 2]
    a, b, c = np.polyfit(xs, ys, 2)
    if a <= 0:
        return float(x[i]), float(y[i])
    xm = -b / (2 * a)
    return float(xm), float(np.polyval([a, b, c], xm))


def gear_optima(sweep: pd.DataFrame, metric: str = "time_s",
                flat_tol_s: float = 0.005, maximize: bool = False) -> pd.DataFrame:
    """Per (axle, mu_long): grid optimum, parabola-refined optimum, metric there, and the flat
    range of ratios within ``flat_tol_s`` (in the metric's unit: s, or points) of the best.
    ``at_bound`` flags an optimum on the edge of the swept range (widen the range).
    ``maximize``: the best is the largest value (competition points)."""
    sign = -1.0 if maximize else 1.0
    rows = []
    for (axle, mu), g in sweep.groupby(["axle", "mu_long"], sort=True):
        g = g.sort_values("gear_ratio")
        x = g["gear_ratio"].to_numpy(float)
        y = sign * g[metric].to_numpy(float)  # minimise sign * metric
        ok = np.isfinite(y)
        if not ok.any():
            continue
        x, y = x[ok], y[ok]
        i = int(np.argmin(y))
        xr, yr = _parabola_min(x, y, i)
        flat = x[y <= y[i] + flat_tol_s]
        rows.append({"axle": axle, "mu_long": mu, "best_ratio_grid": float(x[i]),
                     f"best_{metric}": sign * float(y[i]), "best_ratio": xr, f"refined_{metric}": sign * yr,
                     "flat_from": float(flat.min()), "flat_to": float(flat.max()),
                     **({"flat_tol_points": flat_tol_s} if maximize else {"flat_tol_ms": flat_tol_s * 1e3}),
                     "at_bound": bool(i == 0 or i == len(x) - 1)})
    return pd.DataFrame(rows)


__all__ = ["gear_sweep", "gear_optima"]
