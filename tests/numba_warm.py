"""Compile the solvers' big kernels in parallel before the tests run, when the cache is cold.

After a physics edit (a new ``models.cache_digest()``: see ``models/numba_cache.py``) every test
process would compile the accel kernel and the lap kernels itself, one after the other, and with
pytest-xdist every worker would compile the same kernels at once. Instead the test session (the
xdist controller, or the only process) first starts one subprocess per solver, which compile into
the shared on-disk cache side by side, then the tests load them. With a warm cache (the index
files are there) nothing is started.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# (index files that must exist in the cache folder, code that compiles them)
_WARMERS = {
    "accel": (("models.solvers/accel.accel_kernel-*.nbi",),
              "from models.parameter_sets import load_vehicle\n"
              "from models.solvers.accel import run_accel\n"
              "run_accel(load_vehicle('wr217e'))\n"),
    "lap": (("models.solvers/lap.speed_profile-*.nbi", "models.solvers/lap.standing_profile-*.nbi",
             "models.solvers/lap.energy_pass-*.nbi"),
            "from models.parameter_sets import load_vehicle\n"
            "from models.solvers.lap import run_laps\n"
            "from models.track import load_track\n"
            "run_laps(load_vehicle('wr217e'), load_track('fsae_autocross', ds_m=0.5), n_laps=2)\n"),
}


def cold_solvers(folder: Path) -> list[str]:
    """The solvers whose kernels have no index file in the cache folder yet."""
    return [name for name, (patterns, _) in _WARMERS.items()
            if not all(any(folder.glob(p)) for p in patterns)]


def warm(solvers: tuple[str, ...] = tuple(_WARMERS), min_cold: int = 1,
         timeout_s: float = 900.0) -> dict[str, float]:
    """Compile the kernels of those ``solvers`` ("accel", "lap") whose cache is cold, one
    subprocess each, side by side; returns the wall time [s] of each warmer started. A warmer that
    fails only costs time: the tests compile then. Nothing is started when fewer than ``min_cold``
    are cold (one process compiling one solver gains nothing from a subprocess)."""
    if os.environ.get("NUMBA_DISABLE_JIT") == "1":
        return {}
    from models.numba_cache import cache_folder

    cold = [s for s in cold_solvers(cache_folder()) if s in solvers]
    if not cold or len(cold) < min_cold:
        return {}
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])))
    t0 = time.perf_counter()
    procs = {name: subprocess.Popen([sys.executable, "-c", _WARMERS[name][1]], cwd=ROOT, env=env,
                                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
             for name in cold}
    took = {}
    for name, proc in procs.items():
        try:
            proc.wait(timeout=max(1.0, timeout_s - (time.perf_counter() - t0)))
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        took[name] = time.perf_counter() - t0
    return took
