"""``camplace lab init``: a commented starter lab file, from the trials alone.

The lab is the one ``map`` and ``solve`` use when no ``--lab`` is given (the room around
the movement, the up axis the markers show), decided without mapping; the file says
where each value came from and what to measure and edit.  It reads back, with
:func:`camplace.io.lab.load_lab`, to the same room, up axis, capture volume, target and
mounting.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from camplace.body import describe
from camplace.body.movement import body_extents, clear_vertical_axis
from camplace.commands._inputs import load_inputs, trial_words
from camplace.commands._outputs import check_parent
from camplace.commands.options import TrialSelection
from camplace.errors import ConfigError
from camplace.io.atomic import write_text
from camplace.io.lab import dump_lab
from camplace.mapping.room import (
    DEFAULT_MOUNT_HEIGHT,
    DEFAULT_ROOM_HEIGHT,
    DEFAULT_VOLUME_MARGIN,
    DEFAULT_WALL_MARGIN,
    movement_bounds,
)
from camplace.model import AXES, Lab, Trial, horizontal_axes, wall_names

#: Trials named one by one in the file's header; the rest are counted.
NAMED_TRIALS = 12


@dataclass(frozen=True)
class LabInitResult:
    """What :func:`run_lab_init` made: the ``lab`` (as the file reads back, ``source``
    aside), the ``trials`` read, the file's ``text``, the path ``written`` (None without
    ``out``) and ``notes`` (how the room and the up axis were decided, the body template
    found), one line each."""

    lab: Lab
    trials: tuple[Trial, ...]
    text: str
    written: Path | None = None
    notes: tuple[str, ...] = ()


def check_lab_path(out, *, force: bool = False) -> Path:
    """Refuse, before any work, a lab file path that is a folder, or an existing file
    unless ``force``."""
    path = Path(os.fspath(out))
    if path.is_dir():
        raise ConfigError(f"--out: {path} is a folder; expected a lab file name such as {path / 'lab.yaml'}")
    check_parent(path, "--out", "a lab file")
    if path.exists() and not force:
        raise ConfigError(f"--out: {path} already exists; expected a new file name, or --force to replace it")
    return path


def run_lab_init(trials: Sequence, *, select: TrialSelection = TrialSelection(), out=None, force: bool = False) -> LabInitResult:
    """What ``camplace lab init`` does: read ``trials``, decide the default lab around
    them as ``map`` and ``solve`` do without a lab (no mapping), and, given ``out``, write
    it as a commented starter lab file (atomically; its folder is made when missing; an
    existing file is refused unless ``force``)."""
    path = None if out is None else check_lab_path(out, force=force)
    if not trials:
        raise ConfigError("lab init: no trials given; expected C3D files")
    inputs = load_inputs(trials, None, select, folder=False)
    loaded = inputs.trials
    names = [t.name for t in loaded]
    shown = ", ".join(names[:NAMED_TRIALS]) + (f" and {len(names) - NAMED_TRIALS} more" if len(names) > NAMED_TRIALS else "")
    lab = replace(inputs.lab, name=f"lab started from {shown}", is_default=False, source="")
    text = starter_text(lab, loaded, trial_words(trials), select)
    if path is not None:
        write_text(path, text)
    return LabInitResult(lab, loaded, text, path, (room_words(lab, loaded), up_words(lab, loaded), body_words(lab, loaded)))


# ----------------------------------------------------------------------------- words


def _span(lo, hi, axes=range(3)) -> str:
    return ", ".join(f"{AXES[a]} {lo[a]:.2f} to {hi[a]:.2f}" for a in axes)


def room_words(lab: Lab, trials: Sequence[Trial]) -> str:
    """How the room was decided, in one line."""
    lo, hi = movement_bounds(trials)
    h = horizontal_axes(lab.up)
    return (
        f"the room is the movement's extent ({_span(lo, hi)} m) plus {DEFAULT_WALL_MARGIN:g} m each side along "
        f"{AXES[h[0]]} and {AXES[h[1]]}; the floor at 0 (or below the lowest marker), at least {DEFAULT_ROOM_HEIGHT:g} m "
        "high and 0.5 m above the highest marker"
    )


def up_words(lab: Lab, trials: Sequence[Trial]) -> str:
    """Which up axis and why, in one line: the markers' median extent per axis."""
    extents = body_extents(trials)
    axis = clear_vertical_axis(trials)
    if extents is None:
        return f"up axis {lab.up}, the default: no frame has enough markers to show which axis is vertical"
    k = AXES.index(lab.up)
    others = " and ".join(f"{extents[a]:.2f} m along {AXES[a]}" for a in range(3) if a != k)
    seen = f"a frame's markers span {extents[k]:.2f} m along {lab.up} (the median frame), against {others}"
    if axis:
        return f"up axis {lab.up}: the markers look vertical along {lab.up}: {seen}"
    return f"up axis {lab.up}, the default: the markers show no clear vertical axis ({seen.replace(' along ' + lab.up, '', 1)})"


def body_words(lab: Lab, trials: Sequence[Trial]) -> str:
    """The body template each trial gets (``body.template: auto``), in one line."""
    found: dict[str, list[str]] = {}
    for t in trials:
        name = describe(t, lab.body)[0] or "none (no template fits the labels)"
        found.setdefault(name, []).append(t.name)
    if len(found) == 1:
        return f"body template {next(iter(found))} for every trial"
    return "body templates: " + "; ".join(f"{n} for {', '.join(ts)}" for n, ts in found.items())


# ----------------------------------------------------------------------------- the file


def _comment(text: str, indent: str = "", width: int = 88) -> list[str]:
    """``text`` as ``# `` comment lines of at most about ``width`` characters."""
    lines, line = [], ""
    for word in text.split():
        if line and len(indent) + 2 + len(line) + 1 + len(word) > width:
            lines.append(line)
            line = word
        else:
            line = f"{line} {word}" if line else word
    if line:
        lines.append(line)
    return [f"{indent}# {x}" for x in lines]


def _capital(text: str) -> str:
    return text[:1].upper() + text[1:]


def _f(x: float) -> str:
    """A length to the centimetre, with at least one decimal: ``2.0``, ``-1.25``."""
    text = f"{round(float(x), 2) + 0.0:.2f}".rstrip("0")
    return text + "0" if text.endswith(".") else text


def _header(lab: Lab, trials: Sequence[Trial], sources: Sequence[str], select: TrialSelection) -> list[str]:
    out = ["# camplace starter lab, derived from the recorded movement of these trials:"]
    for t, src in list(zip(trials, sources))[:NAMED_TRIALS]:
        out.append(f"#   {t.name} ({src}): {t.n_frames} frames, {t.n_markers} markers")
    if len(trials) > NAMED_TRIALS:
        out.append(f"#   and {len(trials) - NAMED_TRIALS} more")
    chosen = [
        f"{what} {value}"
        for what, value in (
            ("frames", select.frames and ":".join("" if v is None else str(v) for v in select.frames)),
            ("markers included", select.include and ", ".join(select.include)),
            ("markers left out", select.exclude and ", ".join(select.exclude)),
        )
        if value
    ]
    if chosen:
        out.append(f"# with {'; '.join(chosen)}.")
    out += _comment(
        "It is the lab that map, solve and the other commands use when no --lab is given (written by camplace lab init). "
        + _capital(room_words(lab, trials))
        + f"; the capture volume is the movement grown by {DEFAULT_VOLUME_MARGIN:g} m each side, from the floor to "
        f"{DEFAULT_VOLUME_MARGIN:g} m above the highest marker; cameras on every wall, {DEFAULT_MOUNT_HEIGHT:g} m above "
        "the floor to 0.2 m below the ceiling."
    )
    out += _comment(
        "Measure your lab and edit: the walls (room), the band cameras can be mounted in, the doors and windows "
        "(mounting.exclude), the cameras you have now.  Then check it against the trials with "
        "'camplace preview --lab THIS_FILE TRIALS' and pass it to every command with --lab."
    )
    out.append("# Every key is written out; the reference for each is docs/config.md in camplace.")
    return out + [""]


def _door_example(lab: Lab) -> list[str]:
    """A commented exclusion zone on the first wall of the second horizontal axis
    (``y_min`` in a Z-up lab), inside this room: what a door looks like."""
    k = AXES.index(lab.up)
    h1, h2 = horizontal_axes(lab.up)
    wall = wall_names(lab.up)[2]  # the low wall of h2: the door spans h1 along it
    lo = float(lab.room.lo[h1]) + 1.0
    top = lab.floor_level + 2.3
    return [
        "  # exclude:  # e.g. a door and a window; an omitted axis is unbounded, null is an open end",
        "  #   - name: door",
        f"  #     surface: {wall}",
        f"  #     {AXES[h1]}: [{_f(lo)}, {_f(lo + 1.2)}]",
        f"  #     {AXES[k]}: [null, {_f(top)}]  # the door and its closer: cameras can still go above it",
        "  #   - name: window",
        f"  #     surface: {wall}",
        f"  #     {AXES[h1]}: [{_f(lo + 2.5)}, {_f(lo + 4.5)}]",
        f"  #     {AXES[k]}: [{_f(lab.floor_level + 0.8)}, {_f(lab.floor_level + 2.2)}]",
    ]


def _camera_example(lab: Lab) -> list[str]:
    """A commented camera entry on the first wall, in the middle of the mounting band."""
    k = AXES.index(lab.up)
    h1, h2 = horizontal_axes(lab.up)
    wall = wall_names(lab.up)[0]  # the low wall of h1
    band = lab.mounting.height or (0.0, float(lab.room.size[k]))
    p = np.array(lab.room.centre, dtype=float)
    p[h1] = lab.room.lo[h1] + 0.1
    p[k] = lab.floor_level + sum(band) / 2
    return [
        "# cameras:",
        "#   - name: cam1",
        f"#     position: [{', '.join(_f(x) for x in p)}]  # [m], measured, or from your calibration",
        f"#     surface: {wall}",
        "#     keep: true  # stays where it is; solve places the others around it",
    ]


def section_comments(lab: Lab, trials: Sequence[Trial]) -> dict[str, list[str]]:
    """The comment block above each top-level key of the starter file."""
    h1, h2 = horizontal_axes(lab.up)
    band = lab.mounting.height
    band_text = f"{band[0]:g} to {band[1]:g} m" if band else "the whole wall"
    target = lab.aim_point()
    return {
        "up": _comment(
            _capital(up_words(lab, trials))
            + f".  Every height below (mounting.height, tiers) is measured along {lab.up}, up from the floor; "
            "set up: to your system's vertical axis if this is wrong (most gait labs: z; OptiTrack/Motive: y)."
        ),
        "room": _comment(
            "Room: measure your lab wall to wall and floor to ceiling, in the trials' own coordinates (the origin and "
            f"axes your system calibrated).  These values only hold the movement with {DEFAULT_WALL_MARGIN:g} m to "
            f"spare along {AXES[h1]} and {AXES[h2]}: a real room is rarely centred on the walk."
        ),
        "volume": _comment(
            f"Capture volume: where the subject moves and the cameras should see; here the movement grown by "
            f"{DEFAULT_VOLUME_MARGIN:g} m.  Cameras aim at its centre unless target says otherwise."
        ),
        "mounting": _comment(
            f"Mounting: where cameras can go.  height is the band above the floor your brackets or truss allow "
            f"(here {band_text}: measure the lowest and highest mount); surfaces [] = every wall; exclude lists the "
            "zones without cameras (doors, windows), one is shown commented out below."
        ),
        "cameras": _comment(
            "Cameras the lab has now (none yet): add each with its position and surface, or read them from a "
            "calibration file with 'camplace layout convert'.  For example:"
        ),
        "target": _comment(
            f"Target: the point the cameras aim at; null = the capture volume's centre, here ({', '.join(f'{x:.2f}' for x in target)}) m."
        ),
        "body": _comment(
            _capital(body_words(lab, trials))
            + " ("
            + "; ".join(_segments_words(lab, trials))
            + ").  template: auto picks the template for each trial's labels; write its name to fix it, or none to "
            "count marker merges only (the paper's method)."
        ),
    }


def _segments_words(lab: Lab, trials: Sequence[Trial]) -> list[str]:
    seen, out = set(), []
    for t in trials:
        name, rows, not_formed = describe(t, lab.body)
        key = (name, tuple(r[0] for r in rows), not_formed)
        if key in seen:
            continue
        seen.add(key)
        words = f"{t.name}: " + (", ".join(r[0] for r in rows) or "no segments")
        if not_formed:
            words += "; not formed: " + ", ".join(f"{n} ({why})" for n, why in not_formed)
        out.append(words)
    return out


def starter_text(lab: Lab, trials: Sequence[Trial], sources: Sequence[str], select: TrialSelection = TrialSelection()) -> str:
    """The starter lab file: :func:`~camplace.io.lab.dump_lab` of ``lab`` (so it reads
    back to the same lab), a header saying where it came from, a comment above each
    section saying what to measure, and commented examples of an exclusion zone and a
    camera."""
    comments = section_comments(lab, trials)
    out = _header(lab, trials, sources, select)
    in_mounting = False
    for line in dump_lab(lab).splitlines():
        key = line.split(":", 1)[0] if line and not line.startswith((" ", "#")) else None
        if key is not None:
            in_mounting = key == "mounting"
            if key in comments:
                out += [""] + comments[key]
        out.append(line)
        if in_mounting and line.startswith("  exclude: []"):
            out += _door_example(lab)
        if key == "cameras" and line.startswith("cameras: []"):
            out += _camera_example(lab)
    return "\n".join(out) + "\n"
