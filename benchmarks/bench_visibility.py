"""Benchmark: predicted visibility of a full real trial from 8 cameras.

    /work/venv/bin/python benchmarks/bench_visibility.py [TRIAL.c3d] [--runs 7] [--cameras 8]

Workload: ``Gait - CGM2 1.c3d`` (49 markers, 344 frames: 1176 marker pairs a frame) seen
from the 8 cameras of ``configs/gait-lab.yaml``.  Prints the first call (numba compile,
or loading the cache), the median and spread of several warm runs of
:func:`camplace.visibility.visibility`, and the ratio against the naive pair-by-pair
loop of ``tests/twins/visibility.py`` run in this process on a frame subset and
extrapolated; checks that both give the same states on that subset.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

DEFAULT_TRIAL = ROOT.parent / "shared/data/c3d/cgm2-web-report-uploader/TestFiles/ClinicalGaitExample/Gait - CGM2 1.c3d"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("trial", nargs="?", default=str(DEFAULT_TRIAL))
    ap.add_argument("--runs", type=int, default=7)
    ap.add_argument("--cameras", type=int, default=8)
    ap.add_argument("--naive-frames", type=int, default=4, help="frames for the naive loop (extrapolated)")
    args = ap.parse_args(argv)

    import warnings

    import camplace
    from twins import visibility as naive_visibility
    from camplace.model import Layout
    from camplace.visibility import predict_states, visibility

    lab = camplace.load_lab(ROOT / "configs/gait-lab.yaml")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", camplace.CamplaceWarning)
        trial = camplace.load_trial(args.trial, lab)
    layout = Layout(cameras=lab.cameras[: args.cameras], name="gait-lab")
    print(f"trial {trial.name}: {trial.n_frames} frames x {trial.n_markers} markers, {len(layout)} cameras, "
          f"{trial.n_frames * trial.n_markers * (trial.n_markers - 1) // 2 * len(layout):,} (camera, frame, pair) tests")

    t0 = time.perf_counter()
    v = visibility(layout, trial, warn=False)
    first = time.perf_counter() - t0
    times = []
    for _ in range(args.runs):
        t0 = time.perf_counter()
        v = visibility(layout, trial, warn=False)
        times.append(time.perf_counter() - t0)
    med = statistics.median(times)
    print(f"first call (compile or cache load): {first:.3f} s")
    print(f"warm visibility(): median {1000 * med:.1f} ms over {args.runs} runs (min {1000 * min(times):.1f}, max {1000 * max(times):.1f})")

    # the kernel alone, without the Visibility bookkeeping
    cams = layout.positions
    kt = []
    for _ in range(args.runs):
        t0 = time.perf_counter()
        predict_states(cams, trial.positions, trial.radius)
        kt.append(time.perf_counter() - t0)
    print(f"kernel alone (predict_states): median {1000 * statistics.median(kt):.1f} ms")

    sub = slice(0, args.naive_frames)
    t0 = time.perf_counter()
    slow = naive_visibility.states(cams, trial.positions[sub], trial.radius)
    naive = time.perf_counter() - t0
    fast = predict_states(cams, trial.positions[sub], trial.radius)
    agree = int(np.count_nonzero(slow == fast))
    naive_full = naive * trial.n_frames / args.naive_frames
    print(f"naive loop: {naive:.2f} s for {args.naive_frames} frames -> about {naive_full:.0f} s for the trial; "
          f"ratio {naive_full / med:,.0f}x")
    print(f"agreement on the subset: {agree} of {slow.size} (camera, frame, marker) states equal")
    s = v.summary()
    lost = np.mean([c["frames_losing_a_marker_pct"] for c in s["cameras"]])
    print(f"(sanity) mean % frames losing a marker per camera: {lost:.1f}%")
    return 0 if agree == slow.size else 1


if __name__ == "__main__":
    sys.exit(main())
