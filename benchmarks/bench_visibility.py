"""Benchmark: predicted visibility of a full real trial from 8 cameras.

    /work/venv/bin/python benchmarks/bench_visibility.py [TRIAL.c3d] [--runs 7] [--cameras 8]

Workload: ``Gait - CGM2 1.c3d`` (49 markers, 344 frames: 1176 marker pairs a frame) seen
from the 8 cameras of ``configs/gait-lab.yaml``.  Prints the first call (numba compile,
or loading the cache), the median and spread of several warm runs of
:func:`camplace.visibility.visibility`, and the ratio against the naive pair-by-pair
loop of ``benchmarks/naive_visibility.py`` run in this process on a frame subset and
extrapolated; checks that both give the same states on that subset.

The body case: the same layout and trial with 15 body segments (head, trunk, pelvis,
upper arms, forearms, thighs, shanks, feet, hand-placed from the Plug-in Gait markers
below, present wherever their markers are) and one obstacle; prints its median and its
ratio to the merges-only case of the same run, and checks it against the twin too.

The camera-model case: each camera a 56° x 46° sensor aimed at the target with a 6 m
range (the lab's default camera model); the kernel's median against the unlimited view
of the same run, and the twin on the subset.
"""

from __future__ import annotations

import sys
import time

import harness
import numpy as np


def main(argv=None) -> int:
    ap = harness.parser(__doc__.splitlines()[0], runs=7, runs_help="warm runs of each case")
    ap.add_argument("trial", nargs="?", help="the trial (default: Gait - CGM2 1.c3d of the real recordings)")
    ap.add_argument("--cameras", type=int, default=8)
    ap.add_argument("--naive-frames", type=int, default=4, help="frames for the naive loop (extrapolated)")
    args = harness.parse(ap, argv)
    args.trial = args.trial or str(harness.real_trial())

    import warnings

    import naive_visibility

    import camplace
    from camplace.model import Layout
    from camplace.visibility import predict_states, visibility

    lab = camplace.load_lab(harness.CONFIGS / "gait-lab.yaml")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", camplace.CamplaceWarning)
        trial = camplace.load_trial(args.trial, lab)
    layout = Layout(cameras=lab.cameras[: args.cameras], name="gait-lab")
    print(
        f"trial {trial.name}: {trial.n_frames} frames x {trial.n_markers} markers, {len(layout)} cameras, "
        f"{trial.n_frames * trial.n_markers * (trial.n_markers - 1) // 2 * len(layout):,} (camera, frame, pair) tests"
    )

    t0 = time.perf_counter()
    v = visibility(layout, trial, warn=False)
    first = time.perf_counter() - t0
    med, times = harness.median_time(lambda: visibility(layout, trial, warn=False), args.runs)
    print(f"first call (compile or cache load): {first:.3f} s")
    print(f"warm visibility(): median {1000 * med:.1f} ms over {args.runs} runs (min {1000 * min(times):.1f}, max {1000 * max(times):.1f})")
    harness.emit("first call", seconds=first)
    harness.emit("warm visibility()", median_s=med, min_s=min(times), max_s=max(times), times_s=times)

    # the kernel alone, without the Visibility bookkeeping
    cams = layout.positions
    kernel_med, _ = harness.median_time(lambda: predict_states(cams, trial.positions, trial.radius), args.runs)
    print(f"kernel alone (predict_states): median {1000 * kernel_med:.1f} ms")
    harness.emit("kernel alone", median_s=kernel_med)

    sub = slice(0, args.naive_frames)
    t0 = time.perf_counter()
    slow = naive_visibility.states(cams, trial.positions[sub], trial.radius)
    naive = time.perf_counter() - t0
    fast = predict_states(cams, trial.positions[sub], trial.radius)
    agree = int(np.count_nonzero(slow == fast))
    naive_full = naive * trial.n_frames / args.naive_frames
    print(
        f"naive loop: {naive:.2f} s for {args.naive_frames} frames -> about {naive_full:.0f} s for the trial; "
        f"ratio {naive_full / med:,.0f}x"
    )
    print(f"agreement on the subset: {agree} of {slow.size} (camera, frame, marker) states equal")
    harness.emit(
        "naive loop",
        seconds=naive,
        frames=args.naive_frames,
        extrapolated_s=naive_full,
        ratio=harness.ratio(naive_full, med),
        agree=agree,
        states=slow.size,
    )
    s = v.summary()
    lost = np.mean([c["frames_losing_a_marker_pct"] for c in s["cameras"]])
    print(f"(sanity) mean % frames losing a marker per camera: {lost:.1f}%")

    # -- the body case: the same layout with 15 segments and an obstacle
    from camplace.model import Obstacle

    seg = plug_in_gait_segments(trial)
    obstacles = (Obstacle("stairs", "box", [4.3, -0.5, 0.0], [5.3, 1.0, 0.8]),)
    print(f"body case: {seg.n_segments} segments ({seg.present.mean():.0%} present), {len(obstacles)} obstacle")
    vb = visibility(layout, trial, segments=seg, obstacles=obstacles, warn=False)  # compile the body kernels
    # merges only and with the body, alternating, in this run; wall and CPU time (on a
    # shared machine the CPU time of this process is the steadier figure)
    bt, mt, bc, mc, kb, km = [], [], [], [], [], []
    for _ in range(args.runs):
        for wall, cpu, kw in ((bt, bc, dict(segments=seg, obstacles=obstacles)), (mt, mc, {})):
            t0, c0 = time.perf_counter(), time.process_time()
            visibility(layout, trial, warn=False, **kw)
            wall.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
        for kt_, kw in ((kb, dict(segments=seg, obstacles=obstacles)), (km, {})):
            t0 = time.perf_counter()
            predict_states(cams, trial.positions, trial.radius, **kw)
            kt_.append(time.perf_counter() - t0)
    med = harness.median
    print(
        f"warm visibility() with the body: median {1000 * med(bt):.1f} ms wall (min {1000 * min(bt):.1f}, max {1000 * max(bt):.1f}), "
        f"{1000 * med(bc):.1f} ms CPU; merges only in the same run: {1000 * med(mt):.1f} ms wall, {1000 * med(mc):.1f} ms CPU; "
        f"ratio {med(bt) / med(mt):.2f} wall, {med(bc) / med(mc):.2f} CPU"
    )
    print(f"kernel alone: with the body {1000 * med(kb):.1f} ms, merges only {1000 * med(km):.1f} ms; ratio {med(kb) / med(km):.2f}")
    harness.emit(
        "body case",
        wall_median_s=med(bt),
        cpu_median_s=med(bc),
        merges_wall_median_s=med(mt),
        merges_cpu_median_s=med(mc),
        ratio_wall=harness.ratio(med(bt), med(mt)),
        ratio_cpu=harness.ratio(med(bc), med(mc)),
        kernel_ratio=harness.ratio(med(kb), med(km)),
    )
    t = vb.summary()["totals"]
    print(
        f"(sanity) lost samples by cause: {t['lost_samples']}; marker-frames seen by < 2 cameras: "
        f"{t['marker_frames_below_2']} (merges only: {s['totals']['marker_frames_below_2']}), < 3: {t['marker_frames_below_3']}"
    )
    sub_seg = type(seg)(seg.names, seg.start[sub], seg.end[sub], seg.radius, seg.defines)
    slow_b = naive_visibility.states(cams, trial.positions[sub], trial.radius, segments=sub_seg, obstacles=obstacles)
    fast_b = predict_states(cams, trial.positions[sub], trial.radius, segments=sub_seg, obstacles=obstacles)
    agree_b = int(np.count_nonzero(slow_b == fast_b))
    print(f"agreement with the body on the subset: {agree_b} of {slow_b.size} states equal")
    harness.emit("body case agreement", agree=agree_b, states=slow_b.size)

    # -- the camera-model case: each camera a 56 x 46 degree sensor aimed at the target, 6 m range
    from dataclasses import replace

    from camplace.model import CameraModel
    from camplace.visibility.predict import camera_views

    model_lab = replace(lab, camera=CameraModel((56.0, 46.0), 6.0))
    views = camera_views(layout, model_lab)
    view_kw = dict(rotations=views.rotations, fov_rect_deg=views.fov_rect_deg, max_range=views.max_range)
    kv, kp = [], []
    for _ in range(args.runs):
        for kt_, kw in ((kv, view_kw), (kp, {})):
            t0 = time.perf_counter()
            predict_states(cams, trial.positions, trial.radius, **kw)
            kt_.append(time.perf_counter() - t0)
    vm = visibility(layout, trial, lab=model_lab, warn=False)
    print(
        f"camera-model case ({views.texts[0]}): kernel median {1000 * med(kv):.1f} ms, unlimited view in the same run "
        f"{1000 * med(kp):.1f} ms; ratio {med(kv) / med(kp):.2f}; lost outside the view: {vm.summary()['totals']['lost_samples']['outside']:,} samples"
    )
    slow_v = naive_visibility.states(cams, trial.positions[sub], trial.radius, **view_kw)
    fast_v = predict_states(cams, trial.positions[sub], trial.radius, **view_kw)
    agree_v = int(np.count_nonzero(slow_v == fast_v))
    print(f"agreement with the camera model on the subset: {agree_v} of {slow_v.size} states equal")
    harness.emit(
        "camera-model case",
        kernel_median_s=med(kv),
        unlimited_median_s=med(kp),
        ratio=harness.ratio(med(kv), med(kp)),
        agree=agree_v,
        states=slow_v.size,
    )
    return 0 if agree == slow.size and agree_b == slow_b.size and agree_v == slow_v.size else 1


#: (name, from markers, to markers, radius [m]): adult radii, ends from the Plug-in Gait
#: markers (a rough hand-made body for the benchmark; camplace.body has the real templates).
PIG_SEGMENTS = (
    ("head", ("LFHD", "RFHD"), ("LBHD", "RBHD"), 0.09),
    ("trunk", ("C7", "CLAV"), ("T10", "STRN"), 0.14),
    ("pelvis", ("LASI", "RASI"), ("LPSI", "RPSI"), 0.11),
    ("left upper arm", ("LSHO",), ("LELB",), 0.05),
    ("left forearm", ("LELB",), ("LWRA", "LWRB"), 0.04),
    ("right upper arm", ("RSHO",), ("RELB",), 0.05),
    ("right forearm", ("RELB",), ("RWRA", "RWRB"), 0.04),
    ("left thigh", ("LASI", "LPSI"), ("LKNE",), 0.08),
    ("left shank", ("LKNE",), ("LANK",), 0.05),
    ("left foot", ("LHEE",), ("LTOE",), 0.04),
    ("right thigh", ("RASI", "RPSI"), ("RKNE",), 0.08),
    ("right shank", ("RKNE",), ("RANK",), 0.05),
    ("right foot", ("RHEE",), ("RTOE",), 0.04),
    ("left hand", ("LWRA", "LWRB"), ("LFIN",), 0.035),
    ("right hand", ("RWRA", "RWRB"), ("RFIN",), 0.035),
)


def plug_in_gait_segments(trial):
    """:data:`PIG_SEGMENTS` for a trial (each end the mean of its markers; NaN where one
    is missing)."""
    from camplace.model import Segments

    index = {label.rsplit(":", 1)[-1]: k for k, label in enumerate(trial.labels)}
    specs = [sp for sp in PIG_SEGMENTS if all(m in index for m in sp[1] + sp[2])]
    pos = trial.positions

    def ends(markers):
        return pos[:, [index[m] for m in markers]].mean(axis=1)  # NaN if any is missing

    start = np.stack([ends(sp[1]) for sp in specs], axis=1)
    end = np.stack([ends(sp[2]) for sp in specs], axis=1)
    defines = np.zeros((len(specs), trial.n_markers), dtype=bool)
    for k, sp in enumerate(specs):
        defines[k, [index[m] for m in sp[1] + sp[2]]] = True
    return Segments(tuple(sp[0] for sp in specs), start, end, [sp[3] for sp in specs], defines)


if __name__ == "__main__":
    sys.exit(main())
