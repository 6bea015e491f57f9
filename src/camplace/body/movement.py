"""Where the markers of a trial went: vertical axis, progression direction, distance.

Science on a :class:`~camplace.model.Trial` (positions in metres), not file reading:
:func:`camplace.io.c3d.trial_info` and the plots call it, and so can anyone holding a
trial from any source.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from camplace.model import AXES, Trial, horizontal_axes

__all__ = [
    "STATIC_DISTANCE",
    "CLEAR_VERTICAL",
    "ClearVertical",
    "Movement",
    "body_extents",
    "clear_vertical_axis",
    "movement",
    "vertical_axis_guess",
    "walking_direction",
]

#: Below this horizontal displacement [m] a trial counts as static or in place.
STATIC_DISTANCE = 0.5


def _end_frames(valid: np.ndarray) -> tuple[int, int] | None:
    """First and last frame where at least half of the best frame's markers are seen."""
    counts = valid.sum(axis=1)
    if counts.size == 0 or counts.max() == 0:
        return None
    good = np.flatnonzero(counts >= max(1, 0.5 * counts.max()))
    return int(good[0]), int(good[-1])


def _displacement(positions: np.ndarray) -> tuple[np.ndarray, int]:
    """Displacement [m] (3,) of the markers between the two end frames, and the frames
    between them.  Uses the markers seen in both end frames, so that markers dropping
    in and out do not move the result; falls back to the centroids."""
    valid = np.all(np.isfinite(positions), axis=-1)
    ends = _end_frames(valid)
    if ends is None:
        return np.zeros(3), 0
    a, b = ends
    both = valid[a] & valid[b]
    if both.any():
        d = (positions[b, both] - positions[a, both]).mean(axis=0)
    else:
        d = positions[b, valid[b]].mean(axis=0) - positions[a, valid[a]].mean(axis=0)
    return d, b - a


def _frame_extents(positions: np.ndarray, min_markers: int = 2) -> np.ndarray:
    """(frames, 3) extent of the markers seen in each frame with at least ``min_markers``."""
    valid = np.all(np.isfinite(positions), axis=-1)
    frames = valid.sum(axis=1) >= min_markers
    if not frames.any():
        return np.zeros((0, 3))
    p = np.where(valid[frames][..., None], positions[frames], np.nan)
    return np.nanmax(p, axis=1) - np.nanmin(p, axis=1)


def vertical_axis_guess(positions: np.ndarray) -> str:
    """The axis along which the body is tallest: largest median per-frame extent of the
    markers (a standing or walking person is taller than wide or deep)."""
    extent = _frame_extents(positions)
    if not len(extent):
        return ""
    return AXES[int(np.argmax(np.median(extent, axis=0)))]


@dataclass(frozen=True)
class ClearVertical:
    """When the tallest axis of the markers is clearly the vertical one: frames with at
    least ``min_markers`` markers (a body, not a few points), a median extent along it of
    at least ``min_height`` [m] (a person's markers, head or pelvis to toe) and at least
    ``ratio`` times the median extent along either other axis.  ``max_frames``: frames of
    a trial looked at, evenly spaced (the answer needs no more)."""

    min_markers: int = 6
    min_height: float = 0.8
    ratio: float = 1.5
    max_frames: int = 2000


#: The rule :func:`clear_vertical_axis` applies.
CLEAR_VERTICAL = ClearVertical()


def body_extents(trials, rule: ClearVertical = CLEAR_VERTICAL) -> np.ndarray | None:
    """The median extent (3,) [m] along x, y and z of the markers seen together in a
    frame, over the frames of ``trials`` with at least ``rule.min_markers`` markers (at
    most ``rule.max_frames`` of each trial, evenly spaced): how tall, wide and deep the
    body is; None when no frame has that many markers.  :func:`clear_vertical_axis`
    decides the up axis from it."""
    extents = []
    for t in trials:
        step = max(1, -(-t.n_frames // rule.max_frames))
        extents.append(_frame_extents(t.positions[::step], rule.min_markers))
    extent = np.concatenate(extents) if extents else np.zeros((0, 3))
    return np.median(extent, axis=0) if len(extent) else None


def clear_vertical_axis(trials, rule: ClearVertical = CLEAR_VERTICAL) -> str:
    """The axis (``"x"``, ``"y"`` or ``"z"``) the markers of ``trials`` are clearly tallest
    along (:class:`ClearVertical`), over the frames of all of them; ``""`` when none is
    clear (few markers, a small or lying movement, two axes alike)."""
    median = body_extents(trials, rule)
    if median is None:
        return ""
    k = int(np.argmax(median))
    others = np.delete(median, k)
    if median[k] < rule.min_height or np.any(median[k] < rule.ratio * others):
        return ""
    return AXES[k]


def walking_direction(trial: Trial, up: str = "z", min_distance: float = 0.1) -> np.ndarray:
    """Unit (3,) vector of the progression direction of ``trial``.

    The displacement of the markers between the first and the last well-seen frames
    (frames where at least half as many markers are seen as in the best frame; markers
    seen in both), projected on the horizontal plane (normal to ``up``).  The zero vector
    when that displacement is shorter than ``min_distance`` [m]: a static trial, or no
    marker seen, has no direction to draw.
    """
    d, _ = _displacement(trial.positions)
    d = d.copy()
    d[AXES.index(up)] = 0.0
    norm = float(np.linalg.norm(d))
    return d / norm if norm >= min_distance and norm > 0 else np.zeros(3)


@dataclass(frozen=True)
class Movement:
    """Where the markers went: the displacement of the centroid of the markers seen in
    both end frames (the first and last frames where at least half as many markers are
    seen as in the best frame), so that markers dropping in and out do not move it.

    ``progression_axis`` ('x', 'y' ...) and ``direction`` (+1 or -1) of the larger
    horizontal displacement component; ``distance`` [m] along it; ``horizontal`` [m] the
    whole horizontal displacement; ``duration`` [s] between the end frames;
    ``vertical_guess`` the axis the data look vertical along; ``up`` the axis used.
    """

    up: str
    vertical_guess: str
    progression_axis: str
    direction: int
    distance: float
    horizontal: float
    duration: float

    @property
    def static(self) -> bool:
        return self.horizontal < STATIC_DISTANCE

    @property
    def speed(self) -> float:
        """Mean progression speed [m/s] (NaN when no time elapsed)."""
        return self.distance / self.duration if self.duration > 0 else float("nan")


def movement(trial: Trial, up: str | None = None) -> Movement:
    """Summarise the movement of ``trial``; ``up`` None = the guessed vertical axis."""
    guess = vertical_axis_guess(trial.positions)
    up = up or guess or "z"
    d, n = _displacement(trial.positions)
    h = horizontal_axes(up)
    k = max(h, key=lambda i: abs(d[i]))
    return Movement(
        up=up,
        vertical_guess=guess,
        progression_axis=AXES[k],
        direction=1 if d[k] >= 0 else -1,
        distance=float(abs(d[k])),
        horizontal=float(np.hypot(d[h[0]], d[h[1]])),
        duration=n / trial.rate if trial.rate > 0 else float("nan"),
    )
