"""RawC3D -> Trial: units, gaps, model-output filtering, labels, frames, camera masks.

See the package docstring (:mod:`camplace.io.c3d`) for the rules.  :func:`load_trial`,
the public reader, is :func:`~camplace.io.c3d.reading.read_raw` then :func:`parse_trial`.
"""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass
from fnmatch import fnmatchcase
from pathlib import Path

import numpy as np

from camplace.errors import C3DError, CamplaceWarning, ConfigError
from camplace.io.c3d.header import decode_fourth_word
from camplace.io.c3d.reading import RawC3D, clean_text, read_raw
from camplace.model import Lab, Trial

__all__ = [
    "load_trial",
    "parse_trial",
    "unit_scale",
    "UNIT_SCALE",
    "MASK_PER_SAMPLE",
    "MASK_ZERO",
    "MASK_NOT_WORDS",
    "MASK_NOT_READ",
]

#: ``POINT:UNITS`` (lower-cased, blanks and NULs removed) -> metres per unit.
UNIT_SCALE = {
    "mm": 1e-3,
    "millimeter": 1e-3,
    "millimeters": 1e-3,
    "millimetre": 1e-3,
    "millimetres": 1e-3,
    "cm": 1e-2,
    "centimeter": 1e-2,
    "centimeters": 1e-2,
    "centimetre": 1e-2,
    "centimetres": 1e-2,
    "m": 1.0,
    "meter": 1.0,
    "meters": 1.0,
    "metre": 1.0,
    "metres": 1.0,
}

_BONE_AXES = "OALP"


def unit_scale(units: str, name: str = "file") -> float:
    """Metres per unit of a ``POINT:UNITS`` value (``'mm'``, ``'cm'``, ``'m'``, any case,
    blanks and NULs ignored); :class:`C3DError` naming the file and the value otherwise."""
    key = re.sub(r"[\s\x00]+", "", str(units)).lower()
    if key not in UNIT_SCALE:
        raise C3DError(f"{name}: unknown POINT:UNITS {clean_text(units)!r}; expected mm, cm or m")
    return UNIT_SCALE[key]


MASK_PER_SAMPLE = "per-sample mask"
MASK_ZERO = "none (all zero)"
MASK_NOT_WORDS = "none (non-standard fourth word)"
MASK_NOT_READ = "none (fourth words not read)"


def _placeholder(value: int) -> str:
    return f"constant placeholder 0x{value:02X}"


def lab_value(lab: Lab | None, name: str):
    """``lab.name``, or the default of that :class:`Lab` field when there is no lab."""
    if lab is not None:
        return getattr(lab, name)
    return Lab.__dataclass_fields__[name].default


def _short(label: str) -> str:
    return label.rsplit(":", 1)[-1]


def _matches(label: str, pattern: str) -> bool:
    """Glob match on the full label or on the part after its last ':' (``A22:RKNE``)."""
    return fnmatchcase(label, pattern) or fnmatchcase(_short(label), pattern)


def _globs(value) -> tuple[str, ...]:
    if value is None:
        return ()
    if isinstance(value, str):
        return (value,)
    return tuple(value)


def frame_slice(frames) -> slice:

    if frames is None:
        return slice(None)
    if isinstance(frames, slice):
        s = frames
    else:
        try:
            parts = tuple(frames)
        except TypeError:
            raise ConfigError(f"frames: expected a slice or (start, stop, step), got {frames!r}") from None
        if not 1 <= len(parts) <= 3:
            raise ConfigError(f"frames: expected a slice or (start, stop, step), got {frames!r}")
        s = slice(*parts) if len(parts) > 1 else slice(None, parts[0])
    for v in (s.start, s.stop, s.step):
        if v is not None and not isinstance(v, (int, np.integer)):
            raise ConfigError(f"frames: slice parts must be integers or None, got {frames!r}")
    if s.step is not None and s.step <= 0:
        raise ConfigError(f"frames: step must be a positive integer, got {s.step}")
    return s


def slice_text(s: slice) -> str:
    return ":".join("" if v is None else str(v) for v in (s.start, s.stop, s.step)).rstrip(":") or ":"


def _model_output_reasons(raw: RawC3D) -> dict[int, str]:
    """Point index -> why it is a model output (rules 2 and 3 of the module docstring)."""
    listed: dict[str, str] = {}
    for group, labels in raw.groups.items():
        for label in labels:
            listed.setdefault(label, group)
            listed.setdefault(_short(label), group)
    reasons: dict[int, str] = {}
    present = set(raw.labels)
    for i, label in enumerate(raw.labels):
        if not label:
            continue
        group = listed.get(label) or (listed.get(_short(label)) if ":" in label else None)
        if group:
            reasons[i] = f"model output (POINT:{group})"
        elif raw.declares_model_outputs and len(label) > 1 and label[-1] in _BONE_AXES:
            stem = label[:-1]
            if all(stem + c in present for c in _BONE_AXES):
                reasons[i] = f"bone axis of {stem} (model output)"
    return reasons


def _unique(labels: list[str]) -> tuple[list[str], list[tuple[str, str]]]:
    """Make labels unique (RKNE, RKNE -> RKNE, RKNE_2); return the renames too."""
    taken = set(labels)
    seen: set[str] = set()
    out, renamed = [], []
    for label in labels:
        if label not in seen:
            seen.add(label)
            out.append(label)
            continue
        k = 2
        while f"{label}_{k}" in taken:
            k += 1
        new = f"{label}_{k}"
        taken.add(new)
        seen.add(new)
        out.append(new)
        renamed.append((label, new))
    return out, renamed


@dataclass(frozen=True)
class _Parsed:
    trial: Trial
    mask_kind: str
    cameras_seen: tuple[int, ...]
    residual_median: float  # [file units]


def _positions_m(raw: RawC3D, zero_is_gap: bool):
    """Positions [m] with every gap as NaN; and the decoded fourth words (or None)."""
    xyz = np.asarray(raw.xyz, dtype=np.float64) * unit_scale(raw.units, raw.name)
    # a damaged sample (an infinite or NaN coordinate, as garbage bytes decode) is a gap
    # whole, so that no arithmetic on it can warn
    xyz[~np.all(np.isfinite(xyz), axis=-1)] = np.nan
    decoded = None
    if raw.words is not None:
        decoded = decode_fourth_word(raw.words, raw.scale)
        xyz[~decoded[2]] = np.nan
    if zero_is_gap:
        xyz[np.all(xyz == 0.0, axis=-1)] = np.nan
    return xyz, decoded


def _file_filter(raw: RawC3D, valid: np.ndarray, named: tuple[str, ...]):
    """Rules 1-4 of the module docstring on the whole file: the point indices kept, and
    (label, reason) for the others.  ``named`` include patterns rescue model outputs."""
    outputs = _model_output_reasons(raw)
    kept, excluded = [], []
    for i, label in enumerate(raw.labels):
        if not label:
            excluded.append((label, "empty label"))
        elif i in outputs and not any(_matches(label, p) for p in named):
            excluded.append((label, outputs[i]))
        elif not valid[:, i].any():
            excluded.append((label, "no valid sample"))
        else:
            kept.append(i)
    return kept, excluded


def _warn_renamed(name: str, renamed, stacklevel: int) -> None:
    if not renamed:
        return
    news: dict[str, list[str]] = {}
    for old, new in renamed:
        news.setdefault(old, []).append(new)
    pairs = "; ".join(f"{old} -> {', '.join(new)}" for old, new in news.items())
    warnings.warn(f"{name}: duplicate marker labels made unique: {pairs}", CamplaceWarning, stacklevel=stacklevel + 1)


def _user_filter(candidates, labels, valid_kept: np.ndarray, includes, excludes):
    """The user's globs, then the frame selection: kept (index, label) pairs and the rest."""
    kept, excluded = [], []
    for i, label in zip(candidates, labels):
        hit = next((p for p in excludes if _matches(label, p)), None)
        if includes and not any(_matches(label, p) for p in includes):
            excluded.append((label, "not matched by include " + ", ".join(includes)))
        elif hit is not None:
            excluded.append((label, f"excluded by {hit!r}"))
        elif not valid_kept[:, i].any():
            excluded.append((label, "no valid sample in the selected frames"))
        else:
            kept.append((i, label))
    return kept, excluded


def _camera_mask(decoded, valid: np.ndarray, markers, rows, cols):
    """(kind, per-sample mask or None, cameras seen, median residual).

    The kind is a property of the file: it is judged on every valid sample of the
    ``markers`` that passed rules 1-4 (so that a short frame selection cannot make a real
    mask look constant); the mask, cameras and residual are those of the kept samples.
    """
    if decoded is None:
        return MASK_NOT_READ, None, (), float("nan")
    residual, mask, _ = decoded
    kind = _mask_kind(mask[:, markers], residual[:, markers], valid[:, markers])
    seen = valid[np.ix_(rows, cols)]
    m = np.where(seen, mask[np.ix_(rows, cols)], 0).astype(np.uint8)
    r = residual[np.ix_(rows, cols)]
    good = seen & np.isfinite(r)
    # writers that leave the residual byte 0 (Vicon Nexus, Cortex) have no residual
    res_med = float(np.median(r[good])) if good.any() and r[good].any() else float("nan")
    if kind != MASK_PER_SAMPLE:
        return kind, None, (), res_med
    union = int(np.bitwise_or.reduce(m[good])) if good.any() else 0
    return kind, m, tuple(b + 1 for b in range(7) if union >> b & 1), res_med


def parse_trial(raw: RawC3D, lab: Lab | None = None, *, frames=None, include=(), exclude=(), stacklevel: int = 1):
    """Turn a :class:`RawC3D` into a :class:`Trial` (see the module docstring for the rules).

    Returns the trial (possibly with no marker: :func:`load_trial` refuses that, and
    :func:`trial_info` reports it) and the camera-mask facts.  The duplicate-label
    warning points ``stacklevel`` frames above the caller (1 = the caller).
    """
    sel = frame_slice(frames if frames is not None else lab_value(lab, "frames"))
    n_stored = raw.xyz.shape[0]
    rows = np.arange(n_stored)[sel]
    if n_stored and not len(rows):
        raise C3DError(f"{raw.name}: frames {slice_text(sel)} select no frame (the file has {n_stored})")
    xyz, decoded = _positions_m(raw, bool(lab_value(lab, "zero_is_gap")))
    valid = np.all(np.isfinite(xyz), axis=-1)

    includes = _globs(lab_value(lab, "include")) + _globs(include)
    excludes = _globs(lab_value(lab, "exclude")) + _globs(exclude)
    named = tuple(p for p in includes if not any(ch in p for ch in "*?["))
    candidates, excluded = _file_filter(raw, valid, named)
    unique, renamed = _unique([raw.labels[i] for i in candidates])
    _warn_renamed(raw.name, renamed, stacklevel + 1)
    kept, dropped = _user_filter(candidates, unique, valid[rows], includes, excludes)
    cols = [i for i, _ in kept]
    labels = tuple(label for _, label in kept)

    positions = xyz[np.ix_(rows, cols)]
    kind, cam_mask, cams, res_med = _camera_mask(decoded, valid, candidates, rows, cols)
    trial = Trial(
        name=Path(raw.name).stem,
        labels=labels,
        positions=positions,
        rate=raw.rate,
        frames=rows,
        radius=[_radius(lab, raw.labels[i]) for i in cols],  # RKNE_2 is sized as RKNE
        source=raw.source,
        excluded=tuple(excluded + dropped),
        units=raw.units,
        camera_mask=cam_mask,
        first_frame=raw.header.first_frame,
    )
    return trial, _Parsed(trial, kind, cams, res_med)


def _mask_kind(mask: np.ndarray, residual: np.ndarray, seen: np.ndarray) -> str:
    """Classify the camera masks of the valid samples."""
    words = seen & np.isfinite(residual)
    if seen.any() and not words.any():
        return MASK_NOT_WORDS
    values = np.unique(mask[words])
    values = values[values != 0]
    if values.size == 0:
        return MASK_ZERO
    if values.size == 1:
        return _placeholder(int(values[0]))
    return MASK_PER_SAMPLE


def _radius(lab: Lab | None, label: str) -> float:
    if lab is None:
        return float(lab_value(None, "marker_radius"))
    r = lab.radius_of(label)
    if ":" in label and r == lab.marker_radius:
        r = lab.radius_of(_short(label))
    return float(r)


def load_trial(path, lab: Lab | None = None, *, frames=None, include=(), exclude=()) -> Trial:
    """Read the marker trajectories of a C3D file.

    Parameters
    ----------
    path : str or Path
        The C3D file.
    lab : Lab, optional
        Supplies ``zero_is_gap``, ``include``/``exclude`` globs, ``frames`` and the marker
        radius (``radius_of``); None = the defaults of the :class:`Lab` fields.
    frames : slice or (start, stop, step), optional
        Frames to keep (Python slice meaning, 0 = first stored frame); overrides
        ``lab.frames``.
    include, exclude : sequence of str
        Label globs, added to the lab's (see the module docstring).

    Returns
    -------
    Trial
        Positions [m], NaN at gaps; ``frames`` the kept frame indices; ``first_frame`` the
        header's (1-based) first frame; ``excluded`` every label left out with the reason;
        ``camera_mask`` the per-sample camera mask or None.

    Raises
    ------
    C3DError
        The file cannot be read, or holds no usable marker (one line, naming the file).
    """
    raw = read_raw(path)
    trial, _ = parse_trial(raw, lab, frames=frames, include=include, exclude=exclude, stacklevel=2)
    if trial.n_markers == 0:
        raise C3DError(f"{raw.name}: no usable marker ({_exclusion_summary(trial.excluded, len(raw.labels))})")
    return trial


def load_trials(paths, lab: Lab | None = None, *, frames=None, include=(), exclude=()) -> list[Trial]:
    """Read C3D files into trials, each as :func:`load_trial` reads it."""
    return [load_trial(p, lab, frames=frames, include=include, exclude=exclude) for p in paths]


def _exclusion_summary(excluded, n_points: int) -> str:
    counts: dict[str, int] = {}
    for _, reason in excluded:
        key = reason.split(" (")[0] if reason.startswith(("model output", "not matched")) else reason
        key = "bone axis" if key.startswith("bone axis") else key
        key = "excluded by a glob" if key.startswith("excluded by") else key
        counts[key] = counts.get(key, 0) + 1
    parts = ", ".join(f"{n} {k}" for k, n in counts.items())
    return f"{n_points} points: {parts}" if parts else f"{n_points} points"
