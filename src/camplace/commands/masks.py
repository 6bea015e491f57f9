"""``camplace masks``: observed camera contributions to a marker, from a C3D camera mask."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from camplace.assess.masks import observed_contributions
from camplace.commands._inputs import read_lab
from camplace.commands._outputs import check_picture_path, make_parent
from camplace.commands.options import TrialSelection


@dataclass(frozen=True)
class MasksResult:
    """What :func:`run_masks` did: the :class:`~camplace.assess.masks.Contributions`, their
    ``summary`` and the picture ``written`` (None without ``out``)."""

    contributions: object
    summary: dict
    written: Path | None = None


def run_masks(trial, *, marker: str | None = None, lab=None, select: TrialSelection = TrialSelection(), out=None) -> MasksResult:
    """What ``camplace masks`` does: read which cameras contributed to ``marker`` (None:
    the one whose camera count changes most) and, given ``out``, draw the bars there
    (one picture, written atomically; its suffix says the format; a missing folder is
    made)."""
    from camplace.render.plots import plot_observed_bars

    if out is not None:
        check_picture_path(out)
    contrib = observed_contributions(trial, marker, read_lab(lab), frames=select.frames, include=select.include, exclude=select.exclude)
    if out is not None:
        plot_observed_bars(contrib, path=make_parent(out))
    return MasksResult(contrib, contrib.summary(), None if out is None else Path(os.fspath(out)))
