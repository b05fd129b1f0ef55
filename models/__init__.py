"""lapcal physics: parameters, compiled physics functions, solvers, tracks.

Numba's on-disk cache is invalidated only when a jitted function's own file changes, not when a
function it inlines from another module does; so the cache lives in a folder keyed by a hash of
the source files compiled code can depend on (``~/.cache/lapcal/numba/<hash>-numba<ver>-py<ver>``
under ``$XDG_CACHE_HOME`` or ``NUMBA_CACHE_DIR``, chosen by ``models.numba_cache``'s locator, which
ignores the checkout's path so a new clone reuses it; ``CACHE_DIR`` below is numba's fallback for
functions outside ``models/``): every module of this package that uses numba, and the ``models.*`` modules
they import, transitively (``numba_sources``). Editing a pure-Python module (the studies, the
event summaries) keeps the compiled code.
"""

import hashlib
import os
import re
from pathlib import Path

import numba

_SRC = Path(__file__).resolve().parent
_USES_NUMBA = re.compile(r"^\s*(?:from|import) (?:numba\b|models\.jit\b)", re.M)
_IMPORTS = re.compile(r"^\s*from models\.([\w.]+) import", re.M)


def numba_sources(root: Path = _SRC) -> list[Path]:
    """The package's files that use numba, plus the ``models.*`` modules they import (closure)."""
    files = {p.relative_to(root): p.read_text(encoding="utf-8") for p in root.rglob("*.py")}
    todo = [rel for rel, text in files.items() if _USES_NUMBA.search(text)]
    keep: set[Path] = set()
    while todo:
        rel = todo.pop()
        if rel in keep:
            continue
        keep.add(rel)
        for mod in _IMPORTS.findall(files[rel]):
            for cand in (Path(*mod.split(".")).with_suffix(".py"), Path(*mod.split(".")) / "__init__.py"):
                if cand in files:
                    todo.append(cand)
    return sorted(root / rel for rel in keep)


def cache_digest(root: Path = _SRC) -> str:
    """16 hex digits of the SHA-256 over ``numba_sources`` (path and content of each)."""
    h = hashlib.sha256()
    for p in numba_sources(root):
        h.update(str(p.relative_to(root)).encode() + b"\0" + p.read_bytes())
    return h.hexdigest()[:16]


if not os.environ.get("NUMBA_CACHE_DIR"):
    _root = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    numba.config.CACHE_DIR = str(_root / "lapcal" / "numba" / cache_digest())  # type: ignore[attr-defined]  # set at run time
