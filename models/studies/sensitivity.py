"""Sensitivity report (guide, "Sensitivity Report"): one-at-a-time finite differences.

For each variable: Δmetric = metric(nominal + delta) - metric(nominal), and
sensitivity = Δmetric / delta in the metric's display unit per the variable's display unit
(time in ms, so Δt [ms] and ms/kg, ms/cm, ...; "ms" for dimensionless variables). With
``symmetric=True`` the variable is also moved by -delta, giving the central difference and a
curvature check (large |Δ+ + Δ-| means the response is not linear over ±delta, e.g. near an
optimum gear ratio).
"""

from __future__ import annotations

from collections.abc import Sequence

import pandas as pd

from models.params import Vehicle
from models.studies.events import Event
from models.studies.parameters import Variable
from models.studies.runner import ResultCache, evaluate

_DISPLAY = {"_s": ("ms", 1e3), "_wh": ("Wh", 1.0), "_kwh": ("kWh", 1.0), "_mps": ("m/s", 1.0),
            "_g": ("g", 1.0), "_kw": ("kW", 1.0)}


def metric_display(metric: str) -> tuple[str, float]:
    """(display unit, factor from the metric's SI value) from the metric name's unit suffix;
    competition points (``points``, ``points_*``) in ``pts``."""
    if metric == "points" or metric.startswith("points_"):
        return "pts", 1.0
    for suffix, (unit, factor) in _DISPLAY.items():
        if metric.endswith(suffix):
            return unit, factor
    return "-", 1.0


def sensitivity_table(vehicle: Vehicle, variables: Sequence[Variable], event: Event,
                      metric: str = "time_s", symmetric: bool = False,
                      cache: ResultCache | None = None, progress: bool = False) -> pd.DataFrame:
    """The guide's table for ``event``: variable, nominal, delta, Δmetric, sensitivity, units.

    Columns ``delta_<unit>`` (e.g. ``delta_ms``) and ``sensitivity`` are in the display unit of
    ``metric``; ``guide_delta_ms`` and ``sign_agrees`` compare with the guide where given.
    """
    unit, factor = metric_display(metric)
    vehicles = [vehicle] + [var.perturbed(vehicle, +1.0) for var in variables]
    if symmetric:
        vehicles += [var.perturbed(vehicle, -1.0) for var in variables]
    res = evaluate(event, vehicles, cache=cache, progress=progress, desc="sensitivity")
    base = res[0][metric]
    n = len(variables)
    rows = []
    for i, var in enumerate(variables):
        d_plus = (res[1 + i][metric] - base) * factor
        sens_unit = (unit if var.unit in ("-", "") else
                     f"{unit}/({var.unit})" if "/" in var.unit else f"{unit}/{var.unit}")
        row = {"variable": var.name, "path": var.path, "nominal": var.nominal(vehicle),
               "unit": var.unit, "delta": var.delta, f"delta_{unit}": d_plus,
               "sensitivity": d_plus / var.delta, "sensitivity_units": sens_unit}
        if symmetric:
            d_minus = (res[1 + n + i][metric] - base) * factor
            row["central_sensitivity"] = (d_plus - d_minus) / (2.0 * var.delta)
            row[f"curvature_{unit}"] = d_plus + d_minus
        if var.guide_delta_ms is not None:
            row["guide_delta_ms"] = var.guide_delta_ms
            # no change at all agrees with neither sign: None
            row["sign_agrees"] = (bool((d_plus > 0) == (var.guide_delta_ms > 0)) if d_plus
                                  else None)
        rows.append(row)
    df = pd.DataFrame(rows)
    df.attrs["nominal_" + metric] = base
    return df


__all__ = ["sensitivity_table", "metric_display"]
