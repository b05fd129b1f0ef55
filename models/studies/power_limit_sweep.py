"""Software power-limit sweep of the 22 km endurance (guide, "Accumulator Energy Determination").

For each software limit at the accumulator terminals the endurance is driven with the lap solver
(``models.solvers.lap.run_laps``: the first lap from a standing start, the rest flying, pack SOC
and voltage sag integrated) and summarised: total and lap time, energy at the terminals (the
energy meter) and at the cells, where the difference went (pack I^2 R, motor joule + speed
losses, gearbox/inverter, drag), mean power, SOC at the end and whether the pack runs out.

    table = power_limit_sweep(vehicle, load_track("fsae_autocross"), np.arange(30e3, 80e3 + 1, 5e3))

Energies are in Wh (``*_wh``), times in s, powers in W, as the column names say.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from models.params import Vehicle, replace_paths
from models.solvers.lap import LapError, LapResult, LapSettings, run_laps
from models.studies.points import Competition
from models.studies.points_metric import finish_probability, score
from models.track import Track, load_track

if TYPE_CHECKING:  # pandas (0.3 s) only for the sweep tables, not for an endurance run
    import pandas as pd

ENDURANCE_DISTANCE_M = 22_000.0  # FSAE endurance


@dataclass(frozen=True)
class Endurance:
    """Endurance settings: distance [m] (laps = round(distance / lap length), at least 1),
    standing first lap, lap-solver settings."""

    distance_m: float = ENDURANCE_DISTANCE_M
    standing_start: bool = True
    settings: LapSettings = field(default_factory=LapSettings)
    laps: int | None = None  # None: from distance_m

    def n_laps(self, track: Track) -> int:
        """Number of laps of ``track`` that make up the distance."""
        if not track.closed:
            raise ValueError(f"track {track.name!r} is open: the endurance needs a closed lap")
        if self.laps is not None:
            return int(self.laps)
        return max(1, round(self.distance_m / track.length_m))


def energy_breakdown_wh(res: LapResult) -> dict[str, float]:
    """Where the energy went over a run [Wh]: cells, terminals, pack I^2 R, motor losses, the
    rest of the driveline (gearbox, inverter) and mechanical drive energy, and drag."""
    c = res.columns
    dt_s = np.diff(np.append(c["time_s"], res.time_s))
    e = {
        "energy_cells_wh": float(sum(res.lap_energy_cells_wh)),
        "energy_terminal_wh": float(sum(res.lap_energy_terminal_wh)),
        "pack_loss_wh": float(np.sum(c["p_pack_loss_w"] * dt_s) / 3600.0),
        "motor_loss_wh": float(np.sum(c["p_motor_loss_w"] * dt_s) / 3600.0),
        "mech_drive_wh": float(np.sum(np.maximum(c["p_mech_w"], 0.0) * dt_s) / 3600.0),
        "drag_wh": float(np.sum(c["drag_n"] * c["speed_mps"] * dt_s) / 3600.0),
    }
    e["driveline_loss_wh"] = e["energy_terminal_wh"] - e["motor_loss_wh"] - e["mech_drive_wh"]
    return e


def endurance_metrics(vehicle: Vehicle, track: Track, endurance: Endurance = Endurance()) -> dict[str, Any]:
    """One endurance run of ``vehicle`` as flat metrics (SI, units in the names).

    An infeasible setting (the pack cannot supply the power limit at any SOC) gives NaN metrics
    and ``infeasible`` = the solver's reason instead of raising.
    """
    n_laps = endurance.n_laps(track)
    acc = vehicle.accumulator
    base: dict[str, Any] = {"laps": n_laps, "distance_m": n_laps * track.length_m,
            "min_soc": acc.min_soc if acc is not None else math.nan}
    try:
        res = run_laps(vehicle, track, n_laps=n_laps, standing_start=endurance.standing_start,
                       settings=endurance.settings)
    except LapError as exc:
        nan_keys = ("time_s", "mean_lap_s", "first_lap_s", "flying_lap_s", "energy_cells_wh",
                    "energy_terminal_wh", "pack_loss_wh", "motor_loss_wh", "driveline_loss_wh",
                    "mech_drive_wh", "drag_wh", "mean_terminal_power_w", "peak_terminal_power_w",
                    "peak_cell_power_w", "pack_efficiency", "soc_end", "soc_min")
        return base | {k: math.nan for k in nan_keys} | {"pack_runs_out": True,
                                                          "infeasible": str(exc)}
    laps = np.asarray(res.lap_times_s)
    c = res.columns
    out = base | {
        "time_s": res.time_s,
        "mean_lap_s": float(laps.mean()),
        "first_lap_s": float(laps[0]),
        "flying_lap_s": float(np.median(laps[1:])) if laps.size > 1 else float(laps[0]),
    }
    out |= energy_breakdown_wh(res)
    out |= {
        "mean_terminal_power_w": out["energy_terminal_wh"] * 3600.0 / res.time_s,
        "peak_terminal_power_w": float(c["p_terminal_w"].max()),
        "peak_cell_power_w": float(c["p_cells_w"].max()),
        "pack_efficiency": out["energy_terminal_wh"] / out["energy_cells_wh"]
        if out["energy_cells_wh"] > 0 else math.nan,
        "soc_end": res.soc_end,
        "soc_min": float(np.min(c["soc"])) if acc is not None else math.nan,
        "pack_runs_out": bool(res.warnings) or (acc is not None and res.soc_end < acc.min_soc),
        "infeasible": "",
    }
    return out


def power_limit_sweep(vehicle: Vehicle, track: Track, limits_w: Sequence[float] | np.ndarray,
                      endurance: Endurance = Endurance()) -> pd.DataFrame:
    """Endurance metrics for each software power limit [W] (one row each, ascending limit).

    ``vehicle.power_limit.mode`` must be ``electrical`` (the limit at the terminals)."""
    if vehicle.power_limit.mode.value != "electrical":
        raise ValueError("power_limit_sweep needs vehicle.power_limit.mode = electrical (the "
                         f"limit at the accumulator terminals), not {vehicle.power_limit.mode.value}")
    if len(limits_w) == 0:
        raise ValueError("power_limit_sweep: no power limits given")
    rows = []
    for limit_w in sorted(float(x) for x in limits_w):
        if limit_w <= 0:
            raise ValueError(f"software power limit {limit_w} W: expected > 0")
        v = replace_paths(vehicle, {"power_limit.software_limit_w": limit_w})
        rows.append({"software_limit_w": limit_w,
                     "effective_limit_w": v.power_limit.effective_limit_w}
                    | endurance_metrics(v, track, endurance))
    import pandas as pd

    table = pd.DataFrame(rows)
    table.attrs["track"] = track.name
    table.attrs["vehicle"] = vehicle.name
    return table


def compare_limits(table: pd.DataFrame, high_w: float = 80e3, low_w: float = 40e3) -> dict[str, Any]:
    """Change from the high to the low limit (the guide's 80 -> 40 kW: lap time +2.5 %, energy
    -20 %): mean lap time and terminal/cell energy, in % of the high-limit value."""
    rows = table.set_index("software_limit_w")
    for lim in (high_w, low_w):
        if lim not in rows.index:
            raise ValueError(f"compare_limits: {lim} W is not in the sweep")
    hi, lo = rows.loc[high_w], rows.loc[low_w]

    def pct(col: str) -> float:
        return float(100.0 * (lo[col] - hi[col]) / hi[col])

    return {"high_limit_w": high_w, "low_limit_w": low_w,
            "mean_lap_s_high": float(hi["mean_lap_s"]), "mean_lap_s_low": float(lo["mean_lap_s"]),
            "lap_time_change_pct": pct("mean_lap_s"),
            "energy_terminal_change_pct": pct("energy_terminal_wh"),
            "energy_cells_change_pct": pct("energy_cells_wh"),
            "guide_lap_time_change_pct": 2.5, "guide_energy_change_pct": -20.0}


def marginal_rates(table: pd.DataFrame) -> pd.DataFrame:
    """Between neighbouring limits: terminal energy saved per second of endurance time lost
    [Wh/s] when the limit drops, and the slopes dt/dP [s/kW] and dE/dP [Wh/kW]."""
    t = table.dropna(subset=["time_s", "energy_terminal_wh"]).sort_values("software_limit_w")
    p_kw = t["software_limit_w"].to_numpy() / 1e3
    time_s = t["time_s"].to_numpy()
    e_wh = t["energy_terminal_wh"].to_numpy()
    dp = np.diff(p_kw)
    dt = np.diff(time_s)
    de = np.diff(e_wh)
    with np.errstate(divide="ignore", invalid="ignore"):
        rate = np.where(dt != 0, de / -dt, np.nan)
    import pandas as pd

    return pd.DataFrame({"from_limit_w": p_kw[:-1] * 1e3, "to_limit_w": p_kw[1:] * 1e3,
                         "dtime_dp_s_per_kw": dt / dp, "denergy_dp_wh_per_kw": de / dp,
                         "wh_saved_per_s_lost": rate})


def knee_limit_w(table: pd.DataFrame) -> float:
    """Where the energy-vs-time trade bends: the sweep point farthest from the chord of the
    normalised (endurance time, terminal energy) curve (the "kneedle" point). NaN if < 3 points."""
    t = table.dropna(subset=["time_s", "energy_terminal_wh"]).sort_values("software_limit_w")
    if len(t) < 3:
        return math.nan
    x = t["time_s"].to_numpy()
    y = t["energy_terminal_wh"].to_numpy()
    if np.ptp(x) == 0 or np.ptp(y) == 0:
        return math.nan
    xn = (x - x.min()) / np.ptp(x)
    yn = (y - y.min()) / np.ptp(y)
    # chord from the first (lowest limit) to the last (highest limit) point
    dx, dy = xn[-1] - xn[0], yn[-1] - yn[0]
    dist = np.abs(dy * (xn - xn[0]) - dx * (yn - yn[0])) / math.hypot(dx, dy)
    return float(t["software_limit_w"].to_numpy()[int(np.argmax(dist))])


def power_limit_figure(table: pd.DataFrame, path: Path, guide: bool = True) -> Path:
    """The guide's plot: mean lap time and terminal energy against the software limit (twin
    axes); cell energy dashed; limits where the pack runs out marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = table.sort_values("software_limit_w")
    p_kw = t["software_limit_w"] / 1e3
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    ax.plot(p_kw, t["mean_lap_s"], "o-", color="C0", label="mean lap time")
    ax.set_xlabel("software power limit [kW]")
    ax.set_ylabel("mean lap time [s]", color="C0")
    ax.tick_params(axis="y", colors="C0")
    ax2 = ax.twinx()
    ax2.plot(p_kw, t["energy_terminal_wh"] / 1e3, "s-", color="C3", label="energy, terminals")
    ax2.plot(p_kw, t["energy_cells_wh"] / 1e3, "s--", color="C1", label="energy, cells")
    out = t[t["pack_runs_out"].astype(bool)]
    if len(out):
        ax2.plot(out["software_limit_w"] / 1e3, out["energy_cells_wh"] / 1e3, "x", color="k",
                 ms=10, label="pack runs out")
    ax2.set_ylabel("endurance energy [kWh]", color="C3")
    ax2.tick_params(axis="y", colors="C3")
    lines = ax.get_legend_handles_labels()
    lines2 = ax2.get_legend_handles_labels()
    knee_w = knee_limit_w(table)
    if math.isfinite(knee_w):
        ax.axvline(knee_w / 1e3, color="grey", ls=":", lw=1.0)
        lines[0].append(ax.lines[-1])
        lines[1].append(f"knee ({knee_w / 1e3:g} kW)")
    fig.legend(lines[0] + lines2[0], lines[1] + lines2[1], loc="lower center", ncol=5,
               fontsize=8, frameon=False)
    title = (f"{table.attrs.get('vehicle', '')} endurance on {table.attrs.get('track', '')}: "
             "lap time and energy vs software power limit")
    if guide:
        title += "\n(guide: 80 → 40 kW, lap time +2.5 %, energy −20 %)"
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def points_table(table: pd.DataFrame, vehicle: Vehicle, competition: Competition,
                 other_summaries: Mapping[str, Mapping[str, Any]] | None = None, sigma: float = 0.05,
                 soc_margin: float = 0.0, dnf_points: float = 0.0) -> pd.DataFrame:
    """Competition points per software limit of a ``power_limit_sweep`` table
    (``models.studies.points_metric``): P(finish) from each row's lowest SOC against
    ``min_soc + soc_margin`` with relative energy sigma ``sigma``, the endurance and efficiency
    points if it finishes and expected, and the total with the events in ``other_summaries``
    (accel, skidpad, autocross: they do not depend on the endurance limit).

    Columns: software_limit_w, time_s, energy_terminal_wh, soc_min, p_finish,
    points_endurance_if_finish, points_efficiency_if_finish, points_endurance, points_efficiency,
    points_if_finish, points (expected total)."""
    import pandas as pd

    acc = vehicle.accumulator
    rows = []
    for r in table.sort_values("software_limit_w").itertuples(index=False):
        endu = {"time_s": r.time_s, "energy_terminal_wh": r.energy_terminal_wh}
        if isinstance(r.infeasible, str) and r.infeasible:
            p = 0.0
        elif acc is None:
            p = 1.0
        else:
            p = finish_probability(acc.initial_soc, float(r.soc_min), acc.min_soc + soc_margin, sigma)
        summaries = {**{k: dict(v) for k, v in (other_summaries or {}).items()}, "endurance": endu}
        pts = score(summaries, competition, p, dnf_points)
        rows.append({"software_limit_w": r.software_limit_w, "time_s": r.time_s,
                     "energy_terminal_wh": r.energy_terminal_wh, "soc_min": r.soc_min, **pts})
    return pd.DataFrame(rows)


def points_optimum(points: pd.DataFrame, metric: str = "points") -> dict[str, Any]:
    """The limit [W] with the most ``metric`` (grid), refined by a parabola through it and its
    neighbours (the grid point when on the edge or the parabola opens upward); ``at_bound`` when
    the best is an end of the sweep."""
    t = points.dropna(subset=[metric]).sort_values("software_limit_w")
    if t.empty:
        return {"limit_w": math.nan, metric: math.nan, "at_bound": True}
    x = t["software_limit_w"].to_numpy(float)
    y = t[metric].to_numpy(float)
    i = int(np.argmax(y))
    xr, yr = float(x[i]), float(y[i])
    if 0 < i < len(x) - 1:
        a, b, c = np.polyfit(x[i - 1:i + 2], y[i - 1:i + 2], 2)
        if a < 0:
            xr, yr = float(-b / (2 * a)), float(np.polyval([a, b, c], -b / (2 * a)))
    return {"limit_w_grid": float(x[i]), f"{metric}_grid": float(y[i]), "limit_w": xr,
            f"refined_{metric}": yr, "at_bound": bool(i == 0 or i == len(x) - 1)}


def limits_from_config(cfg: Mapping[str, Any]) -> np.ndarray:
    """Software limits [W] from ``{start_w, stop_w, step_w}`` (stop included) or ``values_w``."""
    if cfg.get("values_w") is not None:
        return np.asarray([float(x) for x in cfg["values_w"]])
    start, stop, step = float(cfg["start_w"]), float(cfg["stop_w"]), float(cfg["step_w"])
    if step <= 0 or stop < start:
        raise ValueError(f"power limits: start {start}, stop {stop}, step {step}: expected "
                         "step > 0 and stop >= start")
    return np.round(np.arange(start, stop + 0.5 * step, step), 6)


def endurance_from_config(cfg: Mapping[str, Any], model: str = "two_track") -> Endurance:
    """``Endurance`` from a study config node (distance_km, laps, standing_start)."""
    return Endurance(distance_m=float(cfg.get("distance_km", 22.0)) * 1e3,
                     standing_start=bool(cfg.get("standing_start", True)),
                     settings=LapSettings(model=model),
                     laps=None if cfg.get("laps") is None else int(cfg["laps"]))


def study_from_config(study_cfg: Mapping[str, Any], vehicle: Vehicle, model: str = "two_track",
                      figure_dir: Path | None = None, points: Mapping[str, Any] | None = None,
                      ) -> tuple[dict[str, pd.DataFrame], dict[str, Any]]:
    """Run the sweep of ``conf/study/power_limit_sweep.yaml``: (tables by name, summary).
    Writes ``power_limit_sweep.png`` into figure_dir unless it is None. ``points``
    (``study.metric=points``): {competition: Competition, other_summaries, sigma, soc_margin,
    dnf_points} adds the ``power_limit_points`` table, the points-optimal limit and the highest
    limit the pack lasts at (``finish_limit``) to the summary."""
    track = load_track(study_cfg["track"], ds_m=float(study_cfg.get("ds_m", 0.5)))
    endurance = endurance_from_config(study_cfg, model)
    table = power_limit_sweep(vehicle, track, limits_from_config(study_cfg["limits"]), endurance)
    rates = marginal_rates(table)
    summary = {"track": track.name, "laps": int(table["laps"].iloc[0]),
               "knee_limit_w": knee_limit_w(table),
               "pack_runs_out_at_w": [float(x) for x in
                                      table.loc[table["pack_runs_out"], "software_limit_w"]]}
    cmp = study_cfg.get("compare")
    limits = set(table["software_limit_w"])
    if cmp is not None and float(cmp["high_w"]) in limits and float(cmp["low_w"]) in limits:
        summary["comparison"] = compare_limits(table, float(cmp["high_w"]), float(cmp["low_w"]))
    tables = {"power_limit_sweep": table, "power_limit_rates": rates}
    if points is not None:
        from models.studies.finish_limit import finish_limit
        pt = points_table(table, vehicle, points["competition"], points.get("other_summaries"),
                          float(points.get("sigma", 0.05)), float(points.get("soc_margin", 0.0)),
                          float(points.get("dnf_points", 0.0)))
        tables["power_limit_points"] = pt
        summary["points_optimum"] = points_optimum(pt, "points")
        summary["points_optimum_if_finish"] = points_optimum(pt, "points_if_finish")
        fl = finish_limit(vehicle, track, endurance, soc_margin=float(points.get("soc_margin", 0.0)))
        summary["finish_limit"] = fl.as_dict()
        if figure_dir is not None:
            points_figure(pt, Path(figure_dir) / "power_limit_points.png", fl.limit_w)
    if figure_dir is not None:
        power_limit_figure(table, Path(figure_dir) / "power_limit_sweep.png")
    return tables, summary


def points_figure(points: pd.DataFrame, path: Path, finish_limit_w: float | None = None) -> Path:
    """Expected and if-finish points (total, endurance, efficiency) and P(finish) over the limit."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = points.sort_values("software_limit_w")
    p_kw = t["software_limit_w"] / 1e3
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    ax.plot(p_kw, t["points"], "o-", color="C0", label="expected total")
    ax.plot(p_kw, t["points_if_finish"], "o--", color="C0", alpha=0.5, label="total if it finishes")
    for col, c, lab in (("points_endurance", "C2", "endurance (expected)"),
                        ("points_efficiency", "C3", "efficiency (expected)")):
        if col in t:
            ax.plot(p_kw, t[col], "s-", color=c, label=lab)
    ax2 = ax.twinx()
    ax2.plot(p_kw, t["p_finish"], ":", color="k", label="P(finish)")
    ax2.set_ylim(0, 1.05)
    ax2.set_ylabel("P(finish)")
    opt = points_optimum(points)
    if math.isfinite(opt["limit_w"]):
        ax.axvline(opt["limit_w"] / 1e3, color="C0", ls=":", lw=1)
    if finish_limit_w is not None:
        ax.axvline(finish_limit_w / 1e3, color="grey", ls="--", lw=1)
    ax.set_xlabel("endurance software power limit [kW] (dotted: points optimum, dashed: finish limit)")
    ax.set_ylabel("points")
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, fontsize=8, loc="best")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


__all__ = ["Endurance", "ENDURANCE_DISTANCE_M", "energy_breakdown_wh", "endurance_metrics",
           "power_limit_sweep", "compare_limits", "marginal_rates", "knee_limit_w",
           "power_limit_figure", "limits_from_config", "endurance_from_config",
           "study_from_config", "points_table", "points_optimum", "points_figure"]
