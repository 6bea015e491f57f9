"""Many trials at once: serial, processes, threads, and a Dask cluster of 1 and 2 workers.

    python benchmarks/bench_scale.py [--trials 4] [--minutes 0.25] [--runs 3] [--layers merges]

Makes ``--trials`` treadmill trials of ``--minutes`` at 200 Hz with 60 markers
(``benchmarks/long_trial.py``, different seeds), maps them on a default lab at 1 cm
cells with

- ``jobs=1`` (the baseline, one trial after the other, numba's threads inside each),
- ``jobs=2`` (two spawned processes, one numba thread each),
- two threads (:func:`in_threads` below, one numba thread each),
- a ``distributed.LocalCluster`` of 1 and then 2 worker processes (one thread each;
  the cluster's start is not timed, a lab's cluster is already running),

and prints the median wall time of ``--runs`` rounds (each way once per round, in
turn, so a change of load falls on all of them), its ratio to the baseline of the same
run, and whether the composite equals the baseline's cell for cell.  On a shared machine
the load average (printed at the start, after each round and at the end) moves every
figure.
"""

from __future__ import annotations

import contextlib
import os
import sys
import time

import harness
import numpy as np
from harness import median
from long_trial import _trial, walker


def in_threads(trials, lab, layers, n: int = 2) -> list:
    """Each trial's counts (:func:`camplace.mapping.counts.trial_counts`) on ``n`` threads
    instead of processes, each thread running the kernels on ``cores // n`` numba
    threads.  Needs a thread-safe numba threading layer (OpenMP or TBB)."""
    from concurrent.futures import ThreadPoolExecutor

    import numba

    from camplace.mapping.counts import trial_counts
    from camplace.mapping.parallel import cores

    def run(trial):
        numba.set_num_threads(max(1, cores() // n))  # numba's setting is per thread
        return trial_counts(trial, lab, layers)

    with ThreadPoolExecutor(n) as pool:
        return list(pool.map(run, trials))


def make_trials(n: int, minutes: float):
    from camplace.model import Trial

    mt = walker(200.0, 60)
    out = []
    for k in range(n):
        labels, points = mt.build(_trial(mt, minutes, 200.0, seed=100 + k))
        m = len(mt.MARKERS)
        pos = points[:, :m] / 1000.0
        pos[:, :, 1] += 0.3 * k  # each walks on its own line
        out.append(Trial(name=f"t{k}", labels=labels[:m], positions=pos, rate=200.0, frames=np.arange(len(pos)), radius=0.007))
    return out


def same(a, b) -> bool:
    return all(
        np.array_equal(a.surfaces[s].layers[k], b.surfaces[s].layers[k])
        and np.array_equal(a.surfaces[s].layer_occlusion[k], b.surfaces[s].layer_occlusion[k])
        for s in a.surfaces
        for k in a.layers
    )


def main() -> int:
    parser = harness.parser(__doc__.splitlines()[0], runs=3, runs_help="rounds (every way once each; the median is reported)")
    parser.add_argument("--trials", type=int, default=4)
    parser.add_argument("--minutes", type=float, default=0.25)
    parser.add_argument("--layers", default="merges")
    parser.add_argument("--no-dask", action="store_true")
    args = harness.parse(parser)

    import camplace.mapping.parallel as parallel
    from camplace.mapping.counts import trial_counts
    from camplace.mapping.occlusion import occlusion_map
    from camplace.mapping.room import default_lab

    trials = make_trials(args.trials, args.minutes)
    lab = default_lab(trials)
    layers = tuple(args.layers.split(","))
    cones = sum(t.n_frames * t.n_markers * (t.n_markers - 1) for t in trials)
    print(
        f"load average {os.getloadavg()[0]:.2f}; {len(trials)} trials x {trials[0].n_frames} frames x 60 markers, "
        f"about {cones / 1e6:.0f} M cones, layers {','.join(layers)}, {parallel.cores()} cores"
    )

    def run(**kw):
        return occlusion_map(trials, lab, layers=layers, **kw)

    occlusion_map(trials[:1], lab, layers=layers)  # kernels loaded before any timing

    def threads():
        return in_threads(trials, lab, layers, 2)

    want = [trial_counts(t, lab, layers) for t in trials]
    base = run(jobs=1)
    checks = {
        "jobs=1 (baseline)": lambda r: True,
        "jobs=2 processes": lambda r: same(r, base),
        "2 threads": lambda r: all(np.array_equal(x, y) for a, b in zip(r, want) for k in layers for x, y in zip(a.counts[k], b.counts[k])),
    }
    how = {"jobs=1 (baseline)": lambda: run(jobs=1), "jobs=2 processes": lambda: run(jobs=2), "2 threads": threads}
    with contextlib.ExitStack() as stack:
        if not args.no_dask:
            import distributed

            for n in (1, 2):
                c = stack.enter_context(distributed.LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0"))
                client = stack.enter_context(distributed.Client(c, set_as_default=False))
                occlusion_map(trials[:n], lab, layers=layers, scheduler=client)  # the workers load the kernels
                name = f"dask, {n} worker{'s' * (n > 1)}"
                how[name] = (lambda cl: lambda: run(scheduler=cl))(client)
                checks[name] = lambda r: same(r, base)
        times: dict[str, list] = {name: [] for name in how}
        ok = dict.fromkeys(how, True)
        loads = []
        for _ in range(args.runs):  # every way once per round, so a change of load falls on all of them
            for name, fn in how.items():
                t = time.perf_counter()
                r = fn()
                times[name].append(time.perf_counter() - t)
                ok[name] &= checks[name](r)
            loads.append(os.getloadavg()[0])
    print(f"  load average after each round: {', '.join(f'{x:.1f}' for x in loads)}")
    base_t = median(times["jobs=1 (baseline)"])
    for name, ts in times.items():
        t = median(ts)
        print(
            f"  {name:<20} {t:7.1f} s (median of {len(ts)}: {', '.join(f'{x:.1f}' for x in ts)})  "
            f"x{base_t / t:4.2f} of the baseline's speed  composite {'identical' if ok[name] else 'DIFFERENT'}"
        )
        harness.emit(name, median_s=t, times_s=ts, speed_of_baseline=harness.ratio(base_t, t), identical=ok[name])
    print(f"load average at the end {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
