"""The one place where the numba flags of camplace's kernels are set.

Every kernel (:mod:`camplace.mapping.raster._kernel`, :mod:`camplace.visibility._kernel`, and
those of later stages) is decorated with one of the three decorators below; no other
module calls ``numba.njit`` or ``numba.jit`` (``tests/test_kernels.py`` checks that).

``cache=True``: compiled kernels are written next to the sources and loaded on the next
run, so only the very first call of a fresh install pays the compile.  numba treats a
kernel's module globals as compile-time constants and does not notice when they change,
so values a kernel takes from *another* module (the visibility state flags) are passed
to it as arguments instead.
``fastmath=False``: the kernels decide cell membership with the same float operations, in
the same order, as the NumPy twins in the tests; reassociation or FMA contraction would
break that bit-for-bit agreement.
``error_model="numpy"``: a float division by zero gives inf/nan instead of raising, so the
kernels can guard degenerate geometry with ordinary comparisons and carry no exception
checks in their inner loops.

With ``NUMBA_DISABLE_JIT=1`` in the environment the decorators return the Python
functions themselves and ``numba.prange`` is ``range``: the kernels then run as plain
Python, slowly, which is how their lines are measured for coverage (see
``docs/design-notes.md``).
"""

from __future__ import annotations

import numba
from numba.core.cpu_options import ParallelOptions

_FLAGS = dict(cache=True, nogil=True, fastmath=False, error_model="numpy")

#: Serial kernels and the helpers they call.
ngjit = numba.njit(**_FLAGS)

#: Small helpers that take arrays: inlined in numba's IR, so that calling them costs no
#: reference counting (an array argument of an ordinary call is increfed and decrefed).
ngjit_inline = numba.njit(inline="always", **_FLAGS)

#: Kernels that use ``numba.prange``; each thread must own what it writes.  Only the
#: ``prange`` loops are made parallel: numba's other conversions (``np.zeros``, ``.sum()``
#: and array expressions turned into parallel loops of their own) would each be one more
#: parallel region to outline and compile, for work that is small against the loops.
ngjit_parallel = numba.njit(
    parallel=ParallelOptions(
        dict(
            comprehension=False, reduction=False, inplace_binop=False, setitem=False, numpy=False, stencil=False, fusion=False, prange=True
        )
    ),
    **_FLAGS,
)


# ----------------------------------------------------------------------------- cold start


def readonly(*arrays) -> list:
    """Read-only views of ``arrays`` (no copy), for a kernel's input arguments.

    numba compiles a kernel once per combination of its arguments' types, and an array's
    type includes its writeable flag: the same call with a trial's frozen positions and
    with a fresh array (``segments=None``, one camera's broadcast margin, a caller's
    list) would compile, and cache, the kernel again.  Passing every input read-only
    keeps one specialisation per kernel whatever the caller holds.

    The same holds between kernels: a constant argument (``0``, ``True``, a module-level
    int such as ``CAPSULE``, or a variable first set to one) is typed as a literal, and
    numba compiles the callee once for the literal and again for the variable's type at
    the other call sites; a ``prange`` index is ``int64`` where the kernel is typed and
    ``uint64`` in the outlined loop body, two more.  The kernels pass such values as
    ``np.int64(...)`` or ``np.bool_(...)``, which numba types as plain ``int64`` and
    ``bool``.
    """
    out = []
    for a in arrays:
        view = a.view()
        view.flags.writeable = False
        out.append(view)
    return out


#: What a first call compiles, by kernel module, and about how long it takes [s] of one
#: core on the project's 2-core machine (``benchmarks/bench_cold.py``, an empty
#: NUMBA_CACHE_DIR, load average 3: the cones 2 s, the rest of the rasteriser 5 s, the
#: shadow kernel 17 s, the visibility kernels 7.5 s; a loaded machine takes several times
#: longer).
STAGES = {
    "camplace.mapping.raster._cones": ("the rasteriser", 2),  # its cones: part of the rasteriser to the user
    "camplace.mapping.raster._kernel": ("the rasteriser", 5),
    "camplace.mapping.raster._shadow_kernel": ("the body and obstacle shadows", 17),
    "camplace.visibility._kernel": ("the visibility kernels", 8),
}


def dispatchers(module) -> list:
    """The kernels a module's callers call: its public numba functions (the private
    helpers are compiled into them, inlined ones never on their own)."""
    from numba.core.registry import CPUDispatcher

    return [v for k, v in vars(module).items() if isinstance(v, CPUDispatcher) and not k.startswith("_")]


def is_cold(module_name: str) -> bool:
    """True when the kernels of ``module_name`` will be compiled on their first call: none
    compiled in this process and none in numba's cache (a fresh install, a new numba, a
    new NUMBA_CACHE_DIR).  False under ``NUMBA_DISABLE_JIT=1``."""
    import importlib
    import os

    if numba.config.DISABLE_JIT:
        return False
    module = importlib.import_module(module_name)
    for d in dispatchers(module):
        if d.overloads:
            continue
        cache = getattr(d, "_cache", None)
        index = getattr(getattr(cache, "_cache_file", None), "_index_path", None)
        if index is None or not os.path.exists(index):
            return True
    return False


def compile_notice(module_names) -> str | None:
    """What to tell the user before kernels are compiled, or None when they are cached:
    ``compiling the rasteriser, once per install (about 7 s)…``."""
    cold = [name for name in module_names if is_cold(name)]
    if not cold:
        return None
    what = " and ".join(dict.fromkeys(STAGES[n][0] for n in cold))
    seconds = sum(STAGES[n][1] for n in cold)
    return f"compiling {what}, once per install (about {seconds} s)…"
