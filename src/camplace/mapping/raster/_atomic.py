"""An atomic counter and the threads that share it, so that the raster kernels can hand
out work dynamically.

numba's ``prange`` splits its iterations among the threads before they start (with the
OpenMP and workqueue layers, whatever ``numba.set_parallel_chunksize`` says), so on a
shared machine a thread that the system puts aside for a while holds up the whole loop.
The raster kernels instead run a number of workers, each with its own buffers, and every
worker claims the next chunk of work from a shared counter until none is left: a worker
that runs slowly simply claims fewer chunks.

:func:`fetch_add` is that counter's one operation, an LLVM ``atomicrmw add``.
:func:`run_workers` runs the workers: each is one call of a serial, ``nogil`` kernel on a
thread of its own.  A ``prange`` over the workers did the same, but numba outlines and
compiles a ``prange`` body (and everything it calls, again) as a parallel function of its
own, which was about a third of a cold start (``benchmarks/bench_cold.py``); plain threads
need no compile.  With ``NUMBA_DISABLE_JIT=1`` the kernels run as plain Python:
:func:`fetch_add` is then an ordinary read and add and :func:`run_workers` runs the
workers one after the other on the calling thread (the first claims all the work).
"""

from __future__ import annotations

import threading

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
        ordering is enough: the work itself is published when the workers' threads are
        joined."""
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


def run_workers(n_workers: int, work) -> list:
    """``[work(0), ..., work(n_workers - 1)]``, the calls made at once on
    ``min(n_workers, numba.get_num_threads())`` threads (the calling thread one of them;
    thread j runs workers j, j + threads, ... in turn); ``work`` calls a ``nogil`` kernel,
    so the threads run in parallel.  The first exception raised by a worker is raised
    here, after every thread has ended."""
    n_threads = min(n_workers, numba.get_num_threads())
    if n_threads <= 1 or numba.config.DISABLE_JIT:
        return [work(k) for k in range(n_workers)]
    results: list = [None] * n_workers
    errors: list = []

    def run(j: int) -> None:
        try:
            for k in range(j, n_workers, n_threads):
                results[k] = work(k)
        except BaseException as exc:  # raised again by the caller's thread
            errors.append(exc)

    threads = [threading.Thread(target=run, args=(j,), name=f"camplace-worker-{j}", daemon=True) for j in range(1, n_threads)]
    for t in threads:
        t.start()
    run(0)
    for t in threads:
        t.join()
    if errors:
        raise errors[0]
    return results
