"""Submitit launcher, local executor (``hydra/launcher=submitit_local``): the machinery
``submitit_slurm`` uses (pickled job, separate process per job, results collected by the
submitting process), without SLURM. Results equal the same points run in this process."""

import csv
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from pipelines.config import compose_config
from pipelines.study import run_study

pytest.importorskip("hydra_plugins.hydra_submitit_launcher",
                    reason="hydra-submitit-launcher is not installed (the [test] extra installs it)")

ROOT = Path(__file__).resolve().parents[2]
RATIOS = ("4.0", "5.0")


def _metrics(path: Path) -> dict[str, float]:
    with path.open(newline="") as f:
        (row,) = list(csv.DictReader(f))
    return {k: float(v) for k, v in row.items()}


def test_submitit_local_multirun_equals_in_process_runs(tmp_path):
    sweep = tmp_path / "sweep"
    args = [sys.executable, "-m", "pipelines.study", "-m", "hydra/launcher=submitit_local",
            "hydra.launcher.timeout_min=5", "study=point", f"vehicle.rear.gear_ratio={','.join(RATIOS)}",
            "plots=false", "progress=false", "cache_dir=null", f"hydra.sweep.dir={sweep}"]
    r = subprocess.run(args, cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)},
                       capture_output=True, text=True, timeout=240)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-3000:]
    jobs = {}
    for job in sweep.iterdir():
        if (job / "point.csv").exists():
            ratio = yaml.safe_load((job / "config.yaml").read_text())["vehicle"]["rear"]["gear_ratio"]
            jobs[f"{float(ratio):.1f}"] = job
    assert sorted(jobs) == sorted(RATIOS)
    assert any((sweep / ".submitit").rglob("*_result.pkl"))  # the jobs went through submitit
    for ratio in RATIOS:
        cfg = compose_config("study", ["study=point", f"vehicle.rear.gear_ratio={ratio}",
                                       "plots=false", "cache_dir=null"])
        run_study(cfg, tmp_path / f"here_{ratio}")
        assert _metrics(jobs[ratio] / "point.csv") == _metrics(tmp_path / f"here_{ratio}" / "point.csv")
