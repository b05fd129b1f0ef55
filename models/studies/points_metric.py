"""Competition points as a study metric: what one study point (a vehicle) scores.

A point's score needs several events, so ``points`` is a registered *composite* event (run by
every study through ``Event`` like ``accel``; ``evaluate`` caches its metrics per point under a
key made of the vehicle, these settings — the competition's constants and references, the
sub-events' settings, the risk model — and the physics hash):

1. run the sub-events (default ``accel``, ``skidpad``, ``autocross``, ``endurance``; each with
   its ``conf/event/<name>.yaml`` settings) on the vehicle;
2. score them with ``models.studies.points.event_points`` (FSAE 2026 part D), the endurance and
   efficiency *as if the car finishes* (``points_if_finish``);
3. weigh the endurance + efficiency points by the probability of finishing on the pack's energy
   (``finish_probability``) — the guide's "the main goal is to finish at all":

       E[points] = accel + skidpad + autocross + P(finish) (endurance + efficiency)_finish
                   + (1 - P(finish)) dnf_points                                (``expected_points``)

The finish model works in pack charge (the lap solver's SOC). The endurance takes u = SOC_start -
SOC_lowest of the pack; the pack has a = SOC_start - (min_soc + soc_margin) to give. The true need
relative to the pack is u X with X ~ N(1, sigma): sigma is the relative 1-sigma uncertainty of the
energy the endurance takes against the energy the pack holds (consumption model, driver, the
fitted cell capacity: ``sigma = sqrt(energy_sigma^2 + capacity_rel_std^2)``). The car finishes
when u X <= a:

       P(finish) = Phi((a / u - 1) / sigma)          (sigma = 0: 1 if u <= a else 0)

A car without an accumulator model finishes (P = 1; no efficiency score). The metric is higher-is-
better (``HIGHER_IS_BETTER``): optimisers maximise it, sensitivities are d points / d parameter.
Points are dimensionless; times in s, energy in Wh, SOC as a fraction.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from functools import lru_cache
from typing import Any

from models.params import Vehicle, replace_path
from models.studies.events import CACHED_EVENTS, EVENTS, Event, make_event, register_event
from models.studies.points import Competition, competition_from_dict, event_points
from models.studies.runner import ResultCache, point_key

DEFAULT_EVENTS = ("accel", "skidpad", "autocross", "endurance")
FINISH_EVENT = "endurance"
HIGHER_IS_BETTER = frozenset({"points", "points_if_finish", "p_finish", "points_accel",
                              "points_skidpad", "points_autocross", "points_endurance",
                              "points_efficiency", "points_endurance_if_finish",
                              "points_efficiency_if_finish"})
_NOT_SETTINGS = ("name", "finish_limit")  # event-config keys that are not event-function settings


def higher_is_better(metric: str) -> bool:
    """True for the points metrics (maximise), False for times and energies (minimise)."""
    return metric in HIGHER_IS_BETTER or metric.startswith("points_")


def combined_sigma(energy_sigma: float, capacity_rel_std: float | None = None) -> float:
    """Relative 1-sigma of the energy need against the pack: the two independent parts in
    quadrature (``capacity_rel_std``: the cell-capacity fit's std error / value, None: 0)."""
    parts = [float(energy_sigma), float(capacity_rel_std or 0.0)]
    if any(p < 0 or not math.isfinite(p) for p in parts):
        raise ValueError(f"points: energy_sigma and capacity_rel_std must be finite and >= 0, got {parts}")
    return math.hypot(*parts)


def capacity_rel_std_from_provenance(vehicle: Vehicle) -> float | None:
    """Relative std error of the cell-capacity fit of a calibrated vehicle (its ``provenance``
    ``fits["accumulator.cell_capacity_ah"]``, when applied with a finite std error), else None."""
    fits = (vehicle.provenance or {}).get("fits") or {}
    rec = fits.get("accumulator.cell_capacity_ah") if isinstance(fits, Mapping) else None
    if not isinstance(rec, Mapping) or rec.get("applied") is False:
        return None
    value, se = rec.get("value"), rec.get("std_error")
    if not isinstance(value, (int, float)) or not isinstance(se, (int, float)) or not value > 0:
        return None
    rel = float(se) / float(value)
    return rel if math.isfinite(rel) and rel >= 0 else None


def finish_probability(soc_start: float, soc_lowest: float, soc_floor: float, sigma: float) -> float:
    """P(the pack lasts the endurance): Phi((a / u - 1) / sigma), u = soc_start - soc_lowest (the
    charge the run takes, fraction of capacity), a = soc_start - soc_floor (what the pack may
    give); module docstring. NaN inputs (no run): 0."""
    if any(math.isnan(x) for x in (soc_start, soc_lowest, soc_floor, sigma)):
        return 0.0
    if sigma < 0:
        raise ValueError(f"finish_probability: sigma must be >= 0, got {sigma}")
    used = soc_start - soc_lowest
    avail = soc_start - soc_floor
    if used <= 0.0:
        return 1.0 if avail >= 0.0 else 0.0
    if sigma == 0.0:
        return 1.0 if used <= avail else 0.0
    z = (avail / used - 1.0) / sigma
    return 0.5 * math.erfc(-z / math.sqrt(2.0))


def expected_points(p_finish: float, points_if_finish: float, dnf_points: float = 0.0) -> float:
    """P (points if the car finishes) + (1 - P) (points of a DNF)."""
    if not 0.0 <= p_finish <= 1.0:
        raise ValueError(f"expected_points: p_finish must be in [0, 1], got {p_finish}")
    return p_finish * points_if_finish + (1.0 - p_finish) * dnf_points


def score(summaries: Mapping[str, Mapping[str, Any]], competition: Competition,
          p_finish: float, dnf_points: float = 0.0) -> dict[str, float]:
    """Points metrics of one point from its event summaries (``{event: metrics}``) and its
    P(finish): ``points`` (expected total), ``points_if_finish``, ``p_finish``, ``points_<event>``
    (the endurance and efficiency ones expected, ``..._if_finish`` as if finished)."""
    finished = {k: dict(v) for k, v in summaries.items()}
    endu = finished.get(FINISH_EVENT)
    if endu is not None:
        endu["pack_runs_out"] = 0.0  # scored as if it finishes; the risk is in p_finish
    pts = event_points(finished, competition)
    risky = [k for k in (FINISH_EVENT, "efficiency") if k in pts]
    sure = sum(v for k, v in pts.items() if k not in risky and k != "total")
    at_risk = sum(pts[k] for k in risky)
    out: dict[str, float] = {"points_if_finish": float(pts["total"]), "p_finish": float(p_finish)}
    for k, v in pts.items():
        if k == "total":
            continue
        if k in risky:
            out[f"points_{k}_if_finish"] = float(v)
            dnf = dnf_points if k == FINISH_EVENT else 0.0  # a DNF's points count as endurance's
            out[f"points_{k}"] = expected_points(p_finish, float(v), dnf)
        else:
            out[f"points_{k}"] = float(v)
    out["points"] = sure + (expected_points(p_finish, at_risk, dnf_points) if risky else 0.0)
    return out


def _p_finish(vehicle: Vehicle, endu: Mapping[str, Any] | None, sigma: float, soc_margin: float) -> float:
    if endu is None:
        return 1.0
    if endu.get("failed") or not math.isfinite(float(endu.get("time_s", math.nan))):
        return 0.0
    acc = vehicle.accumulator
    soc_lowest = float(endu.get("soc_min", math.nan))
    if acc is None or not math.isfinite(soc_lowest):
        return 1.0  # no pack model: nothing to run out of
    return finish_probability(float(acc.initial_soc), soc_lowest, acc.min_soc + soc_margin, sigma)


@lru_cache(maxsize=16)
def _competition(doc_json: str) -> Competition:
    return competition_from_dict(json.loads(doc_json), "competition")


def _cached_run(event: Event, vehicle: Vehicle, cache: ResultCache | None) -> dict[str, Any]:
    if cache is None:
        return event(vehicle)
    key = point_key(vehicle, event)
    metrics = cache.get(key)
    if metrics is None:
        metrics = event(vehicle)
        cache.put(key, metrics, {"sub_event_of": "points"})
    return metrics


@register_event("points")
def points_metrics(vehicle: Vehicle, competition: Mapping[str, Any],
                   events: Mapping[str, Mapping[str, Any]] | None = None,
                   energy_sigma: float = 0.05, capacity_rel_std: float | None = None,
                   soc_margin: float = 0.0, dnf_points: float = 0.0,
                   model: str = "two_track", software_limit_endurance_only: bool = False) -> dict[str, Any]:
    """Run the sub-events on ``vehicle`` and score them (module docstring).

    ``competition``: the mapping of a ``conf/competition/<name>.yaml``; ``events``: event name ->
    its settings (default: the four dynamic events with their function defaults; the ``endurance``
    one decides P(finish)). Metrics: the ``score`` keys plus ``<event>_<metric>`` of every
    sub-event (``endurance_time_s``, ``endurance_energy_terminal_wh``, ``endurance_soc_min``, ...).
    """
    return points_metrics_cached(vehicle, None, competition, events, energy_sigma, capacity_rel_std,
                                 soc_margin, dnf_points, model, software_limit_endurance_only)


def points_metrics_cached(vehicle: Vehicle, cache: ResultCache | None, competition: Mapping[str, Any],
                          events: Mapping[str, Mapping[str, Any]] | None = None,
                          energy_sigma: float = 0.05, capacity_rel_std: float | None = None,
                          soc_margin: float = 0.0, dnf_points: float = 0.0,
                          model: str = "two_track", software_limit_endurance_only: bool = False,
                          ) -> dict[str, Any]:
    """``points_metrics`` with each sub-event read from / written to ``cache`` under its own key
    (so a new competition reference or risk setting re-scores without re-simulating, and the
    points share runs with studies of the single events). ``software_limit_endurance_only``: the
    vehicle's ``power_limit.software_limit_w`` is a team's endurance setting, so the other events
    run without it (at the rule limit) and the endurance with it (unless its own setting gives
    one) — for sweeps over ``vehicle.power_limit.software_limit_w``."""
    comp = _competition(json.dumps(dict(competition), sort_keys=True, default=str))
    evs = {name: {} for name in DEFAULT_EVENTS} if events is None else events
    summaries: dict[str, dict[str, Any]] = {}
    own_limit = vehicle.power_limit.software_limit_w
    rule_car = (replace_path(vehicle, "power_limit.software_limit_w", None)
                if software_limit_endurance_only and own_limit is not None else vehicle)
    for name, settings in evs.items():
        kw = {k: v for k, v in dict(settings or {}).items() if k not in _NOT_SETTINGS}
        kw.setdefault("model", model)
        car = vehicle if name == FINISH_EVENT else rule_car
        sub = make_event(name, **kw)
        summaries[name] = _cached_run(sub, car, cache)
    sigma = combined_sigma(energy_sigma, capacity_rel_std)
    out: dict[str, Any] = score(summaries, comp, _p_finish(vehicle, summaries.get(FINISH_EVENT), sigma, soc_margin),
                                dnf_points)
    for name, m in summaries.items():
        for k, v in m.items():
            out[f"{name}_{k}"] = v if isinstance(v, str) else float(v)
    return out


CACHED_EVENTS["points"] = points_metrics_cached


def points_event(competition: Mapping[str, Any], events: Mapping[str, Mapping[str, Any]] | Sequence[str] | None = None,
                 energy_sigma: float = 0.05, capacity_rel_std: float | None = None, soc_margin: float = 0.0,
                 dnf_points: float = 0.0, model: str = "two_track",
                 software_limit_endurance_only: bool = False) -> Event:
    """The ``points`` ``Event`` (JSON-able settings, so it is cached per point like any event).
    ``events`` may be a list of names (function defaults) or name -> settings."""
    if events is None or isinstance(events, Sequence) and not isinstance(events, Mapping):
        names = DEFAULT_EVENTS if events is None else tuple(str(e) for e in events)
        ev: dict[str, dict[str, Any]] = {n: {} for n in names}
    else:
        ev = {str(k): {kk: vv for kk, vv in dict(v or {}).items() if kk not in _NOT_SETTINGS}
              for k, v in events.items()}
    unknown = sorted(set(ev) - set(EVENTS))
    if unknown:
        raise ValueError(f"points: unknown event(s) {unknown}; expected names from {sorted(EVENTS)}")
    combined_sigma(energy_sigma, capacity_rel_std)  # validate early
    return make_event("points", competition=dict(competition), events=ev, energy_sigma=float(energy_sigma),
                      capacity_rel_std=None if capacity_rel_std is None else float(capacity_rel_std),
                      soc_margin=float(soc_margin), dnf_points=float(dnf_points), model=model,
                      software_limit_endurance_only=bool(software_limit_endurance_only))


def with_event_settings(event: Event, name: str, **settings: Any) -> Event:
    """A ``points`` event with sub-event ``name``'s settings updated (e.g. the endurance's
    track and software limit of a pack-sizing study)."""
    if event.name != "points":
        raise ValueError(f"with_event_settings: expected the points event, got {event.name!r}")
    events = {k: dict(v) for k, v in event.settings["events"].items()}
    events[name] = {**events.get(name, {}), **settings}
    return make_event("points", **{**dict(event.settings), "events": events})


__all__ = ["DEFAULT_EVENTS", "HIGHER_IS_BETTER", "with_event_settings", "capacity_rel_std_from_provenance",
           "higher_is_better", "combined_sigma", "finish_probability", "expected_points", "score",
           "points_metrics", "points_metrics_cached", "points_event"]
