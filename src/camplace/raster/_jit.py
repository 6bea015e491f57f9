"""The one place where the numba flags of camplace's kernels are set.

``cache=True``: compiled kernels are written next to the sources and loaded on the next
run, so only the very first call of a fresh install pays the compile.
``fastmath=False``: the kernels decide cell membership with the same float operations, in
the same order, as the NumPy twins in the tests; reassociation or FMA contraction would
break that bit-for-bit agreement.
``error_model="numpy"``: a float division by zero gives inf/nan instead of raising, so the
kernels can guard degenerate geometry with ordinary comparisons and carry no exception
checks in their inner loops.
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
