"""Benchmark: whole-process time of `lapcal-sim event=accel vehicle=wr217e` (issue 14), with and
without plots, measured alternately with `python -c "import numpy"` on the same machine.

    .venv/bin/python bench/bench_cli.py                # 7 rounds, this checkout's code
    .venv/bin/python bench/bench_cli.py --rounds 15 --exit-cost
    .venv/bin/python bench/bench_cli.py --command lapcal-sim   # the installed console script
    .venv/bin/python bench/bench_cli.py --compare-root /tmp/old  # also an older checkout, alternately

Every round runs `import numpy`, the simulation without plots, `import numpy` again and the
simulation with plots, so a load change on a shared machine hits all of them alike. One warm-up
round first (the numba cache and the page cache warm: "warm" in the issue's sense). Printed:
best-of-N and median [s] of each command and each simulation's ratio to `import numpy`; the
targets are <= 1.0 s without plots (about 8x `import numpy`) and <= 1.8 s with the five PNGs.

``--exit-cost``: also the time from the end of the CLI's ``main()`` to the process being reaped
(atexit handlers, module teardown, freeing memory): the child prints ``time.monotonic()`` when
``main()`` returns, the parent reads the same clock when ``wait()`` returns.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from timing import machine

ROOT = Path(__file__).resolve().parents[1]
SIM_ARGS = ["event=accel", "vehicle=wr217e"]
TARGET_S = {"plots=false": 1.0, "plots=true": 1.8}

# the CLI's main() in this interpreter, then the monotonic clock on stderr (for --exit-cost)
_EXIT_PROBE = """
import sys, time
sys.argv = ["lapcal-sim", *sys.argv[1:]]
from pipelines.sim import main
main()
sys.stderr.write(f"\\nMAIN_DONE={time.monotonic()!r}\\n")
"""


def _run(cmd: list[str], env: dict[str, str]) -> tuple[float, str]:
    """(wall time [s], stderr); run in the checkout named by PYTHONPATH (``-m`` puts the working
    directory first on sys.path)."""
    t0 = time.monotonic()
    r = subprocess.run(cmd, env=env, cwd=env["PYTHONPATH"], capture_output=True, text=True)
    t1 = time.monotonic()
    if r.returncode != 0:
        raise SystemExit(f"bench_cli: {' '.join(cmd)} failed ({r.returncode}):\n{r.stderr[-2000:]}")
    return t1 - t0, r.stderr


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rounds", type=int, default=7, help="alternating rounds after one warm-up (7)")
    ap.add_argument("--command", default=None,
                    help="the simulator command (default: `<this python> -m pipelines.sim` on this checkout)")
    ap.add_argument("--exit-cost", action="store_true", help="also measure the interpreter's exit")
    ap.add_argument("--compare-root", type=Path, default=None,
                    help="another checkout (e.g. `git archive <commit> | tar -x -C DIR`, its numba "
                         "cache warmed once) whose `python -m pipelines.sim` runs in the same rounds")
    a = ap.parse_args()

    py = sys.executable
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    sim = [a.command] if a.command else [py, "-m", "pipelines.sim"]
    out = Path(tempfile.mkdtemp(prefix="bench_cli_"))
    cmds = {
        "import numpy": [py, "-c", "import numpy"],
        "plots=false": [*sim, *SIM_ARGS, "plots=false", f"hydra.run.dir={out / 'noplots'}"],
        "plots=true": [*sim, *SIM_ARGS, "plots=true", f"hydra.run.dir={out / 'plots'}"],
    }
    envs = {k: env for k in cmds}
    if a.compare_root:
        old = a.compare_root.resolve()
        for k in ("plots=false", "plots=true"):
            cmds[f"{k} (old)"] = [py, "-m", "pipelines.sim", *SIM_ARGS, k, f"hydra.run.dir={out / 'old'}"]
            envs[f"{k} (old)"] = dict(os.environ, PYTHONPATH=str(old))
    print("machine: " + machine())
    print("commands (each run in the folder of its PYTHONPATH):")
    for name, c in cmds.items():
        print(f"  {name:19s} PYTHONPATH={envs[name]['PYTHONPATH']} {' '.join(c)}")

    samples: dict[str, list[float]] = {k: [] for k in cmds}
    exits: list[float] = []
    order = ["import numpy", "plots=false", "import numpy", "plots=true"]
    if a.compare_root:
        order += ["import numpy", "plots=false (old)", "import numpy", "plots=true (old)"]
    for rnd in range(a.rounds + 1):  # round 0: warm-up, not counted
        for name in order:
            dt, _ = _run(cmds[name], envs[name])
            if rnd:
                samples[name].append(dt)
        if a.exit_cost:
            p = subprocess.Popen([py, "-c", _EXIT_PROBE, *SIM_ARGS, "plots=false",
                                  f"hydra.run.dir={out / 'exit'}"], env=env, cwd=ROOT,
                                 stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
            _, err = p.communicate()
            t_end = time.monotonic()
            done = [ln for ln in err.splitlines() if ln.startswith("MAIN_DONE=")]
            if p.returncode != 0 or not done:
                raise SystemExit(f"bench_cli: exit probe failed ({p.returncode}):\n{err[-2000:]}")
            if rnd:
                exits.append(t_end - float(done[-1].split("=", 1)[1]))

    base_best = min(samples["import numpy"])
    base_med = statistics.median(samples["import numpy"])
    print(f"\n{a.rounds} rounds, measured under the load shown above (best / median [s]):")
    print(f"  {'import numpy':19s} {base_best:6.3f} / {base_med:6.3f}")
    for name in [k for k in cmds if k != "import numpy"]:
        best, med = min(samples[name]), statistics.median(samples[name])
        target = TARGET_S[name.removesuffix(" (old)")]
        verdict = "meets" if best <= target else "misses"
        print(f"  {name:19s} {best:6.3f} / {med:6.3f}   ratio to import numpy {best / base_best:5.1f}x best, "
              f"{med / base_med:5.1f}x median   ({verdict} the {target:.1f} s target, best-of-{a.rounds})")
    if exits:
        print(f"  interpreter exit after main(): best {min(exits) * 1e3:.0f} ms, median "
              f"{statistics.median(exits) * 1e3:.0f} ms")
    print(f"outputs under {out}")


if __name__ == "__main__":
    main()
