"""lapcal physics: parameters, compiled physics functions, solvers, tracks.

Numba's on-disk cache is invalidated only when a jitted function's own file changes, not when a
function it inlines from another module does; so the cache lives in a folder keyed by a hash of
every source file of this package (``~/.cache/lapcal/numba/<hash>``, or ``NUMBA_CACHE_DIR``).
"""

import hashlib
import os
from pathlib import Path

import numba

_SRC = Path(__file__).resolve().parent
if not os.environ.get("NUMBA_CACHE_DIR"):
    _digest = hashlib.sha256(b"".join(p.read_bytes() for p in sorted(_SRC.rglob("*.py"))))
    _root = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    numba.config.CACHE_DIR = str(_root / "lapcal" / "numba" / _digest.hexdigest()[:16])
