"""How the kernels are compiled.

Every kernel is compiled by numba with ``cache=True`` and ``error_model="numpy"`` (see the package
docstring). Functions that only read and write arrays they are given, and create none, are compiled
with ``no_alloc``: without numba's runtime (NRT). A function compiled with the runtime increments
and decrements the reference count of every array argument on every call, and its refcount pruning
cannot remove the pairs split across branches (numba issue #2350); for the small helpers the rhs
calls a dozen times per evaluation that was about half of the flight's time. Numba refuses to
compile a ``no_alloc`` function that allocates or receives a new array, so the choice cannot leak.

``inlined`` compiles a function into every kernel that calls it (numba's ``inline="always"``, at its
IR level), for a function given a compiled function as an argument (a stepper given its right-hand
side): a caller naming the function (``dp_step(flight_rhs, ...)``) then calls it directly. Passed as a
value into a separately compiled function, a compiled function is an object address, which numba
cannot cache. The flight loop's phases are inlined too: those that reach numba's runtime (the elastic
riser's events) would count the references of every array they take, each step, and the step phase
``_advance``, which no longer does, measured slower as a runtime-free kernel of its own (docs/solver.md).
"""

from numba import njit


def no_alloc(fn):
    """Compile ``fn`` like every kernel, without numba's runtime: it must create no array."""
    return njit(cache=True, error_model="numpy", _nrt=False)(fn)


def inlined(fn):
    """Compile ``fn`` into every kernel that calls it, rather than as a function of its own."""
    return njit(cache=True, error_model="numpy", inline="always")(fn)
