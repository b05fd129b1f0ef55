"""Composing the project's Hydra configs from Python (stages and CLIs).

Vehicles by name: :mod:`models.parameter_sets` (``load_vehicle``, ``root_design_name``,
re-exported here).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from omegaconf import DictConfig

CONF_DIR = Path(__file__).resolve().parent.parent / "conf"

# vehicle loading by name is the library's (models.parameter_sets); re-exported here for callers
# that predate it (the lead removes these re-exports once nothing uses them). Looked up on first
# use (PEP 562), so that importing this module for CONF_DIR or compose_config does not import
# the models (numba).
_REEXPORTS = ("load_vehicle", "root_design_name")


def __getattr__(name: str) -> Any:
    if name in _REEXPORTS:
        from models import parameter_sets

        return getattr(parameter_sets, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def compose_config(config_name: str = "sim", overrides: Sequence[str] = ()) -> DictConfig:
    """Compose ``conf/<config_name>.yaml`` with Hydra overrides (inside or outside a Hydra app:
    an app's own search path is the same ``conf/``)."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    if GlobalHydra.instance().is_initialized():
        return compose(config_name=config_name, overrides=list(overrides))
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose(config_name=config_name, overrides=list(overrides))
