"""Benchmark: a 200-point gear x mu multirun (20 rear ratios x 10 mu_long, ``study=point``, accel,
no result cache) on a local Ray cluster with 2 CPUs against 1, and on the joblib launcher with
``n_jobs`` 2 against 1 for reference; runs alternate so load drifts hit every configuration.

    PYTHONPATH=$PWD .venv/bin/python bench/bench_ray_sweep.py [--repeat 2] [--ratios 20 --mus 10]

Each figure is the wall time of one ``python -m pipelines.study -m ...`` process (interpreter and
Hydra start, composing 200 configs, 200 job folders, the physics), the Ray clusters already
running (``ray start --head --num-cpus N``, started once and stopped at the end; their start time
is printed). Also printed: the same 200 points in one process without Hydra (``grid_sweep``), the
physics alone. Prints figures; asserts only that every job wrote its result.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from contextlib import ExitStack
from pathlib import Path

import numpy as np
from timing import machine

from hydra_plugins.lapcal_ray_launcher._local_cluster import local_head
from models.studies import make_event
from models.studies.sweep import grid_sweep
from pipelines.config import compose_config, load_vehicle

ROOT = Path(__file__).resolve().parents[1]


def _values(start: float, step: float, n: int) -> list[str]:
    return [f"{start + i * step:.4g}" for i in range(n)]


def _sweep(launcher: list[str], ratios: list[str], mus: list[str], out: Path,
           client_env: dict[str, str] | None = None) -> float:
    """Wall time [s] of one multirun process; checks every job wrote its point.csv."""
    if out.exists():
        shutil.rmtree(out)
    args = [sys.executable, "-m", "pipelines.study", "-m", *launcher, "study=point",
            f"vehicle.rear.gear_ratio={','.join(ratios)}", f"vehicle.mu_long={','.join(mus)}",
            "plots=false", "progress=false", "cache_dir=null", f"hydra.sweep.dir={out}"]
    env = {**os.environ, "PYTHONPATH": str(ROOT), **(client_env or {})}
    env.pop("RAY_ADDRESS", None)
    t0 = time.perf_counter()
    r = subprocess.run(args, cwd=ROOT, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(launcher)}: exit {r.returncode}\n{r.stderr[-3000:]}")
    n = len(ratios) * len(mus)
    done = len(list(out.glob("*/point.csv")))
    if done != n:
        raise RuntimeError(f"{' '.join(launcher)}: {done} of {n} jobs wrote point.csv")
    return wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=2, help="alternating rounds (best and median)")
    ap.add_argument("--ratios", type=int, default=20, help="rear gear ratios from 3.0 in 0.15 steps")
    ap.add_argument("--mus", type=int, default=10, help="mu_long values from 1.0 in 0.1 steps")
    a = ap.parse_args()
    ratios, mus = _values(3.0, 0.15, a.ratios), _values(1.0, 0.1, a.mus)
    n = len(ratios) * len(mus)
    print("machine: " + machine())

    cfg = compose_config("study", ["study=point"])
    event = make_event("accel", **{k: v for k, v in cfg.event.items() if k != "name"}, model=cfg.model)
    car = load_vehicle("wr217e")
    axes = {"mu_long": np.array(mus, dtype=float), "rear.gear_ratio": np.array(ratios, dtype=float)}
    grid_sweep(car, {"mu_long": axes["mu_long"][:1], "rear.gear_ratio": axes["rear.gear_ratio"][:1]}, event)
    t0 = time.perf_counter()
    grid_sweep(car, axes, event)
    print(f"{n} points in one process, no Hydra (grid_sweep): {time.perf_counter() - t0:.2f} s")

    tmp = Path(tempfile.mkdtemp(prefix="bench_ray_sweep_"))
    times: dict[str, list[float]] = {}
    with ExitStack() as stack:
        configs: dict[str, list[str]] = {}
        envs: dict[str, dict[str, str]] = {}  # each head's authentication token for its driver
        for cpus in (1, 2):
            t0 = time.perf_counter()
            head = stack.enter_context(local_head(num_cpus=cpus))
            print(f"ray start --head --num-cpus {cpus}: {time.perf_counter() - t0:.1f} s ({head.address})")
            configs[f"ray {cpus} CPU"] = ["hydra/launcher=lapcal_ray", f"hydra.launcher.address={head.address}"]
            envs[f"ray {cpus} CPU"] = head.client_env
        for jobs in (1, 2):
            configs[f"joblib n_jobs={jobs}"] = ["hydra/launcher=joblib", f"hydra.launcher.n_jobs={jobs}"]
        for rnd in range(a.repeat):
            for name, launcher in configs.items():
                wall = _sweep(launcher, ratios, mus, tmp / name.replace(" ", "_").replace("=", ""), envs.get(name))
                times.setdefault(name, []).append(wall)
                print(f"  round {rnd + 1}: {name}: {wall:.1f} s", flush=True)
    shutil.rmtree(tmp, ignore_errors=True)

    print(f"\n{n}-point gear x mu multirun ({a.ratios} ratios x {a.mus} mu), best / median of {a.repeat}:")
    for name, ts in times.items():
        print(f"  {name:16s} {min(ts):6.1f} s / {statistics.median(ts):6.1f} s  ({1e3 * min(ts) / n:.0f} ms/point)")
    for kind, one, two in (("ray", "ray 1 CPU", "ray 2 CPU"), ("joblib", "joblib n_jobs=1", "joblib n_jobs=2")):
        print(f"  speed-up {kind} 2 vs 1: {min(times[one]) / min(times[two]):.2f}x (best), "
              f"{statistics.median(times[one]) / statistics.median(times[two]):.2f}x (median)")
    print("machine after: " + machine())


if __name__ == "__main__":
    main()
