"""An atomic counter, so that the raster kernels can hand out work dynamically.

numba's ``prange`` splits its iterations among the threads before they start (with the
OpenMP and workqueue layers, whatever ``numba.set_parallel_chunksize`` says), so on a
shared machine a thread that the system puts aside for a while holds up the whole loop.
The kernels instead run one ``prange`` iteration per worker, each with its own buffers,
and every worker claims the next chunk of work from a shared counter until none is left:
a worker that runs slowly simply claims fewer chunks.

:func:`fetch_add` is that counter's one operation, an LLVM ``atomicrmw add``.  With
``NUMBA_DISABLE_JIT=1`` the kernels run as plain Python on one thread and it is an
ordinary read and add.
"""

from __future__ import annotations

import numba

if numba.config.DISABLE_JIT:

    def fetch_add(counter, index, value):
        """Add ``value`` to ``counter[index]`` and return what it held before."""
        old = counter[index]
        counter[index] = old + value
        return old

else:
    from numba.core import cgutils, types
    from numba.extending import intrinsic

    @intrinsic
    def fetch_add(typingctx, counter, index, value):
        """Add ``value`` to ``counter[index]`` (a C-contiguous int64 array) atomically and
        return what it held before.  The counter only hands out indices, so ``monotonic``
        ordering is enough: the work itself is published by the end of the parallel
        region."""
        if not (
            isinstance(counter, types.Array)
            and counter.dtype == types.int64
            and counter.layout == "C"
            and isinstance(index, types.Integer)
            and isinstance(value, types.Integer)
        ):
            return None

        def codegen(context, builder, signature, args):
            arr_t, index_t, value_t = signature.args
            arr = context.make_array(arr_t)(context, builder, args[0])
            i = context.cast(builder, args[1], index_t, types.intp)
            v = context.cast(builder, args[2], value_t, types.int64)
            ptr = cgutils.get_item_pointer(context, builder, arr_t, arr, [i])
            return builder.atomic_rmw("add", ptr, v, "monotonic")

        return types.int64(counter, index, value), codegen
