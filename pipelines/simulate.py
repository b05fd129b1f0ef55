"""Simulate stage: the design and the calibrated vehicle of a test day through the events.

    python -m pipelines.simulate --testday demo [--out outputs] [--events accel autocross endurance]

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


def simulate_testday(testday: str, out_root: Path, events=EVENTS, conf_dir: Path = CONF_DIR) -> dict:
    """Run every event for both vehicles; returns {kind: {event: summary}}."""
    cal_path = conf_dir / "vehicle" / "calibrated" / f"{testday}.yaml"
    if not cal_path.is_file():
        raise FileNotFoundError(f"{cal_path}: no calibrated vehicle (run the calibrate stage first)")
    prov = (yaml.safe_load(cal_path.read_text(encoding="utf-8")) or {}).get("provenance") or {}
    vehicles = {"design": prov.get("design_vehicle", "wr217e"), "calibrated": f"calibrated/{testday}"}
    results: dict = {}
    for kind, name in vehicles.items():
        for event in events:
            cfg = compose_config("sim", [f"vehicle={name}", f"event={event}"])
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
    a = ap.parse_args(argv)
    res = simulate_testday(a.testday, a.out, a.events)
    for kind, evs in res.items():
        for ev, s in evs.items():
            print(f"{kind:10s} {ev:10s} time {s['time_s']:9.3f} s  peak elec "
                  f"{s.get('peak_elec_power_kw') or 0:6.1f} kW  energy "
                  f"{s.get('energy_terminal_kwh') or 0:6.3f} kWh")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
