"""``camplace info``: what camplace sees in C3D files."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from camplace.commands._inputs import read_lab
from camplace.commands.options import TrialSelection
from camplace.io.c3d import format_info, trial_info
from camplace.visibility.predict import camera_model_text, view_text


@dataclass(frozen=True)
class InfoResult:
    """What :func:`run_info` found: one :class:`~camplace.io.c3d.TrialInfo` per file, and
    ``text``, the blocks ``camplace info`` prints."""

    infos: tuple
    text: tuple[str, ...]


def run_info(trials: Sequence, *, lab=None, select: TrialSelection = TrialSelection()) -> InfoResult:
    """What ``camplace info`` does: summarise each file (markers, gaps, exclusions,
    masks, movement) with the lab's rules and the frame selection."""
    labo = read_lab(lab)
    infos = tuple(trial_info(path, labo, frames=select.frames) for path in trials)
    text = tuple(format_info(i) for i in infos)
    models = camera_models_text(labo)
    return InfoResult(infos, text + ((models,) if models else ()))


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
