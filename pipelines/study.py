"""`lapcal-study`: run an architecture study and write its tables, figures and exact config.

    python -m pipelines.study study=sensitivity vehicle=wr217e
    python -m pipelines.study study=gear_sweep vehicle=wr217e study.mus=[1.2,1.6]
    python -m pipelines.study study=architecture
    python -m pipelines.study -m hydra/launcher=joblib study=point vehicle.rear.gear_ratio=4,4.5,5
    python -m pipelines.study -m study=optimise_gears hydra.sweeper.n_trials=40
    python -m pipelines.study study=power_limit_sweep study.metric=points competition=fsae_michigan

Each run's output folder gets ``<table>.csv`` and ``<table>.md`` per table, ``*.png`` figures,
``config.yaml`` (the composed config, resolved) and ``provenance.json`` (overrides, physics hash,
git commit). Per-point results are cached under ``cache_dir`` so a rerun resumes.
"""

from __future__ import annotations

import json
import logging
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import hydra
import numpy as np
import pandas as pd
from hydra.core.global_hydra import GlobalHydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from models.params import Vehicle, VehicleConfigError, vehicle_from_config
from models.solvers.accel import SimulationError
from models.studies import ResultCache, event_from_config, figures, variables_from_config, with_params
from models.studies.runner import physics_version
from pipelines.config import CONF_DIR, load_vehicle

log = logging.getLogger("lapcal.study")


def named_vehicle(name: str) -> Vehicle:
    """``conf/vehicle/<name>.yaml``, also from inside a running Hydra app."""
    if GlobalHydra.instance().is_initialized():
        cfg = hydra.compose(config_name="sim", overrides=[f"vehicle={name}"])
        return vehicle_from_config(cfg.vehicle)
    return load_vehicle(name)


def write_table(df: pd.DataFrame, out_dir: Path, name: str) -> None:
    """``<name>.csv`` and ``<name>.md`` in out_dir."""
    df.to_csv(out_dir / f"{name}.csv", index=False)
    (out_dir / f"{name}.md").write_text(df.to_markdown(index=False, floatfmt=".4g") + "\n")


def _event_kw(cfg: DictConfig) -> dict:
    event = OmegaConf.to_container(cfg.event, resolve=True)
    assert isinstance(event, dict)  # the event group (conf/event/*.yaml) is a mapping
    return {k: v for k, v in event.items() if k != "name"} | {"model": cfg.model}


def _metric(cfg: DictConfig) -> str:
    """The study's metric (``study.metric``; ``points``: competition points, see
    models/studies/points_metric.py)."""
    return str(cfg.study.get("metric") or "time_s")


def _plain(node) -> dict:
    """A config node as a plain dict ({} for None)."""
    if node is None:
        return {}
    out = OmegaConf.to_container(node, resolve=True) if OmegaConf.is_config(node) else dict(node)
    assert isinstance(out, dict)
    return out


def _points_settings(cfg: DictConfig) -> dict:
    """The ``points`` node resolved, with each sub-event's settings: ``conf/event/<name>.yaml``
    under ``points.event_settings.<name>`` under the study's ``study.points_event_settings.<name>``."""
    node = _plain(cfg.get("points"))
    own = _plain(cfg.study.get("points_event_settings"))
    merged = {k: dict(v or {}) for k, v in (node.get("event_settings") or {}).items()}
    for k, v in own.items():
        merged[k] = {**merged.get(k, {}), **dict(v or {})}
    node["event_settings"] = merged
    events = {}
    for name in node.get("events") or ["accel", "skidpad", "autocross", "endurance"]:
        f = CONF_DIR / "event" / f"{name}.yaml"
        if not f.is_file():
            raise ValueError(f"points.events: no event config {f}")
        base = OmegaConf.to_container(OmegaConf.load(f), resolve=True)
        assert isinstance(base, dict)
        base.update((node.get("event_settings") or {}).get(name) or {})
        events[str(name)] = base
    node["events"] = events
    return node


def _competition_doc(cfg: DictConfig) -> dict:
    if cfg.get("competition") is None:
        raise ValueError("study.metric=points needs a competition (competition=<name>, conf/competition/)")
    doc = OmegaConf.to_container(cfg.competition, resolve=True)
    assert isinstance(doc, dict)
    return doc


def _capacity_rel_std(node: dict, vehicle: Vehicle | None) -> float | None:
    """``points.capacity_rel_std``: a number, null (none), or ``auto`` (the calibrated vehicle's
    cell-capacity fit, from its provenance; none for a design vehicle)."""
    from models.studies.points_metric import capacity_rel_std_from_provenance
    v = node.get("capacity_rel_std")
    if isinstance(v, str):
        if v != "auto":
            raise ValueError(f"points.capacity_rel_std = {v!r}: expected a number, null or auto")
        return capacity_rel_std_from_provenance(vehicle) if vehicle is not None else None
    return None if v is None else float(v)


def points_event_from_config(cfg: DictConfig, vehicle: Vehicle | None = None):
    """The ``points`` event of ``study.metric=points``: the competition group and ``points``."""
    from models.studies.points_metric import points_event
    node = _points_settings(cfg)
    return points_event(_competition_doc(cfg), node["events"], energy_sigma=float(node.get("energy_sigma", 0.05)),
                        capacity_rel_std=_capacity_rel_std(node, vehicle),
                        soc_margin=float(node.get("soc_margin", 0.0)),
                        dnf_points=float(node.get("dnf_points", 0.0)), model=cfg.model,
                        software_limit_endurance_only=bool(
                            cfg.study.get("points_software_limit_endurance_only", False)))


def _sensitivity(cfg, vehicle, event, cache, out, plots):
    from models.studies.sensitivity import metric_display, sensitivity_table
    s = cfg.study
    variables = variables_from_config(s.variables)
    if s.get("only"):
        names = [str(n) for n in s.only]
        unknown = sorted(set(names) - {v.name for v in variables})
        if unknown:
            raise ValueError(f"study.only: unknown variable(s) {unknown}; expected names from "
                             f"{[v.name for v in variables]}")
        variables = [v for v in variables if v.name in names]
    table = sensitivity_table(vehicle, variables, event,
                              metric=s.metric, symmetric=s.symmetric, cache=cache,
                              progress=cfg.progress)
    write_table(table, out, "sensitivity")
    if plots:
        figures.sensitivity_figure(table, out / "sensitivity.png", metric_display(s.metric)[0])
    return {f"nominal_{s.metric}": table.attrs[f"nominal_{s.metric}"], "variables": len(table)}


def _gear_sweep(cfg, vehicle, event, cache, out, plots):
    from models.studies.gear_sweep import gear_optima, gear_sweep
    s = cfg.study
    sweeps = []
    for axle, rng in s.axles.items():
        ratios = np.linspace(rng.start, rng.stop, int(rng.num)).round(6)
        sweeps.append(gear_sweep(vehicle, axle, ratios, list(s.mus), event, cache=cache,
                                 progress=cfg.progress))
    sweep = pd.concat(sweeps, ignore_index=True)
    if _metric(cfg) == "points":
        optima = gear_optima(sweep, metric="points", flat_tol_s=float(s.get("flat_tol_points", 1.0)),
                             maximize=True)
    else:
        optima = gear_optima(sweep, metric=s.metric, flat_tol_s=s.flat_tol_ms / 1e3)
    write_table(sweep, out, "gear_sweep")
    write_table(optima, out, "gear_optima")
    if plots:
        figures.gear_sweep_figure(sweep, optima, out / "gear_sweep.png", metric=s.metric)
    return {"optima": optima[["axle", "mu_long", "best_ratio"]].to_dict("records")}


def _architecture(cfg, vehicle, event, cache, out, plots):
    from models.studies.architecture import compare_architectures
    cars = {}
    for car in cfg.study.cars:
        v = vehicle if car.vehicle is None else named_vehicle(car.vehicle)
        if car.same_mass:
            v = with_params(v, {"mass_kg": vehicle.mass_kg})
        cars[car.label] = v
    kw = _event_kw(cfg)
    if cfg.event.name != "accel":
        raise ValueError("study=architecture compares the accel event (event=accel)")
    table, traces = compare_architectures(cars, reference=cfg.study.reference, **kw)
    summary_points = {}
    if _metric(cfg) == "points":
        from models.studies.architecture import add_points
        table = add_points(table, cars, event, cache=cache,
                           reference=cfg.study.reference, progress=cfg.progress)
        summary_points = {"points": dict(zip(table["label"], table["points"], strict=True))}
    write_table(table, out, "architecture")
    traces.to_csv(out / "traces.csv", index=False)
    if plots:
        figures.distance_time_figure(traces, out / "distance_time.png", kw["distance_m"])
    return {"time_s": dict(zip(table["label"], table["time_s"], strict=True))} | summary_points


def _awd_vs_rwd(cfg, vehicle, event, cache, out, plots):
    from models.studies.awd_vs_rwd import awd_vs_rwd, break_even_mass_penalty_kg
    s = cfg.study
    table = awd_vs_rwd(vehicle, list(s.mass_penalties_kg), event, metric=s.metric, cache=cache,
                       progress=cfg.progress)
    summary = {}
    if s.break_even:
        summary["break_even_mass_penalty_kg"] = break_even_mass_penalty_kg(vehicle, event,
                                                                           metric=s.metric)
        table.attrs["break_even_mass_penalty_kg"] = summary["break_even_mass_penalty_kg"]
    write_table(table, out, "awd_vs_rwd")
    if plots:
        figures.awd_rwd_figure(table, out / "awd_vs_rwd.png", metric=s.metric)
    return summary


def _goals(cfg, vehicle, event, cache, out, plots):
    from models.studies import goals
    s = cfg.study
    if _metric(cfg) == "points":
        raise ValueError("study=goals has no points mode (its tables are accel times and energies); "
                         "use study=sensitivity / gear_sweep / point with study.metric=points")
    kw = _event_kw(cfg)
    accel_kw = {k: kw[k] for k in ("distance_m", "dt_s", "model", "max_time_s", "tol_mps2",
                                   "max_iter") if k in kw}
    tl = with_params(named_vehicle(s.requirements_vehicle), {"mass_kg": vehicle.mass_kg})
    req = goals.power_source_requirements(tl, **accel_kw)
    curve = goals.required_torque_curve(tl, n_points=s.torque_curve_points, **accel_kw)
    gears = goals.gear_reduction_table(req, vehicle)
    aero = goals.aero_tradeoff(vehicle, list(s.aero.c_df), list(s.aero.c_d), event, cache=cache,
                               progress=cfg.progress)
    chassis = goals.chassis_sweep(vehicle, list(s.chassis.cg_height_m), list(s.chassis.swd),
                                  event, cache=cache, progress=cfg.progress)
    tables = {"power_source": req, "torque_curve": curve, "gear_reduction": gears,
              "aero_tradeoff": aero, "chassis": chassis}
    if vehicle.power_limit.mode.value != "none":
        tables["power_limit"] = goals.power_limit_sweep(vehicle, list(s.power_limit_w), event,
                                                        cache=cache, progress=cfg.progress)
    for name, df in tables.items():
        write_table(df, out, name)
    if plots:
        figures.torque_curve_figure(curve, out / "torque_curve.png")
        figures.heatmap_figure(aero, "c_df", "c_d", "time_s", out / "aero_time.png",
                               f"{cfg.event.name} time [s] over C_df x C_d")
        if np.isfinite(aero["energy_terminal_wh"]).any():
            figures.heatmap_figure(aero, "c_df", "c_d", "energy_terminal_wh",
                                   out / "aero_energy.png",
                                   f"{cfg.event.name} terminal energy [Wh] over C_df x C_d")
        figures.heatmap_figure(chassis, "swd", "cg_height_m", "time_s", out / "chassis_time.png",
                               f"{cfg.event.name} time [s] over swd x CG height")
        if "power_limit" in tables:
            figures.line_figure(tables["power_limit"], "power_limit.software_limit_w",
                                ["time_s", "energy_terminal_wh"], out / "power_limit.png",
                                "software power limit: time and energy")
    return {"gear_reduction": gears[["axle", "ratio_required"]].to_dict("records")}


def _point(cfg, vehicle, event, cache, out, plots):
    metrics = event(vehicle) if cache is None else None
    if cache is not None:
        from models.studies.runner import evaluate
        metrics = evaluate(event, [vehicle], cache=cache)[0]
    write_table(pd.DataFrame([metrics]), out, "point")
    return metrics


def _endurance_study(module: str) -> Callable:
    """Adaptor for the endurance studies whose module has ``study_from_config(study_cfg,
    vehicle, model, figure_dir) -> (tables, summary)`` (they drive the lap solver themselves)."""
    def run(cfg, vehicle, event, cache, out, plots):
        from importlib import import_module
        kw = {}
        if _metric(cfg) == "points":
            kw["points"] = _endurance_points(cfg, vehicle, cache)
        tables, summary = import_module(f"models.studies.{module}").study_from_config(
            cfg.study, vehicle, model=cfg.model, figure_dir=out if plots else None, **kw)
        for name, df in tables.items():
            write_table(df, out, name)
        return summary
    return run


def _endurance_points(cfg: DictConfig, vehicle: Vehicle, cache) -> dict:
    """What the endurance studies need to score points: the competition, the points of the
    events other than the endurance on the study vehicle (run once, cached), the risk model."""
    from models.studies.points import competition_from_dict
    from models.studies.points_metric import combined_sigma, points_event
    from models.studies.runner import evaluate
    node = _points_settings(cfg)
    comp_doc = _competition_doc(cfg)
    others = {k: v for k, v in node["events"].items() if k != "endurance"}
    summaries = {}
    if others:
        ev = points_event(comp_doc, others, model=cfg.model)
        m = evaluate(ev, [vehicle], cache=cache, desc="points: other events")[0]
        for name in others:
            summaries[name] = {k[len(name) + 1:]: v for k, v in m.items() if k.startswith(f"{name}_")}
    return {"competition": competition_from_dict(comp_doc), "other_summaries": summaries,
            "sigma": combined_sigma(float(node.get("energy_sigma", 0.05)), _capacity_rel_std(node, vehicle)),
            "soc_margin": float(node.get("soc_margin", 0.0)), "dnf_points": float(node.get("dnf_points", 0.0)),
            "event": points_event(comp_doc, node["events"], energy_sigma=float(node.get("energy_sigma", 0.05)),
                                  capacity_rel_std=_capacity_rel_std(node, vehicle),
                                  soc_margin=float(node.get("soc_margin", 0.0)),
                                  dnf_points=float(node.get("dnf_points", 0.0)), model=cfg.model),
            "cache": cache}


STUDIES: dict[str, Callable] = {"sensitivity": _sensitivity, "gear_sweep": _gear_sweep,
                                "architecture": _architecture, "awd_vs_rwd": _awd_vs_rwd,
                                "goals": _goals, "point": _point,
                                "power_limit_sweep": _endurance_study("power_limit_sweep"),
                                "pack_sizing": _endurance_study("pack_sizing")}


def run_study(cfg: DictConfig, out_dir: Path) -> dict:
    """Library entry of the stage: compose -> study -> tables, figures, config in out_dir."""
    name = cfg.study.name
    if name not in STUDIES:
        raise ValueError(f"study.name = {name!r}: expected one of {sorted(STUDIES)}")
    vehicle = vehicle_from_config(cfg.vehicle)
    event = (points_event_from_config(cfg, vehicle) if _metric(cfg) == "points"
             else event_from_config(cfg.event, model=cfg.model))
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))
    cache = ResultCache(cfg.cache_dir) if cfg.get("cache_dir") else None
    summary = STUDIES[name](cfg, vehicle, event, cache, out_dir, bool(cfg.get("plots", True)))
    key = event.key()
    if event.name == "points":  # the full competition is in config.yaml; name it here
        key = {**key, "competition": key["competition"].get("name")}
    prov = {"study": name, "vehicle": vehicle.name, "event": key,
            "physics_version": physics_version(), "git_commit": _git_commit(),
            "overrides": _overrides()}
    if cache is not None:
        prov["cache"] = {"dir": str(cache.dir), "hits": cache.hits, "misses": cache.misses}
    (out_dir / "provenance.json").write_text(json.dumps(prov, indent=2, default=str))
    return summary


def _git_commit() -> str | None:
    try:
        return subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                              cwd=CONF_DIR.parent, timeout=5).stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        return None


def _overrides() -> list[str]:
    try:
        return list(HydraConfig.get().overrides.task)
    except ValueError:
        return []


def _objective(cfg: DictConfig, summary: dict):
    obj = cfg.study.get("objective")
    if obj is None:
        return None
    from models.studies.points_metric import higher_is_better
    if _metric(cfg) == "points":
        obj = "points"  # study.metric=points: one objective, maximised (hydra.sweeper.direction)
    names = [obj] if isinstance(obj, str) else list(obj)
    vals = [float(summary[n]) for n in names]
    # a failed point must not win, whichever the direction
    vals = [v if np.isfinite(v) else (-1e9 if higher_is_better(n) else 1e9)
            for n, v in zip(names, vals, strict=True)]
    return vals[0] if isinstance(obj, str) else vals


def _direction(metric: object, default: object = "minimize") -> object:
    """Resolver ``${lapcal_direction:${study.metric},<default>}`` for hydra.sweeper.direction:
    ``maximize`` for the points metric, else ``default`` (a direction or a list of them)."""
    from models.studies.points_metric import higher_is_better
    return "maximize" if metric is not None and higher_is_better(str(metric)) else default


if not OmegaConf.has_resolver("lapcal_direction"):
    OmegaConf.register_new_resolver("lapcal_direction", _direction)


@hydra.main(config_path=str(CONF_DIR), config_name="study", version_base="1.3")
def _app(cfg: DictConfig):
    out_dir = Path(HydraConfig.get().runtime.output_dir)
    try:
        summary = run_study(cfg, out_dir)
    except (VehicleConfigError, SimulationError, ValueError) as exc:
        print(f"lapcal-study: error: {exc}", file=sys.stderr)
        sys.exit(2)
    print(json.dumps(summary, default=str))
    print(f"outputs: {out_dir}")
    return _objective(cfg, summary)


def main() -> None:
    _app()


if __name__ == "__main__":
    main()
