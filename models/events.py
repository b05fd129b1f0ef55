"""Event summaries: the numbers a run is judged by, computed from a solver trace."""

from __future__ import annotations

import math

import numpy as np

from models.params import G_MPS2, Vehicle
from models.solvers.accel import TIRES, AccelResult


def _first_time(mask: np.ndarray, time_s: np.ndarray) -> float | None:
    idx = np.flatnonzero(mask)
    return float(time_s[idx[0]]) if idx.size else None


def accel_summary(res: AccelResult, vehicle: Vehicle) -> dict:
    """Summary of a straight-line run (FSAE acceleration event when distance is 75 m).

    Tire torque = F_x r_tire, tire power = F_x v; mechanical power = sum F_x v; electrical power
    is at the accumulator terminals (None without a motor and pack model).
    """
    c = res.columns
    t = c["time_s"]
    v = c["speed_mps"]
    r = vehicle.tire_radius_m
    a = c["accel_mps2"]
    out = {
        "event": "accel",
        "vehicle": vehicle.name,
        "model": res.model,
        "distance_m": res.distance_m,
        "dt_s": res.dt_s,
        "time_s": res.finish_time_s,
        "final_speed_mps": res.finish_speed_mps,
        "initial_accel_g": float(a[0] / G_MPS2),
        "peak_accel_g": float(a.max() / G_MPS2),
        "power_limit_onset_s": _first_time(c["power_limited"] > 0.5, t),
        "peak_mech_power_kw": float(c["p_mech_w"].max() / 1e3),
        "peak_elec_power_kw": float(c["p_terminal_w"].max() / 1e3) if res.has_electrical else None,
        "peak_cell_power_kw": float(c["p_cells_w"].max() / 1e3) if res.has_electrical else None,
        "energy_terminal_wh": (float(np.sum(c["p_terminal_w"]) * res.dt_s / 3600.0)
                               if res.has_electrical else None),
        "min_pack_voltage_v": (float(np.nanmin(c["pack_voltage_v"])) if res.has_electrical
                               else None),
        "peak_tire_power_kw": {k: float((c[f"fx_n_{k}"] * v).max() / 1e3) for k in TIRES},
        "peak_tire_torque_nm": {k: float((c[f"fx_n_{k}"] * r).max()) for k in TIRES},
        "peak_motor_torque_nm": {k: float(c[f"motor_torque_nm_{k}"].max()) for k in TIRES},
        "peak_phase_current_a": {k: float(c[f"phase_current_a_{k}"].max()) for k in TIRES},
        "load_transfer_nonconverged_steps": res.nonconverged_steps,
        "steps": int(t.size),
    }
    for key, val in list(out.items()):
        if isinstance(val, float) and not math.isfinite(val):
            out[key] = None
    return out
