"""Shared timing for the benchmark scripts (run them from the repository root)."""

from __future__ import annotations

import os
import platform
import statistics
import time


def time_call(fn, repeat: int = 200) -> tuple[float, float]:
    """(median, best) wall time [s] of fn() over ``repeat`` calls after one warm-up call."""
    fn()
    samples = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        samples.append(time.perf_counter() - t0)
    return statistics.median(samples), min(samples)


def machine() -> str:
    """CPU model, core count, load average and Python version, for the benchmark's header."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return f"{cpu}, {os.cpu_count()} cores, load {load:.2f}, python {platform.python_version()}"


def time_call_cpu(fn, repeat: int = 200) -> tuple[float, float, float]:
    """(wall median, wall best, CPU median) [s] of fn() over ``repeat`` calls after one warm-up
    call. The process CPU time (``time.process_time``) is the figure to read on a shared, loaded
    machine: it leaves out the time the process waited for a core."""
    fn()
    wall, cpu = [], []
    for _ in range(repeat):
        c0 = time.process_time()
        t0 = time.perf_counter()
        fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return statistics.median(wall), min(wall), statistics.median(cpu)
