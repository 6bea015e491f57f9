"""``camplace solve``: recommend where K cameras go."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

from .. import __version__
from ..model import Lab, Layout, OcclusionMap, Trial
from ._inputs import map_inputs, view_cost
from ._outputs import LAB_DEFAULT, body_words, lab_default_text, results
from .options import STATISTICS, MapOptions, ScoreOptions, SolveOptions, TrialSelection

#: What ``run_solve`` and ``run_evaluate`` write into ``out``.
OUTPUTS = ("map.png", "plan.png", "occlusion.npz", "layout.yaml", "report.html", LAB_DEFAULT)


@dataclass(frozen=True)
class SolveResult:
    """What :func:`run_solve` (or :func:`~camplace.commands.run_evaluate`) did.

    ``layout`` the recommended (or scored) layout, its ``solver`` dict holding status,
    objective, gap, alternatives...; ``elapsed`` [s] the solve (or scoring) time;
    ``inputs`` the report's inputs table; ``trials`` empty when a map file was given.
    """

    lab: Lab
    trials: tuple[Trial, ...]
    omap: OcclusionMap
    layout: Layout
    elapsed: float
    inputs: dict
    notes: tuple[str, ...] = ()
    written: tuple[Path, ...] = field(default_factory=tuple)


def _model_words(lab: Lab) -> str:
    from ..visibility.predict import view_text

    return view_text(lab.camera.fov_deg, lab.camera.max_range)


def report_inputs(lab: Lab, omap: OcclusionMap, select: TrialSelection, map_arg, fov=None) -> dict:
    """The inputs table of a solve or evaluate report."""
    import os

    inputs = {
        "lab": lab.source or "default lab around the recorded movement",
        "trials": ", ".join(t[1] or t[0] for t in omap.trials),
        **select.report(),
        "map cell [m]": next(iter(omap.surfaces.values())).surface.cell,
        "cones": f"{omap.n_cones:,}",
        "layers counted": ", ".join(omap.layers),
        "body template": body_words(omap),
        "field of view [°]": "unlimited" if fov is None else f"{fov:g} (candidates pay for the samples outside it)",
        **({"default camera model": f"{_model_words(lab)} (candidates and cameras without their own; "
            "candidates pay for the samples outside it)"} if lab.camera.is_set else {}),
        "normalised": omap.normalised,
        "camplace": __version__,
    }
    if map_arg is not None:
        inputs["map"] = os.fspath(map_arg) if not isinstance(map_arg, OcclusionMap) else "given"
    return inputs


def run_solve(
    trials: Sequence = (),
    *,
    request: SolveOptions,
    lab=None,
    map_file=None,
    select: TrialSelection = TrialSelection(),
    mapping: MapOptions = MapOptions(),
    score: ScoreOptions = ScoreOptions(),
    out=None,
    progress=None,
) -> SolveResult:
    """What ``camplace solve`` does: map (or read a map), solve, and given ``out`` write
    ``layout.yaml``, ``report.html``, ``map.png``, ``plan.png``, ``occlusion.npz`` (and
    ``lab-default.yaml``) as one set.

    Parameters
    ----------
    trials : sequence of path or Trial
        C3D files; none when ``map_file`` is given.
    request : SolveOptions
        Cameras, kept ones, solver, time limit, alternatives.
    lab : path, Lab or None
        The lab (needed with ``map_file``); None for a default lab around the movement.
    map_file : path or OcclusionMap, optional
        A map from ``camplace map`` instead of the trials.
    select, mapping, score
        Trial selection; map options; candidate spacing, statistic and separation.
    out : path, optional
        Results folder, replaced as a unit.
    progress : callable(done, total, what), optional
        Called as frames are mapped.
    """
    from ..optimise import solve_layout

    inputs, omap = map_inputs(trials, lab, map_file, select, mapping, score, progress)
    view = view_cost(score, mapping, inputs, omap)
    t0 = time.perf_counter()
    layout = solve_layout(
        omap, inputs.lab, request.cameras, keep=request.keep, min_separation_deg=score.min_separation,
        separation=score.separation, spacing=score.spacing, statistic=score.statistic, solver=request.solver,
        time_limit=request.time_limit, alternatives=request.alternatives, view=view,
    )
    elapsed = time.perf_counter() - t0
    table = report_inputs(inputs.lab, omap, select, map_file, score.fov)
    written = ()
    if out is not None:
        written = write_solve_outputs(
            out, omap, inputs.lab, layout, table, "camplace: recommended camera layout", mapping.scale,
            trials=inputs.trials, fov=score.fov,
        )
    return SolveResult(inputs.lab, inputs.trials, omap, layout, elapsed, table, inputs.notes, written)


def camera_losses(layout: Layout, trials: Sequence[Trial], lab: Lab, fov=None) -> dict:
    """Camera name -> :class:`~camplace.explain.Explanation`: which markers each camera
    of ``layout`` loses over ``trials`` and why (empty without trials)."""
    if not trials:
        return {}
    from ..body import segments_for
    from ..explain import explain

    segments = [segments_for(t, lab.body) for t in trials]
    target = layout.target if layout.target is not None else lab.aim_point()
    return {
        cam.name: explain(cam.position, list(trials), lab, segments=segments, target=target, fov_deg=fov, camera=cam)
        for cam in layout.cameras
    }


def write_solve_outputs(
    out, omap: OcclusionMap, lab: Lab, layout: Layout, inputs: dict, title: str, scale: str, *, trials=(), fov=None
) -> tuple[Path, ...]:
    """The results folder of ``solve`` and ``evaluate``, written as one set.  With
    ``trials``, the report lists the markers each camera loses most, with the cause."""
    from ..io.layout import save_layout
    from ..io.mapfile import save_map
    from ..optimise import build_candidates
    from ..plots import plot_map, plot_top_view
    from ..report import png_bytes, solve_report

    cands = build_candidates(omap, lab, layout.solver.get("spacing"), statistic=layout.solver.get("statistic", STATISTICS[0]))
    cand_surfaces = [cands.surface_of(i) for i in range(cands.n)]
    figs = {
        "map": png_bytes(
            plot_map(omap, cameras=layout.cameras, candidates=(cands.position, cand_surfaces), zones=lab.mounting.exclude,
                     obstacles=lab.obstacles, scale=scale)
        ),
        "plan": png_bytes(plot_top_view(lab, [layout], target=layout.target)),
    }
    html = solve_report(omap, lab, layout, figures=figs, inputs=inputs, title=title, losses=camera_losses(layout, trials, lab, fov))
    with results(out) as s:
        s.write_bytes("map.png", figs["map"])
        s.write_bytes("plan.png", figs["plan"])
        save_map(omap, s.path("occlusion.npz"))
        save_layout(layout, s.path("layout.yaml"), lab, inputs)
        s.write_text("report.html", html)
        if lab.is_default:
            s.write_text(LAB_DEFAULT, lab_default_text(lab))
    return tuple(s.final(n) for n in s.names)
