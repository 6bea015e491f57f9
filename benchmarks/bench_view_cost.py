"""The candidates' view cost (the samples outside each candidate's lens): the numba kernel
against the NumPy computation it replaced, in the same run.

    python benchmarks/bench_view_cost.py [--runs 3]

On the bundled example trials in their default lab (1 cm map, 0.1 m candidate spacing,
the default lens): every candidate's weighted count of samples outside its view, timed
warm (median of ``--runs``), the two results checked equal.
"""

from __future__ import annotations

import math

import harness
import numpy as np

from camplace.commands._inputs import read_trials
from camplace.commands.options import TrialSelection
from camplace.commands.preview import blank_map
from camplace.mapping.occlusion import lab_for
from camplace.optimise import build_candidates
from camplace.optimise.fov import ViewCost, _level_frames


def numpy_events(view: ViewCost, positions, frames, fov_rect, max_range, block: int = 64) -> np.ndarray:
    """The NumPy computation ``ViewCost`` used before its kernel: candidates in blocks of
    ``block``, every sample at once."""
    out = np.zeros(len(positions))
    circle = view.fov_deg is not None and view.fov_deg < 360
    cos_half = math.cos(math.radians(view.fov_deg) / 2.0) if circle else -2.0
    tan_h, tan_v = (math.tan(math.radians(float(a)) / 2.0) for a in fov_rect) if fov_rect is not None else (0.0, 0.0)
    for a in range(0, len(positions), block):
        b = min(len(positions), a + block)
        ray = view.points[None, :, :] - positions[a:b, None, :]
        d = np.linalg.norm(ray, axis=2)
        z = np.einsum("bnk,bk->bn", ray, frames[a:b, :, 2])
        outside = np.zeros(d.shape, dtype=bool)
        if circle:
            outside |= z < cos_half * d
        if fov_rect is not None:
            x = np.einsum("bnk,bk->bn", ray, frames[a:b, :, 0])
            y = np.einsum("bnk,bk->bn", ray, frames[a:b, :, 1])
            outside |= ~((z > 0) & (np.abs(x) <= tan_h * z) & (np.abs(y) <= tan_v * z))
        if max_range is not None:
            outside |= d > max_range
        out[a:b] = outside.astype(np.float64) @ view.weight
    return out


def main(argv=None) -> int:
    args = harness.parse(harness.parser(__doc__.splitlines()[0], runs=3), argv)
    trials = read_trials(harness.EXAMPLE_TRIALS, None, TrialSelection())
    lab = lab_for(trials)
    coarse, blank = blank_map(lab)
    cands = build_candidates(blank, coarse, lab.mounting.spacing)
    view = ViewCost.of_lab(trials, lab)
    target = lab.aim_point()
    axis = target - cands.position
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    frames = _level_frames(axis, lab.up)
    view.events(cands.position[:2], target)  # compile
    t_new, _ = harness.median_time(lambda: view.events(cands.position, target), args.runs)
    t_old, _ = harness.median_time(lambda: numpy_events(view, cands.position, frames, view.fov_rect_deg, view.max_range), args.runs)
    new = view.events(cands.position, target)
    old = numpy_events(view, cands.position, frames, view.fov_rect_deg, view.max_range)
    np.testing.assert_allclose(new, old, rtol=1e-12)
    print(f"load average {harness.load_average()}")
    print(
        f"{cands.n:,} candidates x {len(view.points):,} samples: kernel {t_new:.3f} s, NumPy {t_old:.3f} s, "
        f"ratio {harness.ratio(t_new, t_old):.3f}; the costs agree to 1e-12"
    )
    harness.emit(
        "view_cost", candidates=cands.n, samples=len(view.points), kernel_s=t_new, numpy_s=t_old, ratio=harness.ratio(t_new, t_old)
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
