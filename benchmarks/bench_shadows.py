"""Benchmark the body layer against the merges layer on a real gait trial, in one run.

    python benchmarks/bench_shadows.py [--runs 5] [--trial PATH] [--obstacles] [--no-reference]

The room, cell size and trial are those of ``benchmarks/bench_map.py`` (10 x 8 x 3 m,
1 cm cells, ``Gait - CGM2 1.c3d``: 49 markers, 344 frames).  The merges layer is
``count_cones`` on the trial's cones (``camplace.mapping.cones.make_cones``); the body layer is
``count_segment_shadows`` on the trial's segments: ``camplace.body.segments_for`` with the
lab's default body when that package imports, else the local CGM2 segment list below.
Both are timed warm over ``--runs`` alternating calls (median, wall time); the ratio
body / merges is the figure of issue 8 part 5 (target: <= 1).  ``--obstacles`` also
times two obstacles (a box of stairs and a pillar) beside the walk.  Each shadow layer is
also timed against the plain scanline kernel of ``benchmarks/reference_shadow_scanline.py``
given the same shadows in the same run (issue 10 part 1: ratio <= 1), and its counts are
asserted identical cell for cell (``--no-reference`` skips it).

Local segment list (used only when ``camplace.body`` is absent): each end the mean of
the markers listed, radius [m] a round adult value (trunk and pelvis from torso depth,
limbs from mid-segment girths):

    pelvis      LASI LPSI      -> RASI RPSI        0.10
    trunk       LASI RASI LPSI RPSI -> C7 CLAV     0.14
    head        LFHD RFHD      -> LBHD RBHD        0.09
    L/R thigh   xASI xPSI      -> xKNE             0.07
    L/R shank   xKNE           -> xANK             0.05
    L/R foot    xHEE           -> xTOE             0.04
    L/R upper arm xSHO         -> xELB             0.045
    L/R forearm xELB           -> xWRA xWRB        0.035
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import harness
import numpy as np
from bench_map import CELL, room_around
from harness import median

LOCAL_SEGMENTS = [
    ("pelvis", ["LASI", "LPSI"], ["RASI", "RPSI"], 0.10),
    ("trunk", ["LASI", "RASI", "LPSI", "RPSI"], ["C7", "CLAV"], 0.14),
    ("head", ["LFHD", "RFHD"], ["LBHD", "RBHD"], 0.09),
] + [
    (f"{name} {part}", [f"{side}{m}" for m in a], [f"{side}{m}" for m in b], r)
    for side, name in (("L", "left"), ("R", "right"))
    for part, a, b, r in (
        ("thigh", ["ASI", "PSI"], ["KNE"], 0.07),
        ("shank", ["KNE"], ["ANK"], 0.05),
        ("foot", ["HEE"], ["TOE"], 0.04),
        ("upper arm", ["SHO"], ["ELB"], 0.045),
        ("forearm", ["ELB"], ["WRA", "WRB"], 0.035),
    )
]


def local_segments(trial):
    """Segments of the local list whose markers the trial has (ends: marker means)."""
    from camplace.model import Segments

    index = {name: k for k, name in enumerate(trial.labels)}
    names, starts, ends, radii, defines = [], [], [], [], []
    for name, a, b, r in LOCAL_SEGMENTS:
        if not all(m in index for m in a + b):
            continue
        names.append(name)
        starts.append(np.mean(trial.positions[:, [index[m] for m in a]], axis=1))
        ends.append(np.mean(trial.positions[:, [index[m] for m in b]], axis=1))
        radii.append(r)
        row = np.zeros(len(trial.labels), bool)
        row[[index[m] for m in a + b]] = True
        defines.append(row)
    return Segments(tuple(names), np.stack(starts, 1), np.stack(ends, 1), np.array(radii), np.array(defines), template="bench local CGM2")


def build_segments(trial):
    try:
        from camplace.body import segments_for
        from camplace.model import Body
    except ImportError:
        return local_segments(trial), "local CGM2 list (camplace.body absent)"
    return segments_for(trial, Body()), "camplace.body.segments_for(trial, Body())"


def main(argv=None) -> int:
    parser = harness.parser(__doc__.splitlines()[0], runs=5, runs_help="warm calls of each layer, alternating")
    parser.add_argument("--trial", type=Path, default=None, help="the trial (default: Gait - CGM2 1.c3d of the real recordings)")
    parser.add_argument("--obstacles", action="store_true")
    parser.add_argument("--no-reference", action="store_true", help="skip the reference kernel")
    parser.add_argument("--checked", action="store_true", help="also time the reference with every row settled by the predicate")
    args = harness.parse(parser, argv)
    args.trial = args.trial or harness.real_trial()

    import numba
    from reference_shadow_scanline import count_shadows_reference

    from camplace.io.c3d import load_trial
    from camplace.mapping.cones import make_cones
    from camplace.mapping.raster import count_cones, count_obstacle_shadows, count_segment_shadows
    from camplace.mapping.raster.count import pack_surfaces
    from camplace.mapping.raster.shadows import _count_flat, obstacle_shadows, segment_shadows
    from camplace.model import Obstacle

    print(f"{os.cpu_count()} CPUs, numba threads {numba.get_num_threads()}, load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    trial = load_trial(args.trial)
    positions = np.asarray(trial.positions)
    radius = np.broadcast_to(np.asarray(trial.radius, float), positions.shape[1:2])
    t = time.perf_counter()
    cones = make_cones(trial, warn=False)
    cones_s = time.perf_counter() - t
    segments, how = build_segments(trial)
    surfaces = room_around(positions).surfaces(CELL)
    n_cells = sum(s.shape[0] * s.shape[1] for s in surfaces)
    kinds, prm = segment_shadows(np.asarray(positions, float), np.asarray(radius, float), segments)
    print(f"trial {args.trial.name}: {positions.shape[0]} frames, {positions.shape[1]} markers; {n_cells:,} cells of {CELL} m")
    print(f"merges: {len(cones):,} cones (make_cones {cones_s:.2f} s)")
    print(f"body: {segments.n_segments} segments from {how}: {', '.join(segments.names)}; {len(kinds):,} shadows")

    layers = {
        "merges": lambda: count_cones(cones, surfaces),
        "body": lambda: count_segment_shadows(positions, radius, segments, surfaces),
    }
    if args.obstacles:
        lo = np.nanmin(positions, axis=(0, 1))
        hi = np.nanmax(positions, axis=(0, 1))
        mid = (lo + hi) / 2
        obstacles = [
            Obstacle("stairs", "box", lo=(mid[0] - 0.6, hi[1] + 0.3, 0.0), hi=(mid[0] + 0.6, hi[1] + 1.0, 0.7)),
            Obstacle("pillar", "cylinder", lo=(mid[0] - 0.2, lo[1] - 1.0, 0.0), hi=(mid[0] + 0.2, lo[1] - 0.6, 3.0), radius=0.2, axis=2),
        ]
        layers["obstacles"] = lambda: count_obstacle_shadows(positions, radius, obstacles, surfaces)
        o_kinds, o_prm = obstacle_shadows(np.asarray(positions, float), obstacles)
        print(f"obstacles: {len(o_kinds):,} shadows")
    if not args.no_reference:
        layers["reference body"] = lambda: count_shadows_reference(kinds, prm, surfaces)[0]
        if args.checked:
            layers["reference body checked"] = lambda: count_shadows_reference(kinds, prm, surfaces, checked=True)[0]
        if args.obstacles:
            layers["reference obstacles"] = lambda: count_shadows_reference(o_kinds, o_prm, surfaces)[0]
    first = {}
    for name, run in layers.items():
        t = time.perf_counter()
        first[name] = run()
        print(f"first call {name}: {time.perf_counter() - t:.2f} s (includes compile or cache load)")
    times = {name: [] for name in layers}
    for _ in range(args.runs):
        for name, run in layers.items():
            t = time.perf_counter()
            again = run()
            times[name].append(time.perf_counter() - t)
            assert all(np.array_equal(a, b) for a, b in zip(first[name], again))
    med = {name: median(v) for name, v in times.items()}
    for name in ("body", "obstacles", "body checked"):
        if f"reference {name}" in first:
            mine = first[name.split()[0]]
            same = all(np.array_equal(a, b) for a, b in zip(mine, first[f"reference {name}"]))
            print(f"{name}: counts identical to the reference cell for cell: {same}")
            assert same, f"{name} counts differ from the reference kernel's"
    for name, v in times.items():
        total = sum(int(c.sum()) for c in first[name])
        print(f"{name:10s} median {med[name]:.3f} s, min {min(v):.3f} s over {args.runs} runs; total count {total:,}")
        harness.emit(name, median_s=med[name], min_s=min(v), times_s=v, total_count=total)
    from camplace.mapping.raster.count import _check_cones
    from camplace.mapping.raster.count import _count_flat as _count_cones_flat

    packed = pack_surfaces(surfaces)
    _, visited = _count_flat(kinds, prm, packed)
    _, cone_rows = _count_cones_flat(*_check_cones(cones), packed)
    print(
        f"rows visited: {visited:,} by the body ({visited / max(len(kinds), 1):.1f} per shadow), "
        f"{cone_rows:,} by the merges ({cone_rows / max(len(cones), 1):.1f} per cone); "
        f"time per row: body {med['body'] / max(visited, 1) * 1e9:.0f} ns, "
        f"merges {med['merges'] / max(cone_rows, 1) * 1e9:.0f} ns"
    )
    if "obstacles" in med:
        _, o_visited = _count_flat(o_kinds, o_prm, packed)
        print(
            f"rows visited: {o_visited:,} by the obstacles ({o_visited / max(len(o_kinds), 1):.1f} per shadow); "
            f"time per row {med['obstacles'] / max(o_visited, 1) * 1e9:.0f} ns"
        )
        if "reference obstacles" in med:
            _, r_visited, r_runs = count_shadows_reference(o_kinds, o_prm, surfaces)
            print(f"reference obstacles: {r_visited:,} rows visited, {r_runs:,} non-empty runs")
    ratio = med["body"] / med["merges"]
    print(f"ratio body / merges: {ratio:.2f}  ({'PASS' if ratio <= 1.0 else 'MISS'}: target <= 1)")
    harness.emit("ratio body / merges", ratio=ratio, target=1.0, passed=ratio <= 1.0)
    if "obstacles" in med:
        print(f"ratio obstacles / merges: {med['obstacles'] / med['merges']:.2f}")
    if "reference body checked" in med:
        print(f"ratio body / reference checked: {med['body'] / med['reference body checked']:.2f}")
    for name in ("body", "obstacles"):
        if f"reference {name}" in med:
            per_run = [a / b for a, b in zip(times[name], times[f"reference {name}"])]
            r = med[name] / med[f"reference {name}"]
            print(
                f"ratio {name} / reference: {r:.2f} (median of per-run ratios {median(per_run):.2f}; "
                f"{'PASS' if r <= 1.0 else 'MISS'}: target <= 1)"
            )
            harness.emit(f"ratio {name} / reference", ratio=r, per_run_ratio=median(per_run), target=1.0, passed=r <= 1.0)
    if "reference body" in first:
        _, r_visited, r_runs = count_shadows_reference(kinds, prm, surfaces)
        print(
            f"reference body: {r_visited:,} rows visited, {r_runs:,} non-empty runs; "
            f"{med['reference body'] / max(r_visited, 1) * 1e9:.0f} ns a row"
        )
    print(f"load average at end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
