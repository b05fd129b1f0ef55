"""Compile options of every numba function in lapcal, in one place.

``error_model="numpy"``: a float division by zero gives inf/NaN instead of raising, which drops a
zero check from every division in the hot loops (the accel kernel runs ~35 % faster); the physics
guards its divisions itself and the solvers check their results (a car that never finishes, a
pack that cannot deliver, a lap that cannot be held raise with a message).
``cache=True``: compiled code is kept on disk, in a folder keyed by the sources' content (not their
path: a new checkout or clone reuses it), see ``models/numba_cache.py``.
``jit_inline`` functions are inlined into their callers at numba IR level: the parameter tuple is
then never passed through a call. ``jit_loop`` functions (the solvers' loops) are compiled without
numba's runtime (``_nrt=False``): they cannot allocate, and the reference counting numba would
otherwise do on every array held by a variable (the parameter tuple's OCV table, the work array)
at every inlined call is gone (docs/performance.md).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from typing import TYPE_CHECKING, Any, TypeVar, cast

import numpy as np
import numpy.typing as npt
from numba import njit

from models.numba_cache import register

register()  # before any kernel is decorated: numba picks a function's cache locator then

F = TypeVar("F", bound=Callable[..., Any])
FloatArray = npt.NDArray[np.float64]  # the float64 arrays compiled functions read and fill

if TYPE_CHECKING:
    # For the type checker a compiled function is called exactly like its Python source (numba
    # dispatches on the runtime argument types; the annotations are for readers and mypy only).
    def jit(fn: F, /) -> F: ...
    def jit_inline(fn: F, /) -> F: ...
    def jit_loop(fn: F, /) -> F: ...
else:
    jit = partial(njit, cache=True, error_model="numpy")
    jit_inline = partial(njit, cache=True, inline="always", error_model="numpy")
    # the solvers' inner loops: compiled without numba's runtime, so no reference counting at
    # all (every array a loop reads, its scratch included, is allocated by the caller)
    jit_loop = partial(jit, _nrt=False)


def py_func(fn: F) -> F:
    """The Python source of a compiled function (``fn`` itself if it is not one): runs in the
    interpreter, without compiling (for one-off evaluations outside the solvers)."""
    return cast(F, getattr(fn, "py_func", fn))
