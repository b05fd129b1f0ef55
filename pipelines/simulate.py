"""Simulate stage: the design and the calibrated vehicle of a test day through the events.

    python -m pipelines.simulate --testday demo [--out outputs] [--events accel autocross endurance]
        [--params params.yaml]

``--params``: the ``simulate`` section of a DVC params file (what ``dvc exp run -S`` edits) turns
into Hydra overrides of ``conf/sim.yaml`` for both vehicles (``sim_overrides``); null = the config's
own value.

Writes ``<out>/<testday>/sim/<design|calibrated>/<event>/`` (summary.json, trace.parquet, plots),
the inputs of the report's reality-vs-expectation table.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import yaml

from pipelines.config import CONF_DIR, compose_config
from pipelines.sim import run_event

EVENTS = ("accel", "autocross", "endurance")
_TOP_KNOBS = ("model", "ds_m")  # conf/sim.yaml keys, one value for every event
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
                             f"{list(_TOP_KNOBS) + list(_EVENT_KNOBS) + ['vehicle']}")
    return out


def load_sim_section(params_file: Path | None) -> dict:
    """The ``simulate`` section of a DVC params file ({} without a file or section)."""
    if params_file is None:
        return {}
    doc = yaml.safe_load(Path(params_file).read_text(encoding="utf-8")) or {}
    return doc.get("simulate") or {}


def simulate_testday(testday: str, out_root: Path, events=EVENTS, conf_dir: Path = CONF_DIR,
                     knobs: dict | None = None, knobs_source: str = "params.yaml") -> dict:
    """Run every event for both vehicles, with the ``knobs`` of ``sim_overrides``; returns
    {kind: {event: summary}}."""
    cal_path = conf_dir / "vehicle" / "calibrated" / f"{testday}.yaml"
    if not cal_path.is_file():
        raise FileNotFoundError(f"{cal_path}: no calibrated vehicle (run the calibrate stage first)")
    prov = (yaml.safe_load(cal_path.read_text(encoding="utf-8")) or {}).get("provenance") or {}
    vehicles = {"design": prov.get("design_vehicle", "wr217e"), "calibrated": f"calibrated/{testday}"}
    results: dict = {}
    for kind, name in vehicles.items():
        for event in events:
            cfg = compose_config("sim", [f"vehicle={name}", f"event={event}"]
                                 + sim_overrides(knobs, event, knobs_source))
            out = out_root / testday / "sim" / kind / event
            summary = run_event(cfg, out)
            summary.pop("vehicle_params", None)
            results.setdefault(kind, {})[event] = summary
    (out_root / testday / "sim" / "summaries.json").write_text(json.dumps(results, indent=2))
    return results


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--testday", required=True)
    ap.add_argument("--out", type=Path, default=Path("outputs"))
    ap.add_argument("--events", nargs="+", default=list(EVENTS))
    ap.add_argument("--params", type=Path, default=None,
                    help="DVC params file whose `simulate` section overrides conf/sim.yaml")
    a = ap.parse_args(argv)
    knobs = load_sim_section(a.params)
    sim_overrides(knobs, "", str(a.params))  # reject a misspelt knob before any run
    res = simulate_testday(a.testday, a.out, a.events, knobs=knobs, knobs_source=str(a.params))
    for kind, evs in res.items():
        for ev, s in evs.items():
            print(f"{kind:10s} {ev:10s} time {s['time_s']:9.3f} s  peak elec "
                  f"{s.get('peak_elec_power_kw') or 0:6.1f} kW  energy "
                  f"{s.get('energy_terminal_kwh') or 0:6.3f} kWh")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
