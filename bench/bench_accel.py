"""Benchmark: one 75 m acceleration run after warm-up (numba compiled, cached on disk).

    .venv/bin/python bench/bench_accel.py

Target (issue 14): <= 0.7 ms per run on a 2-core machine (issue 4's was 2 ms). Prints the wall
median and best of 200 and the median process CPU time (the figure to read when the machine is
shared), for ``run_accel`` and for the compiled kernel alone.
"""

from __future__ import annotations

from functools import partial

import numpy as np
from timing import machine, time_call_cpu

from models.kernel import MODEL_CODES, pack
from models.solvers.accel import N_COLS, accel_kernel, run_accel
from pipelines.config import load_vehicle


def main() -> None:
    print("machine: " + machine())
    for name in ("wr217e", "traction_limit_80kw"):
        v = load_vehicle(name)
        p = pack(v)
        out = np.empty((6000, N_COLS))
        med, best, cpu = time_call_cpu(partial(run_accel, v))
        kmed, kbest, kcpu = time_call_cpu(partial(accel_kernel, p, MODEL_CODES["two_track"], 1e-3, 75.0,
                                                  1e-6, 50, 0.02, 20, 0.0, 0.0, out))
        steps = run_accel(v)["time_s"].size
        print(f"{name:22s} run_accel median {med * 1e3:6.3f} ms (best {best * 1e3:.3f}, cpu "
              f"{cpu * 1e3:.3f}); kernel only median {kmed * 1e3:6.3f} ms (best {kbest * 1e3:.3f}, "
              f"cpu {kcpu * 1e3:.3f}); {steps} steps; target <= 0.7 ms: "
              f"{'met' if med <= 0.7e-3 else 'MISSED'}")


if __name__ == "__main__":
    main()
