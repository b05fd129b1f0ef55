"""Benchmark: `dvc repro` after one calibration knob changes, stage by stage.

    . .venv/bin/activate; export PYTHONPATH=$PWD
    python bench/bench_dvc_knob.py --knob kt.max_current_a --value 150   # then --value null

Run it in a checkout whose pipeline is up to date (`dvc status` clean): it sets
``calibration.<knob>`` in params.yaml to ``--value`` (YAML; the line is edited in place, the
rest of the file is kept), runs ``dvc repro`` and prints the wall time of each stage (from one
"Running stage" line to the next) and the total wall and CPU time of every process it ran.
``--keep`` leaves the new value in params.yaml (default: the old line is restored, so the
pipeline is then out of date by that knob: run it again with the old value to flip back).
"""

from __future__ import annotations

import argparse
import re
import resource
import subprocess
import sys
import time
from pathlib import Path

from timing import machine


def set_knob(params: Path, knob: str, value: str) -> str:
    """Set ``calibration.<knob>`` (dotted, e.g. ``kt.max_current_a``) to ``value``; the old text."""
    text = params.read_text(encoding="utf-8")
    lines = text.splitlines(keepends=True)
    path = ["calibration", *knob.split(".")]
    depth, start = 0, 0
    for i, line in enumerate(lines):
        m = re.match(r"^(\s*)([A-Za-z0-9_]+):(.*)$", line.rstrip("\n"))
        if not m or i < start:
            continue
        if len(m.group(1)) == 2 * depth and m.group(2) == path[depth]:
            if depth == len(path) - 1:
                comment = m.group(3).split("#", 1)[1] if "#" in m.group(3) else None
                lines[i] = f"{m.group(1)}{path[depth]}: {value}" + (f"  #{comment}" if comment else "") + "\n"
                params.write_text("".join(lines), encoding="utf-8")
                return text
            depth, start = depth + 1, i + 1
    raise SystemExit(f"{params}: no calibration.{knob} line")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--params", type=Path, default=Path("params.yaml"))
    ap.add_argument("--knob", default="kt.max_current_a")
    ap.add_argument("--value", required=True)
    ap.add_argument("--keep", action="store_true")
    a = ap.parse_args()
    print("machine: " + machine())
    old = set_knob(a.params, a.knob, a.value)
    stages: list[tuple[str, float]] = []
    t0 = time.perf_counter()
    try:
        proc = subprocess.Popen(["dvc", "repro"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        assert proc.stdout is not None
        for line in proc.stdout:
            m = re.match(r"Running stage '([^']+)'", line)
            if m:
                stages.append((m.group(1), time.perf_counter()))
        rc = proc.wait()
    finally:
        if not a.keep:
            a.params.write_text(old, encoding="utf-8")
    t1 = time.perf_counter()
    cpu = resource.getrusage(resource.RUSAGE_CHILDREN)
    for (name, t), nxt in zip(stages, [s[1] for s in stages[1:]] + [t1], strict=True):
        print(f"  {name:28s} {nxt - t:7.1f} s")
    print(f"dvc repro (calibration.{a.knob} = {a.value}): exit {rc}, {t1 - t0:.1f} s wall, "
          f"{cpu.ru_utime + cpu.ru_stime:.1f} s CPU of all processes, {len(stages)} stage(s)")
    sys.exit(rc)


if __name__ == "__main__":
    main()
