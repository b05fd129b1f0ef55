"""Overall architecture comparison (guide, "Overall Architecture Comparison"): the acceleration
event for several cars on one distance-over-time plot and one table."""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import pandas as pd

from models.params import Vehicle
from models.solvers.accel import run_accel
from models.studies.events import Event
from models.studies.runner import ResultCache, evaluate


def _drive(v: Vehicle) -> str:
    axles = [name for name in ("front", "rear") if getattr(v, name).driven]
    kind = "AWD" if len(axles) == 2 else ("RWD" if axles == ["rear"] else "FWD")
    ideal = all(getattr(v, a).motor is None for a in axles)
    return f"{kind}, {'ideal (traction limit)' if ideal else 'motor model'}"


def _time_to_speed_s(t: np.ndarray, v: np.ndarray, target_mps: float) -> float:
    idx = np.flatnonzero(v >= target_mps)
    if not idx.size:
        return float("nan")
    j = int(idx[0])
    if j == 0:
        return float(t[0])
    f = (target_mps - v[j - 1]) / (v[j] - v[j - 1])
    return float(t[j - 1] + f * (t[j] - t[j - 1]))


def compare_architectures(vehicles: Mapping[str, Vehicle], reference: str | None = None,
                          distance_m: float = 75.0, dt_s: float = 1e-3,
                          model: str = "two_track", max_time_s: float = 30.0,
                          tol_mps2: float = 1e-6, max_iter: int = 100
                          ) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(table, traces). Table: one row per car (label -> vehicle) with time_s, its gap to
    ``reference`` in ms, final speed, launch/peak acceleration, 0-100 km/h, peak mechanical
    power. Traces: long format label, time_s, distance_m, speed_mps."""
    rows, traces = [], []
    for label, veh in vehicles.items():
        res = run_accel(veh, distance_m=distance_m, dt_s=dt_s, model=model,
                        max_time_s=max_time_s, tol_mps2=tol_mps2, max_iter=max_iter)
        c = res.columns
        rows.append({"label": label, "vehicle": veh.name, "drive": _drive(veh),
                     "mass_kg": veh.mass_kg, "power_limit": veh.power_limit.mode.value,
                     "time_s": res.finish_time_s, "final_speed_mps": res.finish_speed_mps,
                     "initial_accel_g": float(c["accel_mps2"][0] / 9.80665),
                     "peak_accel_g": float(c["accel_mps2"].max() / 9.80665),
                     "time_0_100kph_s": _time_to_speed_s(c["time_s"], c["speed_mps"], 100 / 3.6),
                     "peak_mech_power_kw": float(c["p_mech_w"].max() / 1e3)})
        traces.append(pd.DataFrame({"label": label, "time_s": c["time_s"],
                                    "distance_m": c["distance_m"], "speed_mps": c["speed_mps"]}))
    table = pd.DataFrame(rows)
    ref = reference if reference is not None else table["label"].iloc[0]
    t_ref = float(table.loc[table["label"] == ref, "time_s"].iloc[0])
    table[f"gap_to_{ref}_ms"] = (table["time_s"] - t_ref) * 1e3
    return table, pd.concat(traces, ignore_index=True)


def add_points(table: pd.DataFrame, vehicles: Mapping[str, Vehicle], event: Event,
               cache: ResultCache | None = None, reference: str | None = None,
               progress: bool = False) -> pd.DataFrame:
    """``table`` of ``compare_architectures`` with each car's competition points from the
    ``points`` event (``models.studies.points_metric``): ``points`` (expected), ``p_finish``,
    ``points_if_finish``, the per-event points, and the gap to ``reference`` in points."""
    res = evaluate(event, list(vehicles.values()), cache=cache, progress=progress, desc="architecture points")
    cols = ["points", "points_if_finish", "p_finish"] + sorted(
        {k for m in res for k in m if k.startswith("points_") and k != "points_if_finish"})
    out = table.copy()
    for c in cols:
        out[c] = [float(m.get(c, math.nan)) for m in res]
    ref = reference if reference is not None else out["label"].iloc[0]
    p_ref = float(out.loc[out["label"] == ref, "points"].iloc[0])
    out[f"points_gap_to_{ref}"] = out["points"] - p_ref
    return out


__all__ = ["compare_architectures", "add_points"]
