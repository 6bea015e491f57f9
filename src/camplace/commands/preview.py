"""``camplace preview``: draw a lab config before any trial is mapped, and, given trials,
the movement inside its room with the share of marker samples outside it."""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from camplace.commands._inputs import load_inputs, read_lab
from camplace.commands._outputs import check_picture_path, make_parent
from camplace.commands.options import ScoreOptions, TrialSelection
from camplace.errors import ConfigError
from camplace.mapping.room import RoomFit, centroid_path, marker_sample, room_fit, warn_outside_room
from camplace.model import Lab, OcclusionMap, SurfaceMap, Trial
from camplace.optimise import build_candidates

#: Cell side of the blank preview map [m], at least: the picture needs no finer grid.
PREVIEW_CELL = 0.05


@dataclass(frozen=True)
class PreviewResult:
    """What :func:`run_preview` did: the lab, the candidate positions (a
    :class:`~camplace.optimise.Candidates` on a blank map), the picture ``written`` and
    the time ``elapsed`` [s], reading included; given trials, the ``trials`` read and
    their ``fits`` (:class:`~camplace.mapping.room.RoomFit`: the samples outside the room
    and the capture volume), one per trial."""

    lab: Lab
    candidates: object
    elapsed: float
    written: Path | None = None
    trials: tuple[Trial, ...] = ()
    fits: tuple[RoomFit, ...] = ()


def blank_map(lab: Lab) -> tuple[Lab, OcclusionMap]:
    """A coarse lab and an all-zero map of its room: what candidates are built on before
    any trial is mapped."""
    coarse = replace(lab, cell=max(lab.cell, PREVIEW_CELL), map_volume=False)
    surfaces = coarse.surfaces()
    blank = OcclusionMap(
        surfaces={s.name: SurfaceMap(s, np.zeros(s.shape, np.int64), np.zeros(s.shape)) for s in surfaces},
        trials=(),
        marker_radius=lab.marker_radius,
        n_cones=0,
        up=lab.up,
        room=lab.room,
        volume=lab.volume,
    )
    return coarse, blank


def run_preview(
    lab,
    *,
    trials: Sequence = (),
    select: TrialSelection = TrialSelection(),
    spacing: float | None = None,
    out=None,
) -> PreviewResult:
    """What ``camplace preview`` does: the room, capture volume, mountable regions with
    their candidate positions (at ``spacing`` [m], default the lab's), exclusion zones,
    obstacles and cameras of ``lab``, drawn to ``out`` (one picture, written atomically;
    a missing folder is made).

    Given ``trials`` (read against the lab, with ``select``), the picture also shows the
    movement (its centroid path and a sparse sample of the marker samples, red outside the
    room), ``fits`` holds each trial's samples outside the room and the capture volume, and
    a :class:`~camplace.errors.CamplaceWarning` says so when any sample is outside the room.
    """
    from camplace.render.plots import plot_map

    t0 = time.perf_counter()
    score = ScoreOptions(spacing=spacing)
    if out is not None:
        check_picture_path(out)
    labo = read_lab(lab)
    if labo is None:
        raise ConfigError("preview: no lab given; expected a lab file (--lab LAB.yaml)")
    score.check_for(labo)
    loaded = load_inputs(trials, labo, select, folder=False).trials if trials else ()
    fits = tuple(room_fit(t, labo) for t in loaded)
    warn_outside_room(fits, labo)
    coarse, blank = blank_map(labo)
    if loaded:
        path = np.concatenate([np.vstack([centroid_path(t), np.full((1, 3), np.nan)]) for t in loaded])[:-1]
        blank = replace(blank, path=path, trials=tuple((t.name, t.source, t.n_frames, 1.0) for t in loaded))
    cands = build_candidates(blank, coarse, score.spacing)
    if out is not None:
        name = labo.name or (os.fspath(lab) if not isinstance(lab, Lab) else "lab")
        make_parent(out)
        plot_map(
            # every camera the lab lists is an existing one: drawn solid
            blank,
            out,
            cameras=[replace(c, kept=True) for c in labo.cameras],
            candidates=(cands.position, [cands.surface_of(i) for i in range(cands.n)]),
            zones=labo.mounting.exclude,
            obstacles=labo.obstacles,
            markers=marker_sample(loaded) if loaded else None,
            title=f"lab preview: {name}" + (f", {len(loaded)} trial(s)" if loaded else ""),
        )
    written = None if out is None else Path(os.fspath(out))
    return PreviewResult(labo, cands, time.perf_counter() - t0, written, tuple(loaded), fits)
