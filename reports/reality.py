"""Reality vs expectation (guide, "Model Validation"): the design vehicle and the calibrated one
through the same events, side by side with absolute and relative deltas.

Inputs are the simulate stage's
``<sim_root>/<testday>/sim/<design|calibrated>/<event>/summary.json``.
Peak tire torque is ``F_x · r_tire`` at each tire (``peak_tire_torque_nm``); the table shows the
largest of the four, the guide's "peak tire torque". ``guide_pct`` is the guide's WR-217e
finding for comparison (accel +40 %, tire torque −50 %, autocross +5 %, peak electrical power
80 → 65 kW, endurance energy "negligible change" taken as 0 %).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

from models.studies.finish_limit import describe as describe_finish_limit

KINDS = ("design", "calibrated")
EVENTS = ("accel", "autocross", "endurance")
SCORED_EVENTS = ("skidpad",)
"""Events the table has no metric row for but the points rows score when simulated
(``reports.points_row``; ``python -m pipelines.simulate --events ... skidpad``)."""


@dataclass(frozen=True)
class Metric:
    key: str            # metrics.json name, carries the unit
    label: str
    unit: str
    event: str
    get: Callable[[dict], float | None]
    guide_pct: float | None = None  # the guide's WR-217e finding, % change (None: not given)
    relative: bool = True  # False: a fraction (SOC) whose % change means nothing; delta only


@dataclass(frozen=True)
class Row:
    key: str
    label: str
    unit: str
    event: str
    design: float | None
    calibrated: float | None
    delta: float | None          # calibrated - design, in unit
    delta_pct: float | None      # 100 * delta / design
    guide_pct: float | None = None

    def as_dict(self) -> dict:
        return asdict(self)


def _tire_max(summary: dict, tires=("fl", "fr", "rl", "rr")) -> float | None:
    t = summary.get("peak_tire_torque_nm") or {}
    vals = [float(t[k]) for k in tires if t.get(k) is not None]
    return max(vals) if vals else None


def _field(name: str) -> Callable[[dict], float | None]:
    def get(summary: dict) -> float | None:
        v = summary.get(name)
        return None if v is None else float(v)
    return get


def _finish_limit_kw(summary: dict) -> float | None:
    """The highest software limit the pack lasts the endurance at [kW] (summary
    ``finish_limit``, ``models.studies.finish_limit``): None when not searched or not found;
    the search's upper bound (the rule limit) when the car lasts even there."""
    fl = summary.get("finish_limit") or {}
    return None if fl.get("limit_w") is None else float(fl["limit_w"]) / 1e3


METRICS = (
    Metric("accel_time_s", "Accel time (75 m)", "s", "accel", _field("time_s"), 40.0),
    Metric("accel_peak_tire_torque_nm", "Peak tire torque (accel, any tire)", "N·m", "accel",
           _tire_max, -50.0),
    Metric("accel_peak_elec_power_kw", "Peak electrical power (accel)", "kW", "accel",
           _field("peak_elec_power_kw"), 100.0 * (65.0 - 80.0) / 80.0),
    Metric("autocross_time_s", "Autocross time", "s", "autocross", _field("time_s"), 5.0),
    Metric("autocross_peak_elec_power_kw", "Peak electrical power (autocross)", "kW", "autocross",
           _field("peak_elec_power_kw"), 100.0 * (65.0 - 80.0) / 80.0),
    Metric("endurance_time_s", "Endurance time", "s", "endurance", _field("time_s")),
    Metric("endurance_energy_kwh", "Endurance energy at the terminals", "kWh", "endurance",
           _field("energy_terminal_kwh"), 0.0),
    Metric("endurance_mean_elec_power_kw", "Endurance mean electrical power", "kW", "endurance",
           _field("mean_elec_power_kw")),
    Metric("endurance_soc_end", "Pack SOC at the end of the endurance (< 0: energy short of the "
           "pack)", "-", "endurance", _field("soc_end"), relative=False),
    Metric("endurance_finish_limit_kw", "Highest endurance power limit the pack lasts at",
           "kW", "endurance", _finish_limit_kw),
)


def summary_path(sim_root: Path | str, testday: str, kind: str, event: str) -> Path:
    return Path(sim_root) / testday / "sim" / kind / event / "summary.json"


def load_summaries(sim_root: Path | str, testday: str) -> dict[str, dict[str, dict]]:
    """{kind: {event: summary}} for the summaries that exist (missing ones are left out)."""
    out: dict[str, dict[str, dict]] = {}
    for kind in KINDS:
        for event in EVENTS + SCORED_EVENTS:
            p = summary_path(sim_root, testday, kind, event)
            if p.is_file():
                out.setdefault(kind, {})[event] = json.loads(p.read_text(encoding="utf-8"))
    return out


def load_uncertainty(sim_root: Path | str, testday: str) -> dict[str, dict]:
    """{metric key: {value, std, contributions}} of the calibrated car from the simulate stage's
    ``<sim_root>/<testday>/sim/calibrated/uncertainty.json`` ({} when it was not written)."""
    p = Path(sim_root) / testday / "sim" / "calibrated" / "uncertainty.json"
    if not p.is_file():
        return {}
    return (json.loads(p.read_text(encoding="utf-8")).get("metrics") or {})


def reality_table(summaries: dict[str, dict[str, dict]], metrics=METRICS) -> list[Row]:
    """One row per metric; a value is None where its event was not simulated."""
    rows = []
    for m in metrics:
        vals = []
        for kind in KINDS:
            s = summaries.get(kind, {}).get(m.event)
            vals.append(m.get(s) if s is not None else None)
        d, c = vals
        delta = c - d if d is not None and c is not None else None
        pct = (100.0 * delta / d if m.relative and delta is not None and d not in (0, 0.0)
               else None)
        rows.append(Row(m.key, m.label, m.unit, m.event, d, c, delta, pct, m.guide_pct))
    return rows


def effects_text(rows: list[Row]) -> list[str]:
    """The guide's bullet list ("Accel times increased by 40 %") from the table."""
    out = []
    for r in rows:
        if r.delta_pct is None or r.delta is None:  # delta_pct is None whenever delta is
            continue
        word = "increased" if r.delta > 0 else "decreased" if r.delta < 0 else "unchanged"
        change = f" by {abs(r.delta_pct):.1f} %" if r.delta != 0 else ""
        out.append(f"{r.label} {word}{change} ({r.design:.4g} → {r.calibrated:.4g} {r.unit})")
    return out


def endurance_verdict(summaries: dict[str, dict[str, dict]]) -> list[str]:
    """Whether each simulated car finishes the endurance on its pack (the guide: "the car still
    would have been able to finish an endurance"): from the endurance summary's
    ``min_soc_distance_m`` (None: SOC never fell below the pack's min_soc) and ``soc_end``, and
    the highest software limit it would finish at (``finish_limit``) where the summary has it."""
    out = []
    for kind in KINDS:
        s = summaries.get(kind, {}).get("endurance")
        if s is None or s.get("soc_end") is None:
            continue
        where = s.get("min_soc_distance_m")
        if where is None:
            text = (f"The {kind} car finishes the endurance on its pack "
                    f"(SOC at the end {float(s['soc_end']):.3f})")
        else:
            text = (f"The {kind} car's pack falls below its min_soc at "
                    f"{float(where):,.0f} m of {float(s['distance_m']):,.0f} m: it would not "
                    "finish the endurance")
        if s.get("finish_limit"):
            text += "; " + describe_finish_limit(s["finish_limit"])
        out.append(text + ".")
    return out
