"""The room around the recorded movement: the default lab, and the checks of a trial against a lab's room and obstacles."""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from camplace.body.movement import clear_vertical_axis
from camplace.config import schema
from camplace.errors import CamplaceWarning, ConfigError
from camplace.io.lab import DEFAULT_UP
from camplace.mapping.chunks import frame_chunks
from camplace.model import AXES, Box, Lab, Mounting, Obstacle, Trial, horizontal_axes

# The default lab: a room around the recorded movement.
DEFAULT_WALL_MARGIN = 3.0  # [m] from the movement to each wall


DEFAULT_ROOM_HEIGHT = 3.0  # [m] floor to ceiling, at least


DEFAULT_VOLUME_MARGIN = 0.3  # [m] around the movement for the capture volume


DEFAULT_MOUNT_HEIGHT = 1.5  # [m] lowest camera mount of the default lab


DEFAULT_MAX_SPAN = 100.0  # [m] a movement wider than this is a unit slip or damaged data


def movement_bounds(trials: Sequence[Trial]) -> tuple[np.ndarray, np.ndarray]:
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    for t in trials:
        for start, stop in frame_chunks(t.n_frames):
            p = t.positions[start:stop].reshape(-1, 3)
            p = p[np.all(np.isfinite(p), axis=1)]
            if len(p):
                lo = np.minimum(lo, p.min(axis=0))
                hi = np.maximum(hi, p.max(axis=0))
    if not np.all(np.isfinite(lo)):
        raise ConfigError("no marker samples in the trials: cannot derive a default lab; give one with --lab")
    span = hi - lo
    if np.any(span > DEFAULT_MAX_SPAN):
        a = int(np.argmax(span))
        names = ", ".join(t.source or t.name for t in trials[:3]) + (f" and {len(trials) - 3} more" if len(trials) > 3 else "")
        raise ConfigError(
            f"{names}: the markers span {span[a]:.4g} m along {AXES[a]} ({lo[a]:.4g} to {hi[a]:.4g} m), too far to put a "
            f"default lab around; expected a movement within {DEFAULT_MAX_SPAN:.0f} m: check the file's POINT:UNITS and "
            "damaged samples, or give the room with --lab"
        )
    return lo, hi


def default_up(trials: Sequence[Trial]) -> tuple[str, str]:
    """The up axis of the default lab around ``trials`` and the words that say where it
    came from: the markers' clear vertical axis (:func:`~camplace.body.movement.clear_vertical_axis`:
    ``y`` for OptiTrack/Motive's Y-up files), else :data:`DEFAULT_UP`."""
    axis = clear_vertical_axis(trials)
    if axis:
        return axis, f"up axis {axis}, from the markers"
    return DEFAULT_UP, f"up axis {DEFAULT_UP} (the markers show no clear vertical axis)"


def check_up(trials: Sequence[Trial], lab: Lab) -> None:
    """Warn, in one line naming the lab and both axes, when ``lab``'s ``up`` is not the
    axis the markers of ``trials`` are clearly vertical along (a Y-up recording in a Z-up
    lab lies on its side: its floor is a wall)."""
    axis = clear_vertical_axis(trials)
    if axis and axis != lab.up:
        names = ", ".join(t.name for t in trials[:3]) + (f" and {len(trials) - 3} more" if len(trials) > 3 else "")
        warnings.warn(
            f"{lab.source or 'the lab'}: up is {lab.up}, but the markers of {names} are clearly vertical along {axis}; "
            f"check the lab's up (up: {axis}) or the trials' axes",
            CamplaceWarning,
            stacklevel=2,
        )


def default_lab(
    trials: Sequence[Trial],
    *,
    up: str = "z",
    cell: float = schema.default("grid.cell"),
    marker_radius: float = schema.default("markers.radius"),
) -> Lab:
    """A lab around the recorded movement, for when no lab file is given.

    The room reaches ``DEFAULT_WALL_MARGIN`` (3 m) beyond the movement horizontally; its
    floor is at 0 (or below the lowest sample, if lower) and it is at least 3 m high and
    0.5 m above the highest marker.  The capture volume is the movement's bounding box
    grown by 0.3 m horizontally, from the floor to 0.3 m above the highest marker.
    Cameras may be mounted on the four walls between ``DEFAULT_MOUNT_HEIGHT`` (1.5 m)
    and 0.2 m below the ceiling, the band most gait labs use.
    """
    lo, hi = movement_bounds(trials)
    k = AXES.index(up)
    h = list(horizontal_axes(up))
    room_lo, room_hi = lo.copy(), hi.copy()
    room_lo[h] = np.floor((lo[h] - DEFAULT_WALL_MARGIN) * 10) / 10
    room_hi[h] = np.ceil((hi[h] + DEFAULT_WALL_MARGIN) * 10) / 10
    floor = min(0.0, math.floor(lo[k] * 100) / 100)
    room_lo[k] = floor
    room_hi[k] = max(floor + DEFAULT_ROOM_HEIGHT, math.ceil((hi[k] + 0.5) * 10) / 10)
    vol_lo, vol_hi = lo.copy(), hi.copy()
    vol_lo[h] = np.round(lo[h] - DEFAULT_VOLUME_MARGIN, 2)
    vol_hi[h] = np.round(hi[h] + DEFAULT_VOLUME_MARGIN, 2)
    vol_lo[k] = floor
    vol_hi[k] = round(hi[k] + DEFAULT_VOLUME_MARGIN, 2)
    height = float(room_hi[k] - room_lo[k])
    return Lab(
        room=Box(room_lo, room_hi),
        volume=Box(vol_lo, vol_hi),
        mounting=Mounting(height=(DEFAULT_MOUNT_HEIGHT, round(height - 0.2, 2))),
        up=up,
        cell=cell,
        marker_radius=marker_radius,
        name="default lab (around the recorded movement)",
        is_default=True,
    )


def check_in_room(trial: Trial, room: Box, up: str = "z") -> None:
    """Warn when samples of ``trial`` lie outside ``room``, saying how many, how far and
    where (real files often put toe markers a few cm below the floor).  Reads the trial
    in chunks of :data:`CHUNK_FRAMES` frames."""
    k = AXES.index(up)
    n = n_valid = 0
    over_count = np.zeros((3, 2), dtype=np.int64)  # samples beyond each side (axis, min/max)
    over_max = np.zeros((3, 2))  # and how far [m]
    for start, stop in frame_chunks(trial.n_frames):
        p = trial.positions[start:stop].reshape(-1, 3)
        p = p[np.all(np.isfinite(p), axis=1)]
        if not len(p):
            continue
        n_valid += len(p)
        below = np.maximum(room.lo - p, 0.0)
        above = np.maximum(p - room.hi, 0.0)
        n += int(np.count_nonzero(np.max(np.maximum(below, above), axis=1) > 0))
        for side, over in enumerate((below, above)):
            over_count[:, side] += np.count_nonzero(over > 0, axis=0)
            over_max[:, side] = np.maximum(over_max[:, side], over.max(axis=0))
        del p, below, above, over  # before the next chunk's are made: one chunk's worth at a time
    if not n:
        return
    # the side most samples leave by
    sides = {}
    for a in range(3):
        for side, end in enumerate(("min", "max")):
            if a == k:
                name = "below the floor" if end == "min" else "above the ceiling"
            else:
                name = f"beyond {AXES[a]}_{end}"
            sides[name] = (int(over_count[a, side]), float(over_max[a, side]))
    where = ", ".join(f"{c} {name} (up to {d:.3f} m)" for name, (c, d) in sorted(sides.items(), key=lambda kv: -kv[1][0]) if c)
    warnings.warn(
        f"{trial.name}: {n} of {n_valid} samples ({100.0 * n / n_valid:.2g}%) lie outside the room: {where}; their cones are still counted",
        CamplaceWarning,
        stacklevel=3,
    )


def share_text(n: int, total: int) -> str:
    """``n`` of ``total`` as a percentage: one decimal, two significant figures below 0.1%
    (a few toe samples under the floor are not "0.0%")."""
    if not total:
        return "-"
    pct = 100.0 * n / total
    return f"{pct:.2g}%" if 0 < pct < 0.1 else f"{pct:.1f}%"


@dataclass(frozen=True)
class RoomFit:
    """How much of a trial's movement a lab holds: the trial's valid marker ``samples``,
    how many lie outside the room and outside the capture volume (None: the lab has no
    volume).  A sample on a wall is inside."""

    trial: str
    samples: int
    outside_room: int
    outside_volume: int | None = None

    @property
    def room_share(self) -> float:
        """Share of the samples outside the room, 0 to 1 (0 without samples)."""
        return self.outside_room / self.samples if self.samples else 0.0

    @property
    def volume_share(self) -> float | None:
        """Share of the samples outside the capture volume (None: no volume)."""
        if self.outside_volume is None:
            return None
        return self.outside_volume / self.samples if self.samples else 0.0

    def text(self, *, named: bool = True) -> str:
        """``walk01: 1,200 of 10,920 marker samples (11.0%) outside the room, 2,400 (22.0%)
        outside the capture volume`` (without ``walk01: `` when not ``named``)."""
        line = (
            f"{self.trial}: " if named else ""
        ) + f"{self.outside_room:,} of {self.samples:,} marker samples ({share_text(self.outside_room, self.samples)}) outside the room"
        if self.outside_volume is not None:
            line += f", {self.outside_volume:,} ({share_text(self.outside_volume, self.samples)}) outside the capture volume"
        return line


def room_fit(trial: Trial, lab: Lab) -> RoomFit:
    """The trial's marker samples outside ``lab``'s room and capture volume (read in
    chunks of frames)."""
    n = out_room = out_volume = 0
    for start, stop in frame_chunks(trial.n_frames):
        p = trial.positions[start:stop].reshape(-1, 3)
        p = p[np.all(np.isfinite(p), axis=1)]
        n += len(p)
        out_room += int(np.count_nonzero(~lab.room.contains(p)))
        if lab.volume is not None:
            out_volume += int(np.count_nonzero(~lab.volume.contains(p)))
    return RoomFit(trial.name, n, out_room, out_volume if lab.volume is not None else None)


def room_fit_warning(fits: Sequence[RoomFit], lab: Lab) -> str:
    """One line saying which trials have samples outside ``lab``'s room and what share
    (:meth:`RoomFit.text`); ``""`` when every sample is inside."""
    out = [f for f in fits if f.outside_room]
    if not out:
        return ""
    which = "; ".join(f"{f.trial} {share_text(f.outside_room, f.samples)} of {f.samples:,}" for f in out)
    r = lab.room
    room = ", ".join(f"{a} [{lo:g}, {hi:g}]" for a, lo, hi in zip(AXES, r.lo, r.hi))
    return (
        f"{lab.source or 'the lab'}: marker samples lie outside the room ({room} m): {which}; "
        "expected the movement inside: grow the room, or check the lab's coordinates and up axis"
    )


def warn_outside_room(fits: Sequence[RoomFit], lab: Lab) -> None:
    """:func:`room_fit_warning` as a :class:`~camplace.errors.CamplaceWarning`, when there is one."""
    text = room_fit_warning(fits, lab)
    if text:
        warnings.warn(text, CamplaceWarning, stacklevel=2)


def marker_sample(trials: Sequence[Trial], max_points: int = 4000) -> np.ndarray:
    """At most ``max_points`` valid marker positions (n, 3) [m], every so many of the
    samples of ``trials`` (frame by frame, marker by marker), for drawing the movement."""
    total = sum(t.n_frames * t.n_markers for t in trials)
    step = max(1, math.ceil(total / max_points)) if total else 1
    parts = []
    for t in trials:
        k = step
        while k > 1 and math.gcd(k, t.n_markers) != 1:  # so the samples taken go round every marker
            k += 1
        p = t.positions.reshape(-1, 3)[::k]
        parts.append(p[np.all(np.isfinite(p), axis=1)])
    return np.concatenate(parts) if parts else np.zeros((0, 3))


#: Markers named in an inside-obstacle warning; the rest are counted.
MAX_MARKERS_NAMED = 6


def check_obstacles(trial: Trial, obstacles: Sequence[Obstacle]) -> dict[str, dict[str, int]]:
    """Warn, once per obstacle, about samples of ``trial`` that lie inside it.

    A marker cannot be inside a solid obstacle: the obstacle is probably placed wrong
    (or given in other coordinates).  Those samples are left out of that obstacle's
    shadow (:class:`~camplace.model.Obstacle`); the warning says how many of which
    markers, so the obstacle can be fixed.

    Parameters
    ----------
    trial : Trial
    obstacles : sequence of Obstacle

    Returns
    -------
    dict
        Obstacle name -> {marker label: samples inside}, for the obstacles that hold any
        (labels in the order of the trial's markers).
    """
    out: dict[str, dict[str, int]] = {}
    n_samples = int(np.count_nonzero(np.all(np.isfinite(trial.positions), axis=2)))
    for ob in obstacles:
        inside = np.zeros(trial.n_markers, dtype=np.int64)  # NaN samples are never inside
        for start, stop in frame_chunks(trial.n_frames):
            inside += ob.contains(trial.positions[start:stop]).sum(axis=0)
        if not inside.any():
            continue
        counts = {trial.labels[m]: int(inside[m]) for m in np.flatnonzero(inside)}
        out[ob.name] = counts
        total = sum(counts.values())
        ranked = sorted(counts.items(), key=lambda kv: -kv[1])
        named = ", ".join(f"{label} ({n})" for label, n in ranked[:MAX_MARKERS_NAMED])
        more = len(ranked) - MAX_MARKERS_NAMED
        if more > 0:
            named += f" and {more} more marker{'s' * (more > 1)}"
        warnings.warn(
            f"{trial.name}: {total} of {n_samples} samples lie inside obstacle {ob.name!r}: {named}; they are "
            "left out of its shadow: check the obstacle's extent in the lab file",
            CamplaceWarning,
            stacklevel=2,
        )
    return out


def centroid_path(trial: Trial, max_points: int = 200) -> np.ndarray:
    """Centroid of the visible markers over time, subsampled [m] (n, 3)."""
    c = np.empty((trial.n_frames, 3))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # frames with no marker give NaN
        for start, stop in frame_chunks(trial.n_frames):
            c[start:stop] = np.nanmean(trial.positions[start:stop], axis=1)
    c = c[np.all(np.isfinite(c), axis=1)]
    step = max(1, math.ceil(len(c) / max_points))
    return c[::step]
