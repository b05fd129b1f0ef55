"""Ray side of the ``lapcal_ray`` launcher (imported only when a sweep is launched).

The driver fixes the sweep directory once and submits one Ray task per job; each task enters the
driver's working directory (``worker_cwd``), restores Hydra's global state, composes its job's
config (``compose=worker``: composing takes 0.1-0.5 s a job, which on the driver alone would
serialise the sweep; ``compose=driver`` composes there, for workers that cannot read the
driver's config search path) and runs the job with Hydra's ``run_job``, which writes the job's
folder and returns its ``JobReturn``.
"""

from __future__ import annotations

import functools
import logging
import os
import socket
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import ray
from hydra.core.hydra_config import HydraConfig
from hydra.core.singleton import Singleton
from hydra.core.utils import JobReturn, configure_log, filter_overrides, run_job, setup_globals
from hydra.types import HydraContext, TaskFunction
from omegaconf import DictConfig, OmegaConf, open_dict

if TYPE_CHECKING:
    from hydra_plugins.lapcal_ray_launcher.launcher import LapcalRayLauncher

log = logging.getLogger(__name__)


def _plain(value: Any) -> Any:
    """Launcher option as plain Python (options may arrive as DictConfig nodes)."""
    if isinstance(value, DictConfig):
        return OmegaConf.to_container(value, resolve=True)
    return value


def init_kwargs(options: dict[str, Any]) -> dict[str, Any]:
    """``ray.init`` keyword arguments from the launcher options (see config.LapcalRayLauncherConf)."""
    kw: dict[str, Any] = dict(_plain(options.get("init")) or {})
    address = options.get("address")
    kw["address"] = address
    if address is None and options.get("num_cpus") is not None and not os.environ.get("RAY_ADDRESS"):
        kw["num_cpus"] = int(options["num_cpus"])  # only a cluster Ray starts here takes num_cpus
    runtime_env = _plain(options.get("runtime_env"))
    if runtime_env:
        kw["runtime_env"] = runtime_env
    return kw


def _exits_as_errors(task_function: TaskFunction, cfg: DictConfig) -> Any:
    """A job that calls ``sys.exit`` fails like one that raises (instead of killing the worker)."""
    try:
        return task_function(cfg)
    except SystemExit as exc:
        raise RuntimeError(f"job exited with status {exc.code}") from exc


def compose_job(hydra_context: HydraContext, config: DictConfig, overrides: Sequence[str], idx: int,
                sweep_dir: str) -> DictConfig:
    """The config of job ``idx``: the sweep's config with the job's overrides."""
    sweep_config = hydra_context.config_loader.load_sweep_config(config, list(overrides))
    with open_dict(sweep_config):
        sweep_config.hydra.job.id = f"{sweep_config.hydra.job.name}_{idx}"
        sweep_config.hydra.job.num = idx
        sweep_config.hydra.sweep.dir = sweep_dir
    return sweep_config


def _execute_job(hydra_context: HydraContext, config: DictConfig, overrides: Sequence[str] | None,
                 idx: int, sweep_dir: str, task_function: TaskFunction, singleton_state: dict[Any, Any],
                 worker_cwd: str | None) -> JobReturn:
    """One job, inside a Ray worker; ``overrides`` None: ``config`` is the job's, composed already."""
    if worker_cwd is not None:
        if not os.path.isdir(worker_cwd):
            raise FileNotFoundError(
                f"lapcal_ray: worker on {socket.gethostname()} has no directory {worker_cwd!r} "
                "(hydra.launcher.worker_cwd): mount the project at the same path on every node, or "
                "set hydra.launcher.worker_cwd=null with hydra.launcher.runtime_env.working_dir")
        os.chdir(worker_cwd)
    setup_globals()
    Singleton.set_state(singleton_state)
    sweep_config = config if overrides is None else compose_job(hydra_context, config, overrides, idx, sweep_dir)
    HydraConfig.instance().set_config(sweep_config)
    return run_job(hydra_context=hydra_context, config=sweep_config,
                   task_function=functools.partial(_exits_as_errors, task_function),
                   job_dir_key="hydra.sweep.dir", job_subdir_key="hydra.sweep.subdir")


def launch(launcher: LapcalRayLauncher, job_overrides: Sequence[Sequence[str]],
           initial_job_idx: int) -> Sequence[JobReturn]:
    """Run a batch of jobs on Ray; the returns are in the order of ``job_overrides``."""
    setup_globals()
    config, context, task = launcher.config, launcher.hydra_context, launcher.task_function
    assert config is not None and context is not None and task is not None, "launch before setup"
    configure_log(config.hydra.hydra_logging, config.hydra.verbose)
    sweep_dir = str(config.hydra.sweep.dir)  # resolved once: ${now:...} must not differ per job
    Path(sweep_dir).mkdir(parents=True, exist_ok=True)
    opts = launcher.options
    if not ray.is_initialized():
        kw = init_kwargs(opts)
        log.info("lapcal_ray: ray.init(%s)", ", ".join(f"{k}={v!r}" for k, v in kw.items()))
        ray.init(**kw)
    cpus = ray.cluster_resources().get("CPU", 0.0)
    log.info("lapcal_ray: %d jobs on a Ray cluster of %g CPUs (%g per job), sweep dir %s",
             len(job_overrides), cpus, opts.get("cpus_per_job", 1.0), sweep_dir)
    remote = ray.remote(num_cpus=float(opts.get("cpus_per_job", 1.0)),
                        max_retries=int(opts.get("max_retries", 0)))(_execute_job)
    compose = str(opts.get("compose", "worker"))
    if compose not in ("worker", "driver"):
        raise ValueError(f"hydra.launcher.compose = {compose!r}: expected 'worker' or 'driver'")
    # put once, not serialised again for every job
    context_ref, task_ref, state_ref = ray.put(context), ray.put(task), ray.put(Singleton.get_state())
    config_ref = ray.put(config)
    worker_cwd = None if opts.get("worker_cwd") is None else os.path.abspath(str(opts["worker_cwd"]))
    refs = []
    for i, overrides in enumerate(job_overrides):
        idx = initial_job_idx + i
        log.info("\t#%d : %s", idx, " ".join(filter_overrides(overrides)))
        if compose == "driver":
            job_config = compose_job(context, config, overrides, idx, sweep_dir)
            refs.append(remote.remote(context_ref, job_config, None, idx, sweep_dir, task_ref, state_ref,
                                      worker_cwd))
        else:
            refs.append(remote.remote(context_ref, config_ref, list(overrides), idx, sweep_dir, task_ref,
                                      state_ref, worker_cwd))
    returns = ray.get(refs)
    assert all(isinstance(r, JobReturn) for r in returns)
    return list(returns)
