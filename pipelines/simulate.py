"""Simulate stage: the design and the calibrated vehicle of a test day through the events.

    python -m pipelines.simulate --testday demo [--out outputs] [--events accel autocross endurance]
        [--params params.yaml]

``--params``: the ``simulate`` section of a DVC params file (what ``dvc exp run -S`` edits) turns
into Hydra overrides of ``conf/sim.yaml`` for both vehicles (``sim_overrides``); null = the config's
own value. ``simulate.competition`` (conf/competition/<name>, default fsae_michigan) is the
competition both cars are scored for (``reports.points_row``; ``sim/points.json``).

Writes ``<out>/<testday>/sim/<design|calibrated>/<event>/`` (summary.json, trace.parquet, plots),
the inputs of the report's reality-vs-expectation table, and
``<out>/<testday>/sim/calibrated/uncertainty.json``: the σ of that table's metrics for the
calibrated car from its fits' standard errors (``propagate_fit_uncertainty``).

``--workers N`` (default: the CPU count): the six event runs, then the propagation's ±σ
evaluations, run in a pool of N forked processes (the solver holds the GIL, so threads would
not overlap); ``--workers 1`` runs everything in this process. The results are the same either
way; the propagation's nominal evaluation is the calibrated car's own event runs, not solved again.
"""

from __future__ import annotations

import argparse
import json
import logging
import multiprocessing
import os
import pickle
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from pathlib import Path

import yaml

from models.json_safe import json_safe
from models.params import vehicle_from_config
from pipelines.config import CONF_DIR, compose_config
from pipelines.sim import run_event, simulate_event
from reports import points_row

EVENTS = ("accel", "autocross", "endurance")
log = logging.getLogger("lapcal.simulate")
_TOP_KNOBS = ("model", "ds_m")  # conf/sim.yaml keys, one value for every event
_POINTS_KNOB = "competition"  # conf/competition/<name>: the points rows' scoring, no Hydra override
_EVENT_KNOBS = {"accel": ("dt_s", "distance_m"), "skidpad": ("track",),
                "autocross": ("track", "laps"),
                "endurance": ("track", "distance_km", "laps", "software_limit_w")}


def _flatten(prefix: str, node, out: dict) -> dict:
    if isinstance(node, dict):
        for k, v in node.items():
            _flatten(f"{prefix}.{k}" if prefix else str(k), v, out)
    else:
        out[prefix] = node
    return out


def sim_overrides(section: dict | None, event: str, source: str = "params.yaml") -> list[str]:
    """Hydra overrides for one event from a params file's ``simulate`` section:

        model / ds_m                      -> model=..., ds_m=...          (every event)
        <event>: {track, laps, ...}       -> track=<name>, event.<key>=... (that event only)
        vehicle: {mass_kg: 290, rear: {gear_ratio: 4.2}}
                                          -> vehicle.mass_kg=290, vehicle.rear.gear_ratio=4.2
                                             (both the design and the calibrated vehicle)

    null values are skipped (the config's own value). Unknown keys are an error naming the file
    and the key, so a misspelt knob never runs a silently unchanged simulation."""
    section = section or {}
    if not isinstance(section, dict):
        raise ValueError(f"{source}: simulate: expected a mapping, got {section!r}")
    out: list[str] = []
    for key, value in section.items():
        if key in _TOP_KNOBS:
            if value is not None:
                out.append(f"{key}={value}")
        elif key == _POINTS_KNOB:
            continue
        elif key in _EVENT_KNOBS:
            if value is None:
                continue
            if not isinstance(value, dict):
                raise ValueError(f"{source}: simulate.{key}: expected a mapping of "
                                 f"{list(_EVENT_KNOBS[key])}, got {value!r}")
            for k, v in value.items():
                if k not in _EVENT_KNOBS[key]:
                    raise ValueError(f"{source}: simulate.{key}.{k}: unknown knob, expected one "
                                     f"of {list(_EVENT_KNOBS[key])}")
                if v is None or key != event:
                    continue
                out.append(f"track={v}" if k == "track" else f"event.{k}={v}")
        elif key == "vehicle":
            if value is None:
                continue
            if not isinstance(value, dict):
                raise ValueError(f"{source}: simulate.vehicle: expected a mapping of vehicle "
                                 f"parameters, got {value!r}")
            out += [f"vehicle.{k}={v}" for k, v in _flatten("", value, {}).items()
                    if v is not None]
        else:
            raise ValueError(f"{source}: simulate.{key}: unknown knob, expected one of "
                             f"{list(_TOP_KNOBS) + list(_EVENT_KNOBS) + ['vehicle', _POINTS_KNOB]}")
    return out


def load_sim_section(params_file: Path | None) -> dict:
    """The ``simulate`` section of a DVC params file ({} without a file or section)."""
    if params_file is None:
        return {}
    doc = yaml.safe_load(Path(params_file).read_text(encoding="utf-8")) or {}
    return doc.get("simulate") or {}


def fit_sigmas(testday: str, conf_dir: Path = CONF_DIR, max_depth: int = 20) -> dict[str, float]:
    """Standard errors [SI] of the fitted vehicle parameters the calibrated car of ``testday``
    carries: the applied, ok fits of its provenance, then those of its base day's car for what
    this day did not fit (``base_test_day``, as far back as the chain goes); and the σ of the
    constants this day did not fit (testday.yaml ``uncertainty:``, provenance
    ``constant_sigmas``: mass, c_d, rolling resistance, tire radius, air density)."""
    out: dict[str, float] = {}
    day: str | None = testday
    seen = 0
    while day and seen < max_depth:
        path = conf_dir / "vehicle" / "calibrated" / f"{day}.yaml"
        if not path.is_file():
            break
        prov = (yaml.safe_load(path.read_text(encoding="utf-8")) or {}).get("provenance") or {}
        if seen == 0:  # the constants as run on this day (a base day's car is not this one)
            for name, se in (prov.get("constant_sigmas") or {}).items():
                if isinstance(se, (int, float)) and not isinstance(se, bool) and se > 0:
                    out[name] = float(se)
        for name, fit in (prov.get("fits") or {}).items():
            se = fit.get("std_error")
            if (name not in out and fit.get("applied") and fit.get("status") == "ok"
                    and isinstance(se, (int, float)) and not isinstance(se, bool)):
                out[name] = float(se)
        day, seen = prov.get("base_test_day"), seen + 1
    return out


def _metrics_of(summaries: dict, competition=None) -> dict:
    """The reality table's metrics of {event: summary} (reports.reality.METRICS), and the points
    of ``competition`` when given (``reports.points_row.points_metrics``)."""
    from reports.reality import METRICS
    out = {m.key: m.get(summaries[m.event]) for m in METRICS if m.event in summaries}
    if competition is not None:
        from reports.points_row import points_metrics
        out.update(points_metrics(summaries, competition))
    return out


def _evaluate_task(cfgs: dict, vehicle, competition=None) -> dict:
    """The metrics (and points) of ``vehicle`` through the events of ``cfgs`` (no finish-limit search)."""
    return _metrics_of({ev: simulate_event(cfg, vehicle, finish=False)[1] for ev, cfg in cfgs.items()},
                       competition)


_UNPACKED: dict[bytes, dict] = {}  # a worker's configs, unpickled once (OmegaConf pickles slowly)


def _evaluate_packed(packed: bytes, vehicle) -> dict:
    """:func:`_evaluate_task` with the configs pickled once by the caller, not once per car."""
    cfgs = _UNPACKED.get(packed)
    if cfgs is None:
        _UNPACKED.clear()
        cfgs = _UNPACKED[packed] = pickle.loads(packed)
    return _evaluate_task(cfgs["cfgs"], vehicle, cfgs["competition"])


def _same_vehicle_config(cfgs: dict) -> bool:
    first = next(iter(cfgs.values())).vehicle
    return all(cfg.vehicle == first for cfg in cfgs.values())


def propagate_fit_uncertainty(testday: str, events=EVENTS, conf_dir: Path = CONF_DIR,
                              knobs: dict | None = None, knobs_source: str = "params.yaml",
                              vehicle_name: str | None = None,
                              sigmas: dict[str, float] | None = None, cfgs: dict | None = None,
                              nominal: dict | None = None, pool: Executor | None = None,
                              competition=None):
    """σ of the reality table's metrics for the calibrated car (``vehicle_name``, default
    ``calibrated/<testday>``) from its fits' standard errors (``sigmas``, default
    ``fit_sigmas``; fits that are not one numeric vehicle field are left out) by
    ``models.studies.uncertainty.propagate``; the finish-limit search is not repeated).
    ``cfgs``: the events' composed configs when the caller has them ({event: cfg}).
    ``nominal``: {event: summary} of this car already solved on these configs (the simulate
    stage's own runs): the nominal evaluation is read from them, not solved again (the
    finish-limit search they carry is dropped, as it is not repeated). ``pool``: the ±σ
    evaluations run there (each car once, all submitted before any is awaited).
    ``competition`` (``models.studies.points.Competition``): the points of every evaluation
    too (``reports.points_row.points_metrics``), so the points rows' σ come from the same runs."""
    from models.params import VehicleConfigError, vehicle_from_config
    from models.studies.parameters import get_param, with_params
    from models.studies.uncertainty import propagate

    name = vehicle_name or f"calibrated/{testday}"
    cfgs = cfgs or {ev: compose_config("sim", [f"vehicle={name}", f"event={ev}"]
                                       + sim_overrides(knobs, ev, knobs_source)) for ev in events}
    vehicle = vehicle_from_config(cfgs[events[0]].vehicle)
    given = fit_sigmas(testday, conf_dir) if sigmas is None else sigmas
    sigmas = {}
    for path, se in given.items():
        try:
            value = get_param(vehicle, path)
        except ValueError:
            continue  # a fit that is not one vehicle field (efficiency map, track η)
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            sigmas[path] = se

    # a car is told apart by the values of the perturbed fields: propagate changes one at a time
    def key(v) -> tuple:
        return tuple(float(get_param(v, path)) for path in sigmas)

    known: dict[tuple, dict | Future] = {}
    if nominal is not None and set(nominal) >= set(cfgs) and _same_vehicle_config(cfgs):
        known[key(vehicle)] = _metrics_of({ev: {k: v for k, v in nominal[ev].items() if k != "finish_limit"}
                                           for ev in cfgs}, competition)
    if pool is not None:
        packed = pickle.dumps({"cfgs": cfgs, "competition": competition})
        for path, se in sigmas.items():
            p0 = float(get_param(vehicle, path))
            for sign in (1.0, -1.0) if se else ():
                try:
                    v = with_params(vehicle, {path: p0 + sign * se})
                except (VehicleConfigError, ValueError):
                    continue  # propagate takes the one-sided difference
                known.setdefault(key(v), pool.submit(_evaluate_packed, packed, v))

    def evaluate(v):
        got = known.get(key(v))
        if got is None:
            return _evaluate_task(cfgs, v, competition)
        return dict(got.result() if isinstance(got, Future) else got)

    return propagate(vehicle, sigmas, evaluate)


def simulate_testday(testday: str, out_root: Path, events=EVENTS, conf_dir: Path = CONF_DIR,
                     knobs: dict | None = None, knobs_source: str = "params.yaml",
                     uncertainty: bool = True, workers: int | None = None) -> dict:
    """Run every event for both vehicles, with the ``knobs`` of ``sim_overrides``, score both
    cars' points for ``knobs["competition"]`` (default fsae_michigan) into
    ``<out>/<day>/sim/points.json``, and (unless ``uncertainty`` is False) the calibrated car's
    metrics' σ (points included) from its fits into
    ``<out>/<day>/sim/calibrated/uncertainty.json``; returns {kind: {event: summary}}.
    ``workers``: processes (default :func:`default_workers`; 1 = all in this process)."""
    cal_path = conf_dir / "vehicle" / "calibrated" / f"{testday}.yaml"
    if not cal_path.is_file():
        raise FileNotFoundError(f"{cal_path}: no calibrated vehicle (run the calibrate stage first)")
    prov = (yaml.safe_load(cal_path.read_text(encoding="utf-8")) or {}).get("provenance") or {}
    vehicles = {"design": prov.get("design_vehicle", "wr217e"), "calibrated": f"calibrated/{testday}"}
    comp_name = (knobs or {}).get(_POINTS_KNOB) or points_row.DEFAULT_COMPETITION
    competition = points_row.resolve_competition(comp_name, conf_dir)  # a bad name fails first
    jobs = [(kind, name, event) for kind, name in vehicles.items() for event in events]
    jobs.sort(key=lambda j: j[2] != "endurance")  # the longest first (its finish-limit search)
    n = default_workers() if workers is None else max(1, int(workers))
    # the design car's short events run here first: they load the compiled kernels, Hydra, the
    # track and the plot modules once, which the forked workers then inherit instead of each loading them
    warm = [j for j in jobs if n > 1 and j[0] == "design" and j[2] != "endurance"]

    def submit(run, kind, name, event):
        return kind, event, run(_event_task, name, event, sim_overrides(knobs, event, knobs_source),
                                out_root / testday / "sim" / kind / event)

    futures = [submit(_call, *j) for j in warm]
    pool = _fork_pool(n) if n > 1 else None
    try:
        futures += [submit(pool.submit if pool else _call, *j) for j in jobs if j not in warm]
        results: dict = {kind: {} for kind in vehicles}
        cfgs: dict = {kind: {} for kind in vehicles}
        for kind, event, fut in futures:
            cfgs[kind][event], results[kind][event] = fut.result()
        results = {kind: {ev: results[kind][ev] for ev in events} for kind in vehicles}  # as before
        cfgs = {kind: {ev: cfgs[kind][ev] for ev in events} for kind in vehicles}
        (out_root / testday / "sim" / "summaries.json").write_text(json.dumps(results, indent=2))
        points_row.write_points(out_root / testday / "sim" / points_row.POINTS_FILE, comp_name,
                                competition, results)
        if uncertainty:
            u = propagate_fit_uncertainty(testday, tuple(events), conf_dir, cfgs=cfgs["calibrated"],
                                          nominal=results["calibrated"], pool=pool,
                                          competition=competition)
            (out_root / testday / "sim" / "calibrated" / "uncertainty.json").write_text(
                json.dumps(json_safe(u.as_dict()), indent=2))
    finally:
        if pool is not None:
            pool.shutdown(cancel_futures=True)
    return results


def default_workers() -> int:
    """Processes of the simulate stage: ``LAPCAL_SIM_WORKERS``, else the CPUs this process may use."""
    env = os.environ.get("LAPCAL_SIM_WORKERS")
    if env:
        try:
            return max(1, int(env))
        except ValueError:
            raise ValueError(f"LAPCAL_SIM_WORKERS={env!r}: expected a whole number of processes") from None
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def _fork_pool(n: int) -> Executor | None:
    """A pool of ``n`` forked workers: they inherit this process's imports and loaded kernels
    (Hydra, the solvers, the plot modules the warm-up runs used), so a worker starts in
    milliseconds. None where fork is unavailable (the jobs then run in this process)."""
    if "fork" not in multiprocessing.get_all_start_methods():
        return None
    return ProcessPoolExecutor(max_workers=n, mp_context=multiprocessing.get_context("fork"))


class _Done:
    """A finished call with the interface of a Future (``result()``), for ``workers=1``."""

    def __init__(self, value):
        self.value = value

    def result(self):
        return self.value


def _call(fn, *args) -> _Done:
    return _Done(fn(*args))


def _event_task(vehicle_name: str, event: str, overrides: list[str], out_dir: Path):
    """One event for one vehicle into ``out_dir``: (the composed config, the summary without
    its ``vehicle_params``)."""
    cfg = compose_config("sim", [f"vehicle={vehicle_name}", f"event={event}", *overrides])
    summary = run_event(cfg, out_dir)
    summary.pop("vehicle_params", None)
    return cfg, summary


def design_summaries(vehicle: str, events=EVENTS, overrides: list[str] | None = None
                     ) -> tuple[dict[str, dict[str, dict]], dict[str, str]]:
    """The design car's expectation for a day with no simulate outputs (``lapcal-report
    --vehicle <name>``): ({"design": {event: summary}}, {event: error}) for conf/vehicle/<vehicle>,
    as ``reports.reality.load_summaries`` returns them. The summaries are this stage's
    (``pipelines.sim.simulate_event`` on ``conf/sim.yaml`` with ``vehicle=<name> event=<event>``),
    without files and without the endurance's finish-limit search (``finish=False``); an event
    that fails is left out and its error returned."""
    out: dict[str, dict] = {}
    errors: dict[str, str] = {}
    for event in events:
        try:
            cfg = compose_config("sim", [f"vehicle={vehicle}", f"event={event}", *(overrides or [])])
            _, summary, _ = simulate_event(cfg, vehicle_from_config(cfg.vehicle), finish=False)
        except Exception as exc:  # noqa: BLE001 -- one event never takes the others down
            log.warning("design car %s, %s: %s", vehicle, event, exc)
            errors[event] = f"{type(exc).__name__}: {exc}"
            continue
        out[event] = summary
    return ({"design": out} if out else {}), errors


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--testday", required=True)
    ap.add_argument("--out", type=Path, default=Path("outputs"))
    ap.add_argument("--events", nargs="+", default=list(EVENTS))
    ap.add_argument("--params", type=Path, default=None,
                    help="DVC params file whose `simulate` section overrides conf/sim.yaml")
    ap.add_argument("--no-uncertainty", action="store_true",
                    help="skip propagating the fits' standard errors (2 runs per fitted field)")
    ap.add_argument("--workers", type=int, default=None,
                    help="processes for the event runs and the propagation (default: "
                         "LAPCAL_SIM_WORKERS, else the CPU count; 1 = in this process)")
    a = ap.parse_args(argv)
    knobs = load_sim_section(a.params)
    sim_overrides(knobs, "", str(a.params))  # reject a misspelt knob before any run
    res = simulate_testday(a.testday, a.out, a.events, knobs=knobs, knobs_source=str(a.params),
                           uncertainty=not a.no_uncertainty, workers=a.workers)
    for kind, evs in res.items():
        for ev, s in evs.items():
            print(f"{kind:10s} {ev:10s} time {s['time_s']:9.3f} s  peak elec "
                  f"{s.get('peak_elec_power_kw') or 0:6.1f} kW  energy "
                  f"{s.get('energy_terminal_kwh') or 0:6.3f} kWh")
    pts = json.loads((a.out / a.testday / "sim" / points_row.POINTS_FILE).read_text())
    print(f"points ({pts['competition']}): " + ", ".join(
        f"{kind} {pts[kind]['total']:.1f}" for kind in res if kind in pts))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
