"""Peak memory of ingesting one long session (issue 13: <= 1 GB for 4 h at 100 Hz).

    .venv/bin/python bench/bench_ingest_memory.py --hours 0.25 1 4 --work /tmp/lapcal-mem

For each duration it writes (once, kept in ``--work``) a track session as a 50-channel 100 Hz
CSV (canonical names + pass-through channels) and the demo car's CAN bus as a candump log
(7 messages, 274 frames/s), then ingests each alone in a fresh process under
``/usr/bin/time -v`` and prints the peak RSS ("Maximum resident set size"), the wall time and
the slope in MB per session hour; ``--where`` also prints where the RSS rose (sampled call
sites). Figures, no asserts (speed and memory are measured here, never in unit tests). Run
it alone: it needs several GB of disk for 4 h and all of a core.
"""
from __future__ import annotations

import argparse
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

RATE_HZ = 100.0
N_CHANNELS = 50
CHUNK_S = 600.0  # files are written 10 min at a time (the generator is bounded too)
CANONICAL = ["speed_mps", "accel_long_mps2", "accel_lat_mps2", "yaw_rate_radps", "pack_voltage_v", "pack_current_a",
             "throttle", "brake_pressure_bar", *(f"{b}_{c}" for b in ("motor_speed_rpm", "phase_current_a",
                                                                     "torque_cmd_nm") for c in ("rl", "rr"))]


def _csv_chunk(t: np.ndarray) -> np.ndarray:
    """Columns of one chunk: smooth, plausible values (a 90 s lap pattern)."""
    ph = 2 * np.pi * t / 90.0
    speed = 15 + 8 * np.sin(ph)
    cols = [t, speed, 2 * np.cos(ph), 5 * np.sin(2 * ph), 0.5 * np.sin(2 * ph) / np.maximum(speed, 1) * 10,
            115 - 5 * np.sin(ph), 60 + 50 * np.sin(ph), 0.5 + 0.4 * np.sin(ph), 5 + 4 * np.cos(ph)]
    rpm = speed / 0.22 * 4.5 * 60 / (2 * np.pi)
    cols += [rpm, rpm, 80 + 60 * np.sin(ph), 80 + 60 * np.sin(ph), 12 + 10 * np.sin(ph), 12 + 10 * np.sin(ph)]
    k = 0
    while len(cols) < N_CHANNELS:
        cols.append(20 + 5 * np.sin(ph * (1 + 0.1 * k)) + 0.01 * k)  # pass-through sensors
        k += 1
    return np.column_stack(cols)


def write_csv(path: Path, hours: float) -> None:
    names = ["time_s", *CANONICAL] + [f"sensor_{k:02d}" for k in range(N_CHANNELS - 1 - len(CANONICAL))]
    n = int(hours * 3600 * RATE_HZ)
    step = int(CHUNK_S * RATE_HZ)
    with open(path, "w") as fh:
        fh.write(",".join(names) + "\n")
        for a in range(0, n, step):
            t = np.arange(a, min(n, a + step)) / RATE_HZ
            # time to 1 ms in every row: "%.6g" wrote 10000.01 s as "10000", so past 2.8 h a
            # session was 40 % duplicate timestamps (dropped, with a copy of every column)
            np.savetxt(fh, _csv_chunk(t), delimiter=",", fmt=["%.3f"] + ["%.6g"] * (N_CHANNELS - 1))


def write_candump(path: Path, hours: float) -> None:
    import cantools

    from ingest.candecode import compile_database, encode_message
    from pipelines.demo_testday import CAN_SCHEDULE, DBC_TEXT
    db = cantools.database.load_string(DBC_TEXT, database_format="dbc")
    plans = {p.name: p for p in compile_database(db)}
    hexd = np.array([f"{i:02X}" for i in range(256)])
    dur = hours * 3600
    t0 = 1_781_000_000.0
    with open(path, "w") as fh:
        for a in np.arange(0.0, dur, CHUNK_S):
            b = min(dur, a + CHUNK_S)
            rows_t, rows = [], []
            for name, (rate, phase) in CAN_SCHEDULE.items():
                t = np.arange(np.ceil((a - phase) * rate), np.ceil((b - phase) * rate)) / rate + phase
                t = t[(t >= a) & (t < b)]
                ph = 2 * np.pi * t / 90.0
                vals = {"MotorSpeed_" + c: 3000 + 2000 * np.sin(ph) for c in ("FL", "FR", "RL", "RR")}
                vals |= {"PhaseCurrent_" + c: 80 + 60 * np.sin(ph) for c in ("FL", "FR", "RL", "RR")}
                vals |= {"TorqueCmd_" + c: 12 + 10 * np.sin(ph) for c in ("FL", "FR", "RL", "RR")}
                vals |= {"InvTemp_" + c: 50 + 0 * t for c in ("FL", "FR", "RL", "RR")}
                vals |= {"PackVoltage": 115 - 5 * np.sin(ph), "PackCurrent": 60 + 50 * np.sin(ph),
                         "SOC": 90 - 80 * t / max(dur, 1), "StatusMux": np.arange(len(t)) % 2,
                         "CellTempMax": 35 + 0 * t, "CellTempMin": 30 + 0 * t, "CellVoltMin": 3.7 + 0 * t,
                         "CellVoltMax": 3.8 + 0 * t, "Throttle": 50 + 40 * np.sin(ph),
                         "BrakePressureFront": 5 + 4 * np.cos(ph)}
                mp = plans[name]
                data = encode_message(mp, vals, len(t))[:, :mp.length]
                hx = np.apply_along_axis("".join, 1, hexd[data]) if len(t) else np.array([], str)
                rows_t.append(t)
                rows.append(np.char.add(f" can0 {mp.frame_id:03X}#", hx))
            t = np.concatenate(rows_t)
            o = np.argsort(t, kind="stable")
            us = np.round((t0 + t[o]) * 1e6).astype(np.int64)
            stamp = np.char.add(np.char.add("(", (us // 10**6).astype(str)),
                                np.char.add(".", np.char.zfill((us % 10**6).astype(str), 6)))
            lines = np.char.add(np.char.add(stamp, ")"), np.concatenate(rows)[o])
            fh.write("\n".join(lines.tolist()) + "\n")


def make_day(work: Path, kind: str, hours: float) -> Path:
    from pipelines.demo_testday import DBC_TEXT
    day = work / f"{kind}_{hours:g}h" if kind == "can" else work / f"{kind}_{hours:g}h_v2"  # v2: time to 1 ms
    name = "session.csv" if kind == "csv" else "bus.log"
    if not (day / name).is_file():
        day.mkdir(parents=True, exist_ok=True)
        t = time.perf_counter()
        (write_csv if kind == "csv" else write_candump)(day / (name + ".part"), hours)
        (day / (name + ".part")).rename(day / name)
        print(f"  wrote {day / name} ({(day / name).stat().st_size / 1e6:.0f} MB) in {time.perf_counter() - t:.0f} s")
    entry = {"file": name, "run": "long", "kind": "track", "session": "endurance",
             "logger": "canonical_csv" if kind == "csv" else "wr217e_can"}
    if kind == "can":
        (day / "car.dbc").write_text(DBC_TEXT)
        entry["dbc"] = "car.dbc"
    (day / "testday.yaml").write_text(yaml.safe_dump({
        "testday": day.name.replace(".", "_"), "date": "2026-06-14", "venue": "bench", "vehicle": "wr217e",
        "driven_corners": ["rl", "rr"], "files": [entry]}, sort_keys=False))
    return day


CHILD = ("import sys; from ingest import ingest_testday; "
         "r = ingest_testday(sys.argv[1], sys.argv[2], sys.argv[3], force=True); "
         "print(r.summary().splitlines()[0]); print(*[p.text() for p in r.problems if p.severity == 'error'][:5])")
# --where: a thread samples the RSS and the main thread's innermost lapcal frames every 20 ms
# and prints where the RSS rose (how the top contributors of the peak were found)
WHERE = """
import os, sys, threading, time
fd = os.open("/proc/self/statm", os.O_RDONLY); page = os.sysconf("SC_PAGE_SIZE")
main, marks, done = threading.main_thread().ident, [], []
def site():
    f, out = sys._current_frames().get(main), []
    while f is not None and len(out) < 3:
        if "/ingest/" in f.f_code.co_filename:
            out.append(f"{os.path.basename(f.f_code.co_filename)}:{f.f_code.co_name}:{f.f_lineno}")
        f = f.f_back
    return " < ".join(out)
def sample():
    while not done:
        marks.append((int(os.pread(fd, 64, 0).split()[1]) * page / 1e6, site())); time.sleep(0.02)
threading.Thread(target=sample, daemon=True).start()
import atexit
@atexit.register
def report():
    done.append(1); last = 0.0
    print("where the RSS rose (MB, innermost ingest frames):", file=sys.stderr)
    for mb, s in marks:
        if abs(mb - last) > 25:
            print(f"  {mb:7.0f}  {s}", file=sys.stderr); last = mb
"""


def measure(day: Path, work: Path, where: bool = False) -> tuple[float, float, str]:
    """(peak RSS MB, wall s, first summary line) of one ingest in a fresh process."""
    cmd = ["/usr/bin/time", "-v", sys.executable, "-c", (WHERE if where else "") + CHILD, str(day),
           str(work / "processed"), str(work / "catalog.duckdb")]
    t = time.perf_counter()
    out = subprocess.run(cmd, check=False, capture_output=True, text=True, cwd=ROOT, env={"PYTHONPATH": str(ROOT),
                                                                                           "PATH": "/usr/bin:/bin"})
    wall = time.perf_counter() - t
    m = re.search(r"Maximum resident set size \(kbytes\): (\d+)", out.stderr)
    if m is None:
        raise RuntimeError(out.stderr[-2000:])
    if where:
        print(out.stderr[:out.stderr.find("\tCommand being timed")].rstrip())
    return int(m.group(1)) / 1024, wall, out.stdout.strip().replace("\n", " | ")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, nargs="+", default=[0.25, 1.0])
    ap.add_argument("--kinds", nargs="+", default=["csv", "can"], choices=["csv", "can"])
    ap.add_argument("--work", type=Path, default=Path("/tmp/lapcal-mem"))
    ap.add_argument("--where", action="store_true", help="print where the RSS rose (sampled; adds a little RSS)")
    args = ap.parse_args(argv)
    args.work.mkdir(parents=True, exist_ok=True)
    for kind in args.kinds:
        pts = []
        for h in args.hours:
            day = make_day(args.work, kind, h)
            rss, wall, summary = measure(day, args.work, args.where)
            pts.append((h, rss))
            print(f"{kind:4s} {h:5g} h at 100 Hz: peak RSS {rss:7.0f} MB, {wall:6.1f} s  [{summary}]", flush=True)
        if len(pts) > 1:
            (h0, r0), (h1, r1) = pts[0], pts[-1]
            slope = (r1 - r0) / (h1 - h0)
            print(f"{kind:4s} slope {slope:.0f} MB per session hour (baseline {r0 - slope * h0:.0f} MB)")


if __name__ == "__main__":
    main()
