"""Many trials at once: serial, processes, threads, and a Dask cluster of 1 and 2 workers.

    python benchmarks/bench_scale.py [--trials 4] [--minutes 0.25] [--runs 3] [--layers merges]

Makes ``--trials`` treadmill trials of ``--minutes`` at 200 Hz with 60 markers
(``benchmarks/long_trial.py``, different seeds), maps them on a default lab at 1 cm
cells with

- ``jobs=1`` (the baseline, one trial after the other, numba's threads inside each),
- ``jobs=2`` (two spawned processes, one numba thread each),
- two threads (``camplace.parallel._in_threads``, one numba thread each),
- a ``distributed.LocalCluster`` of 1 and then 2 worker processes (one thread each;
  the cluster's start is not timed, a lab's cluster is already running),

and prints the median wall time of ``--runs`` runs of each, its ratio to the baseline of
the same run, and whether the composite equals the baseline's cell for cell.  On a shared
machine the load average (printed at the start and the end) moves every figure.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from long_trial import _trial, walker  # noqa: E402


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


def timed(fn, runs: int):
    times, result = [], None
    for _ in range(runs):
        t = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times), result


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=4)
    parser.add_argument("--minutes", type=float, default=0.25)
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--layers", default="merges")
    parser.add_argument("--no-dask", action="store_true")
    args = parser.parse_args()

    import camplace.parallel as parallel
    from camplace.pipeline import default_lab, occlusion_map

    trials = make_trials(args.trials, args.minutes)
    lab = default_lab(trials)
    layers = tuple(args.layers.split(","))
    cones = sum(t.n_frames * t.n_markers * (t.n_markers - 1) for t in trials)
    print(f"load average {os.getloadavg()[0]:.2f}; {len(trials)} trials x {trials[0].n_frames} frames x 60 markers, "
          f"about {cones / 1e6:.0f} M cones, layers {','.join(layers)}, {parallel.cores()} cores")

    def run(**kw):
        return occlusion_map(trials, lab, layers=layers, **kw)

    occlusion_map(trials[:1], lab, layers=layers)  # kernels loaded before any timing
    base_t, base = timed(lambda: run(jobs=1), args.runs)
    rows = [("jobs=1 (baseline)", base_t, True)]
    t, omap = timed(lambda: run(jobs=2), args.runs)
    rows.append(("jobs=2 processes", t, same(omap, base)))

    def threads():
        tracker = parallel._Progress(None, 0)
        return list(parallel._in_threads(trials, lab, layers, [None] * len(trials), 2, tracker))

    t, res = timed(threads, args.runs)
    want = list(parallel._here(trials, lab, layers, [None] * len(trials), parallel._Progress(None, 0)))
    ok = all(np.array_equal(x, y) for a, b in zip(res, want) for k in layers for x, y in zip(a.counts[k], b.counts[k]))
    rows.append(("2 threads", t, ok))
    if not args.no_dask:
        import distributed

        for n in (1, 2):
            with distributed.LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0") as c:
                with distributed.Client(c) as client:
                    occlusion_map(trials[:n], lab, layers=layers, scheduler=client)  # the workers load the kernels
                    t, omap = timed(lambda: run(scheduler=client), args.runs)
            rows.append((f"dask, {n} worker{'s' * (n > 1)}", t, same(omap, base)))
    for name, t, ok in rows:
        print(f"  {name:<20} {t:7.1f} s  x{base_t / t:4.2f} of the baseline's speed  composite {'identical' if ok else 'DIFFERENT'}")
    print(f"load average at the end {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
