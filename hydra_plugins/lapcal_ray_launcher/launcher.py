"""The ``lapcal_ray`` Hydra launcher: one Ray task per job of a multirun batch."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from hydra.core.utils import JobReturn
from hydra.plugins.launcher import Launcher
from hydra.types import HydraContext, TaskFunction
from omegaconf import DictConfig


class LapcalRayLauncher(Launcher):
    """Hydra ``Launcher``: ``setup`` keeps the context, ``launch`` runs a batch on Ray
    (``_core.launch``; ray is imported only then, so the plugin loads without it)."""

    def __init__(self, **options: Any) -> None:
        self.options = options  # the fields of config.LapcalRayLauncherConf except _target_
        self.config: DictConfig | None = None
        self.task_function: TaskFunction | None = None
        self.hydra_context: HydraContext | None = None

    def setup(self, *, hydra_context: HydraContext, task_function: TaskFunction,
              config: DictConfig) -> None:
        self.config = config
        self.task_function = task_function
        self.hydra_context = hydra_context

    def launch(self, job_overrides: Sequence[Sequence[str]], initial_job_idx: int) -> Sequence[JobReturn]:
        from hydra_plugins.lapcal_ray_launcher import _core
        return _core.launch(self, job_overrides, initial_job_idx)
