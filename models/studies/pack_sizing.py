"""Accumulator sizing (guide, "Accumulator Energy Determination"): the smallest pack, cells in
series x cells in parallel, that finishes the 22 km endurance at a software power limit with an
SOC margin.

The guide's warning: the pack losses depend on the pack resistance R = Ns/Np * R_cell, which
depends on the cell count being chosen, so the energy the endurance needs cannot be found once
and divided by the cell energy. Here every candidate pack is simulated with its own resistance,
capacity and OCV (``models.solvers.lap.run_laps``), and for each Ns the parallel count is found by
a fixed-point iteration:

    Np_0     = Ns * R_cell / R_guess                  (the guide's educated resistance guess)
    E_k      = cell energy of the endurance driven with the pack (Ns, Np_k)      [Wh]
    Np_{k+1} = ceil(E_k / (Ns * e_cell))   e_cell = C_cell * integral_{SOC_target}^{SOC_0} OCV dSOC

until Np_{k+1} = Np_k. The solver counts cell energy as OCV * I, so E <= Np Ns e_cell is exactly
SOC_end >= SOC_target. E falls as Np grows (lower R, higher voltage), so the fixed point is the
smallest feasible Np; it is then confirmed by simulating Np (finishes) and Np - 1 (does not).
``method="bisect"`` instead bisects Np over its range on the monotone SOC at the end (slower,
kept as the check of the iteration).

The smallest pack is the one with the fewest cells (pack mass and cost go with the cell count);
ties go to the faster endurance.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from models.params import Accumulator, Vehicle, replace_paths
from models.solvers.lap import LapError, run_laps
from models.studies.events import Event
from models.studies.points_metric import with_event_settings
from models.studies.power_limit_sweep import Endurance, endurance_from_config
from models.studies.runner import ResultCache, evaluate
from models.track import Track, load_track

CELL_MASS_18650_KG = 0.048


def cell_energy_wh(ocv_soc: Sequence[float], ocv_v: Sequence[float], capacity_ah: float,
                   soc_high: float, soc_low: float) -> float:
    """Open-circuit energy of one cell [Wh] from soc_high down to soc_low: C * integral OCV dSOC
    (the piecewise-linear OCV curve integrated exactly)."""
    if soc_low >= soc_high:
        return 0.0
    knots = [s for s in ocv_soc if soc_low < s < soc_high]
    s = np.array([soc_low, *knots, soc_high])
    v = np.interp(s, ocv_soc, ocv_v)
    return float(capacity_ah * np.sum(0.5 * (v[1:] + v[:-1]) * np.diff(s)))


@dataclass
class SizingResult:
    """Outcome of :meth:`PackSizer.size`. ``best`` is None when nothing in range finishes;
    ``reason`` then says why."""

    best: dict[str, Any] | None
    candidates: pd.DataFrame  # per Ns: smallest Np that finishes (or why none)
    iterations: pd.DataFrame  # every fixed-point step (or bisection probe)
    evaluations: pd.DataFrame  # every simulated pack
    reason: str = ""
    settings: dict[str, Any] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)  # e.g. the answer sits on a range edge

    @property
    def feasible(self) -> bool:
        return self.best is not None

    @property
    def simulations(self) -> int:
        return len(self.evaluations)


def _accumulator(vehicle: Vehicle) -> Accumulator:
    """The car's accumulator (pack sizing needs one; ``PackSizer`` checks it on construction)."""
    if vehicle.accumulator is None:
        raise ValueError(f"pack sizing: vehicle {vehicle.name!r} has no accumulator")
    return vehicle.accumulator


class PackSizer:
    """Simulates candidate packs (each once: results are memoised by (Ns, Np)).

    vehicle: the car (its accumulator gives the cell: R_cell, capacity, OCV, SOC limits);
    software_limit_w: endurance power limit at the terminals [W]; soc_margin: SOC the pack must
    still have above ``min_soc`` at the finish; cell_mass_kg: per cell [kg] for the pack mass
    (None: no mass column); mass_follows_pack: the car's mass changes by the cell mass of the
    difference to its own pack (off: the car's mass is held, as in the guide).
    """

    def __init__(self, vehicle: Vehicle, track: Track, software_limit_w: float,
                 soc_margin: float = 0.05, endurance: Endurance | None = None,
                 cell_mass_kg: float | None = CELL_MASS_18650_KG,
                 mass_follows_pack: bool = False) -> None:
        acc = vehicle.accumulator
        if acc is None or not vehicle.has_motors:
            raise ValueError("pack sizing needs a vehicle with motors and an accumulator")
        if vehicle.power_limit.mode.value != "electrical":
            raise ValueError("pack sizing needs vehicle.power_limit.mode = electrical")
        if not 0.0 <= soc_margin < acc.initial_soc - acc.min_soc:
            raise ValueError(f"soc_margin = {soc_margin}: expected 0 <= margin < initial_soc - "
                             f"min_soc = {acc.initial_soc - acc.min_soc:.3f}")
        if software_limit_w <= 0:
            raise ValueError(f"software_limit_w = {software_limit_w}: expected > 0")
        if mass_follows_pack and cell_mass_kg is None:
            raise ValueError("mass_follows_pack needs cell_mass_kg")
        self.vehicle = replace_paths(vehicle, {"power_limit.software_limit_w":
                                               float(software_limit_w)})
        self.track = track
        if endurance is None:
            endurance = Endurance()
        self.endurance = endurance
        self.n_laps = endurance.n_laps(track)
        self.soc_margin = float(soc_margin)
        self.soc_target = acc.min_soc + self.soc_margin
        self.cell_mass_kg = cell_mass_kg
        self.mass_follows_pack = mass_follows_pack
        self.limit_w = self.vehicle.power_limit.effective_limit_w
        self.cell_usable_wh = cell_energy_wh(acc.ocv_soc, acc.ocv_v, acc.cell_capacity_ah,
                                             acc.initial_soc, self.soc_target)
        self._memo: dict[tuple[int, int], dict[str, Any]] = {}

    # -- one candidate ------------------------------------------------------------------------
    def candidate_vehicle(self, ns: int, np_: int) -> Vehicle:
        """The car with an Ns x Np pack (its resistance Ns/Np R_cell follows)."""
        acc = _accumulator(self.vehicle)
        changes: dict[str, Any] = {"accumulator.cells_series": int(ns), "accumulator.cells_parallel": int(np_)}
        if self.mass_follows_pack and self.cell_mass_kg is not None:  # __init__: one implies the other
            d_cells = ns * np_ - acc.cells_series * acc.cells_parallel
            changes["mass_kg"] = self.vehicle.mass_kg + d_cells * self.cell_mass_kg
        return replace_paths(self.vehicle, changes)

    def np_min_for_power(self, ns: int) -> int:
        """Fewest parallel strings with which Ns cells can deliver the limit at full charge:
        OCV^2 / (4 R) >= P  ->  Np >= 4 P R_cell / (Ns OCV_cell,max^2)."""
        acc = _accumulator(self.vehicle)
        ocv_max = max(acc.ocv_v)
        return max(1, math.ceil(4.0 * self.limit_w * acc.cell_resistance_ohm
                                / (ns * ocv_max ** 2) - 1e-12))

    def np_for_energy(self, ns: int, energy_cells_wh: float) -> int:
        """Parallel strings whose usable energy (down to the SOC target) covers the cell energy
        [Wh] of the endurance."""
        return max(1, math.ceil(energy_cells_wh / (ns * self.cell_usable_wh) - 1e-9))

    def evaluate(self, ns: int, np_: int) -> dict[str, Any]:
        """Simulate the endurance with an Ns x Np pack (memoised): SOC at the end, energies,
        time, and ``finishes`` (SOC_end >= min_soc + margin) or the reason it does not."""
        key = (int(ns), int(np_))
        if key in self._memo:
            return self._memo[key]
        v = self.candidate_vehicle(ns, np_)
        acc = _accumulator(v)
        row: dict[str, Any] = {"cells_series": key[0], "cells_parallel": key[1], "cells": key[0] * key[1],
               "pack_resistance_ohm": acc.resistance_ohm, "capacity_ah": acc.capacity_ah,
               "energy_nominal_wh": key[0] * key[1] * cell_energy_wh(
                   acc.ocv_soc, acc.ocv_v, acc.cell_capacity_ah, 1.0, 0.0),
               "max_ocv_v": key[0] * max(acc.ocv_v), "vehicle_mass_kg": v.mass_kg}
        if self.cell_mass_kg is not None:
            row["cells_mass_kg"] = key[0] * key[1] * self.cell_mass_kg
        try:
            res = run_laps(v, self.track, n_laps=self.n_laps,
                           standing_start=self.endurance.standing_start,
                           settings=self.endurance.settings)
        except LapError as exc:
            row |= {"time_s": math.nan, "energy_cells_wh": math.nan,
                    "energy_terminal_wh": math.nan, "soc_end": math.nan, "finishes": False,
                    "reason": f"cannot supply the power limit: {exc}"}
        else:
            e_cells = float(sum(res.lap_energy_cells_wh))
            finishes = res.soc_end >= self.soc_target
            reason = "" if finishes else (
                f"SOC at the end {res.soc_end:.3f} < min_soc + margin {self.soc_target:.3f}"
                + (" (pack runs out)" if res.warnings else ""))
            row |= {"time_s": res.time_s, "energy_cells_wh": e_cells, "soc_min": float(np.min(res["soc"])),
                    "energy_terminal_wh": float(sum(res.lap_energy_terminal_wh)),
                    "soc_end": res.soc_end, "finishes": bool(finishes), "reason": reason}
        self._memo[key] = row
        return row

    # -- smallest Np for one Ns -----------------------------------------------------------------
    def _confirm_minimal(self, ns: int, np_: int, np_lo: int, np_hi: int,
                         log: list[dict[str, Any]]) -> int | None:
        """From a candidate Np, step until Np finishes and Np - 1 does not (or Np = np_lo)."""
        while np_ <= np_hi and not self.evaluate(ns, np_)["finishes"]:
            log.append(self._log_row(ns, np_, "confirm: does not finish, +1"))
            np_ += 1
        if np_ > np_hi:
            return None
        while np_ > np_lo and self.evaluate(ns, np_ - 1)["finishes"]:
            log.append(self._log_row(ns, np_ - 1, "confirm: one fewer also finishes, -1"))
            np_ -= 1
        if np_ > np_lo:
            log.append(self._log_row(ns, np_ - 1, "confirm: one fewer string does not finish"))
        return np_

    def _log_row(self, ns: int, np_: int, step: str, iteration: int | None = None,
                 np_next: int | None = None) -> dict[str, Any]:
        r = self.evaluate(ns, np_)
        return {"cells_series": ns, "iteration": iteration, "step": step,
                "cells_parallel": np_, "pack_resistance_ohm": r["pack_resistance_ohm"],
                "energy_cells_wh": r["energy_cells_wh"], "soc_end": r["soc_end"],
                "finishes": r["finishes"], "np_required": np_next, "reason": r["reason"]}

    def min_parallel_fixed_point(self, ns: int, np_lo: int, np_hi: int, np_guess: int,
                                 max_iter: int = 12) -> tuple[int | None, list[dict[str, Any]]]:
        """Smallest Np in [np_lo, np_hi] for Ns by the resistance/energy fixed point (module
        docstring); returns (Np or None, the iteration log)."""
        log: list[dict[str, Any]] = []
        np_min = max(np_lo, self.np_min_for_power(ns))
        if np_min > np_hi:
            return None, log
        np_k = min(max(int(np_guess), np_min), np_hi)
        seen: list[int] = []
        for k in range(max_iter):
            r = self.evaluate(ns, np_k)
            if math.isnan(r["energy_cells_wh"]):
                np_next = np_k + 1  # cannot supply at some SOC: more strings
            else:
                np_next = max(self.np_for_energy(ns, r["energy_cells_wh"]), np_min)
            log.append(self._log_row(ns, np_k, "fixed point", k, np_next))
            if np_next == np_k:
                break
            if np_next in seen:  # a 2-cycle from the ceil: the larger one is the candidate
                np_k = max(np_k, np_next)
                break
            seen.append(np_k)
            if np_next > np_hi:
                if np_k == np_hi:
                    break
                np_next = np_hi
            np_k = max(np_next, np_min)
        return self._confirm_minimal(ns, np_k, np_lo, np_hi, log), log

    def min_parallel_bisect(self, ns: int, np_lo: int, np_hi: int) -> tuple[int | None, list[dict[str, Any]]]:
        """Smallest Np in [np_lo, np_hi] for Ns by bisection on "finishes" (monotone in Np)."""
        log: list[dict[str, Any]] = []
        if not self.evaluate(ns, np_hi)["finishes"]:
            log.append(self._log_row(ns, np_hi, "bisect: largest does not finish"))
            return None, log
        log.append(self._log_row(ns, np_hi, "bisect: hi"))
        if self.evaluate(ns, np_lo)["finishes"]:
            log.append(self._log_row(ns, np_lo, "bisect: smallest finishes"))
            return np_lo, log
        lo, hi = np_lo, np_hi  # lo fails, hi finishes
        while hi - lo > 1:
            mid = (lo + hi) // 2
            ok = self.evaluate(ns, mid)["finishes"]
            log.append(self._log_row(ns, mid, "bisect"))
            lo, hi = (lo, mid) if ok else (mid, hi)
        return hi, log

    # -- the search -------------------------------------------------------------------------------
    def size(self, series: Sequence[int], parallel: tuple[int, int], method: str = "fixed_point",
             r_guess_ohm: float | None = None, max_time_s: float | None = None) -> SizingResult:
        """Smallest pack over Ns in ``series`` and Np in [parallel[0], parallel[1]].

        r_guess_ohm: the first resistance guess of the fixed point (default: the car's own
        pack); later Ns start from the previous Ns's converged energy. max_time_s: only packs
        whose endurance takes at most this long [s] may be chosen (a low-voltage pack saves cells
        by hitting the motors' back-EMF limit earlier, i.e. by driving slower)."""
        series = sorted({int(x) for x in series})
        np_lo, np_hi = int(parallel[0]), int(parallel[1])
        if not series or series[0] < 1 or np_lo < 1 or np_hi < np_lo:
            raise ValueError(f"pack ranges: series {series}, parallel [{np_lo}, {np_hi}]: "
                             "expected positive cell counts and parallel[0] <= parallel[1]")
        if method not in ("fixed_point", "bisect"):
            raise ValueError(f"method = {method!r}: expected fixed_point or bisect")
        acc = _accumulator(self.vehicle)
        r_guess = acc.resistance_ohm if r_guess_ohm is None else float(r_guess_ohm)
        if not r_guess > 0:
            raise ValueError(f"r_guess_ohm = {r_guess_ohm}: expected > 0")
        cand_rows, log = [], []
        e_prev = None
        for ns in series:
            if method == "bisect":
                np_best, steps = self.min_parallel_bisect(ns, np_lo, np_hi)
            else:
                guess = (self.np_for_energy(ns, e_prev) if e_prev is not None
                         else round(ns * acc.cell_resistance_ohm / r_guess))
                np_best, steps = self.min_parallel_fixed_point(ns, np_lo, np_hi, guess)
            log += steps
            if np_best is None:
                why = self._why_none(ns, np_hi)
                cand_rows.append({"cells_series": ns, "cells_parallel": None, "finishes": False,
                                  "reason": why})
                continue
            r = self.evaluate(ns, np_best)
            e_prev = r["energy_cells_wh"]
            cand_rows.append(dict(r))
        cands = pd.DataFrame(cand_rows)
        evals = pd.DataFrame(list(self._memo.values()))
        iters = pd.DataFrame(log)
        settings = {"software_limit_w": self.limit_w, "soc_margin": self.soc_margin,
                    "soc_target": self.soc_target, "laps": self.n_laps,
                    "distance_m": self.n_laps * self.track.length_m, "track": self.track.name,
                    "series": series, "parallel": [np_lo, np_hi], "method": method,
                    "cell_usable_wh": self.cell_usable_wh, "r_guess_ohm": r_guess,
                    "cell_mass_kg": self.cell_mass_kg, "mass_follows_pack": self.mass_follows_pack}
        settings["max_time_s"] = max_time_s
        ok = cands[cands["finishes"].astype(bool)] if len(cands) else cands
        if max_time_s is not None and len(ok):
            cands["within_time"] = cands["finishes"].astype(bool) & (cands["time_s"] <= max_time_s)
            if not cands["within_time"].any():
                reason = (f"packs finish, but none within max_time_s = {max_time_s:g} s (fastest "
                          f"{ok['time_s'].min():.1f} s)")
                return SizingResult(None, cands, iters, evals, reason, settings)
            ok = cands[cands["within_time"]]
        if len(ok) == 0:
            reasons = sorted(set(cands["reason"]))
            reason = (f"no pack with series in [{series[0]}, {series[-1]}] and parallel in "
                      f"[{np_lo}, {np_hi}] finishes {self.n_laps} laps at "
                      f"{self.limit_w / 1e3:g} kW with SOC >= {self.soc_target:.3f}: "
                      + "; ".join(reasons))
            return SizingResult(None, cands, iters, evals, reason, settings)
        best = ok.sort_values(["cells", "time_s"], kind="stable").iloc[0].to_dict()
        best = {k: (int(v) if k in ("cells_series", "cells_parallel", "cells")
                    else v.item() if isinstance(v, np.generic) else v)
                for k, v in best.items()}
        notes = []
        if best["cells_parallel"] == np_hi:
            notes.append(f"the chosen Np = {np_hi} is the top of the parallel range")
        if best["cells_series"] in (series[0], series[-1]) and len(series) > 1:
            notes.append(f"the chosen Ns = {best['cells_series']} is an end of the series range: "
                         "a wider range may hold a smaller pack")
        return SizingResult(best, cands, iters, evals, "", settings, notes)

    def _why_none(self, ns: int, np_hi: int) -> str:
        if self.np_min_for_power(ns) > np_hi:
            return (f"Ns={ns}: cannot supply {self.limit_w / 1e3:g} kW with <= {np_hi} strings "
                    f"(needs Np >= {self.np_min_for_power(ns)})")
        r = self.evaluate(ns, np_hi)
        return f"Ns={ns}: even Np={np_hi} does not finish ({r['reason']})"


def iteration_table(result: SizingResult, ns: int | None = None) -> pd.DataFrame:
    """The fixed-point steps of one Ns (default: the chosen pack's)."""
    if ns is None:
        if result.best is None:
            return result.iterations.iloc[0:0]
        ns = result.best["cells_series"]
    it = result.iterations
    return it[it["cells_series"] == ns].reset_index(drop=True)


def pack_sizing_figure(result: SizingResult, path: str | os.PathLike[str]) -> str | os.PathLike[str]:
    """Smallest Np and the cell count per Ns (left), SOC at the end of every simulated pack
    against Np with the target (right)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    c = result.candidates[result.candidates["finishes"].astype(bool)]
    if len(c):
        ax.bar(c["cells_series"], c["cells"], color="C0", alpha=0.7, label="cells Ns x Np")
        for r in c.itertuples():
            ax.annotate(f"{int(r.cells_parallel)}p", (r.cells_series, r.cells), ha="center",
                        va="bottom", fontsize=8)
        ax.set_ylim(0.9 * c["cells"].min(), 1.04 * c["cells"].max())
        axt = ax.twinx()
        axt.plot(c["cells_series"], c["time_s"], "k.-", label="endurance time")
        axt.set_ylabel("endurance time [s]")
        axt.legend(loc="upper right", fontsize=8)
    if result.best is not None:
        ax.bar([result.best["cells_series"]], [result.best["cells"]], color="C3",
               label=f"chosen {result.best['cells_series']}s{result.best['cells_parallel']}p")
    ax.set_xlabel("cells in series Ns")
    ax.set_ylabel("cells in the smallest pack that finishes")
    ax.legend(loc="upper left", fontsize=8)
    ax.grid(alpha=0.3)
    ev = result.evaluations
    groups = list(ev.groupby("cells_series"))
    cmap = plt.get_cmap("viridis")
    for k, (ns, g) in enumerate(groups):
        g = g.sort_values("cells_parallel")
        ax2.plot(g["cells_parallel"], g["soc_end"], "o-", ms=3,
                 color=cmap(k / max(len(groups) - 1, 1)), label=f"{ns}s")
    ax2.axhline(result.settings["soc_target"], color="k", ls="--", lw=1, label="min_soc + margin")
    ax2.set_xlabel("cells in parallel Np")
    ax2.set_ylabel("SOC at the end of the endurance")
    ax2.legend(fontsize=7, ncol=3)
    ax2.grid(alpha=0.3)
    s = result.settings
    fig.suptitle(f"pack sizing: {s['laps']} laps of {s['track']} at {s['software_limit_w'] / 1e3:g}"
                 f" kW, SOC margin {s['soc_margin']:g}", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def pack_points(sizer: PackSizer, result: SizingResult, event: Event, cache: ResultCache | None = None,
                extra_parallel: int = 3, track: str | None = None, ds_m: float = 0.5,
                other_events_software_limit_w: float | None = None) -> pd.DataFrame:
    """Competition points (``models.studies.points_metric``, the ``points`` event) of the packs
    around each Ns's smallest finishing one: Np from Np_min - 1 to Np_min + ``extra_parallel``
    (a bigger pack finishes more surely, but is heavier when the mass follows the pack and has
    a lower resistance). The endurance runs at the sizer's software limit on its track; the other
    events with ``other_events_software_limit_w`` (the study vehicle's own setting: the sizing
    limit is an endurance setting). One row per pack: cells_series, cells_parallel, cells,
    vehicle_mass_kg, then the points metrics."""
    endurance = sizer.endurance
    ev = with_event_settings(event, "endurance", software_limit_w=float(sizer.limit_w),
                             track=track or sizer.track.name, ds_m=float(ds_m),
                             standing_start=bool(endurance.standing_start),
                             laps=int(sizer.n_laps), distance_km=None)
    packs: list[tuple[int, int]] = []
    for r in result.candidates.itertuples(index=False):
        np_min = getattr(r, "cells_parallel", None)
        if np_min is None or not np.isfinite(np_min):
            continue
        lo = max(1, int(np_min) - 1)
        packs += [(int(r.cells_series), n) for n in range(lo, int(np_min) + int(extra_parallel) + 1)]
    if not packs:
        return pd.DataFrame()
    own = {"power_limit.software_limit_w": other_events_software_limit_w}
    vehicles = [replace_paths(sizer.candidate_vehicle(ns, n), own) for ns, n in packs]
    res = evaluate(ev, vehicles, cache=cache, desc="pack points",
                   labels=[{"cells_series": ns, "cells_parallel": n} for ns, n in packs])
    keep = ("points", "points_if_finish", "p_finish")
    rows = [{"cells_series": ns, "cells_parallel": n, "cells": ns * n, "vehicle_mass_kg": v.mass_kg,
             **{k: m[k] for k in m if k in keep or k.startswith("points_")},
             "endurance_time_s": m.get("endurance_time_s"), "endurance_soc_min": m.get("endurance_soc_min")}
            for (ns, n), v, m in zip(packs, vehicles, res, strict=True)]
    return pd.DataFrame(rows)


def study_from_config(study_cfg: Mapping[str, Any], vehicle: Vehicle, model: str = "two_track",
                      figure_dir: str | os.PathLike[str] | None = None,
                      points: Mapping[str, Any] | None = None,
                      ) -> tuple[dict[str, pd.DataFrame], dict[str, Any]]:
    """Run ``conf/study/pack_sizing.yaml``: (tables by name, summary). Writes
    ``pack_sizing.png`` into figure_dir unless it is None. ``points`` (``study.metric=points``:
    {event: the points Event, cache}) adds the ``pack_points`` table (``pack_points``) and to the
    summary the smallest pack within ``points_tol`` of the most expected points (``points_best``)."""
    from pathlib import Path

    track = load_track(study_cfg["track"], ds_m=float(study_cfg.get("ds_m", 0.5)))
    endurance = endurance_from_config(study_cfg, model)
    sizer = PackSizer(vehicle, track, float(study_cfg["software_limit_w"]),
                      soc_margin=float(study_cfg.get("soc_margin", 0.05)), endurance=endurance,
                      cell_mass_kg=study_cfg.get("cell_mass_kg"),
                      mass_follows_pack=bool(study_cfg.get("mass_follows_pack", False)))
    ser = study_cfg["series"]
    par = study_cfg["parallel"]
    result = sizer.size(range(int(ser["start"]), int(ser["stop"]) + 1),
                        (int(par["start"]), int(par["stop"])),
                        method=str(study_cfg.get("method", "fixed_point")),
                        r_guess_ohm=study_cfg.get("r_guess_ohm"),
                        max_time_s=study_cfg.get("max_time_s"))
    if figure_dir is not None and len(result.evaluations):
        pack_sizing_figure(result, Path(figure_dir) / "pack_sizing.png")
    summary = {"feasible": result.feasible, "best": result.best, "reason": result.reason,
               "notes": result.notes, "simulations": result.simulations, **result.settings}
    tables = {"pack_candidates": result.candidates, "pack_iterations": result.iterations,
              "pack_evaluations": result.evaluations}
    if points is not None:
        pp = pack_points(sizer, result, points["event"], cache=points.get("cache"),
                         extra_parallel=int(study_cfg.get("points_extra_parallel", 3)),
                         track=str(study_cfg["track"]), ds_m=float(study_cfg.get("ds_m", 0.5)),
                         other_events_software_limit_w=vehicle.power_limit.software_limit_w)
        tables["pack_points"] = pp
        if len(pp) and pp["points"].notna().any():
            # the smallest pack within points_tol of the most points (more cells for less than
            # that is not worth it; ties: more points)
            tol = float(study_cfg.get("points_tol", 0.5))
            near = pp[pp["points"] >= pp["points"].max() - tol]
            best = near.sort_values(["cells", "points"], ascending=[True, False], kind="stable").iloc[0]
            summary["points_best"] = {k: (v.item() if isinstance(v, np.generic) else v)
                                      for k, v in best.to_dict().items()}
    return tables, summary


__all__ = ["CELL_MASS_18650_KG", "cell_energy_wh", "SizingResult", "PackSizer",
           "iteration_table", "pack_sizing_figure", "study_from_config", "pack_points"]
