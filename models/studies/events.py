"""Events as functions ``vehicle -> dict of metrics``, and their registry.

A study never calls a solver itself: it is given an ``Event`` (a registered metric function plus
its settings) and calls ``event(vehicle)``. Metrics are flat floats in SI with units in their
names (``time_s``, ``energy_terminal_wh``). ``accel`` is registered here; the lap events
(autocross, endurance) register themselves with ``register_event`` the same way.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from models.kernel import MODEL_CODES, pack
from models.params import G_MPS2, Vehicle
from models.solvers.accel import N_COLS, SimulationError, accel_kernel, column_names, finish_crossing

if TYPE_CHECKING:
    from models.track import Track

EventFn = Callable[..., dict[str, Any]]
EVENTS: dict[str, EventFn] = {}
# composite events (``points``) that can read and write their sub-events through a study cache:
# ``fn(vehicle, cache, **settings)``; ``runner.evaluate`` uses them when it has a cache
CACHED_EVENTS: dict[str, Callable[..., dict[str, Any]]] = {}


def register_event(name: str) -> Callable[[EventFn], EventFn]:
    """Decorator: register ``fn(vehicle, **settings) -> dict[str, float]`` as event ``name``."""
    def deco(fn: EventFn) -> EventFn:
        EVENTS[name] = fn
        return fn
    return deco


@dataclass(frozen=True)
class Event:
    """A registered event with fixed settings; ``event(vehicle)`` returns its metrics."""

    name: str
    settings: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.name not in EVENTS:
            raise ValueError(f"event {self.name!r}: expected one of {sorted(EVENTS)}")

    def __call__(self, vehicle: Vehicle) -> dict[str, Any]:
        return EVENTS[self.name](vehicle, **self.settings)

    def key(self) -> dict[str, Any]:
        """JSON-able identity of the event (part of every cache key)."""
        return {"event": self.name, **{k: self.settings[k] for k in sorted(self.settings)}}


def make_event(name: str, **settings: Any) -> Event:
    """``Event`` for a registered name; settings are passed to its function on every call."""
    return Event(name, dict(settings))


def event_from_config(event_cfg: Mapping[str, Any], model: str | None = None) -> Event:
    """``Event`` from a ``conf/event/<name>.yaml`` node (its ``name`` plus settings)."""
    settings = {k: v for k, v in dict(event_cfg).items() if k != "name"}
    if model is not None:
        settings["model"] = model
    return make_event(str(event_cfg["name"]), **settings)


_COL = {name: i for i, name in enumerate(column_names())}
_BUFFERS: dict[int, np.ndarray] = {}


def _buffer(rows: int) -> np.ndarray:
    """Reused trace buffer (allocating 30 s x 60 columns per run costs as much as the run)."""
    buf = _BUFFERS.get(rows)
    if buf is None:
        _BUFFERS.clear()
        buf = _BUFFERS[rows] = np.empty((rows, N_COLS))
    return buf


@register_event("accel")
def accel_metrics(vehicle: Vehicle, distance_m: float = 75.0, dt_s: float = 1e-3,
                  model: str = "two_track", max_time_s: float = 30.0, tol_mps2: float = 1e-6,
                  max_iter: int = 100) -> dict[str, Any]:
    """Standing-start straight (FSAE acceleration at 75 m) through the compiled solver kernel.

    Same kernel, settings and finish interpolation as ``run_accel``, without building the trace
    dict. Metrics: time_s, final_speed_mps, initial/peak_accel_g, peak_mech_power_kw,
    peak_terminal_power_kw, energy_terminal_wh (NaN without a pack model), nonconverged_steps.
    A car that never reaches the finish gets time_s = NaN and ``failed`` set.
    """
    if model not in MODEL_CODES:
        raise ValueError(f"model = {model!r}: expected one of {sorted(MODEL_CODES)}")
    p = pack(vehicle.validate())
    out = _buffer(int(math.ceil(max_time_s / dt_s)) + 2)
    rows, bad = accel_kernel(
        p, MODEL_CODES[model], float(dt_s), float(distance_m), float(tol_mps2), int(max_iter), 0.02, 20, 0.0, 0.0, out)
    tr = out[:rows]
    x = tr[:, _COL["distance_m"]]
    if x[-1] < distance_m:
        err = SimulationError(f"vehicle {vehicle.name!r} covered only {x[-1]:.2f} m of "
                              f"{distance_m} m in {max_time_s} s")
        return {"time_s": math.nan, "final_speed_mps": math.nan, "initial_accel_g": math.nan,
                "peak_accel_g": math.nan, "peak_mech_power_kw": math.nan,
                "peak_terminal_power_kw": math.nan, "energy_terminal_wh": math.nan,
                "nonconverged_steps": float(bad), "failed": str(err)}
    t_fin, v_fin = finish_crossing(tr, distance_m, dt_s)
    a = tr[:, _COL["accel_mps2"]]
    elec = bool(p.has_acc and vehicle.has_motors)
    p_term = tr[:, _COL["p_terminal_w"]]
    return {
        "time_s": float(t_fin),
        "final_speed_mps": float(v_fin),
        "initial_accel_g": float(a[0] / G_MPS2),
        "peak_accel_g": float(a.max() / G_MPS2),
        "peak_mech_power_kw": float(tr[:, _COL["p_mech_w"]].max() / 1e3),
        "peak_terminal_power_kw": float(p_term.max() / 1e3) if elec else math.nan,
        "energy_terminal_wh": float(p_term.sum() * dt_s / 3600.0) if elec else math.nan,
        "nonconverged_steps": float(bad),
    }


_TRACKS: dict[tuple[str, float], Track] = {}


def _lap_metrics(vehicle: Vehicle, default_track: str, laps: int | None = 1, standing_start: bool = True,
                 distance_km: float | None = None, software_limit_w: float | None = None,
                 track: str | None = None, ds_m: float = 0.5, model: str = "two_track",
                 kind: str = "lap") -> dict[str, Any]:
    """Lap events through ``models.solvers.lap.run_laps`` (settings as in conf/event/*.yaml).
    Metrics: time_s, best_lap_s, energy_terminal_wh, energy_cells_wh, peak_terminal_power_kw,
    soc_end, soc_min (lowest SOC of the run), soc_start, pack_runs_out (1/0)."""
    from models.params import replace_path
    from models.solvers.lap import LapSettings, run_laps
    from models.track import load_track

    key = (track or default_track, float(ds_m))
    if key not in _TRACKS:
        _TRACKS[key] = load_track(key[0], ds_m=key[1])
    tr = _TRACKS[key]
    if software_limit_w is not None:
        vehicle = replace_path(vehicle, "power_limit.software_limit_w", float(software_limit_w))
    if laps is not None:
        n = laps
    elif distance_km is not None:
        n = max(1, round(float(distance_km) * 1000.0 / tr.length_m))
    else:
        raise ValueError(f"{kind} event on {key[0]!r}: give laps or distance_km")
    res = run_laps(vehicle, tr, n_laps=int(n) if tr.closed else 1,
                   standing_start=bool(standing_start), settings=LapSettings(model=model))
    elec = res.has_electrical
    return {
        "time_s": res.time_s,
        "best_lap_s": float(min(res.lap_times_s)),
        "energy_terminal_wh": float(sum(res.lap_energy_terminal_wh)) if elec else math.nan,
        "energy_cells_wh": float(sum(res.lap_energy_cells_wh)) if elec else math.nan,
        "peak_terminal_power_kw": float(res["p_terminal_w"].max() / 1e3) if elec else math.nan,
        "soc_end": res.soc_end if elec else math.nan,
        "soc_min": float(np.min(res["soc"])) if elec else math.nan,
        "soc_start": float(vehicle.accumulator.initial_soc) if elec and vehicle.accumulator else math.nan,
        "pack_runs_out": float(bool(res.warnings)),
    }


@register_event("skidpad")
def skidpad_metrics(vehicle: Vehicle, default_track: str = "skidpad", **settings: Any) -> dict[str, Any]:
    return _lap_metrics(vehicle, default_track, **{"standing_start": False, **settings})


@register_event("autocross")
def autocross_metrics(vehicle: Vehicle, default_track: str = "fsae_autocross",
                      **settings: Any) -> dict[str, Any]:
    return _lap_metrics(vehicle, default_track, **settings)


@register_event("endurance")
def endurance_metrics(vehicle: Vehicle, default_track: str = "fsae_autocross",
                      **settings: Any) -> dict[str, Any]:
    settings.setdefault("laps", None)
    settings.setdefault("distance_km", 22.0)
    return _lap_metrics(vehicle, default_track, **settings)


__all__ = ["Event", "EVENTS", "register_event", "make_event", "event_from_config",
           "accel_metrics", "autocross_metrics", "endurance_metrics", "skidpad_metrics"]
