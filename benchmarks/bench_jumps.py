"""Benchmark: what the predicted trajectory jumps cost beside one ``evaluate``.

    python benchmarks/bench_jumps.py [--runs 5] [--cases example,gait] [--json]

Cases: ``example``, the ten cameras of ``examples/calibration/gait-lab.xcp`` in
``examples/calibration/lab.yaml`` on the bundled trials (walk01, walk02, stairs01);
``gait``, the eight cameras of ``configs/gait-lab.yaml`` on ``Gait - CGM2 1.c3d`` (the
real recordings, skipped when absent).  Per case, after one warm-up evaluate (the numba
kernels compiled): the median over ``--runs`` of one :func:`camplace.run_evaluate` of
the layout on the trials (map, scores, the visibility test, the failure of one camera
and the jumps; no output files), of the visibility test alone, and of the jump figures
from that visibility (:func:`camplace.visibility.jumps.layout_jumps`: the changes, their
positions, the batched covariances, the figures); the ratio jumps / evaluate in the
same run, and the load average (the machine is shared).
"""

from __future__ import annotations

import harness
from harness import median_time, ratio

EXAMPLES = harness.ROOT / "examples"


def _cases(names):
    out = []
    for name in names:
        if name == "example":
            out.append(
                (
                    name,
                    EXAMPLES / "calibration" / "gait-lab.xcp",
                    EXAMPLES / "calibration" / "lab.yaml",
                    [EXAMPLES / "trials" / f"{t}.c3d" for t in ("walk01", "walk02", "stairs01")],
                )
            )
        elif name == "gait":
            path = harness.REAL / harness.GAIT_CGM2
            if not path.is_file():
                print(f"gait: {path} not found (the real recordings are not on this machine): skipped")
                continue
            lab = harness.CONFIGS / "gait-lab.yaml"
            out.append((name, lab, lab, [path]))
        else:
            raise SystemExit(f"bench_jumps: unknown case {name!r}; expected example or gait")
    return out


def main(argv=None) -> int:
    import warnings

    from camplace import load_lab, load_trial, read_layout, run_evaluate
    from camplace.optimise.failure import layout_visibility
    from camplace.visibility.jumps import layout_jumps

    p = harness.parser(__doc__.splitlines()[0], runs=5)
    p.add_argument("--cases", default="example,gait", help="comma-separated: example, gait")
    args = harness.parse(p, argv)
    print(f"load average at the start: {harness.load_average()}")
    for name, layout_path, lab_path, trial_paths in _cases(args.cases.split(",")):
        lab = load_lab(str(lab_path))
        layout = read_layout(str(layout_path), lab).layout
        trials = [load_trial(str(t), lab) for t in trial_paths]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")

            def evaluate():
                return run_evaluate(str(layout_path), [str(t) for t in trial_paths], lab=str(lab_path))

            evaluate()  # compile the kernels
            t_eval, _ = median_time(evaluate, args.runs)
        vis = layout_visibility(layout, trials, lab)
        t_vis, _ = median_time(lambda: layout_visibility(layout, trials, lab), args.runs)
        fig = layout_jumps(vis, layout, trials, lab)
        t_jumps, _ = median_time(lambda: layout_jumps(vis, layout, trials, lab), max(args.runs, 20))
        samples = vis.n_frames * vis.n_markers
        print(
            f"{name}: {len(layout.cameras)} cameras, {vis.n_frames} frames x {vis.n_markers} markers, "
            f"{fig.transitions + fig.unreconstructed} changes of camera set; evaluate {t_eval:.3f} s, visibility {t_vis:.3f} s, "
            f"jumps {1000 * t_jumps:.1f} ms = {100 * ratio(t_jumps, t_eval):.2f}% of evaluate "
            f"({100 * ratio(t_jumps, t_vis):.2f}% of the visibility test); load {harness.load_average()}"
        )
        harness.emit(
            name,
            cameras=len(layout.cameras),
            marker_frames=samples,
            changes=fig.transitions + fig.unreconstructed,
            evaluate_s=t_eval,
            visibility_s=t_vis,
            jumps_s=t_jumps,
            jumps_over_evaluate=ratio(t_jumps, t_eval),
            jumps_over_visibility=ratio(t_jumps, t_vis),
            load=harness.load_average(),
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
