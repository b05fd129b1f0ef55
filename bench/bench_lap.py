"""Benchmark: the lap solver and the endurance studies, after warm-up (numba compiled, cached on
disk), on the study vehicle WR-217e and the bundled ~1 km FSAE autocross lap (0.5 m grid).

    .venv/bin/python bench/bench_lap.py [--quick]

Targets (issue 14, 2-core machine): one autocross lap <= 1 ms; a full 22 km endurance with the
electrical model <= 10 ms (issue 4's were 5 ms and 50 ms). The 30-80 kW power-limit sweep (11
endurances) and the pack sizing (Ns 24-36 x Np 12-30 at 40 kW) have no target; their times are
printed for the record. Prints wall medians and best of N and the median process CPU time (the
figure to read when the machine is shared); asserts nothing. The corner-speed table is cached per
(vehicle, model, voltage, size) (models/solvers/lap.py): the "cold table" row clears that cache
before every lap, the others reuse it as repeated laps, studies and tunings of one car do.
--quick: fewer repeats, no sizing.
"""

from __future__ import annotations

import argparse

import numpy as np
from timing import machine, time_call, time_call_cpu

from models.params import replace_paths
from models.solvers.lap import LapSettings, clear_corner_table_cache, run_laps
from models.studies.pack_sizing import PackSizer
from models.studies.power_limit_sweep import Endurance, power_limit_sweep
from models.track import load_track
from pipelines.config import load_vehicle


def _line(label: str, med_s: float, best_s: float, n: int, target_s: float | None = None,
          extra: str = "", cpu_s: float | None = None) -> None:
    tgt = ""
    if target_s is not None:
        tgt = f"  target <= {target_s * 1e3:g} ms: {'met' if med_s <= target_s else 'MISSED'}"
    cpu = f"  cpu {cpu_s * 1e3:8.3f} ms" if cpu_s is not None else ""
    print(f"{label:44s} median {med_s * 1e3:9.3f} ms  best {best_s * 1e3:9.3f} ms{cpu}  "
          f"(N={n}){tgt}{extra}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    print("machine: " + machine())
    car = load_vehicle("wr217e")
    track = load_track("fsae_autocross", ds_m=0.5)
    print(f"track {track.name}: {track.length_m:.1f} m, {track.curvature_1pm.size} nodes "
          f"(ds {track.ds_m:.3f} m); vehicle {car.name}, model two_track")
    settings = LapSettings()

    n = 20 if args.quick else 100
    med, best, cpu = time_call_cpu(lambda: run_laps(car, track, n_laps=1, standing_start=True,
                                                    settings=settings), n)
    _line("autocross lap (standing, electrical)", med, best, n, 1e-3, cpu_s=cpu)
    med, best, cpu = time_call_cpu(lambda: run_laps(car, track, n_laps=1, standing_start=False,
                                                    settings=settings), n)
    _line("flying lap (electrical)", med, best, n, cpu_s=cpu)

    def cold() -> None:
        clear_corner_table_cache()
        run_laps(car, track, n_laps=1, standing_start=True, settings=settings)

    med, best, cpu = time_call_cpu(cold, n)
    _line("autocross lap, cold corner table", med, best, n, cpu_s=cpu)

    endu = replace_paths(car, {"power_limit.software_limit_w": 40e3})
    laps = Endurance().n_laps(track)
    n = 5 if args.quick else 20
    med, best, cpu = time_call_cpu(lambda: run_laps(endu, track, n_laps=laps, standing_start=True,
                                                    settings=settings), n)
    res = run_laps(endu, track, n_laps=laps, standing_start=True, settings=settings)
    _line(f"endurance {laps} laps, 40 kW (electrical)", med, best, n, 10e-3,
          f"  [{res.profiles_computed} speed profiles, "
          f"{1e6 * cpu / (laps * track.curvature_1pm.size):.3f} us CPU/node]", cpu_s=cpu)

    # --- pulse current (models/current_budget.py): 200 A continuous, 280 A for 2 s (guide's car)
    pulse = {f"{a}.motor.{k}": val for a in ("front", "rear")
             for k, val in (("continuous_current_a", 200.0), ("peak_current_duration_s", 2.0))}
    car_p, endu_p = replace_paths(car, pulse), replace_paths(endu, pulse)
    n = 20 if args.quick else 100
    med, best = time_call(lambda: run_laps(car_p, track, n_laps=1, standing_start=True,
                                       settings=settings), n)
    _line("autocross lap, I²t budget 280 A 2 s / 200 A", med, best, n)
    n = 5 if args.quick else 20
    med, best = time_call(lambda: run_laps(endu_p, track, n_laps=laps, standing_start=True,
                                       settings=settings), n)
    res = run_laps(endu_p, track, n_laps=laps, standing_start=True, settings=settings)
    _line(f"endurance {laps} laps, 40 kW, I²t budget", med, best, n, None,
          f"  [{res.profiles_computed} speed profiles, solves per lap "
          f"{res.current_iterations}]")
    # --- end pulse current

    limits = np.arange(30e3, 80e3 + 1.0, 5e3)
    n = 1 if args.quick else 3
    med, best = time_call(lambda: power_limit_sweep(car, track, limits), n)
    _line(f"power-limit sweep, {limits.size} endurances", med, best, n,
          extra=f"  [{1e3 * med / limits.size:.0f} ms/endurance]")

    if args.quick:
        return
    sims = []

    def sizing():
        sizer = PackSizer(car, track, 40e3, soc_margin=0.05)
        r = sizer.size(range(24, 37), (12, 30))
        sims.append(r.simulations)

    n = 3
    med, best = time_call(sizing, n)
    _line("pack sizing 24-36 s x 12-30 p (fixed point)", med, best, n,
          extra=f"  [{sims[-1]} endurances, {1e3 * med / sims[-1]:.0f} ms each]")


if __name__ == "__main__":
    main()
