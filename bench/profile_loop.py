"""Run one solver in a loop for a profiler (``perf record``), after warm-up (numba compiled).

    python bench/profile_loop.py lap|accel|endurance [--seconds 10]

``lap``: 1 km autocross at 0.5 m, WR-217e, standing start; ``accel``: the 75 m accel kernel of
WR-217e; ``endurance``: 22 laps at 40 kW. Prints calls and the mean wall and process CPU time per call
(the CPU time is the figure to compare on a shared machine). Runs on older checkouts as well
(it uses only ``run_laps`` and ``accel_kernel``), for before/after comparisons. The exact
``perf`` commands are in docs/performance.md.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np

from models.kernel import MODEL_CODES, pack
from models.params import replace_paths
from models.solvers.accel import N_COLS, accel_kernel
from models.solvers.lap import LapSettings, run_laps
from models.studies.power_limit_sweep import Endurance
from models.track import load_track
from pipelines.config import load_vehicle


def write_perf_map() -> None:
    """Name numba's compiled code for ``perf report``: every function of every compiled library
    (the solvers', their callees' and the runtime's NRT_incref/NRT_decref) at its address, its
    size taken as the distance to the next function (perf's JIT map format)."""
    import gc
    import os

    from numba.core.registry import CPUDispatcher
    from numba.core.runtime import nrt

    addrs: dict[int, str] = {}
    for obj in gc.get_objects():
        if isinstance(obj, CPUDispatcher):
            for cres in obj.overloads.values():  # a cached library lists no functions: the entry
                res: Any = cres
                a = res.library.get_pointer_to_function(res.fndesc.llvm_func_name)
                if a:
                    addrs.setdefault(a, res.fndesc.qualname)
    lib = nrt.rtsys.library
    for f in lib.get_defined_functions():
        if not f.is_declaration and (a := lib.get_pointer_to_function(f.name)):
            addrs.setdefault(a, f.name)
    items = sorted(addrs.items())
    with open(f"/tmp/perf-{os.getpid()}.map", "w") as fh:
        for (a, name), nxt in zip(items, [x for x, _ in items[1:]] + [items[-1][0] + 4096], strict=True):
            fh.write(f"{a:x} {min(nxt - a, 1 << 20):x} {name}\n")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("event", choices=("lap", "accel", "endurance"))
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--perf-map", action="store_true",
                    help="write /tmp/perf-<pid>.map naming the compiled functions for perf")
    args = ap.parse_args()
    car = load_vehicle("wr217e")
    if args.event == "accel":
        p = pack(car)
        out = np.empty((6000, N_COLS))

        def fn() -> object:
            return accel_kernel(p, MODEL_CODES["two_track"], 1e-3, 75.0, 1e-6, 50, 0.02, 20,
                                0.0, 0.0, out)
    else:
        track = load_track("fsae_autocross", ds_m=0.5)
        settings = LapSettings()
        if args.event == "lap":
            def fn() -> object:
                return run_laps(car, track, n_laps=1, standing_start=True, settings=settings)
        else:
            endu = replace_paths(car, {"power_limit.software_limit_w": 40e3})
            laps = Endurance().n_laps(track)

            def fn() -> object:
                return run_laps(endu, track, n_laps=laps, standing_start=True, settings=settings)
    fn()
    if args.perf_map:
        write_perf_map()
    print("warm", flush=True)
    n = 0
    t0 = time.perf_counter()
    c0 = time.process_time()
    while time.perf_counter() - t0 < args.seconds:
        fn()
        n += 1
    dt = time.perf_counter() - t0
    dc = time.process_time() - c0
    print(f"{args.event}: {n} calls, {1e3 * dt / n:.3f} ms per call (wall), "
          f"{1e3 * dc / n:.3f} ms CPU per call")


if __name__ == "__main__":
    main()
