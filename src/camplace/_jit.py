"""The one place where the numba flags of camplace's kernels are set.

Every kernel (:mod:`camplace.raster._kernel`, :mod:`camplace.visibility._kernel`, and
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

_FLAGS = dict(cache=True, nogil=True, fastmath=False, error_model="numpy")

#: Serial kernels and the helpers they call.
ngjit = numba.njit(**_FLAGS)

#: Small helpers that take arrays: inlined in numba's IR, so that calling them costs no
#: reference counting (an array argument of an ordinary call is increfed and decrefed).
ngjit_inline = numba.njit(inline="always", **_FLAGS)

#: Kernels that use ``numba.prange``; each thread must own what it writes.
ngjit_parallel = numba.njit(parallel=True, **_FLAGS)
