"""Count numba runtime reference-count calls (NRT_incref / NRT_decref) in the compiled solver
kernels, from the assembly numba generates (compiled in this process: run it with an empty
``NUMBA_CACHE_DIR``, the assembly of a function loaded from the cache is not available).

    NUMBA_CACHE_DIR=$(mktemp -d) python bench/nrt_calls.py

Prints, per compiled function of each kernel (the kernel, the loops it calls, their wrappers),
the number of call sites of each. The loops (``jit_loop``: compiled without numba's runtime)
must show none; the thin kernels around them allocate their work arrays (a few, once per call).
"""

from __future__ import annotations

import re
from typing import Any

import numpy as np

from models.kernel import MODEL_CODES, pack
from models.solvers import accel, lap
from models.solvers.lap import LapSettings, run_laps
from models.track import load_track
from pipelines.config import load_vehicle


def nrt_calls(asm: str) -> dict[str, tuple[int, int]]:
    """{function symbol: (NRT_incref call sites, NRT_decref call sites)} of an assembly listing."""
    res: dict[str, list[int]] = {}
    cur = None
    for line in asm.splitlines():
        m = re.match(r"^([\w.$]+):\s*$", line)
        if m and not line.startswith(".L"):
            cur = m.group(1)
            res.setdefault(cur, [0, 0])
            continue
        if cur is not None and "$NRT_incref" in line:
            res[cur][0] += 1
        if cur is not None and "$NRT_decref" in line:
            res[cur][1] += 1
    return {k: (v[0], v[1]) for k, v in res.items()}


def _short(symbol: str) -> str:
    """``module.function`` of a numba-mangled symbol (``_ZN<len><name>...B<abi>...``)."""
    body = symbol[3:] if symbol.startswith("_ZN") else symbol
    parts, i = [], 0
    while i < len(body) and body[i].isdigit():
        j = i
        while body[j].isdigit():
            j += 1
        n = int(body[i:j])
        parts.append(body[j:j + n])
        i = j + n
    wrapper = parts[0] == "cpython"
    name = ".".join(parts[1:] if wrapper else parts)
    return ("cpython wrapper of " if wrapper else "") + (name or symbol[:60])


def main() -> None:
    car = load_vehicle("wr217e")
    p = pack(car)
    out = np.empty((6000, accel.N_COLS))
    accel.accel_kernel(p, MODEL_CODES["two_track"], 1e-3, 75.0, 1e-6, 50, 0.02, 20, 0.0, 0.0, out)
    run_laps(car, load_track("fsae_autocross", ds_m=0.5), settings=LapSettings())
    kernels: list[Any] = [accel.accel_kernel, lap.corner_speed_table, lap.backward_profile,
                          lap.forward_profile, lap.standing_profile, lap.energy_pass]
    for disp in kernels:
        for sig in disp.signatures:
            counts = nrt_calls(disp.inspect_asm(sig))
            print(f"{disp.__name__}:")
            for sym, (inc, dec) in sorted(counts.items()):
                if sym.startswith("_ZN") and "NRT" not in sym:
                    print(f"    {_short(sym):40s} NRT_incref {inc:3d}  NRT_decref {dec:3d}")


if __name__ == "__main__":
    main()
