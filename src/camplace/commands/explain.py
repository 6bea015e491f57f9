"""``camplace explain``: which markers a camera at a given place loses, and why."""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

from camplace.assess.explain import explain
from camplace.body import segments_for
from camplace.commands._inputs import load_inputs
from camplace.commands.options import TrialSelection, split_fov
from camplace.errors import ConfigError
from camplace.mapping.counts import body_notes
from camplace.model import Lab, Trial


def parse_point(text, flag: str = "--at"):
    """``X,Y,Z`` [m] (or three numbers) -> (3,) tuple of float."""
    parts = text.split(",") if isinstance(text, str) else list(text)
    try:
        values = tuple(float(v) for v in parts)
    except (TypeError, ValueError):
        raise ConfigError(f"{flag}: {text!r} is not a point; expected X,Y,Z in metres, e.g. 4.0,-3.5,2.4") from None
    if len(values) != 3 or not all(v == v and abs(v) != float("inf") for v in values):
        raise ConfigError(f"{flag}: {text!r} is not a point; expected X,Y,Z in metres, e.g. 4.0,-3.5,2.4")
    return values


@dataclass(frozen=True)
class ExplainResult:
    """What :func:`run_explain` found: the lab, the trials, the
    :class:`~camplace.assess.explain.Explanation`, its plain-data ``summary``, ``elapsed`` [s]
    and ``notes`` (the default lab; the body template of each trial)."""

    lab: Lab
    trials: tuple[Trial, ...]
    explanation: object
    summary: dict
    elapsed: float
    notes: tuple[str, ...] = ()


def run_explain(
    trials: Sequence,
    *,
    at,
    lab=None,
    select: TrialSelection = TrialSelection(),
    fov: float | tuple[float, float] | str | None = None,
) -> ExplainResult:
    """What ``camplace explain --at X,Y,Z`` does: per marker, the % of its frames a
    camera at ``at`` [m] loses and by which cause (merged, hidden by a marker, outside
    the view, the body, an obstacle), and the worst segments and obstacles.

    ``at``: ``"X,Y,Z"`` or three numbers [m], inside the room; ``fov``: the camera's
    circular field of view [degrees], aimed at the lab's target, in place of the default
    lens (None: the lab's camera model); two numbers (``"H,V"``) are its lens instead, in
    place of the lab's ``camera.fov`` (:func:`camplace.commands.options.parse_fov`).
    """
    point = parse_point(at)
    fov, lens = split_fov(fov)
    if not trials:
        raise ConfigError("explain: no trials given; expected C3D files")
    inputs = load_inputs(trials, lab, select, fov=fov, lens=lens)
    used = inputs.lab
    import numpy as np

    if not used.room.contains(np.array(point), tol=1e-9):
        # --at is in metres: a point given in millimetres is far out (over 10 times the room's
        # furthest corner from the origin) and inside once divided by 1,000
        metres = np.array(point) / 1000.0
        reach = float(np.max(np.abs(np.concatenate([used.room.lo, used.room.hi]))))
        slip = float(np.max(np.abs(point))) > 10.0 * reach and used.room.contains(metres, tol=1e-9)
        hint = f"; did you mean metres? ({', '.join(f'{v:g}' for v in metres)} is inside)" if slip else ""
        raise ConfigError(
            f"--at: {list(point)} is outside the room {used.room.lo.tolist()} .. {used.room.hi.tolist()}; expected a point inside it{hint}"
        )
    t0 = time.perf_counter()
    segments = [segments_for(t, used.body) for t in inputs.trials]
    notes = list(inputs.notes)
    for t, s in zip(inputs.trials, segments):
        notes.extend(body_notes(t.name, s, used.body.template))
    result = explain(point, list(inputs.trials), used, segments=segments, fov_deg=fov)
    elapsed = time.perf_counter() - t0
    return ExplainResult(used, inputs.trials, result, result.summary(), elapsed, tuple(notes))
