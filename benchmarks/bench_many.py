"""Benchmark: 12, 16 and 20 cameras in the gait lab with a ceiling truss (issue 12, part 3).

    python benchmarks/bench_many.py [--runs 2] [--time-limit 120] [--ks 12 16 20]
                                    [--objectives summed coverage] [--fov DEG] [--map FILE]

Workload: ``Gait - CGM2 1.c3d`` (the CGM2 clinical example, found under
``../shared/data/c3d``) in the lab of ``configs/gait-lab-truss.yaml`` (four walls and the
ceiling as a truss, candidates every 0.2 m, three tiers: two wall rings and the truss;
45 degrees within a tier, 15 degrees between any two lines of sight), every frame, the
body template and the lab's obstacles.  The lab's kept cameras are left out, so that all
K cameras are placed (as in bench_coverage.py and bench_solve.py).  K = 12, 16 and 20 are
all above 360 / 45 = 8, so the tier rule applies to every case.

Made once and timed: the occlusion map of the trial (:func:`camplace.mapping.occlusion.occlusion_map`;
``--map FILE`` reads it from FILE, or makes it and saves it there) and, for the coverage
cases, the visibility of every candidate (:func:`camplace.optimise.coverage.seen_set`,
the CLI's default: no field of view; ``--fov`` for one).

Cases, each ``--runs`` times with ``--time-limit`` seconds (120 by default: the issue's
"optimal or a proven gap of 1% within 2 minutes"), median time reported:

- *summed occlusion* (the paper's objective): :func:`camplace.optimise.solve_layout` on the
  map (candidates, kept cameras, :func:`camplace.optimise.place`; no alternatives).
  Objective in map units (summed occlusion of the K cameras); the bound is the MILP's
  dual bound, ``objective x (1 - relative gap)``.
- *coverage N = 2 and N = 3* (marker-frames seen by fewer than N cameras):
  :func:`camplace.optimise.coverage.place_coverage` on the merged rows of the one
  visibility test (tier 1, in marker-frames).  With 12 or more cameras N = 2 is reached
  at 0 at once here; N = 3 ("every marker in three or more cameras") is the meaningful case.

Reported per case: status, objective, bound, the gap (absolute, in the objective's own
unit, and relative to the objective [%]), whether the case meets the target (optimal, or
a relative gap of 1% or less, within 120 s), the solve time (median of the runs, and each
run) and the load average (1, 5, 15 min) after the case.  The times are wall times on a
shared machine: read them with the load average.  The baseline in the same run is the
map itself (the fixed cost every summed solve starts from) and the 12-camera case of
each objective (the ratios to it show how the time grows with K).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import harness
import numpy as np
from harness import median

ROOT = harness.ROOT
DATA_ROOT = harness.REAL
TRIAL = Path(harness.GAIT_CGM2).name
LAB = harness.CONFIGS / "gait-lab-truss.yaml"
TARGET_GAP = 0.01  # the "proven gap of 1%"
TARGET_TIME = 120.0  # "within 2 minutes" [s]


def _load() -> str:
    return harness.load_average()


def find_trial(root: Path | None = None) -> Path | None:
    """The first ``Gait - CGM2 1.c3d`` under ``root`` (default ``../shared/data/c3d``; sorted), or None."""
    root = DATA_ROOT if root is None else Path(root)
    if not root.is_dir():
        return None
    found = sorted(root.rglob(TRIAL))
    return found[0] if found else None


def _relative(gap: float, objective: float) -> float:
    """Gap relative to the objective [fraction]; 0 when both are 0 (proven zero)."""
    if not np.isfinite(gap):
        return float("nan")
    if gap <= 1e-9:
        return 0.0
    return gap / abs(objective) if abs(objective) > 1e-12 else float("inf")


def _meets(status: str, rel: float, t: float) -> str:
    ok = (status == "optimal" or (np.isfinite(rel) and rel <= TARGET_GAP + 1e-12)) and t <= TARGET_TIME + 1.0
    return "yes" if ok else "**no**"


def _row(k, objective_name, unit, status, obj, bound, times, extra=""):
    gap = obj - bound if np.isfinite(bound) else float("nan")
    gap = max(gap, 0.0) if np.isfinite(gap) else gap
    rel = _relative(gap, obj)
    t = median(times)
    rel_text = "–" if not np.isfinite(rel) else ("∞" if rel == float("inf") else f"{100 * rel:.2f}")
    print(
        f"| {k} | {objective_name} | {status} | {obj:.6g} | {bound:.6g} | {gap:.4g} {unit} | {rel_text} | "
        f"{_meets(status, rel, t)} | {t:.1f} ({', '.join(f'{x:.1f}' for x in times)}) | {extra} | {_load()} |",
        flush=True,
    )
    harness.emit(
        f"K={k} {objective_name}",
        status=status,
        objective=obj,
        bound=bound,
        gap=gap,
        gap_relative=rel,
        meets_target=_meets(status, rel, t) == "yes",
        median_s=t,
        times_s=times,
        load=_load(),
    )


def main(argv=None) -> int:
    p = harness.parser(__doc__.splitlines()[0], runs=2, runs_help="solves per case (the median time is reported)")
    p.add_argument("--time-limit", type=float, default=TARGET_TIME, help="time limit of each solve [s]")
    p.add_argument("--ks", type=int, nargs="*", default=[12, 16, 20], help="camera counts")
    p.add_argument("--objectives", nargs="*", default=["summed", "coverage"], choices=("summed", "coverage"))
    p.add_argument("--ns", type=int, nargs="*", default=[2, 3], help="coverage: minimum cameras per marker")
    p.add_argument("--fov", type=float, default=None, help="coverage: circular field of view [deg] (default none, as the CLI)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--map", default=None, help="read the occlusion map from this file, or make it and save it there")
    args = harness.parse(p, argv)

    path = find_trial()
    if path is None:
        print(f"{TRIAL!r} not found under {DATA_ROOT} (the data folder is absent): nothing to measure")
        return 0

    from dataclasses import replace

    from camplace.errors import InfeasibleError
    from camplace.io.c3d import load_trial
    from camplace.io.lab import load_lab
    from camplace.mapping.occlusion import occlusion_map
    from camplace.optimise import coverage as cv

    # the time to stage 1's answer (the least-occlusion MILP and its lazy rounds), before
    # the tie-break (widest spread among equal-cost layouts) spends the rest of the limit
    from camplace.optimise import placement as pl
    from camplace.optimise import search as sr
    from camplace.optimise import solve_layout
    from camplace.optimise.candidates import build_candidates

    stage1 = []
    solve = pl.Stages.solve

    def timed(self, *a, **kw):
        out = solve(self, *a, **kw)
        if not getattr(self, "_bench_timed", False):
            self._bench_timed = True
            stage1.append(time.perf_counter() - self.t0)
        return out

    pl.Stages.solve = timed

    lab = load_lab(str(LAB))
    lab = replace(lab, cameras=tuple(replace(c, kept=False) for c in lab.cameras))
    trial = load_trial(str(path), lab)
    print(
        f"{path.relative_to(DATA_ROOT)}: {trial.n_frames} frames; lab {LAB.relative_to(ROOT)} "
        f"(tiers {list(lab.mounting.tiers)}, {lab.min_separation_deg:g}° within a tier, "
        f"{lab.min_sight_deg:g}° between lines of sight), kept cameras left out"
    )
    print(f"time limit {args.time_limit:g} s, {args.runs} run(s) per case; load average at the start: {_load()}", flush=True)

    t0 = time.perf_counter()
    if args.map and Path(args.map).exists():
        from camplace.io.mapfile import load_map

        omap = load_map(args.map)
        how = f"read from {args.map}"
    else:
        omap = occlusion_map([trial], lab)
        how = "made"
        if args.map:
            from camplace.io.mapfile import save_map

            save_map(omap, args.map)
    t_map = time.perf_counter() - t0
    cands = build_candidates(omap, lab)
    print(f"occlusion map {how} in {t_map:.1f} s; {cands.n} candidates; load {_load()}", flush=True)
    harness.emit("occlusion map", how=how, seconds=t_map, candidates=cands.n)

    seen = None
    if "coverage" in args.objectives:
        t0 = time.perf_counter()
        seen = cv.seen_set(cands.position, [trial], lab, target=cands.target, fov_deg=args.fov)
        print(
            f"visibility of every candidate ({seen.seen.shape[0]} marker-frames, field of view "
            f"{args.fov or 'unlimited'}): {time.perf_counter() - t0:.1f} s; load {_load()}",
            flush=True,
        )

    print()
    print(
        "| K | objective | status | objective value | bound | gap (absolute) | gap [%] | optimal or ≤ 1% in 2 min | "
        "time, median of runs (each) [s] | notes | load (1, 5, 15 min) |"
    )
    print("|---:|---|---|---:|---:|---:|---:|---|---:|---|---|")
    base = {}
    for k in args.ks:
        failed = None
        if "summed" in args.objectives:
            times, total, stage_times = [], [], []
            for _ in range(args.runs):
                t1 = time.perf_counter()
                try:
                    lay = solve_layout(omap, lab, k, time_limit=args.time_limit, alternatives=0)
                except InfeasibleError as exc:
                    # out of time before the lazy rounds found any layout that meets the rule
                    failed = str(exc)
                    times.append(time.perf_counter() - t1)
                    continue
                s = lay.info
                stage_times.append(stage1[-1])
                times.append(float(s.time_s))
                total.append(float(s.time_total_s))
            if failed is not None:
                print(
                    f"| {k} | summed occlusion | no layout | – | – | – | – | **no** | "
                    f"{median(times):.1f} ({', '.join(f'{x:.1f}' for x in times)}) | {failed} | {_load()} |",
                    flush=True,
                )
        if "summed" in args.objectives and failed is None:
            obj, rel = float(s.objective), float(s.gap)
            bound = obj * (1.0 - rel) if np.isfinite(rel) else float("nan")
            base.setdefault("summed", median(times))
            spread = s.spread
            extra = (
                f"stage 1 (least occlusion, proven) {median(stage_times):.1f} s "
                f"({', '.join(f'{x:.1f}' for x in stage_times)}); tie-break: {spread.get('stage', '?')}"
                f"{', stopped at the time limit' if spread.get('stopped') else ''}; "
                f"with candidates {median(total):.1f} s; {s.n_candidates} candidates; "
                f"× {median(times) / base['summed']:.2f} of K = {args.ks[0]}"
            )
            _row(k, "summed occlusion", "map units", s.status, obj, bound, times, extra)
        if seen is not None:
            for n in args.ns:
                t1 = time.perf_counter()
                rows = sr.merge_rows(seen.seen, seen.weight, np.zeros(len(seen.weight), int), k, n)
                t_rows = time.perf_counter() - t1
                times = []
                for _ in range(args.runs):
                    res = cv.place_coverage(
                        cands,
                        rows,
                        k,
                        measure=lab.separation,
                        min_separation_deg=lab.min_separation_deg,
                        transitions=seen.transitions,
                        time_limit=args.time_limit,
                        seed=args.seed,
                        height_tiers=lab.mounting.tiers,
                        min_sight_deg=lab.min_sight_deg,
                    )
                    times.append(res.time_s)
                base.setdefault(n, median(times))
                extra = (
                    f"{res.n_rows} rows ({t_rows:.1f} s); found by {res.source}; local best {res.local_best:g}; "
                    f"{res.rounds} rounds; MILP {res.milp_time_s:.1f} s; "
                    f"× {median(times) / max(base[n], 1e-9):.2f} of K = {args.ks[0]}"
                )
                _row(k, f"coverage N = {n}", "marker-frames", res.status, float(res.uncovered), float(res.bound), times, extra)
    print(f"\nload average at the end: {_load()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
