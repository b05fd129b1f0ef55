"""AWD vs RWD (guide, "Justifying All-Wheel Drive Architecture").

The RWD car is the given car with the front axle undriven at its own mass; the AWD car carries
the front drive's mass penalty on top. The guide's claim: front drive buys ~30 % more
longitudinal acceleration for a small mass increase; it pays while the force it adds grows
faster than the mass (F = m a). The break-even penalty is where both cars tie on the metric.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import pandas as pd
from scipy.optimize import brentq

from models.params import Vehicle
from models.studies.events import Event
from models.studies.parameters import with_params
from models.studies.points_metric import higher_is_better
from models.studies.runner import ResultCache, evaluate


def rwd_variant(vehicle: Vehicle) -> Vehicle:
    """The car with its front axle undriven (front motors removed; mass unchanged)."""
    if not vehicle.front.driven:
        raise ValueError(f"vehicle {vehicle.name!r} has no front drive to remove")
    out = with_params(vehicle, {"front.driven": False})
    out.front.motor = None
    out.name = f"{vehicle.name}_rwd"
    return out.validate()


def awd_vs_rwd(vehicle: Vehicle, mass_penalties_kg: Sequence[float], event: Event,
               metric: str = "time_s", cache: ResultCache | None = None,
               progress: bool = False) -> pd.DataFrame:
    """Per mass penalty: the AWD and RWD metrics, the AWD gain (positive: AWD better; for the
    points metrics higher is better), and the peak/launch acceleration ratio (AWD / RWD - 1,
    the guide's "~30 %")."""
    sign = -1.0 if higher_is_better(metric) else 1.0
    rwd = rwd_variant(vehicle)
    awd = [with_params(vehicle, {"mass_kg": vehicle.mass_kg + float(dm)})
           for dm in mass_penalties_kg]
    res = evaluate(event, [rwd] + awd, cache=cache, progress=progress, desc="awd vs rwd")
    r = res[0]
    rows = []
    for dm, a in zip(mass_penalties_kg, res[1:], strict=True):
        row = {"mass_penalty_kg": float(dm), "awd_mass_kg": vehicle.mass_kg + float(dm),
               "rwd_mass_kg": vehicle.mass_kg, f"awd_{metric}": a[metric],
               f"rwd_{metric}": r[metric], f"awd_gain_{metric}": sign * (r[metric] - a[metric])}
        for key in ("initial_accel_g", "peak_accel_g"):
            if key in a and key in r:
                row[f"awd_{key}"] = a[key]
                row[f"rwd_{key}"] = r[key]
                row[f"{key}_gain_pct"] = 100.0 * (a[key] / r[key] - 1.0)
        rows.append(row)
    return pd.DataFrame(rows)


def break_even_mass_penalty_kg(vehicle: Vehicle, event: Event, metric: str = "time_s",
                               upper_kg: float = 400.0, xtol_kg: float = 0.05) -> float:
    """Front-drive mass penalty at which AWD and RWD tie on ``metric`` (lower is better, higher
    for the points metrics); inf if AWD still wins with ``upper_kg`` extra, NaN if RWD wins at
    no penalty."""
    sign = -1.0 if higher_is_better(metric) else 1.0
    target = event(rwd_variant(vehicle))[metric]

    def gap(dm: float) -> float:  # < 0: AWD better
        return sign * float(event(with_params(vehicle, {"mass_kg": vehicle.mass_kg + dm}))[metric] - target)

    g0 = gap(0.0)
    if not g0 < 0:
        return math.nan
    if gap(upper_kg) < 0:
        return math.inf
    return float(brentq(gap, 0.0, upper_kg, xtol=xtol_kg))


__all__ = ["awd_vs_rwd", "rwd_variant", "break_even_mass_penalty_kg"]
