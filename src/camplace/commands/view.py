"""``camplace view``: load a lab, trials, map and layouts once, for the 3-D view."""

from __future__ import annotations

from typing import Sequence

from camplace.commands.options import MapOptions, ScoreOptions, TrialSelection, VisibilityOptions

#: Cameras placed (by ``camplace solve``) when neither a layout nor lab cameras are given.
START_CAMERAS = 3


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
):
    """What ``camplace view`` computes before it serves the page: a
    :class:`~camplace.app.session.ViewSession` editing the first of ``layouts`` (layout
    files, lab files with cameras, or Layouts; none: the lab's cameras, else the
    ``cameras`` that ``camplace solve`` recommends).

    The map is that of the trials (or ``map_file``, made with the same lab), with the
    body segments that ``camplace compare`` uses; cameras are scored on it as
    ``camplace evaluate`` scores them (``score``) and their visibility predicted as
    ``compare`` predicts it (``predict``: field of view, merge margin, lost rule).
    """
    from dataclasses import replace

    from camplace.assess.compare import body_segments, load_layouts
    from camplace.errors import ConfigError
    from camplace.model import Layout
    from camplace.mapping.room import default_lab
    from camplace.mapping.occlusion import map_for
    from camplace.app.session import Figures, ViewSession
    from camplace.commands._inputs import default_lab_note, read_lab, read_map, read_trials, with_volume

    if not trials:
        raise ConfigError("view: no trials given; expected C3D files (the view shows what the cameras lose on them)")
    labo = read_lab(lab)
    if labo is not None:
        labo = with_volume(labo, mapping, lab)
    omap = read_map(map_file, labo, mapping.layers) if map_file is not None else None
    loaded = read_trials(trials, labo, select)
    notes = []
    if labo is None:
        labo = with_volume(default_lab(loaded), mapping, None)
        notes.append(default_lab_note(labo).replace(" (see lab-default.yaml in the output folder)", ""))
    score.check_for(labo)
    segments = [body_segments(t, labo.body) for t in loaded]
    given = segments if all(s is not None for s in segments) else None
    _, omap = map_for(
        loaded if omap is None else omap, labo, weights=mapping.weights, normalise=mapping.normalise, layers=mapping.layers,
        segments=given, progress=progress,
    )
    notes.extend(omap.notes)
    figures = Figures(
        labo, loaded, omap, segments, fov_deg=predict.fov, merge_margin_deg=predict.merge_margin_deg, lost=predict.lost,
        **score.evaluate_kwargs(),
    )
    if layouts:
        found, sources = load_layouts(layouts, labo)
    elif labo.cameras:
        found, sources = [Layout(labo.cameras, name=labo.name or "lab cameras")], [labo.source]
    else:
        from camplace.optimise import solve_layout

        solved = solve_layout(omap, labo, cameras, alternatives=0, **score.evaluate_kwargs())
        found, sources = [replace(solved, name="recommended")], [""]
        notes.append(f"no layout given and the lab has no cameras: starting from the {cameras} that camplace solve recommends")
    session = ViewSession(figures, list(found), list(sources), notes=tuple(notes), fov_deg=predict.fov, score=score)
    return session
