"""Where numba keeps the compiled code of lapcal's kernels: keyed by source content, not by path.

numba's own locators put a module's cache in a folder named by a hash of the module's absolute
directory, so every checkout, clone or worktree in another folder compiles everything again
(1–2 min). ``SourceHashLocator`` (registered first in numba's locator list by ``register()``,
called from ``models.jit`` before any kernel is decorated) puts it instead in

    <root>/<digest>-numba<version>-py<major><minor>/<package-relative folder, e.g. models.solvers>

``root`` is ``NUMBA_CACHE_DIR`` when set, else ``$XDG_CACHE_HOME/lapcal/numba`` (default
``~/.cache/lapcal/numba``); ``digest`` is ``models.cache_digest()``: the SHA-256 over the path
(relative to the package) and content of every source compiled code can depend on, so a change
in a module a kernel inlines from also moves the folder. Inside a folder numba's own checks stay
in force: the index of each function is stamped with the SHA-256 of its file's content and the
numba version, and each entry is keyed by signature, target CPU (name and features) and the
function's bytecode. The same sources in two folders therefore share one compiled copy; a changed
source, another numba, Python or CPU compiles anew. Functions outside the ``models`` package fall
through to numba's usual locators.
"""

from __future__ import annotations

import functools
import hashlib
import os
import sys
from pathlib import Path
from typing import Any

import numba
from numba.core import caching

_PKG = os.path.realpath(Path(__file__).resolve().parent)  # the models package folder


@functools.cache
def cache_folder() -> Path:
    """The folder of this source tree's compiled code (see the module docstring)."""
    from models import cache_digest  # the package module: imported before any submodule runs

    env = os.environ.get("NUMBA_CACHE_DIR")
    root = Path(env) if env else Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "lapcal" / "numba"
    tag = f"{cache_digest()}-numba{numba.__version__}-py{sys.version_info[0]}{sys.version_info[1]}"
    return root / tag


@functools.cache
def _content_hash(path: str, st_mtime: float, st_size: int) -> bytes:
    """SHA-256 of a file's bytes (memoised on mtime and size: a file edited while running is
    hashed again)."""
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).digest()


class SourceHashLocator(caching._CacheLocator):
    """A numba cache locator for functions defined in the ``models`` package (module docstring)."""

    def __init__(self, py_func: Any, py_file: str, rel_dir: str) -> None:
        self._py_file = py_file
        self._lineno = py_func.__code__.co_firstlineno
        self._cache_path = str(cache_folder() / rel_dir)

    def get_cache_path(self) -> str:
        return self._cache_path

    def get_source_stamp(self) -> bytes:
        st = os.stat(self._py_file)
        return _content_hash(self._py_file, st.st_mtime, st.st_size)

    def get_disambiguator(self) -> str:
        return str(self._lineno)

    @classmethod
    def from_function(cls, py_func: Any, py_file: str) -> SourceHashLocator | None:
        """A locator for a function of a file inside the models package; None (numba tries its
        next locator) for any other file or when the cache folder cannot be written."""
        if not os.path.isfile(py_file):
            return None
        rel = os.path.relpath(os.path.realpath(py_file), _PKG)
        if rel.startswith(os.pardir) or os.path.isabs(rel):
            return None
        rel_dir = ".".join(["models", *Path(rel).parent.parts])
        self = cls(py_func, py_file, rel_dir)
        try:
            self.ensure_cache_path()  # type: ignore[no-untyped-call]  # numba is untyped
        except OSError:
            return None
        return self


def register() -> None:
    """Put ``SourceHashLocator`` first in numba's locator list (idempotent)."""
    classes: list[Any] = caching.CacheImpl._locator_classes
    if SourceHashLocator not in classes:
        classes.insert(0, SourceHashLocator)
