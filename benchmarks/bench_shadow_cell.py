"""The shadow layers (body, facing, obstacles) on their own cell: what a coarser cell
costs in candidate costs and recommended layouts, and what it saves in time.

    python benchmarks/bench_shadow_cell.py [--runs 3] [--cells 0.02,0.03,0.04,0.05,0.06] [--only NAME]

Three labs: the bundled example trials in their default lab (1 cm), the gait lab
(``configs/gait-lab.yaml``, its cameras left out, on ``Gait - CGM2 1`` and ``2``) and
the sports hall (``configs/sports-lab.yaml``, 2 cm, on the bundled trials).  For each,
the reference is every layer on the map's own cell (``grid.shadow_cell`` = ``grid.cell``);
then for each shadow cell: the largest change of a candidate's cost as a share of the
reference costs' range (the goal: at most 1 %), whether the summed-occlusion layouts for
K = 3 and 6 are the reference's (the same candidate positions), and the time of the shadow
layers against the merges layer of the same map, each the median of ``--runs`` warm runs
in the same process (the goal: at most 2).
"""

from __future__ import annotations

from dataclasses import replace

import harness
import numpy as np

from camplace.commands._inputs import read_lab, read_trials
from camplace.commands.options import TrialSelection
from camplace.mapping.occlusion import lab_for, occlusion_map
from camplace.optimise import build_candidates
from camplace.optimise.dispatch import solve

SHADOW_LAYERS = ("body", "facing", "obstacles")


def cases(only: str | None):
    out = []
    if only in (None, "example"):
        trials = read_trials(harness.EXAMPLE_TRIALS, None, TrialSelection())
        out.append(("bundled example", lab_for(trials), trials))
    if only in (None, "gait"):
        paths = [harness.real_trial()]
        second = harness.REAL / harness.GAIT_CGM2.replace("1.c3d", "2.c3d")
        if second.is_file():
            paths.append(second)
        lab = replace(read_lab(harness.CONFIGS / "gait-lab.yaml"), cameras=())
        out.append(("gait lab", lab, read_trials(paths, lab, TrialSelection())))
    if only in (None, "sports"):
        lab = replace(read_lab(harness.CONFIGS / "sports-lab.yaml"), cameras=())
        out.append(("sports lab", lab, read_trials(harness.EXAMPLE_TRIALS, lab, TrialSelection())))
    return out


def layout_key(layout) -> tuple:
    return tuple(sorted(tuple(np.round(c.position, 3)) for c in layout.cameras if not c.kept))


def main(argv=None) -> int:
    p = harness.parser(__doc__.splitlines()[0], runs=3)
    p.add_argument("--cells", default="0.02,0.03,0.04,0.05,0.06", help="shadow cells [m] to try (default 0.02 to 0.06)")
    p.add_argument("--only", choices=("example", "gait", "sports"), help="one lab only")
    p.add_argument("--cameras", default="3,6", help="layout sizes compared (default 3,6)")
    args = harness.parse(p, argv)
    cells = [float(c) for c in args.cells.split(",")]
    ks = [int(k) for k in args.cameras.split(",")]
    print(f"load average {harness.load_average()}")
    for name, lab0, trials in cases(args.only):
        base = replace(lab0, shadow_cell=lab0.cell)
        t_merges, _ = harness.median_time(lambda: occlusion_map(trials, base, layers="merges"), args.runs)
        t_ref, _ = harness.median_time(lambda: occlusion_map(trials, base, layers=SHADOW_LAYERS), args.runs)
        ref = occlusion_map(trials, base)
        spacing = base.mounting.spacing
        c_ref = build_candidates(ref, base, spacing).cost
        span = float(np.ptp(c_ref)) or 1.0
        ref_layouts = {k: layout_key(solve(ref, base, k, alternatives=0, time_limit=120)) for k in ks}
        print(
            f"\n{name}: map cell {base.cell:g} m, {len(trials)} trial(s), {sum(t.n_frames for t in trials)} frames; "
            f"merges {t_merges:.2f} s, shadow layers at the map cell {t_ref:.2f} s ({harness.ratio(t_ref, t_merges):.2f} x merges)"
        )
        print(f"  {'shadow cell':>11}  {'ratio':>5}  {'time [s]':>8}  {'x merges':>8}  {'max cost change':>15}  same layouts (K)")
        for cell in cells:
            lab = replace(base, shadow_cell=cell)
            if lab.shadow_ratio() == 1 and cell != base.cell:
                continue
            t, _ = harness.median_time(lambda: occlusion_map(trials, lab, layers=SHADOW_LAYERS), args.runs)
            omap = occlusion_map(trials, lab)
            cost = build_candidates(omap, lab, spacing).cost
            change = float(np.max(np.abs(cost - c_ref))) / span
            same = {k: layout_key(solve(omap, lab, k, alternatives=0, time_limit=120)) == ref_layouts[k] for k in ks}
            words = ", ".join(f"{k}: {'yes' if v else 'NO'}" for k, v in same.items())
            print(
                f"  {lab.shadow_ratio() * lab.cell:>9.2f} m  {lab.shadow_ratio():>5}  {t:>8.2f}  {harness.ratio(t, t_merges):>8.2f}  "
                f"{100 * change:>14.2f}%  {words}"
            )
            harness.emit(
                "shadow_cell",
                lab=name,
                shadow_cell=lab.shadow_ratio() * lab.cell,
                time_s=t,
                merges_s=t_merges,
                ratio_to_merges=harness.ratio(t, t_merges),
                max_cost_change_pct=100 * change,
                same_layouts={str(k): v for k, v in same.items()},
                load=harness.load_average(),
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
