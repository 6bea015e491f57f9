"""Benchmark: the sports hall's summed-occlusion solve, its time and gap against its limit.

    python benchmarks/bench_hall.py [--map FILE] [--spacings 0.2 0.1] [--ks 12 16]
                                    [--limits 120 300] [--plain] [--runs 1]

Workload: the bundled example trials (``examples/trials/*.c3d``) in the 20 x 12 x 6 m
hall of ``configs/sports-lab.yaml`` with the default layers (merges, body, facing,
obstacles), the lab's kept cameras left out so that all K are placed.  K = 12 and 16 are
above 360 / 35, so the tier rule applies (three tiers: two wall rings and the truss,
35 degrees within a tier, 15 degrees between lines of sight).

Made once and timed: the occlusion map (:func:`camplace.mapping.occlusion.occlusion_map`;
``--map FILE`` reads a ``camplace map`` result, ``occlusion.npz``, or makes it and saves
it there).  Then per case (spacing, K) :func:`camplace.optimise.solve_layout` with the
case's time limit (``--limits``: one per K, 120 s for 12 and 300 s for 16 by default:
"optimal or a proven 1% gap within 120 s, K = 16 within 300 s"), no alternatives.

Reported: candidates, status, gap [%], whether the case meets the target (optimal or a
gap of 1% or less, within its limit), the solve time and its ratio to the limit, and the
load average after the case.  ``--plain``: each case also with the window rows written
out in full (the form before the running sums), the baseline in the same run.
"""

from __future__ import annotations

import time
from dataclasses import replace

import harness
import numpy as np

LAB = harness.CONFIGS / "sports-lab.yaml"
TARGET_GAP = 0.01


def main(argv=None) -> int:
    p = harness.parser(__doc__.splitlines()[0], runs=1, runs_help="solves per case (the median time is reported)")
    p.add_argument("--map", default=None, help="read the occlusion map from this file, or make it and save it there")
    p.add_argument("--spacings", type=float, nargs="*", default=[0.2, 0.1], help="candidate spacings [m]")
    p.add_argument("--ks", type=int, nargs="*", default=[12, 16], help="camera counts")
    p.add_argument("--limits", type=float, nargs="*", default=[120.0, 300.0], help="time limit per K [s], in the order of --ks")
    p.add_argument("--plain", action="store_true", help="also solve each case with the plain window rows (baseline)")
    args = harness.parse(p, argv)
    if len(args.limits) != len(args.ks):
        p.error("--limits: one limit per --ks")

    from pathlib import Path

    from camplace.io.c3d import load_trial
    from camplace.io.lab import load_lab
    from camplace.io.mapfile import load_map, save_map
    from camplace.mapping.occlusion import occlusion_map
    from camplace.optimise import separation as sep
    from camplace.optimise import solve_layout

    lab = replace(load_lab(LAB), cameras=())
    path = Path(args.map) if args.map else None
    if path is not None and path.is_dir():
        path = path / "occlusion.npz"
    if path is not None and path.exists():
        omap = load_map(path)
        print(f"map read from {path} (load {harness.load_average()})")
    else:
        t0 = time.perf_counter()
        trials = [load_trial(t) for t in harness.EXAMPLE_TRIALS]
        omap = occlusion_map(trials, lab)
        print(f"map of {len(trials)} trials made in {time.perf_counter() - t0:.1f} s (load {harness.load_average()})")
        if path is not None:
            save_map(omap, path)
    print(f"layers: {', '.join(omap.layers)}")
    print()
    print("| spacing [m] | K | windows | candidates | status | objective | gap [%] | target met | time [s] | time / limit | load after |")
    print("|---:|---:|---|---:|---|---:|---:|:---:|---:|---:|---|")
    plain_runs = lambda windows, runs=None: False  # noqa: E731 - the rows written out in full
    for spacing in args.spacings:
        for k, limit in zip(args.ks, args.limits):
            forms = [("running sums", sep.use_runs)] + ([("plain", plain_runs)] if args.plain else [])
            for name, rule in forms:
                original = sep.use_runs
                sep.use_runs = rule
                try:
                    times, layout = [], None
                    for _ in range(args.runs):
                        t0 = time.perf_counter()
                        layout = solve_layout(omap, lab, k, spacing=spacing, time_limit=limit)
                        times.append(time.perf_counter() - t0)
                finally:
                    sep.use_runs = original
                s = layout.info
                t = harness.median(times)
                gap = float(s.gap) if np.isfinite(s.gap) else float("nan")
                meets = (s.status == "optimal" or (np.isfinite(gap) and gap <= TARGET_GAP)) and t <= limit + 2.0
                print(
                    f"| {spacing:g} | {k} | {name} | {s.n_candidates:,} | {s.status} | {s.objective:.6g} | {100 * gap:.3f} | "
                    f"{'yes' if meets else '**no**'} | {t:.1f} | {t / limit:.2f} | {harness.load_average()} |",
                    flush=True,
                )
                harness.emit(
                    f"spacing={spacing:g} K={k} {name}",
                    candidates=s.n_candidates,
                    status=s.status,
                    objective=s.objective,
                    gap=gap,
                    meets_target=bool(meets),
                    median_s=t,
                    times_s=times,
                    limit_s=limit,
                    ratio_to_limit=t / limit,
                    load=harness.load_average(),
                )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
