"""A simulation imports only what it uses (issue 14): `lapcal-sim event=accel` never imports the
track smoothing/spline (scipy.signal, scipy.interpolate), pandas, cvxpy, duckdb or matplotlib
(unless plots are asked for). Behaviour, not timing: the modules are looked up in sys.modules of
a fresh interpreter that ran the command's code path."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from pipelines.trace_parquet import write_trace

ROOT = Path(__file__).resolve().parents[2]
HEAVY = ("scipy.signal", "scipy.interpolate", "pandas", "cvxpy", "duckdb", "matplotlib")

# runs the CLI's own entry (Hydra app included) in this interpreter, then reports sys.modules
# (and counts Hydra's compositions of the config)
_PROBE = """
import json, runpy, sys
from hydra._internal.hydra import Hydra
heavy = json.loads(sys.argv[1]); out = sys.argv[2]
sys.argv = ["lapcal-sim", *json.loads(sys.argv[3]), "hydra.run.dir=" + out]
composed = []
compose = Hydra.compose_config
def counting(self, *a, **k):
    composed.append(1)
    return compose(self, *a, **k)
Hydra.compose_config = counting
try:
    runpy.run_module("pipelines.sim", run_name="__main__", alter_sys=True)
except SystemExit as exc:
    if exc.code not in (0, None):
        raise
print("COMPOSED=" + str(len(composed)))
print("IMPORTED=" + json.dumps(sorted(m for m in heavy if m in sys.modules)))
"""


def _imported_by_cli(args: list[str], out: Path) -> tuple[list[str], int]:
    """(the heavy modules imported, how many times Hydra composed the config)"""
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    r = subprocess.run([sys.executable, "-c", _PROBE, json.dumps(HEAVY), str(out), json.dumps(args)],
                       cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    line = [ln for ln in r.stdout.splitlines() if ln.startswith("IMPORTED=")]
    assert line, r.stdout[-2000:]
    composed = [ln for ln in r.stdout.splitlines() if ln.startswith("COMPOSED=")]
    return json.loads(line[-1].removeprefix("IMPORTED=")), int(composed[-1].removeprefix("COMPOSED="))


def test_accel_without_plots_imports_no_heavy_module(tmp_path):
    imported, composed = _imported_by_cli(["event=accel", "vehicle=wr217e", "plots=false"], tmp_path)
    assert imported == []
    assert composed == 1  # Hydra composes conf/sim.yaml once (not again for Hydra.get_mode)
    # and it did run: the outputs are there, the trace with the solver's columns
    summary = json.loads((tmp_path / "summary.json").read_text())
    trace = pq.read_table(tmp_path / "trace.parquet")
    assert summary["time_s"] == pytest.approx(float(trace["time_s"].to_numpy()[-1]), abs=0.02)
    assert not list(tmp_path.glob("*.png"))


def test_accel_with_plots_imports_matplotlib_only(tmp_path):
    imported, _ = _imported_by_cli(["event=accel", "vehicle=wr217e", "plots=true"], tmp_path)
    assert imported == ["matplotlib"]
    assert sorted(p.name for p in tmp_path.glob("*.png")) == [
        "accel.png", "mech_power.png", "tire_power.png", "tire_torque.png", "torque_speed.png"]


def test_single_composition_writes_what_hydra_writes(tmp_path):
    """The plain-run path (one composition) leaves the same .hydra/ files as Hydra's own CLI
    path (``--multirun`` excluded: ``--run`` is Hydra's flag for a single run)."""
    args = ["event=accel", "vehicle=wr217e", "plots=false", "vehicle.mass_kg=281"]
    fast, full = tmp_path / "fast", tmp_path / "full"
    assert _imported_by_cli(args, fast)[1] == 1
    assert _imported_by_cli(["--run", *args], full)[1] == 2  # Hydra.get_mode composes too
    for name in ("config.yaml", "hydra.yaml", "overrides.yaml"):
        a = (fast / ".hydra" / name).read_text().replace(str(fast), "<dir>")
        b = (full / ".hydra" / name).read_text().replace(str(full), "<dir>")
        assert a == b, name
    assert json.loads((fast / "summary.json").read_text()) == json.loads((full / "summary.json").read_text())


def test_trace_parquet_round_trips_columns_and_dtypes(tmp_path):
    cols = {"time_s": np.linspace(0.0, 1.0, 7), "power_limited": np.array([0, 0, 1, 1, 1, 0, 0], np.int8),
            "ok": np.ones(7, bool), "step": np.arange(7, dtype=np.int64)}
    path = write_trace(cols, tmp_path / "trace.parquet")
    t = pq.read_table(path)
    assert t.column_names == list(cols)
    for k, v in cols.items():
        got = t[k].to_numpy()
        assert got.dtype == v.dtype and np.array_equal(got, v), k
    assert not list(tmp_path.glob(".*tmp*"))  # the temporary file was renamed


def test_trace_parquet_names_a_ragged_or_2d_column(tmp_path):
    with pytest.raises(ValueError, match="'speed_mps'.*3 values, expected 4"):
        write_trace({"time_s": np.zeros(4), "speed_mps": np.zeros(3)}, tmp_path / "t.parquet")
    with pytest.raises(ValueError, match="'fx_n'.*1-D"):
        write_trace({"fx_n": np.zeros((2, 2))}, tmp_path / "t.parquet")


def test_importing_the_stage_module_imports_no_framework():
    """`import pipelines.sim` (as pipelines.simulate does) defers Hydra, omegaconf and numba to
    the functions that use them."""
    code = ("import json, sys, pipelines.sim, pipelines.config; "
            "print(json.dumps([m for m in ('hydra', 'omegaconf', 'numba', 'models') if m in sys.modules]))")
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    assert json.loads(r.stdout.strip().splitlines()[-1]) == []
