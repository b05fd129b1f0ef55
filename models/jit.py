"""Compile options of every numba function in lapcal, in one place.

``error_model="numpy"``: a float division by zero gives inf/NaN instead of raising, which drops a
zero check from every division in the hot loops (the accel kernel runs ~35 % faster); the physics
guards its divisions itself and the solvers check their results (a car that never finishes, a
pack that cannot deliver, a lap that cannot be held raise with a message).
``cache=True``: compiled code is kept on disk (see ``models/__init__.py`` for the cache folder).
``jit_inline`` functions are inlined into their callers at numba IR level: the parameter tuple is
then never passed through a call.
"""

from functools import partial

from numba import njit

jit = partial(njit, cache=True, error_model="numpy")
jit_inline = partial(njit, cache=True, inline="always", error_model="numpy")
