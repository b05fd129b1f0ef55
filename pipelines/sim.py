"""`lapcal-sim`: run one event for one vehicle and write summary.json, trace.parquet and plots.

    lapcal-sim event=accel vehicle=wr217e vehicle.mass_kg=300 hydra.run.dir=out/accel
"""

from __future__ import annotations

import json
import logging
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pipelines.config import CONF_DIR  # a path: pipelines.config imports nothing heavy

# Nothing heavy at module level: Hydra, omegaconf and the models (numba) are imported by the
# functions that use them, so that `main` can set the garbage collector up before those imports
# (see `main`) and `import pipelines.sim` stays cheap.
if TYPE_CHECKING:
    from omegaconf import DictConfig

    from models.params import Vehicle

log = logging.getLogger("lapcal.sim")

#: an event's plot writer: (the event's result, the vehicle, output folder) -> files written
PlotWriter = Callable[[Any, "Vehicle", Path], list[Path]]


def run_event(cfg: DictConfig, out_dir: Path) -> dict:
    """Library entry of the stage: validated vehicle -> solver -> outputs in out_dir."""
    from models.params import vehicle_from_config

    vehicle = vehicle_from_config(cfg.vehicle)
    out_dir.mkdir(parents=True, exist_ok=True)
    res, summary, used = simulate_event(cfg, vehicle)
    if getattr(res, "nonconverged_steps", 0):  # accel; lap results carry warnings
        log.warning("load transfer did not converge on %d steps", res.nonconverged_steps)
    for w in getattr(res, "warnings", ()):
        log.warning(w)
    plots: PlotWriter | None = None
    if cfg.get("plots", True):
        if cfg.event.get("kind") == "lap":
            from reports.lap_plots import write_lap_plots as plots
        else:
            from reports.accel_plots import write_accel_plots as plots
    return _write_outputs(res, summary, used, out_dir, plots)


def simulate_event(cfg: DictConfig, vehicle, finish: bool = True):
    """The event of ``cfg`` (conf/event/*.yaml settings, ``cfg.model``, ``cfg.track``) for
    ``vehicle``, without files: (solver result, summary, the vehicle as run, e.g. with the
    event's software limit). ``finish=False`` skips the endurance's finish-limit search."""
    from models.events import accel_summary
    from models.solvers.accel import run_accel

    event = cfg.event
    if event.get("kind") == "lap":
        return _lap_event(cfg, vehicle, finish)
    if event.name != "accel":
        raise ValueError(f"event.name = {event.name!r}: expected accel, skidpad, autocross or "
                         "endurance")
    res = run_accel(vehicle, distance_m=event.distance_m, dt_s=event.dt_s, model=cfg.model,
                    max_time_s=event.max_time_s, tol_mps2=event.tol_mps2,
                    max_iter=event.max_iter)
    return res, accel_summary(res, vehicle), vehicle


_TRACK_CACHE: dict[tuple, object] = {}


def _event_track(cfg: DictConfig):
    from models.track import load_track, track_from_config

    track_cfg = cfg.get("track")
    if track_cfg:
        return track_from_config(track_cfg)
    key = (cfg.event.default_track, float(cfg.get("ds_m", 0.5)))
    if key not in _TRACK_CACHE:  # a bundled track, the same for every run of a process
        _TRACK_CACHE[key] = load_track(key[0], ds_m=key[1])
    return _TRACK_CACHE[key]


def _lap_event(cfg: DictConfig, vehicle, finish: bool):
    from models.events import lap_summary
    from models.params import replace_path
    from models.solvers.lap import LapSettings, run_laps

    event = cfg.event
    track = _event_track(cfg)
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
    if finish and event.get("finish_limit") and track.closed and res.has_electrical \
            and vehicle.power_limit.mode.value == "electrical":
        from models.studies.finish_limit import finish_limit
        from models.studies.power_limit_sweep import Endurance

        summary["finish_limit"] = finish_limit(
            vehicle, track, Endurance(standing_start=bool(event.standing_start),
                                      settings=LapSettings(model=cfg.model), laps=int(laps))
        ).as_dict()
    return res, summary, vehicle


def _write_outputs(res, summary: dict, vehicle, out_dir: Path, plots) -> dict:
    """trace.parquet, summary.json (with the vehicle parameters used) and the event's plots."""
    from models.params import vehicle_to_dict
    from pipelines.trace_parquet import write_trace

    write_trace(res.columns, out_dir / "trace.parquet")
    summary["vehicle_params"] = vehicle_to_dict(vehicle)
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2))
    if plots is not None:
        plots(res, vehicle, out_dir)
    return summary


#: the user errors `lapcal-sim` reports as "error: ..." with exit code 2: (module, class)
_USER_ERRORS = (("models.params", "VehicleConfigError"), ("models.solvers.accel", "SimulationError"),
                ("models.solvers.lap", "LapError"), ("models.track_geometry", "TrackError"))


def _user_error_types() -> tuple[type[BaseException], ...]:
    """The classes of ``_USER_ERRORS`` whose modules the run imported (an exception of a module
    never imported cannot have been raised: an accel run does not import the lap solver or the
    track modules only to name their errors), and ValueError."""
    found = tuple(getattr(sys.modules[m], name) for m, name in _USER_ERRORS if m in sys.modules)
    return (*found, ValueError)


def _task(cfg: DictConfig) -> None:
    """The Hydra task of `lapcal-sim` (``_app`` wraps it in ``hydra.main``)."""
    from hydra.core.hydra_config import HydraConfig

    out_dir = Path(HydraConfig.get().runtime.output_dir)
    try:
        summary = run_event(cfg, out_dir)
    except Exception as exc:
        if not isinstance(exc, _user_error_types()):
            raise
        print(f"lapcal-sim: error: {exc}", file=sys.stderr)
        sys.exit(2)
    keys = ("time_s", "final_speed_mps", "initial_accel_g", "power_limit_onset_s",
            "peak_mech_power_kw", "peak_elec_power_kw", "energy_terminal_kwh", "soc_end",
            "best_lap_s")
    print(json.dumps({k: summary[k] for k in keys if k in summary}))
    print(f"outputs: {out_dir}")


def _app() -> None:
    """`lapcal-sim` through Hydra's own command line (conf/sim.yaml, overrides from sys.argv)."""
    import hydra

    hydra.main(config_path=str(CONF_DIR), config_name="sim", version_base="1.3")(_task)()


def _plain_run(argv: list[str]) -> bool:
    """True for a plain single run (``key=value`` overrides only): no Hydra flag (``-m``,
    ``--cfg``, ``--help``, ...) and no ``hydra.mode`` override."""
    return all(not a.startswith("-") and "hydra.mode" not in a for a in argv)


def main() -> None:
    """The console script: one Hydra run, then the interpreter exits without sweeping its heap.

    Hydra 1.3 composes the whole config twice per run: once in ``Hydra.get_mode`` only to read
    ``hydra.mode`` (0.15-0.4 s on a 2-core machine), then for the run. conf/sim.yaml and its
    groups never set ``hydra.mode``, so for a plain run that first composition can only answer
    "not set" (None): it is skipped, and Hydra itself then runs the job exactly as before
    (``hydra.mode=RUN`` added, the same run dir, .hydra/ files and log). Anything else
    (``--multirun``, ``--cfg``, ``hydra.mode=...``) goes through Hydra unchanged.

    At exit, CPython's finalisation garbage-collects every object still alive, and numba,
    omegaconf and pyarrow leave ~10^6 of them: 0.3-0.9 s measured (bench/bench_cli.py
    --exit-cost), against ~0.05 s for ``import numpy``. The run's outputs are written and closed
    by then (Parquet renamed into place, summary written, Hydra's log handler closed by
    ``logging.shutdown`` at exit as before), so the objects alive at the end are moved to the
    collector's permanent generation (``gc.freeze``): atexit handlers, stream flushing and module
    teardown still run; only the final sweep over those objects is skipped."""
    import gc

    try:
        if not _plain_run(sys.argv[1:]):
            _app()
            return
        from hydra._internal.hydra import Hydra

        get_mode = Hydra.get_mode
        Hydra.get_mode = lambda self, config_name, overrides: None  # type: ignore[method-assign]
        try:
            _app()
        finally:
            Hydra.get_mode = get_mode  # type: ignore[method-assign]
    finally:
        gc.freeze()


if __name__ == "__main__":
    main()
