"""``camplace info``: what camplace sees in C3D files."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from camplace.commands._inputs import read_lab
from camplace.commands.options import TrialSelection
from camplace.io.c3d import format_info, trial_and_info, trial_info
from camplace.mapping.room import RoomFit, room_fit, warn_outside_room
from camplace.visibility.predict import camera_model_text, view_text


@dataclass(frozen=True)
class InfoResult:
    """What :func:`run_info` found: one :class:`~camplace.io.c3d.TrialInfo` per file,
    ``text``, the blocks ``camplace info`` prints, and with a lab each trial's ``fits``
    (:class:`~camplace.mapping.room.RoomFit`: its samples outside the room and the
    capture volume)."""

    infos: tuple
    text: tuple[str, ...]
    fits: tuple[RoomFit, ...] = ()


def run_info(trials: Sequence, *, lab=None, select: TrialSelection = TrialSelection()) -> InfoResult:
    """What ``camplace info`` does: summarise each file (markers, gaps, exclusions,
    masks, movement) with the lab's rules and the frame selection.  With a lab, each
    block also says how many marker samples lie outside its room and capture volume,
    and a :class:`~camplace.errors.CamplaceWarning` says so when any is outside the room."""
    labo = read_lab(lab)
    if labo is None:
        infos = tuple(trial_info(path, None, frames=select.frames) for path in trials)
        fits: tuple[RoomFit, ...] = ()
    else:
        read = [trial_and_info(path, labo, frames=select.frames, stacklevel=3) for path in trials]
        infos = tuple(i for _, i in read)
        fits = tuple(room_fit(t, labo) for t, _ in read)
        del read  # the trials' positions: only their fits are kept
    per_trial = fits or (None,) * len(infos)
    text = tuple(format_info(i) + (f"\n  in the lab: {f.text(named=False)}" if f else "") for i, f in zip(infos, per_trial))
    if labo is not None:
        warn_outside_room(fits, labo)
    models = camera_models_text(labo)
    return InfoResult(infos, text + ((models,) if models else ()), fits)


def camera_models_text(lab) -> str:
    """The lab's camera models, one line per camera that has one and one for the lab's
    default (``camera:``); ``""`` when there is none."""
    if lab is None:
        return ""
    lines = []
    if lab.camera.is_set:
        lines.append(f"  default (candidates and cameras without their own): view {view_text(lab.camera.fov_deg, lab.camera.max_range)}")
    for cam in lab.cameras:
        if cam.has_model or math.isfinite(cam.residual_mm):
            lines.append(f"  {cam.name}: {camera_model_text(cam, lab)}")
    return "\n".join([f"camera models in {lab.source or 'the lab'}:"] + lines) if lines else ""
