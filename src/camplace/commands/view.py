"""``camplace view``: load a lab, trials, map and layouts once, for the 3-D view."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

from camplace.assess.compare import body_segments, load_layouts
from camplace.commands._inputs import check_unused_scheduler, load_inputs, map_trials, view_cost
from camplace.commands.options import MapOptions, ScoreOptions, TrialSelection, VisibilityOptions
from camplace.errors import ConfigError
from camplace.model import Lab, Layout, OcclusionMap, Segments, Trial
from camplace.optimise import solve_layout

#: Cameras placed (by ``camplace solve``) when neither a layout nor lab cameras are given.
START_CAMERAS = 3


@dataclass(frozen=True)
class ViewInputs:
    """What ``camplace view`` starts from: the lab, the trials with the body
    ``segments`` of each (None for a trial without), the map the cameras are scored on,
    the ``layouts`` to edit (the first first) and where each came from, the notes (the
    default lab, the body templates) and the options the figures are made with
    (``score``: as ``camplace evaluate`` scores; ``predict``: as ``compare`` predicts).
    :func:`camplace.app.session.open_session` makes the editing session of it."""

    lab: Lab
    trials: tuple[Trial, ...]
    segments: tuple[Segments | None, ...]
    omap: OcclusionMap
    layouts: tuple[Layout, ...]
    sources: tuple[str, ...]
    notes: tuple[str, ...] = ()
    score: ScoreOptions = ScoreOptions()
    predict: VisibilityOptions = VisibilityOptions()
    #: the marker samples outside each camera's view, as ``camplace evaluate`` counts
    #: them (:class:`camplace.optimise.fov.ViewCost`; None without a lens or ``--fov``)
    view: object = None


def run_view(
    layouts: Sequence = (),
    trials: Sequence = (),
    *,
    lab=None,
    map_file=None,
    select: TrialSelection = TrialSelection(),
    mapping: MapOptions = MapOptions(),
    score: ScoreOptions = ScoreOptions(),
    predict: VisibilityOptions = VisibilityOptions(),
    cameras: int = START_CAMERAS,
    progress=None,
) -> ViewInputs:
    """What ``camplace view`` computes before it serves the page: the
    :class:`ViewInputs` of the first of ``layouts`` (layout files, lab files with
    cameras, or Layouts; none: the lab's cameras, else the ``cameras`` that ``camplace
    solve`` recommends).

    The map is that of the trials (or ``map_file``, made with the same lab), with the
    body segments that ``camplace compare`` uses; cameras are scored on it as
    ``camplace evaluate`` scores them (``score``) and their visibility predicted as
    ``compare`` predicts it (``predict``: field of view, merge margin, lost rule).
    """
    if not trials:
        raise ConfigError("view: no trials given; expected C3D files (the view shows what the cameras lose on them)")
    # the view writes no results folder: the default lab's note points at none
    inputs = load_inputs(trials, lab, select, mapping, map_file=map_file, folder=False, fov=predict.fov, lens=predict.lens)
    used = inputs.lab
    score.check_for(used)
    segments = tuple(body_segments(t, used.body) for t in inputs.trials)
    if inputs.omap is None:
        # the map counts the same segments the visibility test uses
        given = list(segments) if all(s is not None for s in segments) else None
        inputs, omap = map_trials(inputs, select, mapping, progress, segments=given)
    else:
        check_unused_scheduler(mapping, used)
        omap = inputs.omap
        inputs = replace(inputs, notes=inputs.notes + omap.notes)
    notes = inputs.notes
    view = view_cost(score, mapping, inputs, omap)
    if layouts:
        found, sources = load_layouts(layouts, used)
    elif used.cameras:
        found, sources = [Layout(used.cameras, name=used.name or "lab cameras")], [used.source]
    else:
        solved = solve_layout(omap, used, cameras, alternatives=0, view=view, **score.evaluate_kwargs())
        found, sources = [replace(solved, name="recommended")], [""]
        notes = notes + (f"no layout given and the lab has no cameras: starting from the {cameras} that camplace solve recommends",)
    return ViewInputs(used, inputs.trials, segments, omap, tuple(found), tuple(sources), notes, score, predict, view)
