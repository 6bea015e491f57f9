"""Benchmark and study: the failure of one camera, ordinary coverage against ``--robust``.

    python benchmarks/bench_failure.py [--time-limit 60] [--fov 60] [--runs 1] [--cameras 6 8]

Workload (as ``bench_coverage.py target``): ``Gait - CGM2 1.c3d`` in the lab of
``configs/gait-lab.yaml`` (four walls, candidates every 0.1 m in the 1.8-2.9 m band, the
body template and the lab's obstacles, every frame), the lab's kept cameras left out so
that all K cameras are placed, every camera aimed at the target with a 60° circular
field of view (``--fov 0``: none).  The visibility of every candidate is computed once
(timed); then, for K = 6 (45° minimum azimuth separation) and K = 8 (40°), the ordinary
coverage placement (:func:`camplace.optimise.coverage.place_coverage`) and the robust
one (:func:`camplace.optimise.robust.place_robust`), each with the time limit.
Reported per layout: the worst single camera failure (marker-frames below 2 cameras
after it), the ordinary coverage (below 2 with every camera working), the robust
programme's bound and gap, status and solve time (median of ``--runs``; the ratio robust
/ ordinary in the same run); and the load average, since the machine is shared.
"""

from __future__ import annotations

import os
import time
from dataclasses import replace

import harness
import numpy as np
from harness import median

LAB = harness.CONFIGS / "gait-lab.yaml"


def main(argv=None) -> int:
    from camplace.commands.preview import blank_map
    from camplace.io.c3d import load_trial
    from camplace.io.lab import load_lab
    from camplace.optimise import coverage as cv
    from camplace.optimise import robust as rb
    from camplace.optimise import search as sr
    from camplace.optimise.candidates import build_candidates

    p = harness.parser(__doc__.splitlines()[0], runs=1, runs_help="solves per layout (the median time is reported)")
    p.add_argument("--time-limit", type=float, default=60.0)
    p.add_argument("--fov", type=float, default=60.0)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--cameras", type=int, nargs="*", default=[6, 8], help="K values (6: 45°, else 40° minimum separation)")
    args = harness.parse(p, argv)
    path = harness.real_trial(harness.GAIT_CGM2)
    lab = load_lab(str(LAB))
    lab = replace(lab, cameras=tuple(replace(c, kept=False) for c in lab.cameras))
    trial = load_trial(str(path), lab)
    coarse, omap = blank_map(lab)
    cands = build_candidates(omap, coarse)
    fov = None if not args.fov else float(args.fov)
    print(f"load average at the start: {harness.load_average()}")
    t0 = time.perf_counter()
    seen = cv.seen_set(cands.position, [trial], lab, target=cands.target, fov_deg=fov)
    print(
        f"{cands.n} candidates, {seen.seen.shape[0]} marker-frames ({trial.n_frames} frames), field of view "
        f"{fov or 'unlimited'}; visibility of every candidate {time.perf_counter() - t0:.1f} s",
        flush=True,
    )
    print(
        "| K | min sep [°] | objective | worst single failure (below 2) | worst camera's loss | ordinary coverage (below 2) "
        "| robust bound | robust gap | status | solve time [s] | load |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    zero = np.zeros(len(seen.weight), dtype=int)
    for k in args.cameras:
        sep = 45.0 if k <= 6 else 40.0
        rows = sr.merge_rows(seen.seen, seen.weight, zero, k, 2)
        frows = rb.failure_rows(seen.seen, None, seen.weight, k, 2)
        times = {"coverage": [], "robust": []}
        for run in range(args.runs):
            t1 = time.perf_counter()
            ordinary = cv.place_coverage(
                cands, rows, k, min_separation_deg=sep, transitions=seen.transitions, time_limit=args.time_limit, seed=args.seed + run
            )
            times["coverage"].append(time.perf_counter() - t1)
            t1 = time.perf_counter()
            robust = rb.place_robust(
                cands,
                seen.seen,
                seen.weight,
                k,
                rows=rows,
                min_separation_deg=sep,
                transitions=seen.transitions,
                time_limit=args.time_limit,
                seed=args.seed + run,
            )
            times["robust"].append(time.perf_counter() - t1)
        load = os.getloadavg()[0]
        for name, res in (("coverage", ordinary), ("coverage --robust", robust)):
            w, u, per = rb.worst_failure(frows, res.chosen)
            bound = getattr(res, "worst_bound", np.nan)
            gap = getattr(res, "worst_gap", np.nan)
            t = median(times["robust" if "robust" in name else "coverage"])
            print(
                f"| {k} | {sep:g} | {name} | {w:g} | +{w - u:g} | {sr.tier1(rows, res.chosen):g} | {bound:.4g} | {gap:.4g} | "
                f"{res.status} | {t:.1f} | {load:.1f} |",
                flush=True,
            )
            harness.emit(
                f"K={k} {name}",
                min_separation_deg=sep,
                worst_failure=w,
                worst_camera_loss=w - u,
                ordinary_coverage=sr.tier1(rows, res.chosen),
                robust_bound=bound,
                robust_gap=gap,
                status=res.status,
                solve_median_s=t,
                load=load,
            )
        r = harness.ratio(median(times["robust"]), median(times["coverage"]))
        print(f"robust / ordinary solve time at K = {k}: {r:.2f}", flush=True)
        harness.emit(f"K={k} robust / ordinary solve time", ratio=r)
    print(f"load average at the end: {harness.load_average()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
