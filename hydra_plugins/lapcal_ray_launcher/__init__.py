"""Hydra launcher that runs each job of a multirun as a Ray task (``hydra/launcher=lapcal_ray``).

Lives in the ``hydra_plugins`` namespace so Hydra discovers it; ``config.py`` registers the
launcher's config, ``launcher.py`` is the plugin, ``_core.py`` (imported only when launching) talks
to Ray. See docs/studies.md, "Clusters".
"""
