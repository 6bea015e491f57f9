"""``camplace info``: what camplace sees in C3D files."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

from ._inputs import read_lab
from .options import TrialSelection


@dataclass(frozen=True)
class InfoResult:
    """What :func:`run_info` found: one :class:`~camplace.io.c3d.TrialInfo` per file, and
    ``text``, the blocks ``camplace info`` prints."""

    infos: tuple
    text: tuple[str, ...]


def run_info(trials: Sequence, *, lab=None, select: TrialSelection = TrialSelection()) -> InfoResult:
    """What ``camplace info`` does: summarise each file (markers, gaps, exclusions,
    masks, movement) with the lab's rules and the frame selection."""
    from ..io.c3d import format_info, trial_info

    labo = read_lab(lab)
    infos = tuple(trial_info(path, labo, frames=select.frames) for path in trials)
    return InfoResult(infos, tuple(format_info(i) for i in infos))
