"""Benchmark the rasteriser on a real gait trial: a 10 x 8 x 3 m room at 1 cm cells.

    python benchmarks/bench_map.py [--runs 5] [--baseline-frames 3] [--clear-cache] [--trial PATH]
                                   [--load N] [--checked] [--compare-only]

Reads the trial (``camplace.io.c3d.load_trial`` when present, else ezc3d directly:
positions / 1000, NaN gaps), builds one cone per frame and ordered pair of valid markers
(``camplace.mapping.cones.make_cones`` when present, else the same construction here: apex at
the midpoint, axis towards marker j, sin(theta) = r / |p_j - apex|, r = 7 mm, pairs
closer than 2 r skipped), and counts them on the six surfaces of a box around the walk.

Prints the cone and cell counts, the first call (compile, or load from numba's cache:
said which), the median and minimum of ``--runs`` warm calls (wall and CPU time), the
rows visited per cone, peak memory, and the plain-NumPy scanline baseline timed on two
frame subsets and extrapolated linearly to the whole trial, with its ratio to the
kernel.  ``--clear-cache`` deletes the kernel's cache files first, to time a cold
compile.  On a shared machine wall times depend on the other processes: the load
average is printed at the start and the end.

Production against the reference: ``count_cones`` and the plain scanline kernel of
``benchmarks/reference_scanline.py`` are given the same cones and timed alternately,
``--runs`` times each (``--checked`` adds the reference with predicate-checked ends);
the medians, their ratio, the median of the per-run ratios and the time per (cone, row)
interval are printed, and the counts must be identical.  ``--load N`` runs that
comparison while N busy processes compete for the cores (they are started for it and
stopped after it), to show how each kernel holds up on a shared machine.
``--compare-only`` skips everything else.

``--end-to-end``: ``camplace.occlusion_map`` of the trial (merges only, the same room and
cell, from the positions: cones, counts, the map) against the reference end to end,
``reference_scanline.reference_map`` (its own cones, in numba, then the plain kernel),
alternately, ``--runs`` times each: the medians, their ratio (goal <= 1) and the median of
the per-run ratios; the counts must be identical.  It runs after the comparison of the
kernels in a whole run.

``--layer facing`` times the facing layer's cones instead (one per frame and marker with
an outward normal, :func:`camplace.mapping.facing.facing_cones`, the lab's default delta
or ``--facing-deg``): the comparison with the reference only, on the same trial and room.
"""

from __future__ import annotations

import os
import platform
import resource
import subprocess
import sys
import time
from pathlib import Path

import harness
import numpy as np
from harness import median

REPO = harness.ROOT
DEFAULT_TRIAL = harness.REAL / harness.GAIT_CGM2
MARKER_RADIUS = 0.007  # [m]
ROOM_SIZE = (10.0, 8.0, 3.0)  # [m] along x, y, z (Z up)
CELL = 0.01  # [m]

TARGET_WARM = 0.5  # [s]
TARGET_COMPILE = 30.0  # [s]
TARGET_PEAK_MB = 500.0
TARGET_RATIO = 1.0  # production / reference, medians of the same run


def import_check() -> tuple[float, bool]:
    """Wall time of ``python -c "import camplace"`` and whether it imported numba."""
    code = "import sys, camplace; print('numba' in sys.modules)"
    t = time.perf_counter()
    res = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)
    return time.perf_counter() - t, res.stdout.strip() == "True"


def load_positions(path: Path) -> tuple[np.ndarray, str]:
    """(n_frames, n_markers, 3) marker positions [m] with NaN gaps, and how they were read."""
    try:
        from camplace.io.c3d import load_trial
    except ImportError:
        load_trial = None
    if load_trial is not None:
        trial = load_trial(path)
        return np.asarray(trial.positions), "camplace.io.c3d.load_trial"
    import ezc3d

    c3d = ezc3d.c3d(str(path))
    points = c3d["data"]["points"][:3].transpose(2, 1, 0) / 1000.0  # mm -> m
    return points, "ezc3d (all POINT entries, mm assumed)"


def build_cones(positions: np.ndarray):
    """Cones of every frame and ordered pair of valid markers, and how they were built."""
    from camplace.model import Cones, Trial

    try:
        from camplace.mapping.cones import make_cones
    except ImportError:
        make_cones = None
    if make_cones is not None:
        n_markers = positions.shape[1]
        trial = Trial(
            name="bench",
            labels=[f"m{k}" for k in range(n_markers)],
            positions=positions,
            rate=100.0,
            frames=np.arange(len(positions)),
            radius=MARKER_RADIUS,
        )
        return make_cones(trial, warn=False), "camplace.mapping.cones.make_cones"
    n = positions.shape[1]
    i, j = np.nonzero(~np.eye(n, dtype=bool))
    apex = 0.5 * (positions[:, i] + positions[:, j])
    half = positions[:, j] - apex
    d = np.linalg.norm(half, axis=-1)
    with np.errstate(invalid="ignore"):
        keep = np.isfinite(d) & (2.0 * d >= 2.0 * MARKER_RADIUS) & (d > MARKER_RADIUS)
    axis = half[keep] / d[keep][:, None]
    sin = MARKER_RADIUS / d[keep]
    return Cones(apex[keep], axis, np.sqrt(1.0 - sin * sin)), "built here (no camplace.mapping.cones)"


def build_facing_cones(path: Path, facing_deg: float | None):
    """The facing layer's cones of the trial at ``path``, and how they were built."""
    from camplace.body import segments_for
    from camplace.io.c3d import load_trial
    from camplace.mapping.facing import facing_cones
    from camplace.model import Body

    trial = load_trial(path)
    body = Body() if facing_deg is None else Body(facing_deg=facing_deg)
    seg = segments_for(trial, body)
    hosted = int((seg.host >= 0).sum()) if seg.host is not None else 0
    how = f"facing cones, delta {body.facing_deg:g} deg, template {seg.template!r}, {hosted} of {trial.n_markers} markers hosted"
    return facing_cones(trial.positions, seg), how


def room_around(positions: np.ndarray):
    """A ROOM_SIZE box centred on the walk horizontally, its floor just below the lowest
    marker."""
    from camplace.model import Box

    lo = np.nanmin(positions, axis=(0, 1))
    hi = np.nanmax(positions, axis=(0, 1))
    centre = 0.5 * (lo + hi)
    size = np.array(ROOM_SIZE)
    box_lo = np.array([centre[0] - size[0] / 2, centre[1] - size[1] / 2, min(0.0, lo[2]) - 0.05])
    box = Box(box_lo, box_lo + size)
    if not (np.all(box.lo < lo) and np.all(box.hi > hi)):
        raise SystemExit(f"the {ROOM_SIZE} m room does not enclose the trial ({lo} .. {hi})")
    return box


def clear_kernel_cache() -> int:
    cache = REPO / "src/camplace/mapping/raster/__pycache__"
    removed = 0
    for f in list(cache.glob("_kernel.*.nbi")) + list(cache.glob("_kernel.*.nbc")):
        f.unlink()
        removed += 1
    return removed


def start_load(n: int) -> list[subprocess.Popen]:
    """N busy processes (a Python spin loop each), stopped by :func:`stop_load`."""
    return [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(n)]


def stop_load(procs: list[subprocess.Popen]) -> None:
    for proc in procs:
        proc.terminate()
    for proc in procs:
        proc.wait()


def loadavg() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def compare_with_reference(cones, surfaces, runs: int, checked: bool, n_load: int) -> float:
    """Time count_cones and the reference kernel alternately; return the ratio of medians."""
    import numba
    from reference_scanline import count_cones_reference

    from camplace.mapping.raster import count_cones

    t = time.perf_counter()
    ref, visited, intervals = count_cones_reference(cones, surfaces)
    print(f"reference first call: {time.perf_counter() - t:.2f} s (compile or cache load + one count)")
    prod = count_cones(cones, surfaces)
    same = all(np.array_equal(a, b) for a, b in zip(prod, ref))
    print(
        f"reference: {visited:,} (cone, row) pairs visited, {intervals:,} intervals written; "
        f"counts identical to count_cones: {'yes' if same else 'NO'}"
    )
    assert same, "the reference kernel's counts differ from count_cones'"
    kernels = {"count_cones": lambda: count_cones(cones, surfaces), "reference": lambda: count_cones_reference(cones, surfaces)[0]}
    if checked:
        kernels["reference, checked ends"] = lambda: count_cones_reference(cones, surfaces, checked=True)[0]
    procs = start_load(n_load)
    try:
        if n_load:
            time.sleep(1.0)
        print(
            f"alternating {runs} runs each on {numba.get_num_threads()} threads"
            f"{f', {n_load} busy processes competing' if n_load else ''}; load average at start: {loadavg()}"
        )
        wall = {k: [] for k in kernels}
        for _ in range(runs):
            for name, fn in kernels.items():
                t = time.perf_counter()
                fn()
                wall[name].append(time.perf_counter() - t)
        print(f"load average at end: {loadavg()}")
    finally:
        stop_load(procs)
    ref_med = median(wall["reference"])
    for name, times in wall.items():
        med = median(times)
        per_run = median(a / b for a, b in zip(times, wall["reference"]))
        print(
            f"  {name:24s} median {med:.3f} s (min {min(times):.3f}, max {max(times):.3f}); "
            f"ratio to reference {med / ref_med:.2f} (per-run median {per_run:.2f}); "
            f"{1e9 * med / intervals:.1f} ns per interval, {1e9 * med / visited:.1f} per row visited"
        )
        harness.emit(
            f"{name} against the reference",
            median_s=med,
            min_s=min(times),
            max_s=max(times),
            ratio_to_reference=harness.ratio(med, ref_med),
            per_run_ratio=per_run,
            ns_per_interval=1e9 * med / intervals,
            busy_processes=n_load,
        )
    return harness.ratio(median(wall["count_cones"]), ref_med)


def compare_end_to_end(path: Path, runs: int) -> float:
    """Time occlusion_map and the reference end to end alternately; return the ratio of medians."""
    from reference_scanline import reference_map

    from camplace.io.c3d import load_trial
    from camplace.mapping.occlusion import occlusion_map
    from camplace.model import Lab

    trial = load_trial(path)
    lab = Lab(room=room_around(trial.positions), cell=CELL)
    surfaces = lab.surfaces()
    omap = occlusion_map(trial, lab, layers="merges")
    ref = reference_map(trial.positions, trial.radius, surfaces)
    same = all(np.array_equal(omap[s.name].counts, r) for s, r in zip(surfaces, ref))
    print(f"end to end: occlusion_map (merges) and reference_map, counts identical: {'yes' if same else 'NO'}")
    assert same, "the reference map's counts differ from occlusion_map's"
    ways = {
        "occlusion_map": lambda: occlusion_map(trial, lab, layers="merges"),
        "reference_map": lambda: reference_map(trial.positions, trial.radius, surfaces),
    }
    wall: dict[str, list[float]] = {k: [] for k in ways}
    for _ in range(runs):
        for name, fn in ways.items():
            t = time.perf_counter()
            fn()
            wall[name].append(time.perf_counter() - t)
        print(
            f"  round {len(wall['reference_map'])}: occlusion_map {wall['occlusion_map'][-1]:.3f} s, "
            f"reference_map {wall['reference_map'][-1]:.3f} s; load average {loadavg()}"
        )
    a, b = median(wall["occlusion_map"]), median(wall["reference_map"])
    per_run = median(x / y for x, y in zip(wall["occlusion_map"], wall["reference_map"]))
    r = harness.ratio(a, b)
    print(f"  end to end: occlusion_map median {a:.3f} s, reference_map {b:.3f} s: ratio {r:.2f} (per-run median {per_run:.2f})")
    harness.emit("end to end", occlusion_map_s=a, reference_map_s=b, ratio_to_reference=r, per_run_ratio=per_run, load=loadavg())
    return r


def peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux: KiB


def main(argv=None) -> int:
    parser = harness.parser(__doc__.splitlines()[0], runs=5, runs_help="warm calls to time")
    parser.add_argument(
        "--baseline-frames", type=int, default=3, help="frames in the smaller NumPy-baseline subset (the larger has twice as many)"
    )
    parser.add_argument("--clear-cache", action="store_true", help="delete the kernel's numba cache first")
    parser.add_argument("--trial", type=Path, default=None, help="the trial (default: Gait - CGM2 1.c3d of the real recordings)")
    parser.add_argument(
        "--load", type=int, default=0, metavar="N", help="busy processes competing during the comparison with the reference (default 0)"
    )
    parser.add_argument("--checked", action="store_true", help="also time the reference with predicate-checked ends")
    parser.add_argument("--compare-only", action="store_true", help="only the comparison with the reference")
    parser.add_argument(
        "--end-to-end", action="store_true", help="only occlusion_map against the reference end to end (cones from the positions)"
    )
    parser.add_argument("--layer", choices=("merges", "facing"), default="merges", help="the cones timed (default merges)")
    parser.add_argument("--facing-deg", type=float, default=None, help="the facing rule's delta [degrees] (default: the lab's)")
    args = harness.parse(parser, argv)
    args.trial = args.trial or harness.real_trial()

    if args.clear_cache:
        print(f"cleared {clear_kernel_cache()} cache files of camplace.mapping.raster._kernel")

    if args.end_to_end:
        print(f"load average at start: {loadavg()}")
        ratio = compare_end_to_end(args.trial, args.runs)
        print(f"  {'PASS' if ratio <= TARGET_RATIO else 'MISS'}  end-to-end ratio to reference {ratio:.2f} <= {TARGET_RATIO}")
        harness.emit("verdict: end to end", ratio_to_reference=ratio, target=TARGET_RATIO, passed=ratio <= TARGET_RATIO)
        return 0

    import_s, imported_numba = import_check()

    import numba

    print(
        f"python {platform.python_version()}, numpy {np.__version__}, numba {numba.__version__}, "
        f"{os.cpu_count()} CPUs, numba threads {numba.get_num_threads()}"
    )
    print(f"load average at start: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(f"import camplace: {import_s:.2f} s, numba imported: {'YES (bad)' if imported_numba else 'no'}")
    harness.emit("import camplace", seconds=import_s, numba_imported=imported_numba)

    t = time.perf_counter()
    positions, how_read = load_positions(args.trial)
    if args.layer == "facing":
        cones, how_built = build_facing_cones(args.trial, args.facing_deg)
        args.compare_only = True
    else:
        cones, how_built = build_cones(positions)
    prep_s = time.perf_counter() - t
    box = room_around(positions)
    surfaces = box.surfaces(CELL)
    n_cells = sum(s.shape[0] * s.shape[1] for s in surfaces)
    print(f"trial: {args.trial.name}: {positions.shape[0]} frames, {positions.shape[1]} markers ({how_read})")
    print(f"cones: {len(cones):,} ({how_built}; read + build {prep_s:.2f} s)")
    print(f"room: lo {np.round(box.lo, 3)} hi {np.round(box.hi, 3)} m, cell {CELL} m, {len(surfaces)} surfaces, {n_cells:,} cells")
    rss_before = peak_rss_mb()
    if args.compare_only:
        ratio = compare_with_reference(cones, surfaces, args.runs, args.checked, args.load)
        print(f"  {'PASS' if ratio <= TARGET_RATIO else 'MISS'}  ratio to reference {ratio:.2f} <= {TARGET_RATIO}")
        harness.emit("verdict", ratio_to_reference=ratio, target=TARGET_RATIO, passed=ratio <= TARGET_RATIO)
        return 0

    from numpy_scanline import count_cones_numpy

    from camplace.mapping.raster import _kernel, count_cones
    from camplace.mapping.raster.count import _check_cones, _count_flat, pack_surfaces

    t = time.perf_counter()
    counts = count_cones(cones, surfaces)
    first_s = time.perf_counter() - t
    stats = _kernel.count_kernel.stats
    source = "loaded from cache" if sum(stats.cache_hits.values()) else "compiled (cache miss)"
    print(f"first call: {first_s:.2f} s ({source}; includes one count; threading layer {numba.threading_layer()})")
    harness.emit("first call", seconds=first_s, source=source, cones=len(cones), cells=n_cells)

    wall, cpu = [], []
    for _ in range(args.runs):
        t, c = time.perf_counter(), time.process_time()
        again = count_cones(cones, surfaces)
        wall.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    assert all(np.array_equal(a, b) for a, b in zip(counts, again))
    warm = median(wall)
    print(f"warm count_cones ({args.runs} runs): median {warm:.3f} s, min {min(wall):.3f} s wall; CPU median {median(cpu):.3f} s")
    harness.emit("warm count_cones", median_s=warm, min_s=min(wall), cpu_median_s=median(cpu), times_s=wall)
    pool = numba.get_num_threads()
    if pool > 1:
        numba.set_num_threads(1)
        one_med, one = harness.median_time(lambda: count_cones(cones, surfaces), max(1, args.runs // 2))
        numba.set_num_threads(pool)
        print(
            f"warm count_cones on 1 thread ({len(one)} runs): median {one_med:.3f} s "
            f"(parallel speed-up {one_med / warm:.2f} on {pool} threads)"
        )
        harness.emit("warm count_cones on 1 thread", median_s=one_med, speed_up=harness.ratio(one_med, warm), threads=pool)
    packed = pack_surfaces(surfaces)
    _, visited = _count_flat(*_check_cones(cones), packed)
    print(
        f"rows visited per cone: {visited / len(cones):.1f} (over all surfaces); "
        f"total count {sum(int(c.sum()) for c in counts):,}, max per cell {max(int(c.max()) for c in counts):,}"
    )
    buffers = numba.get_num_threads() * int(packed["diff_offsets"][-1]) * 4 + n_cells * 8
    peak = peak_rss_mb()
    print(f"peak RSS: {peak:.0f} MB (before counting {rss_before:.0f} MB; kernel buffers ~{buffers / 2**20:.0f} MB)")
    harness.emit("peak memory", peak_rss_mb=peak, before_counting_mb=rss_before, rows_visited_per_cone=visited / len(cones))

    # NumPy baseline on two frame subsets from the middle of the trial.
    k = args.baseline_frames
    mid = positions.shape[0] // 2
    sizes, times = [], []
    for frames in (k, 2 * k):
        sub, _ = build_cones(positions[mid : mid + frames])
        t = time.perf_counter()
        base = count_cones_numpy(sub, surfaces)
        times.append(time.perf_counter() - t)
        sizes.append(len(sub))
        fast = count_cones(sub, surfaces)
        n_diff = sum(int(np.abs(a - b).sum()) for a, b in zip(base, fast))
        print(f"numpy baseline: {frames} frames, {len(sub):,} cones: {times[-1]:.2f} s (cells differing from the kernel: {n_diff})")
    slope = (times[1] - times[0]) / (sizes[1] - sizes[0])
    full = times[0] + slope * (len(cones) - sizes[0])
    print(f"numpy baseline extrapolated to {len(cones):,} cones: {full:.0f} s ({full / warm:.0f}x the kernel's median warm time)")
    harness.emit("numpy baseline", extrapolated_s=full, ratio_to_kernel=harness.ratio(full, warm))
    print(f"load average at end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    ratio = compare_with_reference(cones, surfaces, args.runs, args.checked, args.load)
    e2e = compare_end_to_end(args.trial, args.runs)

    verdict = [
        ("ratio to reference", ratio <= TARGET_RATIO, f"{ratio:.2f} <= {TARGET_RATIO}"),
        ("end-to-end ratio to reference", e2e <= TARGET_RATIO, f"{e2e:.2f} <= {TARGET_RATIO}"),
        ("warm median", warm <= TARGET_WARM, f"{warm:.3f} s <= {TARGET_WARM} s"),
        ("peak memory", peak <= TARGET_PEAK_MB, f"{peak:.0f} MB <= {TARGET_PEAK_MB:.0f} MB"),
        ("import free of numba", not imported_numba, ""),
    ]
    if source.startswith("compiled"):
        verdict.append(("first compile", first_s <= TARGET_COMPILE, f"{first_s:.1f} s <= {TARGET_COMPILE:.0f} s"))
    for name, ok, detail in verdict:
        print(f"  {'PASS' if ok else 'MISS'}  {name} {detail}")
        harness.emit(f"verdict: {name}", passed=ok, detail=detail)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
