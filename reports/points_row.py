"""The reality table's points rows: what the gap between the design car and the calibrated car
costs in competition points (FSAE / Formula Student dynamic events, ``models.studies.points``).

The simulate stage's event summaries (``models.events``) are scored with
``models.studies.points.event_points`` for a competition of ``conf/competition/<name>.yaml``
(the simulate stage's knob ``simulate.competition`` in params.yaml, default ``fsae_michigan``),
per event (accel, skidpad, autocross, endurance, efficiency) and in total. The same function
scores every evaluation of the fits' uncertainty propagation
(``pipelines.simulate.propagate_fit_uncertainty``: ``points_metrics`` beside the reality
table's other metrics), so a row's ± 1σ is the calibrated car's points moved by each fit's
standard error, as every other row's; the design car is the design intent (no σ), so the σ of
the delta is the calibrated car's.

``scoring_inputs`` maps a stage summary to what ``event_points`` reads: ``energy_terminal_wh``
(the lap summaries carry ``energy_terminal_kwh``) and ``pack_runs_out`` = 1 when the SOC fell
below the pack's ``min_soc`` (``min_soc_distance_m`` set, the solver's "pack runs out"
warning), so such a car is a DNF of the endurance: 0 points for the endurance and for the
efficiency (points.py; the 2026 partial laps score is not modelled). An event that was not
simulated is reported as not simulated (value None), never as 0.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from models.parameter_sets import CONF_DIR
from models.studies.points import Competition, event_points, load_competition
from reports.html import e, missing, table

DEFAULT_COMPETITION = "fsae_michigan"
EVENTS = ("accel", "skidpad", "autocross", "endurance", "efficiency")
KEYS = {ev: f"points_{ev}" for ev in (*EVENTS, "total", "total_at_finish_limit")}
"""uncertainty.json / metrics names of each event's points."""
POINTS_FILE = "points.json"
_NAME_RE = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]{0,63}$")
_DNF_RULE = ("a DNF scores 0 (models/studies/points.py; the FSAE 2026 D.12.13 partial laps "
             "score is not modelled)")


def competition_file(name: str, conf_dir: Path = CONF_DIR) -> Path:
    """``conf_dir/competition/<name>.yaml``; a clear error naming the file and the choices."""
    if not isinstance(name, str) or not _NAME_RE.match(name):
        raise ValueError(f"simulate.competition: {name!r} is not a competition name "
                         "(conf/competition/<name>.yaml)")
    path = Path(conf_dir) / "competition" / f"{name}.yaml"
    if not path.is_file():
        have = sorted(p.stem for p in (Path(conf_dir) / "competition").glob("*.yaml"))
        raise FileNotFoundError(f"{path}: no such competition (simulate.competition = {name!r}; "
                                f"expected one of {have})")
    return path


def resolve_competition(name: str | None, conf_dir: Path = CONF_DIR) -> Competition:
    """The competition named ``name`` (None: ``DEFAULT_COMPETITION``) from ``conf_dir``."""
    return load_competition(competition_file(name or DEFAULT_COMPETITION, conf_dir))


def pack_runs_out(summary: dict[str, Any]) -> bool:
    """The SOC fell below the pack's min_soc in this run (``min_soc_distance_m`` set)."""
    return summary.get("min_soc_distance_m") is not None


def scoring_inputs(summary: dict[str, Any]) -> dict[str, Any]:
    """A simulate-stage event summary as ``event_points`` reads it: ``time_s``, ``failed``,
    ``pack_runs_out`` (1.0 / 0.0), ``energy_terminal_wh`` [Wh] (None without a pack model)."""
    energy_wh = summary.get("energy_terminal_wh")
    if energy_wh is None and summary.get("energy_terminal_kwh") is not None:
        energy_wh = 1e3 * float(summary["energy_terminal_kwh"])
    out = {"time_s": summary.get("time_s"), "energy_terminal_wh": energy_wh,
           "pack_runs_out": 1.0 if pack_runs_out(summary) else 0.0}
    if summary.get("failed"):
        out["failed"] = summary["failed"]
    return out


def car_points(summaries: dict[str, dict[str, Any]], competition: Competition) -> dict[str, float]:
    """``event_points`` of one car's ``{event: summary}`` (the events scored and ``total``)."""
    return event_points({ev: scoring_inputs(s) for ev, s in summaries.items()}, competition)


def points_metrics(summaries: dict[str, dict[str, Any]], competition: Competition
                   ) -> dict[str, float | None]:
    """``{points_<event>: points}`` of one car for the uncertainty propagation; an event not
    scored (not simulated, no energy) is left out."""
    pts = car_points(summaries, competition)
    return {KEYS[ev]: float(v) for ev, v in pts.items() if ev in KEYS}


@dataclass(frozen=True)
class PointsRow:
    event: str                   # accel ... efficiency, total
    label: str
    design: float | None         # points; None: not scored (``design_status`` says why)
    calibrated: float | None
    delta: float | None          # calibrated - design, points
    delta_std: float | None      # 1σ of the delta from the fits (the calibrated car's σ)
    interval: tuple[float, float] | None   # delta ± delta_std
    design_status: str
    calibrated_status: str
    largest_contributor: str | None = None
    note: str = ""

    @property
    def key(self) -> str:
        return KEYS[self.event]

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["interval"] = None if self.interval is None else list(self.interval)
        return d


def _status(event: str, cars: dict[str, dict[str, Any]], pts: dict[str, float],
            competition: Competition) -> str:
    """Why a car has (or has not) points for ``event``: scored / DNF / not simulated / ..."""
    if event == "efficiency":
        endu = cars.get("endurance")
        if endu is None:
            return "not simulated (no endurance)"
        if competition.efficiency_reference is None:
            return f"not scored: {competition.name} has no efficiency reference"
        if event not in pts:
            return "not scored: the endurance has no energy (no pack model)"
        return _dnf_text(endu, "endurance") or "scored"
    if event not in competition.events:
        return f"not scored: {competition.name} has no {event} rule"
    if event not in cars:
        return "not simulated"
    return _dnf_text(cars[event], event) or "scored"


def _dnf_text(summary: dict[str, Any], event: str) -> str:
    if summary.get("failed"):
        return f"DNF ({event} failed: {summary['failed']}): {_DNF_RULE}"
    if pack_runs_out(summary):
        where = float(summary["min_soc_distance_m"])
        of = summary.get("distance_m")
        dist = f" of {float(of):,.0f} m" if of is not None else ""
        return f"DNF ({event}: pack below min_soc at {where:,.0f} m{dist}): {_DNF_RULE}"
    return ""


def points_rows(summaries: dict[str, dict[str, dict[str, Any]]], competition: Competition,
                uncertainty: dict[str, dict] | None = None) -> list[PointsRow]:
    """One row per event and a total for the design and the calibrated car
    (``{kind: {event: summary}}``, ``reports.reality.load_summaries``); σ from the simulate
    stage's ``uncertainty.json`` metrics (``points_<event>``; None where not propagated).
    The total is ``event_points``' ``total`` (the events scored); its delta is given only when
    both cars were scored on the same events."""
    uncertainty = uncertainty or {}
    cars = {k: summaries.get(k, {}) for k in ("design", "calibrated")}
    pts = {k: car_points(s, competition) if s else {} for k, s in cars.items()}
    rows = []
    for ev in EVENTS:
        if ev != "efficiency" and ev not in competition.events:
            continue
        st = {k: _status(ev, cars[k], pts[k], competition) for k in cars}
        vals = {k: pts[k].get(ev) for k in cars}
        rows.append(_row(ev, f"{ev.capitalize()} points", vals, st, uncertainty))
    scored = {k: sorted(e for e in pts[k] if e != "total") for k in cars}
    vals = {k: pts[k].get("total") if pts[k] else None for k in cars}
    st = {k: (f"sum of {', '.join(scored[k])}" if pts[k] else "not simulated") for k in cars}
    row = _row("total", f"Total dynamic points ({competition.name})", vals, st, uncertainty)
    if scored["design"] != scored["calibrated"] and all(pts.values()):
        row = PointsRow(row.event, row.label, row.design, row.calibrated, None, None, None,
                        row.design_status, row.calibrated_status, None,
                        "the two cars were scored on different events: no delta")
    rows.append(row)
    at_limit = _at_finish_limit(cars, pts, competition)
    if at_limit is not None:
        rows.append(at_limit)
    return rows


def _finished_at_limit(summary: dict[str, Any]) -> dict[str, Any] | None:
    """A DNF endurance summary's finish-limit run (``finish_limit``, status found) as an
    endurance summary that finishes: its time and energy at the highest limit the pack lasts."""
    fl = summary.get("finish_limit") or {}
    if not pack_runs_out(summary) or fl.get("status") != "found" \
            or fl.get("time_s") is None or fl.get("energy_terminal_wh") is None:
        return None
    return {"time_s": fl["time_s"], "energy_terminal_wh": fl["energy_terminal_wh"],
            "min_soc_distance_m": None, "limit_w": fl.get("limit_w")}


def _at_finish_limit(cars: dict[str, dict[str, Any]], pts: dict[str, dict[str, float]],
                     competition: Competition) -> PointsRow | None:
    """The total with a car that does not finish the endurance driving it instead at the
    highest software limit its pack lasts at (the endurance summary's ``finish_limit``); None
    when no car needs it. No σ: the propagation does not repeat the finish-limit search."""
    vals: dict[str, float | None] = {}
    st: dict[str, str] = {}
    used = False
    for kind, evs in cars.items():
        fin = _finished_at_limit(evs["endurance"]) if "endurance" in evs else None
        if fin is None:
            vals[kind] = pts[kind].get("total") if pts[kind] else None
            st[kind] = "as simulated" if pts[kind] else "not simulated"
            continue
        used = True
        vals[kind] = car_points({**evs, "endurance": fin}, competition)["total"]
        st[kind] = (f"endurance at {float(fin['limit_w']) / 1e3:.2f} kW, the highest limit its "
                    f"pack lasts at ({float(fin['time_s']):.1f} s, "
                    f"{float(fin['energy_terminal_wh']) / 1e3:.3f} kWh)")
    if not used:
        return None
    d, c = vals["design"], vals["calibrated"]
    return PointsRow("total_at_finish_limit", "Total if a car that does not finish drives the "
                     "endurance at its finish limit", d, c,
                     c - d if d is not None and c is not None else None, None, None,
                     st["design"], st["calibrated"], None,
                     "σ not propagated: the finish-limit search is not repeated in the "
                     "propagation runs")


def _row(ev: str, label: str, vals: dict, st: dict, uncertainty: dict, note: str = ""
         ) -> PointsRow:
    d, c = vals["design"], vals["calibrated"]
    delta = c - d if d is not None and c is not None else None
    u = uncertainty.get(KEYS[ev]) or {}
    std = u.get("std") if delta is not None else None
    if std is not None and not math.isfinite(float(std)):
        std = None
    interval = (delta - std, delta + std) if delta is not None and std is not None else None
    contrib = u.get("contributions") or {}
    top = next(iter(contrib), None) if std else None
    if delta is not None and std is None:
        note = (note + "; " if note else "") + "σ not propagated (uncertainty.json has no " \
            f"{KEYS[ev]})"
    return PointsRow(ev, label, d, c, delta, std, interval, st["design"], st["calibrated"],
                     top, note)


def write_points(path: Path, competition_name: str, competition: Competition,
                 results: dict[str, dict[str, dict[str, Any]]]) -> dict[str, Any]:
    """The simulate stage's ``points.json``: the competition scored and each car's points."""
    rec = {"competition": competition_name, "rules": competition.rules,
           "source": competition.source,
           **{kind: car_points(evs, competition) for kind, evs in results.items()}}
    Path(path).write_text(json.dumps(rec, indent=2), encoding="utf-8")
    return rec


def load_points_choice(sim_root: Path | str, testday: str) -> str | None:
    """The competition the simulate stage scored (``<sim>/<day>/sim/points.json``), or None."""
    p = Path(sim_root) / testday / "sim" / POINTS_FILE
    if not p.is_file():
        return None
    return json.loads(p.read_text(encoding="utf-8")).get("competition")


def points_section(sim_root: Path | str, testday: str, summaries: dict,
                   uncertainty: dict[str, dict] | None, conf_dir: Path = CONF_DIR
                   ) -> tuple[str, dict[str, Any]]:
    """The reality section's points table (HTML) and its ``metrics.json`` record, for the
    competition the simulate stage scored (``points.json``; ``DEFAULT_COMPETITION`` when the
    day has none, e.g. the design car simulated by the report)."""
    chosen = load_points_choice(sim_root, testday)
    name = chosen or DEFAULT_COMPETITION
    try:
        competition = resolve_competition(name, conf_dir)
    except (OSError, ValueError) as exc:  # the other rows stand without the points
        return missing("points rows", exc), {"competition": name, "missing": str(exc)}
    rows = points_rows(summaries, competition, uncertainty)

    def status(r: PointsRow) -> str:
        same = r.design_status == r.calibrated_status
        return r.design_status if same else (f"design: {r.design_status}; "
                                            f"calibrated: {r.calibrated_status}")

    tab = table(["points", "design (expectation)", "calibrated (reality)", "Δ points",
                 "± 1σ from the fits", "Δ interval (± 1σ)", "largest contributor", "status",
                 "note"],
                [[r.label, r.design, r.calibrated, r.delta, r.delta_std,
                  None if r.interval is None else f"{r.interval[0]:.4g} … {r.interval[1]:.4g}",
                  r.largest_contributor, status(r), r.note or None] for r in rows])
    where = ("" if chosen else " (no points.json from the simulate stage: the default)")
    html = (f"<h3>Points: {e(competition.name)}{e(where)}</h3>{tab}"
            f"<p>What the gap between design and calibrated car costs in points at "
            f"{e(competition.name)} ({e(competition.rules)}; reference times: "
            f"{e(competition.source)}), scored by <code>models/studies/points.py</code> from the "
            "event summaries above. ± 1σ: the calibrated car's points in the same propagation "
            "runs as the other rows (points are clipped at the best time and at T_max and drop "
            "to 0 at a DNF, so a ± 1σ that crosses such an edge is first order only). An event "
            "not simulated has no points (not 0); the total sums the events scored.</p>")
    rec = {"competition": competition.name, "rules": competition.rules,
           "rows": {r.event: r.as_dict() for r in rows}}
    return html, rec
