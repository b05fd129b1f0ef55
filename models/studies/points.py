"""Dynamic-event points of FSAE / Formula Student from event times and a competition's references.

Current rules: FSAE Rules 2026 V1.0 (10 Sep 2025), part D (text read from
github.com/russlib/fsae-rules-bot FSAE_Rules_2026_V1.md, commit 9b6e8db). D.1.1 maxima:
acceleration 100, skid pad 75, autocross 125, efficiency 100, endurance 275. Every timed event
has the same shape (D.9 "Acceleration Scoring", D.10.4, D.11.4, D.12.13):

    points = P_perf * (r(T_max / T_your) - 1) / (r(T_max / T_min) - 1) + P_min   (T_your < T_max)
    points = P_min                                                              (T_your >= T_max)

with ``T_max = k * T_min``, ``r(x) = x`` (acceleration 95.5 + 4.5, k 1.50; autocross
118.5 + 6.5, k 1.45; endurance 250 + 25, k 1.45) or ``x**2`` (skid pad 71.5 + 3.5, k 1.25).
Endurance 2026 (D.12.13.2-4) is a time score (0 beyond T_max) plus a laps score of up to 25
points: for a car that finishes this equals P_min = 25 (a DNF's partial laps score is not
modelled; a NaN time scores 0). The constants are data in ``conf/competition/<name>.yaml`` with
their rule, so a rules change (or Formula Student's constants) is a YAML edit.

Efficiency (FSAE 2026 D.13.4): CO2 = endurance energy x 0.65 kg CO2/kWh for an EV
(D.13.4.1.c; regenerative energy credited, D.13.4.2);

    EF = (T_min / Lap_Tmin) / (T_your / Lap_your) * (CO2_min / Lap_CO2min) / (CO2_your / Lap_your)
    EF_min = EF with CO2_your = 20.02 kg CO2/100 km (EV; 60.06 IC) and T_your = 1.45 T_min (D.13.4.5)
    score = 100 * (EF_your - EF_min) / (EF_max - EF_min)                                   (D.13.4.6)

with zero points when the average lap time exceeds 1.45 x the fastest's (D.13.3.1) or the CO2
per lap exceeds EF_min's (D.13.3.2). ``form: inverse`` selects the pre-2024 score
100 * (EF_min/EF_your - 1) / (EF_min/EF_max - 1) (FSAE Rules 2021 D.13.5.6, read from
fsae.engineering.columbia.edu/FSAE_Rules_2021_V1_files/part561.htm).
Times in s, energy in J (input) / kWh (rule conversion), CO2 in kg, lengths in m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

CO2_KG_PER_KWH_ELECTRIC = 0.65
"""FSAE Rules 2026 D.13.4.1.c (and 2021 D.13.5.1.c): electric energy at 0.65 kg CO2 per kWh."""

J_PER_KWH = 3.6e6


@dataclass(frozen=True)
class TimedEventRule:
    """Scoring constants of one timed event: points = p_perf * ratio term + p_min.

    ``tmax_factor``: T_max / T_min; ``exponent``: 1 (linear) or 2 (skid pad); ``rule``: the
    rule number and year the constants come from.
    """

    p_perf: float
    p_min: float
    tmax_factor: float
    exponent: float = 1.0
    rule: str = ""

    def __post_init__(self) -> None:
        if not (self.tmax_factor > 1.0):
            raise ValueError(f"{self.rule or 'event rule'}: tmax_factor must be > 1, got {self.tmax_factor}")
        if self.p_perf < 0 or self.p_min < 0:
            raise ValueError(f"{self.rule or 'event rule'}: p_perf and p_min must be >= 0")

    @property
    def max_points(self) -> float:
        """Points of a car equal to the best time."""
        return self.p_perf + self.p_min


@dataclass(frozen=True)
class EfficiencyRule:
    """FSAE Rules 2026 D.13.4 constants (EV): CO2 factor, EF_min reference, score form.

    ``form``: ``linear`` (2024+ D.13.4.6) or ``inverse`` (2021 D.13.5.6, which used
    60.06 kg CO2/100 km for EF_min for every car).
    """

    max_points: float = 100.0
    co2_kg_per_kwh: float = CO2_KG_PER_KWH_ELECTRIC
    ef_min_co2_kg_per_100km: float = 20.02
    ef_min_time_factor: float = 1.45
    form: str = "linear"
    rule: str = "FSAE Rules 2026 D.13.4"

    def __post_init__(self) -> None:
        if self.form not in ("linear", "inverse"):
            raise ValueError(f"{self.rule}: efficiency form must be 'linear' or 'inverse', got {self.form!r}")


@dataclass(frozen=True)
class EfficiencyReference:
    """A competition's efficiency references (FSAE 2026 D.13.4.3).

    ``tmin_s``/``tmin_laps``: endurance time and laps of the fastest efficiency-eligible team;
    ``co2_min_kg``/``co2_min_laps``: smallest CO2 mass and that team's laps; ``factor_max``:
    the best efficiency factor of the field (a car scored above it sets EF_max itself).
    """

    tmin_s: float
    tmin_laps: int
    co2_min_kg: float
    co2_min_laps: int
    factor_max: float


@dataclass(frozen=True)
class Competition:
    """One competition: its rules constants and reference (best) times of the field, SI units."""

    name: str
    rules: str
    events: dict[str, TimedEventRule]
    tmin_s: dict[str, float]
    efficiency: EfficiencyRule
    efficiency_reference: EfficiencyReference | None
    endurance_lap_length_m: float
    endurance_laps: int
    source: str = ""


def _ratio(x: float, exponent: float) -> float:
    return float(x ** exponent)


def timed_event_points(t_your_s: float, t_min_s: float, rule: TimedEventRule) -> float:
    """Points of a timed event (FSAE 2026 D.9 / D.10.4 / D.11.4 / D.12.13 shape; see module).

    ``t_your_s``: the team's corrected time (s); ``t_min_s``: the field's best (s). A time
    better than ``t_min_s`` (the car would set a new best) scores the maximum: the best time
    becomes the car's own. NaN (did not finish) scores 0.
    """
    if not (t_min_s > 0.0) or not math.isfinite(t_min_s):
        raise ValueError(f"{rule.rule}: reference best time must be a positive finite number of s, got {t_min_s}")
    if math.isnan(t_your_s):
        return 0.0
    if t_your_s <= 0.0:
        raise ValueError(f"{rule.rule}: event time must be > 0 s, got {t_your_s}")
    t_min = min(t_min_s, t_your_s)
    t_max = rule.tmax_factor * t_min
    if t_your_s >= t_max:
        return rule.p_min
    num = _ratio(t_max / t_your_s, rule.exponent) - 1.0
    den = _ratio(t_max / t_min, rule.exponent) - 1.0
    return rule.p_perf * num / den + rule.p_min


def co2_kg(energy_j: float, rule: EfficiencyRule) -> float:
    """CO2 mass (kg) of an electric car's endurance energy (J), FSAE 2026 D.13.4.1.c."""
    if not (energy_j > 0.0):
        raise ValueError(f"{rule.rule}: endurance energy must be > 0 J, got {energy_j}")
    return energy_j / J_PER_KWH * rule.co2_kg_per_kwh


def efficiency_factor(t_your_s: float, co2_your_kg: float, laps_your: int,
                      ref: EfficiencyReference) -> float:
    """Efficiency factor, FSAE 2026 D.13.4.4 (dimensionless; 1 for the car that set both minima)."""
    if laps_your <= 0 or t_your_s <= 0.0 or co2_your_kg <= 0.0:
        raise ValueError(f"efficiency factor: need laps > 0, time > 0 s, CO2 > 0 kg, got "
                         f"{laps_your}, {t_your_s}, {co2_your_kg}")
    time_term = (ref.tmin_s / ref.tmin_laps) / (t_your_s / laps_your)
    co2_term = (ref.co2_min_kg / ref.co2_min_laps) / (co2_your_kg / laps_your)
    return time_term * co2_term


def efficiency_factor_min(lap_length_m: float, ref: EfficiencyReference, rule: EfficiencyRule) -> float:
    """EF_min (FSAE 2026 D.13.4.5): CO2 at ``ef_min_co2_kg_per_100km`` and 1.45 x T_min, per lap."""
    return efficiency_factor(_ef_min_time_per_lap_s(ref, rule), _ef_min_co2_per_lap_kg(lap_length_m, rule), 1, ref)


def _ef_min_co2_per_lap_kg(lap_length_m: float, rule: EfficiencyRule) -> float:
    if not (lap_length_m > 0.0):
        raise ValueError(f"{rule.rule}: endurance lap length must be > 0 m, got {lap_length_m}")
    return rule.ef_min_co2_kg_per_100km * lap_length_m / 100e3


def _ef_min_time_per_lap_s(ref: EfficiencyReference, rule: EfficiencyRule) -> float:
    return rule.ef_min_time_factor * ref.tmin_s / ref.tmin_laps


def efficiency_points(t_your_s: float, energy_j: float, laps_your: int, lap_length_m: float,
                      ref: EfficiencyReference, rule: EfficiencyRule) -> float:
    """Efficiency score 0..100 (FSAE 2026 D.13.4.6, or 2021 D.13.5.6 with ``form: inverse``).

    Inputs: endurance time (s), energy (J), laps driven, lap length (m). Zero points when the
    average lap is slower than 1.45 x the fastest's (D.13.3.1) or the CO2 per lap exceeds the
    EF_min value (D.13.3.2); a car with a better factor than the field's best sets EF_max
    itself (full points). NaN time or energy (did not finish): 0.
    """
    if math.isnan(t_your_s) or math.isnan(energy_j):
        return 0.0
    co2 = co2_kg(energy_j, rule)
    if laps_your <= 0:
        raise ValueError(f"{rule.rule}: laps driven must be > 0, got {laps_your}")
    if (t_your_s / laps_your > _ef_min_time_per_lap_s(ref, rule)
            or co2 / laps_your > _ef_min_co2_per_lap_kg(lap_length_m, rule)):
        return 0.0
    ef = efficiency_factor(t_your_s, co2, laps_your, ref)
    ef_min = efficiency_factor_min(lap_length_m, ref, rule)
    ef_max = max(ref.factor_max, ef)
    if ef_max <= ef_min:
        raise ValueError(f"{rule.rule}: EF_max {ef_max:.4f} must exceed EF_min {ef_min:.4f}")
    if rule.form == "inverse":
        return rule.max_points * (ef_min / ef - 1.0) / (ef_min / ef_max - 1.0)
    return rule.max_points * (ef - ef_min) / (ef_max - ef_min)


def _timed_rule(name: str, node: dict[str, Any], path: Path) -> TimedEventRule:
    try:
        return TimedEventRule(p_perf=float(node["p_perf"]), p_min=float(node["p_min"]),
                              tmax_factor=float(node["tmax_factor"]),
                              exponent=float(node.get("exponent", 1.0)), rule=str(node.get("rule", name)))
    except KeyError as exc:
        raise ValueError(f"{path}: events.{name} lacks {exc.args[0]!r} (need p_perf, p_min, tmax_factor)") from exc


def load_competition(path: str | Path) -> Competition:
    """``Competition`` from ``conf/competition/<name>.yaml`` (layout: see the shipped files)."""
    path = Path(path)
    doc = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
    return competition_from_dict(doc, path)


def competition_from_dict(doc: dict[str, Any], path: str | Path = "<competition>") -> Competition:
    """``Competition`` from the mapping of a ``conf/competition/<name>.yaml`` (e.g. the composed
    ``competition`` group of lapcal-study); ``path`` names it in error messages."""
    path = Path(path)
    for key in ("events", "tmin_s", "endurance"):
        if key not in doc:
            raise ValueError(f"{path}: missing top-level key {key!r}")
    events = {name: _timed_rule(name, node, path) for name, node in doc["events"].items()}
    tmin = {name: float(v) for name, v in doc["tmin_s"].items()}
    missing = set(events) - set(tmin)
    if missing:
        raise ValueError(f"{path}: tmin_s lacks reference times for {sorted(missing)}")
    eff = EfficiencyRule(**doc.get("efficiency", {}).get("rule", {}))
    ref_node = doc.get("efficiency", {}).get("reference")
    ref = None
    if ref_node is not None:
        ref = EfficiencyReference(tmin_s=float(ref_node["tmin_s"]), tmin_laps=int(ref_node["tmin_laps"]),
                                  co2_min_kg=float(ref_node["co2_min_kg"]),
                                  co2_min_laps=int(ref_node["co2_min_laps"]),
                                  factor_max=float(ref_node["factor_max"]))
    endu = doc["endurance"]
    return Competition(name=str(doc.get("name", path.stem)), rules=str(doc.get("rules", "")),
                       events=events, tmin_s=tmin, efficiency=eff, efficiency_reference=ref,
                       endurance_lap_length_m=float(endu["lap_length_m"]), endurance_laps=int(endu["laps"]),
                       source=str(doc.get("source", "")))


def _number(value: Any) -> float:
    """``value`` as float; None (JSON null) as NaN."""
    return math.nan if value is None else float(value)


def _finished_time_s(summary: dict[str, Any]) -> float:
    """The summary's ``time_s``, NaN when the run failed or the pack ran out (a DNF)."""
    if summary.get("failed") or float(summary.get("pack_runs_out", 0.0) or 0.0) > 0.0:
        return math.nan
    return _number(summary.get("time_s"))


def event_points(summaries: dict[str, dict[str, Any]], competition: Competition) -> dict[str, float]:
    """Points per event from the simulate stage's event summaries (``{event: {time_s, ...}}``).

    Timed events present in both ``summaries`` and the competition are scored; a summary with
    ``failed`` or ``pack_runs_out`` is a DNF (0 points: the 2026 partial laps score is not
    modelled). ``efficiency`` is scored from ``endurance`` ``time_s`` and ``energy_terminal_wh``
    when the competition has efficiency references and the summary has an energy (a car
    simulated without a pack model gets no ``efficiency`` key, not 0); the simulated endurance is taken as the
    competition's full distance (``endurance.laps`` x ``lap_length_m``, 22 km in both files, as
    conf/event/endurance.yaml), so its per-lap time and CO2 are the totals over those laps.
    ``total`` sums what was scored.
    """
    out: dict[str, float] = {}
    for name, rule in competition.events.items():
        if name in summaries:
            out[name] = timed_event_points(_finished_time_s(summaries[name]), competition.tmin_s[name], rule)
    endu = summaries.get("endurance")
    energy_wh = _number(endu.get("energy_terminal_wh")) if endu is not None else math.nan
    if endu is not None and competition.efficiency_reference is not None and math.isfinite(energy_wh):
        energy_j = energy_wh * 3600.0
        out["efficiency"] = efficiency_points(_finished_time_s(endu), energy_j,
                                              competition.endurance_laps, competition.endurance_lap_length_m,
                                              competition.efficiency_reference, competition.efficiency)
    out["total"] = float(sum(out.values()))
    return out
