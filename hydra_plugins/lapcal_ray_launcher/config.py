"""Config schema of the ``lapcal_ray`` launcher, registered as ``hydra/launcher=lapcal_ray``.

No ``from __future__ import annotations`` here: Hydra's plugin scan executes this module outside
``sys.modules``, where dataclasses cannot resolve string annotations.
"""

from dataclasses import dataclass, field
from typing import Any

from hydra.core.config_store import ConfigStore


@dataclass
class LapcalRayLauncherConf:
    """``hydra.launcher.*`` of ``hydra/launcher=lapcal_ray``.

    address: Ray cluster to join: ``null`` starts a private local Ray for this sweep (or joins
        the cluster in ``$RAY_ADDRESS``), ``auto`` the cluster started on this node with
        ``ray start``, ``<head-ip>:6379`` a remote head, ``ray://<head-ip>:10001`` via Ray Client.
    num_cpus: CPUs of the local Ray started when ``address`` is null (null: all of this machine);
        ignored when joining a running cluster (its nodes declared theirs at ``ray start``).
    cpus_per_job: Ray CPUs reserved by one job; jobs in flight = cluster CPUs / this.
    worker_cwd: directory each job runs in, relative to the driver's working directory (``.``:
        the driver's own), so relative paths (``cache_dir``, ``data/``, the sweep dir) mean on
        every worker what they mean on the driver; it must exist on every node (shared storage).
        ``null``: stay in Ray's worker directory (use with ``runtime_env.working_dir``).
    runtime_env: Ray runtime environment of the sweep (``env_vars``, ``working_dir``,
        ``py_executable``, ...).
    max_retries: resubmissions of a job whose worker process died (not of a job that raised).
    init: further keyword arguments of ``ray.init``.
    compose: where each job's config is composed: ``worker`` (in parallel; the workers read the
        config search path, ``conf/``, at the driver's path) or ``driver`` (serial, ~0.1-0.5 s a
        job; for workers that see the code only through ``runtime_env.working_dir``).
    """

    _target_: str = "hydra_plugins.lapcal_ray_launcher.launcher.LapcalRayLauncher"
    address: str | None = None
    num_cpus: int | None = None
    cpus_per_job: float = 1.0
    worker_cwd: str | None = "."
    runtime_env: dict[str, Any] = field(default_factory=dict)
    max_retries: int = 0
    compose: str = "worker"
    init: dict[str, Any] = field(default_factory=dict)


ConfigStore.instance().store(group="hydra/launcher", name="lapcal_ray", node=LapcalRayLauncherConf,
                             provider="lapcal_ray_launcher")
