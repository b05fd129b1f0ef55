"""Compile time of the events: cold (empty numba cache, as on a new machine) and warm (cache filled).

    python bench/bench_compile.py                      # every event, then all four in one process
    python bench/bench_compile.py --events accel --repeat 3

Each measurement is a fresh ``python`` subprocess with its own ``NUMBA_CACHE_DIR`` (a new empty
folder for "cold", the folder the cold run filled for "warm") that composes the event like
``lapcal-sim event=<event> vehicle=wr217e plots=false`` and solves it twice. Printed per event:
the import time, the first solve (compile or cache load + solve), the second solve (solve only),
so ``first - second`` is what compiling (cold) or loading (warm) costs; the process's wall and CPU
time (user + sys: the CPU figure is the one that survives a loaded machine); and the numba
functions compiled (entry points with their signatures; inlined functions are compiled into them).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
EVENTS = ("accel", "skidpad", "autocross", "endurance")


def _child(events: list[str]) -> None:
    """Runs in the subprocess: import, compose, solve each event twice, print one JSON line."""
    t0 = time.perf_counter()
    from numba.core.registry import CPUDispatcher

    from models.params import vehicle_from_config
    from pipelines.config import compose_config
    from pipelines.sim import simulate_event

    t_import = time.perf_counter() - t0
    out: dict = {"import_s": t_import, "events": {}}
    for event in events:
        cfg = compose_config("sim", [f"event={event}", "vehicle=wr217e", "plots=false"])
        vehicle = vehicle_from_config(cfg.vehicle)
        t1 = time.perf_counter()
        simulate_event(cfg, vehicle, finish=False)
        t2 = time.perf_counter()
        simulate_event(cfg, vehicle, finish=False)
        t3 = time.perf_counter()
        out["events"][event] = {"first_s": t2 - t1, "second_s": t3 - t2}
    compiled: dict[str, list[str]] = {}
    times: dict[str, list[float]] = {}
    hits = misses = 0
    for name, mod in list(sys.modules.items()):
        if not name.startswith("models"):
            continue
        for attr, obj in vars(mod).items():
            if isinstance(obj, CPUDispatcher) and obj.signatures and obj.__module__ == name:
                compiled[f"{name}.{attr}"] = [str(s) for s in obj.signatures]
                # numba's compiler_lock timer per signature [s]: the whole compile of that entry
                # point, nested compiles of the non-inlined functions it calls first included
                # getattr: CompileResult.metadata is missing from numba's stubs
                metas = [getattr(obj.overloads[s], "metadata", None) for s in obj.signatures]
                times[f"{name}.{attr}"] = [
                    float(m.get("timers", {}).get("compiler_lock", 0.0)) if m else 0.0 for m in metas]
                hits += sum(obj.stats.cache_hits.values())
                misses += sum(obj.stats.cache_misses.values())
    out.update(compiled=compiled, compile_s=times, cache_hits=hits, cache_misses=misses)
    print(json.dumps(out))


def _run(events: list[str], cache_dir: Path) -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env.update(NUMBA_CACHE_DIR=str(cache_dir), PYTHONPATH=str(ROOT))
    cpu0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    res = subprocess.run([sys.executable, __file__, "--child", *events], cwd=ROOT, env=env,
                         capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    cpu1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if res.returncode != 0:
        raise SystemExit(f"child failed for {events}:\n{res.stderr}")
    out = json.loads(res.stdout.strip().splitlines()[-1])
    out["process_s"] = wall
    out["cpu_s"] = (cpu1.ru_utime - cpu0.ru_utime) + (cpu1.ru_stime - cpu0.ru_stime)
    return out


def _elide_tuple(sig: str, head: str) -> str:
    """``sig`` with the field types of every ``head...)`` (the parameter tuple) elided."""
    out, i = [], 0
    while (j := sig.find(head, i)) >= 0:
        k, depth = j + len(head), 1
        while depth and k < len(sig):
            depth += {"(": 1, ")": -1}.get(sig[k], 0)
            k += 1
        out.append(sig[i:j] + head + "...)")
        i = k
    return "".join(out) + sig[i:]


def _line(label: str, r: dict) -> str:
    ev = "  ".join(f"{e} {v['first_s']:.2f}/{v['second_s'] * 1e3:.1f}ms" for e, v in r["events"].items())
    n_sig = sum(len(s) for s in r["compiled"].values())
    return (f"{label:5s} process {r['process_s']:6.2f} s (CPU {r['cpu_s']:6.2f} s)  import {r['import_s']:.2f} s  "
            f"first/second solve: {ev}  | {len(r['compiled'])} entry points, {n_sig} signatures, "
            f"cache hits {r['cache_hits']} misses {r['cache_misses']}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--child", nargs="+", help=argparse.SUPPRESS)
    ap.add_argument("--events", nargs="+", default=list(EVENTS), choices=EVENTS)
    ap.add_argument("--repeat", type=int, default=1, help="cold/warm pairs per event (best is printed)")
    ap.add_argument("--no-all", action="store_true", help="skip the all-events-in-one-process run")
    ap.add_argument("--signatures", action="store_true",
                    help="print the compiled signatures and each one's cold compile time "
                         "(numba's compiler_lock timer, nested compiles included)")
    args = ap.parse_args()
    if args.child:
        _child(args.child)
        return
    from timing import machine

    print(f"# bench_compile  {machine()}")
    groups = [[e] for e in args.events] + ([] if args.no_all else [list(args.events)])
    for events in groups:
        best: dict[str, dict] = {}
        for _ in range(args.repeat):
            with tempfile.TemporaryDirectory(prefix="lapcal-numba-") as tmp:
                for label in ("cold", "warm"):
                    r = _run(events, Path(tmp))
                    if label not in best or r["process_s"] < best[label]["process_s"]:
                        best[label] = r
        print(f"## {'+'.join(events)}")
        for label in ("cold", "warm"):
            print(_line(label, best[label]))
        if args.signatures:
            for fn, sigs in sorted(best["cold"]["compiled"].items()):
                secs = best["cold"].get("compile_s", {}).get(fn, [])
                when = ", ".join(f"{t:.1f}" for t in secs)
                short = [_elide_tuple(s, "VehicleKernel(") for s in sigs]
                print(f"   {fn}: {'; '.join(short)}  [cold compile_lock s: {when}]")
        sys.stdout.flush()


if __name__ == "__main__":
    main()
