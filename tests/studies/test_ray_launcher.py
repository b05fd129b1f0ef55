"""lapcal_ray launcher: a multirun on a local Ray cluster the test starts (``ray start --head``)
and stops, against the same sweep on the joblib launcher; cached points are not recomputed, and
a second run of the sweep computes nothing.

The cluster runs in its own temp dir and working directory and the sweep's driver in another, with
a relative ``cache_dir`` and sweep dir, so the jobs only find them if the launcher runs each job
in the driver's working directory (``hydra.launcher.worker_cwd``).
"""

import csv
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from models.params import vehicle_from_config
from models.studies.events import event_from_config
from models.studies.runner import point_key
from pipelines.config import compose_config

ray = pytest.importorskip("ray", reason="ray is not installed (pip install -e '.[test]' installs it)")

ROOT = Path(__file__).resolve().parents[2]
RATIOS = ("4.0", "4.5", "5.0", "5.5")
SEEDED = ("4.0", "5.0")  # points the joblib run's cache hands to the Ray run


@pytest.fixture(scope="module")
def ray_head():
    """A 2-CPU local Ray head this module starts and stops: (address, its temp dir, the
    environment a driver needs to connect: its authentication token)."""
    from hydra_plugins.lapcal_ray_launcher._local_cluster import local_head, ray_cli

    if not ray_cli().exists():
        pytest.skip(f"ray CLI not found at {ray_cli()}")
    with local_head(num_cpus=2) as head:
        yield head.address, head.temp_dir, head.client_env


def _multirun(cwd: Path, launcher_args: list[str], cache: str, sweep: str,
              client_env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    args = [sys.executable, "-m", "pipelines.study", "-m", *launcher_args, "study=point",
            f"vehicle.rear.gear_ratio={','.join(RATIOS)}", "plots=false", "progress=false",
            f"cache_dir={cache}", f"hydra.sweep.dir={sweep}"]
    env = {**os.environ, "PYTHONPATH": str(ROOT), "RAY_ADDRESS": "", **(client_env or {})}
    r = subprocess.run(args, cwd=cwd, env=env, capture_output=True, text=True, timeout=180)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-3000:]
    return r


def _jobs(sweep: Path) -> dict[str, Path]:
    """Job folder per gear ratio (read back from the config each job wrote)."""
    out = {}
    for job in sorted(p for p in sweep.iterdir() if (p / "config.yaml").exists()):
        ratio = yaml.safe_load((job / "config.yaml").read_text())["vehicle"]["rear"]["gear_ratio"]
        out[f"{float(ratio):.1f}"] = job
    return out


def _metrics(job: Path) -> dict[str, float]:
    """The job's point.csv as exact floats (Python's float() of the text pandas wrote)."""
    with (job / "point.csv").open(newline="") as f:
        (row,) = list(csv.DictReader(f))
    return {k: float(v) for k, v in row.items()}


def _key(ratio: str) -> str:
    cfg = compose_config("study", ["study=point", f"vehicle.rear.gear_ratio={ratio}"])
    return point_key(vehicle_from_config(cfg.vehicle), event_from_config(cfg.event, model=cfg.model))


def test_ray_multirun_matches_joblib_and_reuses_cached_points(tmp_path, ray_head):
    address, ray_temp, client_env = ray_head
    _multirun(tmp_path, ["hydra/launcher=joblib", "hydra.launcher.n_jobs=2"], "cache_joblib", "joblib")
    joblib_jobs = _jobs(tmp_path / "joblib")
    assert sorted(joblib_jobs) == sorted(RATIOS)

    # Hand two points over from the joblib workers' cache (keys computed here, independently).
    for ratio in SEEDED:
        k = _key(ratio)
        src = tmp_path / "cache_joblib" / k[:2] / f"{k}.json"
        assert src.exists(), f"joblib run did not cache gear {ratio} under {src}"
        (tmp_path / "cache_ray" / k[:2]).mkdir(parents=True, exist_ok=True)
        shutil.copy(src, tmp_path / "cache_ray" / k[:2] / src.name)

    r = _multirun(tmp_path, ["hydra/launcher=lapcal_ray", f"hydra.launcher.address={address}"],
                  "cache_ray", "ray", client_env)
    assert "lapcal_ray: 4 jobs on a Ray cluster of 2 CPUs" in r.stderr + r.stdout
    ray_jobs = _jobs(tmp_path / "ray")
    assert sorted(ray_jobs) == sorted(RATIOS)
    times = []
    for ratio in RATIOS:
        # bit for bit: pandas writes floats as round-trip repr (column order may differ: a point
        # from the cache comes back with sorted keys)
        got, ref = (_metrics(j[ratio]) for j in (ray_jobs, joblib_jobs))
        assert got == ref, ratio
        cache = json.loads((ray_jobs[ratio] / "provenance.json").read_text())["cache"]
        assert Path(cache["dir"]) == Path("cache_ray")  # relative, resolved in the driver's cwd
        expected = {"hits": 1, "misses": 0} if ratio in SEEDED else {"hits": 0, "misses": 1}
        assert {k: cache[k] for k in ("hits", "misses")} == expected, ratio
        times.append(got["time_s"])
    assert len(set(times)) == len(RATIOS)  # four different cars, not one result copied
    assert not (ray_temp / "ray").exists() and not (ray_temp / "cache_ray").exists()

    # The jobs ran in the cluster's worker processes, which logged each job's output folder.
    worker_logs = "".join(p.read_text(errors="replace") for p in ray_temp.glob("session_*/logs/worker-*.out"))
    for ratio in RATIOS:
        assert f"outputs: {ray_jobs[ratio]}" in worker_logs, ratio

    # Again, the configs composed on the driver this time: every point from the cache, same numbers.
    _multirun(tmp_path, ["hydra/launcher=lapcal_ray", f"hydra.launcher.address={address}",
                         "hydra.launcher.compose=driver"], "cache_ray", "ray_again", client_env)
    again = _jobs(tmp_path / "ray_again")
    for ratio in RATIOS:
        cache = json.loads((again[ratio] / "provenance.json").read_text())["cache"]
        assert (cache["hits"], cache["misses"]) == (1, 0), ratio
        assert _metrics(again[ratio]) == _metrics(joblib_jobs[ratio]), ratio


def test_a_job_that_exits_fails_like_one_that_raises():
    from hydra_plugins.lapcal_ray_launcher._core import _exits_as_errors

    def bad_config(cfg):
        sys.exit(2)  # what lapcal-study does on a VehicleConfigError

    with pytest.raises(RuntimeError, match="job exited with status 2"):
        _exits_as_errors(bad_config, None)
    assert _exits_as_errors(lambda cfg: cfg["time_s"], {"time_s": 4.0}) == 4.0


def test_ray_init_arguments_from_the_launcher_options(monkeypatch):
    from hydra_plugins.lapcal_ray_launcher._core import init_kwargs

    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    env = {"env_vars": {"NUMBA_NUM_THREADS": "1"}}
    assert init_kwargs({"address": None, "num_cpus": 2, "runtime_env": env, "init": {}}) == {
        "address": None, "num_cpus": 2, "runtime_env": env}
    # joining a running cluster: its CPUs were declared at `ray start`, Ray refuses num_cpus
    assert init_kwargs({"address": "10.0.0.1:6379", "num_cpus": 2, "runtime_env": {},
                        "init": {"namespace": "lapcal"}}) == {"address": "10.0.0.1:6379",
                                                              "namespace": "lapcal"}
    monkeypatch.setenv("RAY_ADDRESS", "10.0.0.1:6379")
    assert "num_cpus" not in init_kwargs({"address": None, "num_cpus": 2})


def test_a_node_without_the_driver_directory_names_it(tmp_path):
    from hydra_plugins.lapcal_ray_launcher._core import _execute_job

    missing = str(tmp_path / "not_mounted")
    with pytest.raises(FileNotFoundError, match="not_mounted.*hydra.launcher.worker_cwd"):
        _execute_job(None, None, None, 0, str(tmp_path), None, {}, missing)
