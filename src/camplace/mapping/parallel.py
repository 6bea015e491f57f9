"""Map many trials at once: on this machine's cores, or on a Dask cluster.

:func:`map_trials` runs :func:`camplace.mapping.counts.trial_counts` for every trial and gives
the results back **in the order of the trials**, whoever made them, so that
:func:`camplace.mapping.occlusion.occlusion_map` adds them up in the same order as a serial run:
the counts are integers (any order gives the same sums) and the weighted occlusion is a
float sum done in one order, so the composite is the same cell for cell.

- ``jobs=1``: here, one trial after the other (the kernels use numba's threads).
- ``jobs=N``: N worker processes (``spawn``: they import camplace afresh and load the
  compiled kernels from numba's cache), each with ``cores // N`` numba threads, so the
  machine's cores are not oversubscribed.  Processes rather than threads, although
  threads start faster (``benchmarks/bench_scale.py``: on the shared 2-core machine,
  load 9-14, 4 trials of 2 M cones took 45 s serially, 65 s on two threads and 88 s in
  two processes; neither beat the serial run, whose kernels already use both cores):
  a process keeps its warnings and numba state to itself, and numba's workqueue layer,
  the fallback without OpenMP or TBB, must not be entered by two threads at once.  A
  process pays off on long work (``MIN_CONES_PER_PROCESS``) and many cores.
- ``scheduler=ADDRESS`` (or a ``distributed.Client``): the trials go to an existing Dask
  cluster, one task per trial; the cluster's workers need camplace installed.

At most ``2 x workers`` trials are in flight, so the per-trial counts held while waiting
for an earlier trial stay bounded whatever the number of trials.  Warnings raised in a
worker (samples outside the room, ...) are sent back and raised again here, in trial
order.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable, Iterator, Sequence

from camplace.config import schema
from camplace.config.validate import SCHEDULER_EXPECTED, check_scheduler
from camplace.errors import ConfigError
from camplace.mapping.counts import trial_counts

#: The pip extra that brings Dask in.
DASK_EXTRA = 'pip install "camplace[dask]"'

#: Seconds a Dask scheduler has to take the connection and answer, unless told otherwise
#: (the lab's ``scheduler_timeout``, ``--scheduler-timeout``).
CONNECT_TIMEOUT = schema.default("scheduler_timeout")

#: With ``jobs=None``, a worker process is started for about every this many cones of
#: the merges layer (about 10 s of one core's work; a process takes 2-5 s to start and
#: load the kernels).
MIN_CONES_PER_PROCESS = 20_000_000

# How often [s] a wait for the next trial looks at the workers' progress.
_POLL = 0.1


def cores() -> int:
    """The cores this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not on Linux
        return max(1, os.cpu_count() or 1)


def resolve_jobs(jobs, flag: str = "--jobs") -> int:
    """``jobs`` as a number of worker processes: None = every core; a whole number >= 1."""
    if jobs is None:
        return cores()
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ConfigError(f"{flag}: {jobs!r} is not allowed; expected a whole number of jobs >= 1 (default: every core, {cores()})")
    return int(jobs)


def map_trials(
    trials: Sequence,
    lab,
    layers: Sequence[str],
    segments: Sequence | None = None,
    *,
    jobs: int | None = 1,
    scheduler=None,
    scheduler_timeout: float | None = None,
    progress: Callable[[int, int, str], None] | None = None,
) -> Iterator:
    """Per-trial counts (:class:`camplace.mapping.counts.TrialCounts`), in the order of
    ``trials``.

    Parameters
    ----------
    trials : sequence of Trial
    lab : Lab
    layers : sequence of str
    segments : sequence of Segments, optional
        Each trial's body segments (None: from ``lab.body``).
    jobs : int or None
        Worker processes; None: about one per :data:`MIN_CONES_PER_PROCESS` cones of
        work, up to every core; 1 maps here, one trial after the other.
    scheduler : str or distributed.Client, optional
        A Dask scheduler's address or a client; overrides ``jobs``.
    scheduler_timeout : float, optional
        Seconds the scheduler has to take the connection and answer [s] (None:
        :data:`CONNECT_TIMEOUT`).
    progress : callable(done, total, what), optional
        Frames done of all trials' frames times the layers.
    """
    trials = list(trials)
    segs = list(segments) if segments is not None else [None] * len(trials)
    total = sum(t.n_frames for t in trials) * len(layers)
    tracker = _Progress(progress, total)
    if scheduler is not None:
        return _on_dask(trials, lab, layers, segs, scheduler, scheduler_timeout, tracker)
    n = min(resolve_jobs(jobs), len(trials))
    if jobs is None:
        work = sum(t.n_frames * t.n_markers * (t.n_markers - 1) for t in trials)
        n = min(n, max(1, work // MIN_CONES_PER_PROCESS))
    if n <= 1:
        return _here(trials, lab, layers, segs, tracker)
    return _in_processes(trials, lab, layers, segs, n, tracker)


class _Progress:
    """Adds up the frames done and calls the user's ``progress``."""

    def __init__(self, progress, total: int):
        self.progress, self.total, self.done = progress, total, 0

    def __call__(self, frames: int, what: str) -> None:
        self.done += frames
        if self.progress is not None:
            self.progress(self.done, self.total, what)


def _here(trials, lab, layers, segs, tracker) -> Iterator:
    for trial, sg in zip(trials, segs):
        yield trial_counts(trial, lab, layers, sg, tracker)


# ----------------------------------------------------------------------------- workers


def _read_only(*objects) -> None:
    """Make the arrays of ``objects`` read-only again, as the frozen model types hold them
    where they were made: unpickled arrays come back writable (or, from Dask's
    out-of-band buffers, either), and numba compiles, and caches, a kernel once per
    such flag, so a worker would otherwise compile what the parent's cache holds."""
    import numpy as np

    for obj in objects:
        for value in vars(obj).values() if obj is not None else ():
            if isinstance(value, np.ndarray):
                value.setflags(write=False)


def _run(trial, lab, layers, segments, report=None, capture: bool = True):
    """One trial's counts and the warnings it raised (as (message, category) pairs)."""
    _read_only(trial, segments)

    if not capture:
        return trial_counts(trial, lab, layers, segments, report), ()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = trial_counts(trial, lab, layers, segments, report)
    return result, tuple((str(w.message), w.category) for w in caught)


def _rewarn(caught) -> None:
    for message, category in caught:
        warnings.warn(message, category, stacklevel=4)


_QUEUE = None


def _init_process(queue, threads: int) -> None:
    """A worker process: where to send progress, and its share of the cores."""
    global _QUEUE
    _QUEUE = queue
    import numba

    numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))


def _report(frames: int, what: str) -> None:
    _QUEUE.put((frames, what))


def _run_in_process(trial, lab, layers, segments):
    return _run(trial, lab, layers, segments, _report)


def _cold(layers) -> bool:
    from camplace._jit import is_cold

    modules = ["camplace.mapping.raster._kernel"] if {"merges", "facing"} & set(layers) else []
    if set(layers) & {"body", "obstacles"}:
        modules.append("camplace.mapping.raster._shadow_kernel")
    return any(is_cold(m) for m in modules)


def _in_processes(trials, lab, layers, segs, n: int, tracker) -> Iterator:
    import multiprocessing
    import queue as queues
    from concurrent.futures import ProcessPoolExecutor
    from concurrent.futures import TimeoutError as Timeout

    if _cold(layers):
        # a fresh install: compile here once, on the first trial, and let the workers
        # load the kernels from the cache instead of each compiling them
        yield from _here(trials[:1], lab, layers, segs[:1], tracker)
        trials, segs = trials[1:], segs[1:]
        n = min(n, len(trials))
        if not trials:
            return
    ctx = multiprocessing.get_context("spawn")
    queue = ctx.Queue()

    def drain():
        while True:
            try:
                frames, what = queue.get_nowait()
            except queues.Empty:
                return
            tracker(frames, what)

    pool = ProcessPoolExecutor(n, mp_context=ctx, initializer=_init_process, initargs=(queue, cores() // n))
    try:
        futures = {}
        submitted = 0
        for i in range(len(trials)):
            while submitted < len(trials) and submitted - i < 2 * n:
                futures[submitted] = pool.submit(_run_in_process, trials[submitted], lab, layers, segs[submitted])
                submitted += 1
            future = futures.pop(i)
            while True:
                drain()
                try:
                    result, caught = future.result(timeout=_POLL)
                    break
                except Timeout:
                    continue
            drain()
            _rewarn(caught)
            yield result
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
        queue.close()


# ----------------------------------------------------------------------------- Dask


def _run_on_dask(trial, lab, layers, segments, origin: int):
    # Warnings are caught only in a worker process of its own: in the submitting
    # process (an in-process cluster) they reach the user directly, and catching them
    # there would swap the warnings filters under the user's other threads.
    return _run(trial, lab, layers, segments, capture=os.getpid() != origin)


def dask_client(scheduler, timeout: float | None = None):
    """A ``distributed.Client`` for ``scheduler`` (an address, a client or a cluster),
    and whether we made it (then we close it).

    An address is checked in three steps, each ending in a one-line :class:`ConfigError`
    that names it: its form (:func:`camplace.config.validate.check_scheduler`), then one
    connection and Dask's handshake, all within ``timeout`` seconds (None:
    :data:`CONNECT_TIMEOUT`; :func:`check_scheduler_answers`), then the client itself.
    Dask retries a refused connection until its timeout and waits for the handshake
    without one (a server that takes the connection and never answers would hang the
    command); the check answers at once for a refused port and within ``timeout`` for a
    silent one.
    """
    distributed = _distributed()
    if isinstance(scheduler, distributed.Client):
        return scheduler, False
    if hasattr(scheduler, "scheduler_address"):  # a cluster object (LocalCluster, ...)
        return distributed.Client(scheduler, set_as_default=False), True
    address = check_scheduler(scheduler, "--scheduler")
    timeout = CONNECT_TIMEOUT if timeout is None else float(timeout)
    if not address.startswith("inproc://"):  # a cluster in this process answers as it can
        check_scheduler_answers(address, timeout)
    error = None
    try:
        client = distributed.Client(address, timeout=timeout, set_as_default=False)
    except Exception as exc:  # noqa: BLE001 - the handshake passed: whatever fails now is named in one line
        error = _unreachable(address, _first_line(exc))
    if error is not None:
        # raised here, not in the except clause: the half-made client, held by the
        # traceback, is closed now, while its event loop runs (not at exit, where closing
        # it would time out and print a traceback)
        raise error
    return client, True


def _distributed():
    try:
        import distributed
    except ImportError:
        raise ConfigError(
            f"--scheduler: mapping on a Dask cluster needs Dask's distributed scheduler; install it with {DASK_EXTRA}"
        ) from None
    return distributed


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0][:200] if text else type(exc).__name__


def _unreachable(address: str, detail: str) -> ConfigError:
    return ConfigError(
        f"--scheduler: cannot reach a Dask scheduler at {address} ({detail}); expected the address of a "
        "running scheduler, e.g. tcp://10.0.0.5:8786 (start one with 'dask scheduler')"
    )


def check_scheduler_answers(address: str, timeout: float | None = None) -> None:
    """Raise a one-line :class:`ConfigError` unless a Dask scheduler at ``address`` (its
    form already checked) takes one connection and answers Dask's handshake within
    ``timeout`` seconds (None: :data:`CONNECT_TIMEOUT`).  Runs on an event loop of its
    own, in a thread of its own, so it works under a running loop too (a notebook)."""
    import threading

    distributed = _distributed()
    timeout = CONNECT_TIMEOUT if timeout is None else float(timeout)
    scheme = address.partition("://")[0] if "://" in address else "tcp"
    args = distributed.Security().get_connection_args("client")
    if scheme in ("tls", "wss") and args.get("ssl_context") is None:
        raise ConfigError(
            f"--scheduler: {address} needs Dask's TLS settings (distributed.comm.tls.ca-file, .client.cert and "
            f".client.key in Dask's configuration); expected them set, or {SCHEDULER_EXPECTED}"
        )
    outcome: list = []
    thread = threading.Thread(target=lambda: outcome.append(_handshake(address, timeout, args)), daemon=True)
    thread.start()
    thread.join(timeout + 5.0)  # the attempt is bounded by ``timeout`` itself; this is a margin
    error = outcome[0] if outcome else _unreachable(address, f"no answer within {timeout:g} s")
    if error is not None:
        raise error


def _handshake(address: str, timeout: float, args: dict) -> ConfigError | None:
    """One connection to ``address`` and Dask's handshake within ``timeout`` seconds;
    what went wrong, as the error to raise (None: nothing)."""
    import asyncio

    from distributed.comm import registry
    from distributed.comm.addressing import parse_address
    from distributed.comm.core import CommClosedError

    async def attempt() -> None:
        scheme, loc = parse_address(address)
        connector = registry.get_backend(scheme).get_connector()
        comm = await connector.connect(loc, deserialize=False, **args)  # once: a refused port is an answer
        try:
            await comm.write(comm.handshake_info())
            reply = await comm.read()
        finally:
            comm.abort()
        if not isinstance(reply, dict):
            raise ValueError(f"a {type(reply).__name__} for a handshake")

    loop = asyncio.new_event_loop()
    try:
        loop.run_until_complete(asyncio.wait_for(attempt(), timeout))
        return None
    except asyncio.TimeoutError:
        return _unreachable(address, f"no answer within {timeout:g} s; a busy scheduler may need a longer --scheduler-timeout")
    except OSError as exc:
        if "refused" in str(exc).lower() or isinstance(exc, ConnectionRefusedError):
            return _unreachable(address, "connection refused")
        if isinstance(exc, CommClosedError):
            return _unreachable(address, "it closed the connection without answering")
        return _unreachable(address, exc.strerror if getattr(exc, "strerror", None) else _first_line(exc))
    except Exception:  # noqa: BLE001 - bytes that are not Dask's handshake: any decoding error
        return ConfigError(
            f"--scheduler: {address} answered, but not as a Dask scheduler does; expected the address of a running "
            "scheduler, e.g. tcp://10.0.0.5:8786 (start one with 'dask scheduler')"
        )
    finally:
        loop.close()


def _on_dask(trials, lab, layers, segs, scheduler, timeout, tracker) -> Iterator:
    client, own = dask_client(scheduler, timeout)
    try:
        workers = max(1, sum(client.nthreads().values()))
        origin = os.getpid()
        try:
            [lab_future] = client.scatter([lab], broadcast=True, timeout=CONNECT_TIMEOUT if timeout is None else timeout)
        except OSError as exc:  # TimeoutError("No valid workers found") among them
            where = getattr(client.scheduler, "address", "the scheduler")
            raise ConfigError(
                f"--scheduler: the Dask scheduler at {where} gives no worker to map on ({_first_line(exc)}); "
                f"expected workers started with 'dask worker {where}'"
            ) from None
        futures = {}
        submitted = 0
        for i in range(len(trials)):
            while submitted < len(trials) and submitted - i < 2 * workers:
                futures[submitted] = client.submit(
                    _run_on_dask,
                    trials[submitted],
                    lab_future,
                    tuple(layers),
                    segs[submitted],
                    origin,
                    pure=False,
                    key=f"camplace-trial-{submitted}-{os.urandom(4).hex()}",
                )
                submitted += 1
            future = futures.pop(i)
            result, caught = future.result()
            tracker(trials[i].n_frames * len(layers), trials[i].name)
            _rewarn(caught)
            yield result
    finally:
        if own:
            client.close()
