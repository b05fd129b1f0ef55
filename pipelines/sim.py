"""`lapcal-sim`: run one event for one vehicle and write summary.json, trace.parquet and plots.

    lapcal-sim event=accel vehicle=wr217e vehicle.mass_kg=300 hydra.run.dir=out/accel
"""

from __future__ import annotations

import json
import logging
import sys
from pathlib import Path

import hydra
import pandas as pd
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from models.events import accel_summary, lap_summary
from models.solvers.lap import LapError, LapSettings, run_laps
from models.studies.finish_limit import finish_limit
from models.studies.power_limit_sweep import Endurance
from models.track import TrackError, load_track, track_from_config
from pipelines.config import CONF_DIR
from models.params import VehicleConfigError, replace_path, vehicle_from_config, vehicle_to_dict
from models.solvers.accel import SimulationError, run_accel

log = logging.getLogger("lapcal.sim")


def run_event(cfg: DictConfig, out_dir: Path) -> dict:
    """Library entry of the stage: validated vehicle -> solver -> outputs in out_dir."""
    vehicle = vehicle_from_config(cfg.vehicle)
    event = cfg.event
    out_dir.mkdir(parents=True, exist_ok=True)
    if event.get("kind") == "lap":
        return _run_lap_event(cfg, vehicle, out_dir)
    if event.name != "accel":
        raise ValueError(f"event.name = {event.name!r}: expected accel, skidpad, autocross or "
                         "endurance")
    res = run_accel(vehicle, distance_m=event.distance_m, dt_s=event.dt_s, model=cfg.model,
                    max_time_s=event.max_time_s, tol_mps2=event.tol_mps2,
                    max_iter=event.max_iter)
    summary = accel_summary(res, vehicle)
    if res.nonconverged_steps:
        log.warning("load transfer did not converge on %d steps", res.nonconverged_steps)
    if cfg.get("plots", True):
        from reports.accel_plots import write_accel_plots as plots
    else:
        plots = None
    return _write_outputs(res, summary, vehicle, out_dir, plots)


def _run_lap_event(cfg: DictConfig, vehicle, out_dir: Path) -> dict:
    event = cfg.event
    track_cfg = cfg.get("track")
    track = (track_from_config(track_cfg) if track_cfg else
             load_track(event.default_track, ds_m=cfg.get("ds_m", 0.5)))
    if event.get("software_limit_w") is not None:
        vehicle = replace_path(vehicle, "power_limit.software_limit_w",
                               float(event.software_limit_w))
    laps = event.get("laps")
    if laps is None:
        laps = max(1, round(event.distance_km * 1000.0 / track.length_m))
    res = run_laps(vehicle, track, n_laps=int(laps) if track.closed else 1,
                   standing_start=bool(event.standing_start),
                   settings=LapSettings(model=cfg.model))
    summary = lap_summary(res, vehicle, event.name)
    for w in res.warnings:
        log.warning(w)
    if event.get("finish_limit") and track.closed and res.has_electrical \
            and vehicle.power_limit.mode.value == "electrical":
        summary["finish_limit"] = finish_limit(
            vehicle, track, Endurance(standing_start=bool(event.standing_start),
                                      settings=LapSettings(model=cfg.model), laps=int(laps))
        ).as_dict()
    if cfg.get("plots", True):
        from reports.lap_plots import write_lap_plots as plots
    else:
        plots = None
    return _write_outputs(res, summary, vehicle, out_dir, plots)


def _write_outputs(res, summary: dict, vehicle, out_dir: Path, plots) -> dict:
    """trace.parquet, summary.json (with the vehicle parameters used) and the event's plots."""
    pd.DataFrame(res.columns).to_parquet(out_dir / "trace.parquet", index=False)
    summary["vehicle_params"] = vehicle_to_dict(vehicle)
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2))
    if plots is not None:
        plots(res, vehicle, out_dir)
    return summary


@hydra.main(config_path=str(CONF_DIR), config_name="sim", version_base="1.3")
def _app(cfg: DictConfig) -> None:
    out_dir = Path(HydraConfig.get().runtime.output_dir)
    try:
        summary = run_event(cfg, out_dir)
    except (VehicleConfigError, SimulationError, LapError, TrackError, ValueError) as exc:
        print(f"lapcal-sim: error: {exc}", file=sys.stderr)
        sys.exit(2)
    keys = ("time_s", "final_speed_mps", "initial_accel_g", "power_limit_onset_s",
            "peak_mech_power_kw", "peak_elec_power_kw", "energy_terminal_kwh", "soc_end",
            "best_lap_s")
    print(json.dumps({k: summary[k] for k in keys if k in summary}))
    print(f"outputs: {out_dir}")


def main() -> None:
    _app()


if __name__ == "__main__":
    main()
