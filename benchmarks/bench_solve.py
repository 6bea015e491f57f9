"""Benchmark: camera placement (candidates + MILP) for K = 3, 6, 8 cameras.

    /work/venv/bin/python benchmarks/bench_solve.py [--runs 5] [--synthetic] [--quick]

Workload: the occlusion map of a real gait trial (``Gait - CGM2 1.c3d``, CGM2 clinical
example) in the lab of ``configs/gait-lab.yaml`` (10 x 8 x 3 m, four walls, height band
1.8-2.9 m, a door and a window excluded), with the lab's kept cameras left out so that
all K cameras are placed.  Without the recording (or with ``--synthetic``): the same
lab with a synthetic map of smooth random blobs.  For each candidate spacing (0.1 m
and 0.05 m) and K, :func:`camplace.optimise.solve_layout` is timed over several runs
(median, min, max; the first call, which imports cvxpy, is excluded).  K = 8 at the
default 45 degrees needs cameras exactly 45 degrees apart all round, which a grid of
candidates almost never offers: the benchmark times the proof of infeasibility, then
solves K = 8 at 40 degrees.  With the 3-D measure, K = 8 at 45 degrees is near the
packing limit of the walls, where the lazy cuts grind: that row runs once, under a time
limit (``--time-limit-3d``).

Baselines, in this process: the same stage-1 problem with (a) every candidate as a
binary and the windows over azimuth groups (no column reduction), and (b) the naive
formulation with one row per conflicting pair, at 0.3 m spacing (more would not fit).
"""

from __future__ import annotations

import sys
import time
import warnings
from dataclasses import replace

import harness
import numpy as np
from harness import median

TRIAL = harness.REAL / harness.GAIT_CGM2
LAB = harness.CONFIGS / "gait-lab.yaml"


def _lab():
    from camplace.model import Box, Lab, Mounting, Zone

    try:
        from camplace.io.lab import load_lab

        lab = load_lab(str(LAB))
    except Exception:  # the config loader or the file is missing: the same lab by hand
        inf = np.inf
        lab = Lab(
            room=Box([-4.0, -4.0, 0.0], [6.0, 4.0, 3.0]),
            volume=Box([-2.0, -0.7, 0.0], [4.0, 1.3, 2.0]),
            mounting=Mounting(
                height=(1.8, 2.9),
                spacing=0.1,
                setback=0.1,
                exclude=(
                    Zone("door", [2.0, -inf, -inf], [3.2, inf, 2.3], "y_min"),
                    Zone("control-room window", [-0.5, -inf, 0.8], [2.5, inf, 2.4], "y_max"),
                ),
            ),
        )
    return replace(lab, cameras=())


def _synthetic_map(lab, seed=0, blobs=40):
    from camplace.model import OcclusionMap, SurfaceMap

    rng = np.random.default_rng(seed)
    surfaces = {}
    for s in lab.surfaces():
        c = s.cell_centres()
        occ = np.zeros(s.shape)
        for _ in range(blobs // 4):
            centre = c[rng.integers(0, s.shape[0]), rng.integers(0, s.shape[1])]
            r = rng.uniform(0.2, 1.0)
            occ += rng.uniform(10, 100) * np.exp(-np.sum((c - centre) ** 2, axis=-1) / (2 * r * r))
        occ = np.floor(occ)
        surfaces[s.name] = SurfaceMap(s, occ.astype(np.int64), occ)
    return OcclusionMap(surfaces=surfaces, trials=(), marker_radius=0.007, n_cones=0, up=lab.up, room=lab.room, volume=lab.volume)


def _real_map(lab):
    from camplace.io.c3d import load_trials
    from camplace.mapping.occlusion import occlusion_map

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        trials = load_trials([str(TRIAL)], lab)
        return occlusion_map(trials, lab)


def _time(fn, runs):
    """Every time of ``runs`` calls [s], and what the last call gave (or raised)."""
    out = [None]

    def call():
        try:
            out[0] = fn()
        except Exception as exc:  # an infeasible request: time its proof
            out[0] = exc

    _, times = harness.median_time(call, runs)
    return times, out[0]


def _baselines(omap, lab, runs):
    from scipy import sparse

    from camplace.optimise import build_candidates, place
    from camplace.optimise import separation as sep
    from camplace.optimise.milp import solve_binary

    rows = []
    for spacing in (0.1, 0.3):
        c = build_candidates(omap, lab, spacing)
        cost = c.cost / max(c.cost.max(), 1e-12)
        gaz, inverse = np.unique(c.azimuth, return_inverse=True)
        groups = sparse.csr_matrix((np.ones(c.n), (inverse, np.arange(c.n))), shape=(len(gaz), c.n))
        windows = sep.azimuth_windows(gaz, 45.0)
        t_red, r_red = _time(lambda: place(c, 3, spread=False), runs)
        t_full, r_full = _time(lambda: solve_binary(cost, 3, groups=groups, windows=windows), runs)
        line = f"  {spacing:.2f} m, K=3, {c.n} candidates: one binary per azimuth {median(t_red):.3f} s; every candidate a binary (windows over groups, {r_full.n_vars} variables, {r_full.n_rows} rows) {median(t_full):.3f} s"
        figures = dict(candidates=c.n, per_azimuth_median_s=median(t_red), every_candidate_median_s=median(t_full))
        assert np.isclose(r_red.cost, c.cost[r_full.chosen].sum(), rtol=1e-6)
        if spacing >= 0.3:
            d = sep.circular_difference(c.azimuth[:, None], c.azimuth[None, :])
            i, j = np.nonzero(np.triu(sep.conflicts(d, 45.0), 1))
            pairs = sparse.csr_matrix(
                (np.ones(2 * len(i)), (np.repeat(np.arange(len(i)), 2), np.stack([i, j], 1).ravel())), shape=(len(i), c.n)
            )
            t_pair, r_pair = _time(lambda: solve_binary(cost, 3, rows=pairs, rhs=np.ones(len(i))), max(1, runs // 2))
            assert np.isclose(r_red.cost, c.cost[r_pair.chosen].sum(), rtol=1e-6)
            line += f"; all pairs ({len(i):,} rows) {median(t_pair):.3f} s = {median(t_pair) / median(t_red):.0f}x the windows"
            figures.update(all_pairs_median_s=median(t_pair), all_pairs_over_windows=harness.ratio(median(t_pair), median(t_red)))
        rows.append(line)
        harness.emit(f"baseline {spacing:.2f} m K=3", **figures)
    return rows


def main(argv=None) -> int:
    ap = harness.parser(__doc__.splitlines()[0], runs=5, runs_help="solves per row (median, min and max reported)")
    ap.add_argument("--synthetic", action="store_true", help="use a synthetic map even if the trial is there")
    ap.add_argument("--quick", action="store_true", help="azimuth only, 0.1 m only")
    ap.add_argument("--time-limit-3d", type=float, default=30.0, help="time limit [s] of the 3-D K=8 45° row")
    args = harness.parse(ap, argv)

    from camplace.optimise import solve_layout

    lab = _lab()
    t = time.perf_counter()
    if TRIAL.exists() and not args.synthetic:
        omap, what = _real_map(lab), f"real trial {TRIAL.name}"
    else:
        omap, what = _synthetic_map(lab), "synthetic blobs"
    print(f"map: {what}, {sum(s.occlusion.size for s in omap):,} cells, built in {time.perf_counter() - t:.1f} s")
    print(f"lab: {LAB.name} without its kept cameras; room {lab.room.size.tolist()} m, height band {lab.mounting.height} m")
    print(f"machine: {sys.platform}, python {sys.version.split()[0]}; {args.runs} runs per row, median [min-max]")

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        solve_layout(omap, lab, 3)  # imports cvxpy and HiGHS: not timed

    measures = ("azimuth",) if args.quick else ("azimuth", "3d")
    spacings = (0.1,) if args.quick else (0.1, 0.05)
    print(
        f"\n{'spacing':>7} {'K':>2} {'sep':>8} {'min°':>5} {'cand':>6} {'vars':>6} {'rows':>5} {'solves':>6} {'median s':>9} {'range s':>13}  result"
    )
    for spacing in spacings:
        for measure in measures:
            for k, min_sep in ((3, 45), (6, 45), (8, 45), (8, 40)):
                runs, limit = args.runs, None
                if measure == "3d" and k == 8:
                    # at 45 degrees the lazy 3-D cuts grind near the packing limit: bounded
                    runs, limit = (1, args.time_limit_3d) if min_sep == 45 else (max(1, args.runs // 2), None)
                times, out = _time(
                    lambda: solve_layout(omap, lab, k, spacing=spacing, separation=measure, min_separation_deg=min_sep, time_limit=limit),
                    runs,
                )
                med = median(times)
                if isinstance(out, Exception):
                    result = f"{type(out).__name__}: {out}"
                    n, nv, nr, ns = "", "", "", ""
                else:
                    s = out.info
                    n, nv, nr, ns = s.n_candidates, s.n_variables, s.n_constraints, s.n_solves
                    result = f"{s.status}, objective {s.objective:.4g}, smallest separation {s.min_separation_found:.1f}°, spread: {s.spread.get('stage')}"
                print(
                    f"{spacing:7.2f} {k:2d} {measure:>8} {min_sep:5g} {n!s:>6} {nv!s:>6} {nr!s:>5} {ns!s:>6} {med:9.3f} {min(times):6.3f}-{max(times):6.3f}  {result}"
                )
                harness.emit(
                    f"{spacing:.2f} m K={k} {measure} {min_sep:g}°",
                    candidates=n or None,
                    variables=nv or None,
                    constraints=nr or None,
                    solves=ns or None,
                    median_s=med,
                    min_s=min(times),
                    max_s=max(times),
                    outcome=result,
                )

    print("\nbaselines (stage 1 only, azimuth, 45°):")
    for line in _baselines(omap, lab, args.runs):
        print(line)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
