"""Evaluate an event over many vehicles, with a per-point result cache and progress.

Cache key = SHA-256 of (vehicle parameters, event name and settings, hash of the physics source
files under ``models/`` and ``models/solvers/``), so a changed parameter, setting or solver never
reuses an old number. One JSON file per point, written atomically: an interrupted study resumes
where it stopped.
"""

from __future__ import annotations

import dataclasses
import enum
import hashlib
import json
import logging
import math
import os
import socket
from collections.abc import Iterable, Sequence
from functools import lru_cache
from pathlib import Path
from typing import Any

from models.params import Vehicle
from models.studies.events import CACHED_EVENTS, Event

log = logging.getLogger("lapcal.study")
_MODELS_DIR = Path(__file__).resolve().parent.parent


@lru_cache(maxsize=1)
def physics_version() -> str:
    """Short hash of the simulator's source (models/*.py, models/solvers/*.py and the event
    functions in models/studies/events.py, the scoring in points.py / points_metric.py). Data
    files an event reads (tracks) are not in it: name them in the event settings, and clear the
    cache when such a file changes."""
    h = hashlib.sha256()
    files = (list(_MODELS_DIR.glob("*.py")) + list((_MODELS_DIR / "solvers").glob("*.py"))
             + [_MODELS_DIR / "studies" / f for f in ("events.py", "points.py", "points_metric.py")])
    for f in sorted(files):
        h.update(f.name.encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def _jsonable(obj: object) -> Any:
    if isinstance(obj, enum.Enum):
        return obj.value
    raise TypeError(f"not JSON-able: {obj!r}")


def point_key(vehicle: Vehicle, event: Event) -> str:
    """Cache key of one (vehicle, event) point."""
    doc = {"vehicle": dataclasses.asdict(vehicle), "event": event.key(),
           "physics": physics_version()}
    blob = json.dumps(doc, sort_keys=True, default=_jsonable, allow_nan=True)
    return hashlib.sha256(blob.encode()).hexdigest()


class ResultCache:
    """Metrics per point as ``<dir>/<key[:2]>/<key>.json``; counts hits and misses."""

    def __init__(self, directory: str | os.PathLike[str]) -> None:
        self.dir = Path(directory)
        self.hits = 0
        self.misses = 0

    def _path(self, key: str) -> Path:
        return self.dir / key[:2] / f"{key}.json"

    def get(self, key: str) -> dict[str, Any] | None:
        p = self._path(key)
        try:
            doc = json.loads(p.read_text())
        except (FileNotFoundError, json.JSONDecodeError):
            self.misses += 1
            return None
        self.hits += 1
        return {k: (math.nan if v is None else v) for k, v in doc["metrics"].items()}

    def put(self, key: str, metrics: dict[str, Any], label: dict[str, Any] | None = None) -> None:
        p = self._path(key)
        p.parent.mkdir(parents=True, exist_ok=True)
        clean = {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                 for k, v in metrics.items()}
        # host and pid: unique among workers of several nodes writing one shared cache directory
        tmp = p.with_suffix(f".tmp-{socket.gethostname()}-{os.getpid()}")
        tmp.write_text(json.dumps({"metrics": clean, "point": label or {}}, sort_keys=True))
        os.replace(tmp, p)


def evaluate(event: Event, vehicles: Sequence[Vehicle], cache: ResultCache | None = None,
             progress: bool = False, desc: str = "points",
             labels: Iterable[dict[str, Any]] | None = None) -> list[dict[str, Any]]:
    """``event(vehicle)`` for each vehicle, in order; cached points are not rerun."""
    point_labels: list[dict[str, Any] | None] = list(labels) if labels is not None else [None] * len(vehicles)
    it = zip(vehicles, point_labels, strict=True)
    bar = None
    if progress:
        from tqdm.auto import tqdm
        bar = tqdm(total=len(vehicles), desc=desc, unit="run", leave=False)
    out = []
    hits0, misses0 = (cache.hits, cache.misses) if cache is not None else (0, 0)
    for vehicle, label in it:
        if cache is None:
            metrics = event(vehicle)
        else:
            key = point_key(vehicle, event)
            cached = cache.get(key)
            if cached is None:
                composite = CACHED_EVENTS.get(event.name)
                metrics = (event(vehicle) if composite is None
                           else composite(vehicle, cache, **event.settings))
                cache.put(key, metrics, label)
            else:
                metrics = cached
        out.append(metrics)
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    if cache is not None:
        log.info("%s: %d cached, %d run", desc, cache.hits - hits0, cache.misses - misses0)
    return out


__all__ = ["evaluate", "ResultCache", "point_key", "physics_version"]
