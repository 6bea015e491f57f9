"""What camplace sees in a C3D file: :func:`trial_info` and its text, :func:`format_info`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from camplace.body import describe, segments_for
from camplace.body.movement import Movement, movement
from camplace.errors import ConfigError
from camplace.io.c3d.header import PROCESSOR_NAMES
from camplace.io.c3d.parsing import frame_slice, lab_value, parse_trial, slice_text
from camplace.io.c3d.reading import read_raw
from camplace.model import Body, Lab, Trial

__all__ = ["MarkerInfo", "BodyInfo", "TrialInfo", "trial_info", "format_info"]


@dataclass(frozen=True)
class MarkerInfo:
    """One marker used: ``n_valid`` samples seen, ``gap_fraction`` of the kept frames
    missing, ``longest_gap`` the longest run of missing frames (at the ends too)."""

    label: str
    n_valid: int
    gap_fraction: float
    longest_gap: int


@dataclass(frozen=True)
class BodyInfo:
    """The body segments the trial would get (:func:`camplace.body.segments_for` with the
    lab's ``body:``): ``template`` chosen ('' for none), ``segments`` as (name, start,
    end, radius [m], fraction of the kept frames present), ``not_formed`` (name, reason)
    and ``error``, the one-line reason when the lab's segments cannot be formed."""

    template: str
    requested: str
    segments: tuple[tuple[str, str, str, float, float], ...] = ()
    not_formed: tuple[tuple[str, str], ...] = ()
    error: str = ""


def _body_info(trial: Trial, lab: Lab | None) -> BodyInfo:
    body = lab.body if lab is not None else Body()
    try:
        template, rows, not_formed = describe(trial, body)
        segs = segments_for(trial, body)
    except ConfigError as exc:
        return BodyInfo("", body.template, error=str(exc))
    present = segs.present.mean(axis=0) if trial.n_frames else np.zeros(segs.n_segments)
    return BodyInfo(template, body.template, tuple(row + (float(p),) for row, p in zip(rows, present)), not_formed)


@dataclass(frozen=True)
class TrialInfo:
    """What camplace sees in a C3D file (see :func:`trial_info`, :func:`format_info`).

    Frame numbers: ``first_frame``/``last_frame`` are the header's (1-based);
    ``selection`` is the Python slice applied to the stored frames (0-based).
    ``mask_kind`` is one of 'per-sample mask', 'constant placeholder 0x7F' (or another
    constant), 'none (all zero)', 'none (non-standard fourth word)', 'none (fourth words
    not read)'; ``cameras_seen`` the cameras (1-7) a per-sample mask names.
    ``residual_median`` is in file units (``units``), NaN when there is none.
    """

    name: str
    source: str
    format: str
    rate: float
    n_frames_stored: int
    n_frames: int
    selection: str
    first_frame: int
    last_frame: int
    units: str
    markers: tuple[MarkerInfo, ...]
    excluded: tuple[tuple[str, str], ...]
    camera_mask: bool
    mask_kind: str
    cameras_seen: tuple[int, ...]
    residual_median: float
    manufacturer: tuple[tuple[str, str], ...]
    movement: Movement
    notes: tuple[str, ...] = ()
    body: BodyInfo | None = None

    @property
    def n_markers(self) -> int:
        return len(self.markers)


def _longest_run(missing: np.ndarray) -> int:
    """Longest run of True in a 1-D bool array."""
    if not missing.any():
        return 0
    edges = np.diff(np.concatenate(([0], missing.astype(np.int8), [0])))
    return int((np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)).max())


def _marker_infos(trial: Trial) -> tuple[MarkerInfo, ...]:
    valid = trial.valid
    n = max(1, trial.n_frames)
    return tuple(
        MarkerInfo(label, int(valid[:, j].sum()), float(1.0 - valid[:, j].sum() / n), _longest_run(~valid[:, j]))
        for j, label in enumerate(trial.labels)
    )


def trial_info(path, lab: Lab | None = None, frames=None) -> TrialInfo:
    """Read a C3D file and summarise it (markers, gaps, exclusions, masks, movement).

    Unlike :func:`load_trial`, a file with no usable marker is reported (with every
    label's reason), not refused; unreadable files still raise :class:`C3DError`.
    """
    return trial_and_info(path, lab, frames, stacklevel=3)[1]


def trial_and_info(path, lab: Lab | None = None, frames=None, *, stacklevel: int = 2) -> tuple[Trial, TrialInfo]:
    """The trial read from a C3D file (a file with no usable marker gives a trial of no
    marker) and its :func:`trial_info`, from one reading of the file."""
    raw = read_raw(path)
    trial, parsed = parse_trial(raw, lab, frames=frames, stacklevel=stacklevel)
    h = raw.header
    sel = frame_slice(frames if frames is not None else lab_value(lab, "frames"))
    n_stored = raw.xyz.shape[0]
    info = TrialInfo(
        name=raw.name,
        source=raw.source,
        format=f"{PROCESSOR_NAMES[h.processor]} {'REAL' if h.is_float else 'INT'}",
        rate=trial.rate,
        n_frames_stored=n_stored,
        n_frames=trial.n_frames,
        selection=slice_text(sel),
        first_frame=h.first_frame,
        last_frame=h.first_frame + n_stored - 1,
        units=raw.units,
        markers=_marker_infos(trial),
        excluded=trial.excluded,
        camera_mask=trial.camera_mask is not None,
        mask_kind=parsed.mask_kind,
        cameras_seen=parsed.cameras_seen,
        residual_median=parsed.residual_median,
        manufacturer=raw.manufacturer,
        movement=movement(trial, lab_value(lab, "up")),
        notes=raw.notes,
        body=_body_info(trial, lab),
    )
    return trial, info


def _software(manufacturer) -> str:
    d = dict(manufacturer)
    version = d.get("VERSION_LABEL") or d.get("VERSION", "")
    software = " ".join(v for v in (d.get("SOFTWARE", ""), version) if v)
    company = d.get("COMPANY", "")
    if software and company:
        return f"{software} ({company})"
    return software or company


def _grouped_exclusions(excluded) -> list[str]:
    groups: dict[str, list[str]] = {}
    for label, reason in excluded:
        if reason.startswith("bone axis"):
            reason = "bone axes (model output)"
        groups.setdefault(reason, []).append(label)
    lines = []
    for reason, labels in groups.items():
        named = [l for l in labels if l]
        text = ", ".join(named[:12]) + (f", ... ({len(named)} in all)" if len(named) > 12 else "")
        lines.append(f"{reason}: {text}" if named else f"{reason}: {len(labels)} point(s)")
    return lines


def format_info(info: TrialInfo) -> str:
    """A human-readable block of text for ``camplace info FILE``."""
    m = info.movement
    duration = info.n_frames_stored / info.rate if info.rate > 0 else float("nan")
    lines = [f"{info.name}  ({info.source})"]
    software = _software(info.manufacturer)
    lines.append(f"  format      {info.format}" + (f", written by {software}" if software else ""))
    lines.append(
        f"  frames      {info.n_frames_stored} stored at {info.rate:g} Hz ({duration:.2f} s), "
        f"header frames {info.first_frame}-{info.last_frame}"
    )
    if info.n_frames != info.n_frames_stored:
        lines.append(f"              {info.n_frames} kept (frames {info.selection})")
    converted = "" if info.units.strip().lower() == "m" else ", converted to m"  # every length is used in metres
    lines.append(f"  units       {info.units!s}{converted}")
    lines.append(f"  markers     {info.n_markers} used, {len(info.excluded)} left out")
    if info.markers:
        width = max(6, max(len(mk.label) for mk in info.markers))
        lines.append(f"    {'label':<{width}}  valid   gaps  longest gap [frames]")
        for mk in info.markers:
            lines.append(f"    {mk.label:<{width}}  {mk.n_valid:5d}  {100 * mk.gap_fraction:4.1f}%  {mk.longest_gap:5d}")
    for line in _grouped_exclusions(info.excluded):
        lines.append(f"    left out, {line}")
    mask = info.mask_kind
    if info.cameras_seen:
        mask += f" (cameras {', '.join(map(str, info.cameras_seen))})"
    lines.append(f"  camera mask {mask}")
    if np.isfinite(info.residual_median):
        lines.append(f"  residual    median {info.residual_median:.2f} {info.units}")
    if m.static:
        lines.append(f"  movement    static or in place ({m.horizontal:.2f} m horizontally)")
    else:
        sign = "+" if m.direction > 0 else "-"
        lines.append(f"  movement    along {sign}{m.progression_axis}, {m.distance:.2f} m in {m.duration:.2f} s ({m.speed:.2f} m/s)")
    vertical = f"  vertical    {m.up}"
    if m.vertical_guess and m.vertical_guess != m.up:
        vertical += f" (but the markers look vertical along {m.vertical_guess})"
    elif m.vertical_guess:
        vertical += " (the markers agree)"
    lines.append(vertical)
    if info.body is not None:
        lines += _body_lines(info.body)
    for note in info.notes:
        lines.append(f"  note        {note}")
    return "\n".join(lines)


def _body_lines(body: BodyInfo) -> list[str]:
    if body.error:
        return [f"  body        {body.error}"]
    how = {"auto": "auto", "none": "none"}.get(body.requested, "as the lab asks")
    if not body.template and not body.segments:
        what = "no segments (template none)" if body.requested == "none" else "no template fits these labels"
        return [f"  body        {what}"]
    lines = [
        f"  body        template {body.template or '(none)'} ({how}), {len(body.segments)} segments"
        + (f", {len(body.not_formed)} not formed" if body.not_formed else "")
    ]
    if body.segments:
        wn = max(7, max(len(r[0]) for r in body.segments))
        ws = max(4, max(len(r[1]) for r in body.segments))
        we = max(2, max(len(r[2]) for r in body.segments))
        lines.append(f"    {'segment':<{wn}}  {'from':<{ws}}  {'to':<{we}}  radius [m]  present")
        for name, start, end, radius, present in body.segments:
            lines.append(f"    {name:<{wn}}  {start:<{ws}}  {end:<{we}}  {radius:10.3f}  {100 * present:5.1f}%")
    for name, reason in body.not_formed:
        lines.append(f"    not formed, {name}: {reason}")
    return lines
