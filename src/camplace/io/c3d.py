"""Read C3D marker trajectories into :class:`camplace.model.Trial`.

The only module that imports ezc3d (lazily, inside :func:`_read_ezc3d`, so that
``import camplace`` stays fast).  Reading is split from parsing: :func:`_read` does the
I/O and returns a :class:`RawC3D` of plain arrays in file units; :func:`parse_trial` turns
that into a trial (units, gaps, label filtering, frame selection, camera mask).

What comes from where
---------------------
- Parameters (labels, units, rate, model-output groups, manufacturer) and positions: ezc3d.
- The file header (processor type, point count, first frame, data start) and the fourth
  word of every point sample: our own byte-level reader (:func:`parse_header`,
  :func:`read_point_block`), because ezc3d 1.7.2 swaps the residual and camera-mask bytes
  of that word.  The words are only trusted when the coordinates our reader finds next to
  them equal ezc3d's: the same layout, read twice.
- When the header's point count disagrees with ``POINT:USED`` (which ezc3d follows), the
  header's layout is the one the data fit (kyowadengyo.c3d: 11 points, not 12, or every
  frame after the first is shifted): points and words are then read by our reader, with a
  :class:`~camplace.errors.CamplaceWarning`.
- SGI/MIPS files, which ezc3d cannot read, are refused; :func:`parse_header` and
  :func:`read_point_block` read their header and data all the same.

The fourth word (C3D spec, "Integer 3D data")
---------------------------------------------
Read as a signed 16-bit integer (REAL files: the float converted to an integer), it is
negative for an invalid sample.  Otherwise its high byte holds the cameras that saw the
marker (bit 0 = camera 1 ... bit 6 = camera 7) and its low byte the residual in units of
``|POINT:SCALE|``.  See :func:`decode_fourth_word`.

Gaps
----
A sample is a gap (NaN) when ezc3d gives NaN, when its fourth word is negative (a REAL
word of 32768.0 to 65535.0 counts as the unsigned form of a negative one: Qualisys 2004
files store their gaps as (0, 0, 0) with word 65535.0, which ezc3d does not flag), or --
with ``Lab.zero_is_gap`` (the default) -- when it sits at exactly (0, 0, 0).

Which labels are markers
------------------------
``POINT`` holds model outputs next to markers.  A label is left out, with its reason kept
in ``Trial.excluded``, when

1. it is empty or blank ("empty label");
2. it is listed in a model-output parameter of ``POINT``: ``ANGLES``, ``FORCES``,
   ``MOMENTS``, ``POWERS``, ``SCALARS``, ``REACTIONS``, ``MODELED_MARKERS`` (Vicon Nexus,
   pyCGM2 joint centres and centre of mass), and any other parameter that Vicon's
   ``POINT:TYPE_GROUPS`` declares as a point type ("model output (POINT:ANGLES)");
3. it is one of four bone-axis points ``<stem>O``, ``<stem>A``, ``<stem>L``, ``<stem>P``
   (origin, anterior, lateral, proximal: Plug-in Gait ``PELO``/``PELA``/``PELL``/``PELP``,
   pyCGM2 ``PELVIS_CGM_2.4O``..., Nexus 2.5 ``PEL_MO``...), all four labels present, in a
   file that declares model outputs (rule 2 found a non-empty group, or ``TYPE_GROUPS``
   is non-empty) ("bone axis of PEL (model output)").  Raw captures, which have
   no such declaration, keep every label;
4. it has no valid sample in the file ("no valid sample"), or none in the selected frames
   ("no valid sample in the selected frames").

Remaining duplicate labels are made unique (``RKNE``, ``RKNE`` -> ``RKNE``, ``RKNE_2``)
with a :class:`~camplace.errors.CamplaceWarning`; this comes after rules 1-4 (on the whole
file, not the frame selection), so the empty duplicates that Cortex and EVa write are
dropped without renaming the label that carries the data, and names do not depend on the
frames chosen.  Then the user's globs apply
(``Lab.include``/``Lab.exclude`` plus the ``include``/``exclude`` arguments, matched with
:func:`fnmatch.fnmatchcase`): a glob matches a label or the part after its last ``':'``,
so ``RKNE`` matches ``A22:RKNE``.  An include pattern without wildcards names a label
explicitly and brings it back even if rules 2-3 left it out.

Camera mask
-----------
``Trial.camera_mask`` is the decoded mask byte when the file carries a per-sample mask,
and None when the valid samples of its markers all have mask 0 (Vicon Nexus, Cortex,
Codamotion), one constant non-zero value (0x7F: QTM, EVa 3.3, some Qualisys 2004 files),
or words that are not fourth words at all (Biogesta's 1.7e38).

Errors
------
Every unreadable file raises :class:`~camplace.errors.C3DError` with one line that names
the file and says why; no ezc3d exception escapes.
"""

from __future__ import annotations

import re
import struct
import warnings
from dataclasses import dataclass, field
from fnmatch import fnmatchcase
from pathlib import Path

import numpy as np

from ..errors import C3DError, CamplaceWarning
from ..model import AXES, Lab, Trial, horizontal_axes

__all__ = [
    "load_trial",
    "trial_info",
    "format_info",
    "walking_direction",
    "decode_fourth_word",
    "TrialInfo",
    "MarkerInfo",
    "Movement",
    "RawC3D",
    "Header",
    "parse_header",
    "read_point_block",
    "parse_trial",
    "unit_scale",
    "movement",
]

BLOCK = 512  # [bytes] C3D block size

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

#: ``POINT`` parameters that list model outputs (labels that are not markers).
MODEL_OUTPUT_GROUPS = ("ANGLES", "FORCES", "MOMENTS", "POWERS", "SCALARS", "REACTIONS", "MODELED_MARKERS")

_PROCESSORS = {84: "intel", 85: "dec", 86: "mips"}
_PROCESSOR_NAMES = {"intel": "Intel", "dec": "DEC (VAX)", "mips": "SGI/MIPS"}
_BONE_AXES = "OALP"


# ============================================================================ byte level


@dataclass(frozen=True)
class Header:
    """What the 512-byte C3D header (and the parameter-section preamble) says.

    ``first_frame``/``last_frame`` are 1-based, as stored.  ``scale`` < 0 means the data
    are 32-bit floats (REAL), > 0 16-bit integers times ``scale``.  ``analog_per_frame``
    is the number of analog values stored after the points of each frame.
    """

    processor: str
    n_points: int
    analog_per_frame: int
    first_frame: int
    last_frame: int
    scale: float
    data_start: int  # block number, 1-based
    rate: float
    param_block: int

    @property
    def is_float(self) -> bool:
        return self.scale < 0

    @property
    def n_frames(self) -> int:
        return max(0, self.last_frame - self.first_frame + 1)

    @property
    def value_size(self) -> int:
        return 4 if self.is_float else 2

    def frame_bytes(self, n_points: int | None = None) -> int:
        n = self.n_points if n_points is None else n_points
        return (4 * n + self.analog_per_frame) * self.value_size


def _dec_to_float(raw: bytes) -> np.ndarray:
    """DEC (VAX F-floating) 32-bit floats -> float64.

    The two 16-bit halves are swapped relative to IEEE and the exponent bias is 128 with
    the hidden bit at 0.5, so the same bit pattern read as IEEE is 4 times too large.
    """
    half = np.frombuffer(raw, dtype="<u2").reshape(-1, 2).astype(np.uint32)
    bits = (half[:, 0] << 16) | half[:, 1]
    exponent = ((bits >> 23) & 0xFF).astype(np.int64)
    mantissa = (bits & 0x7FFFFF).astype(np.float64)
    value = np.ldexp(1.0 + mantissa / 2.0**23, exponent - 129)
    value = np.where(bits >> 31, -value, value)
    return np.where(exponent == 0, 0.0, value)


def _numbers(raw: bytes, processor: str, is_float: bool) -> np.ndarray:
    """Stored numbers (16-bit integers or 32-bit floats) -> float64."""
    if is_float:
        if processor == "dec":
            return _dec_to_float(raw)
        return np.frombuffer(raw, dtype="<f4" if processor == "intel" else ">f4").astype(np.float64)
    return np.frombuffer(raw, dtype="<i2" if processor != "mips" else ">i2").astype(np.float64)


def parse_header(buf: bytes, name: str = "file") -> Header:
    """Parse the C3D header of ``buf`` (the whole file, or at least its first blocks).

    Raises :class:`C3DError` naming ``name`` when ``buf`` is not a C3D file.
    """
    if len(buf) == 0:
        raise C3DError(f"{name}: cannot read: file is empty")
    if len(buf) < BLOCK:
        raise C3DError(f"{name}: cannot read: not a C3D file ({len(buf)} bytes, shorter than the 512-byte header)")
    if buf[1] != 0x50:
        raise C3DError(f"{name}: cannot read: not a C3D file (byte 2 is 0x{buf[1]:02X}, expected 0x50)")
    param_block = buf[0]
    if param_block < 2:
        raise C3DError(f"{name}: cannot read: not a C3D file (parameter section at block {param_block})")
    offset = (param_block - 1) * BLOCK
    if len(buf) < offset + 4:
        raise C3DError(f"{name}: cannot read: file is truncated (no parameter section at block {param_block})")
    code = buf[offset + 3]
    if code not in _PROCESSORS:
        raise C3DError(f"{name}: cannot read: not a C3D file (unknown processor type {code} in the parameter section)")
    processor = _PROCESSORS[code]
    words = struct.unpack((">" if processor == "mips" else "<") + "12H", buf[:24])
    scale, rate = _numbers(buf[12:16] + buf[20:24], processor, True)
    return Header(
        processor=processor,
        n_points=words[1],
        analog_per_frame=words[2],
        first_frame=words[3],
        last_frame=words[4],
        scale=float(scale),
        data_start=words[8],
        rate=float(rate),
        param_block=param_block,
    )


def frames_in_file(buf: bytes, header: Header, n_points: int | None = None) -> int:
    """Number of whole frames the data section of ``buf`` holds."""
    size = header.frame_bytes(n_points)
    start = (header.data_start - 1) * BLOCK
    if size <= 0 or header.data_start < 1:
        return 0
    return max(0, (len(buf) - start) // size)


def read_point_block(buf: bytes, header: Header, n_frames: int, n_points: int | None = None):
    """Coordinates and fourth words of the first ``n_frames`` frames, straight from bytes.

    Returns
    -------
    xyz : (n_frames, n_points, 3) ndarray
        Coordinates in file units (integers already multiplied by ``scale``); invalid
        samples are left as stored.
    word : (n_frames, n_points) ndarray
        The fourth word as stored (an integer for INT files, a float for REAL files):
        decode it with :func:`decode_fourth_word`.
    """
    n_points = header.n_points if n_points is None else n_points
    frame_values = header.frame_bytes(n_points) // header.value_size
    start = (header.data_start - 1) * BLOCK
    raw = buf[start : start + n_frames * header.frame_bytes(n_points)]
    values = _numbers(raw, header.processor, header.is_float).reshape(n_frames, frame_values)
    points = values[:, : 4 * n_points].reshape(n_frames, n_points, 4)
    xyz = points[..., :3] if header.is_float else points[..., :3] * header.scale
    return xyz, points[..., 3].copy()


def decode_fourth_word(word, scale: float):
    """Decode C3D fourth words into residual, camera mask and validity.

    Parameters
    ----------
    word : array_like
        Fourth words as stored: 16-bit integers (INT files) or floats (REAL files, whose
        integer value holds the same 16 bits).  Float values from 32768 to 65535 are read
        as the unsigned form of the same 16 bits (Qualisys writes 65535.0 for 0xFFFF, an
        invalid sample).  Values outside -32768 .. 65535 are not fourth words at all
        (Biogesta writes 1.7e38 everywhere): they are valid when positive, with mask 0
        and residual NaN.  NaN and infinities are invalid.
    scale : float
        ``POINT:SCALE``; the residual unit is ``|scale|``.

    Returns
    -------
    residual : ndarray of float
        Residual in file units (``POINT:UNITS``, e.g. mm): low byte times ``|scale|``;
        NaN where invalid or not a fourth word.
    mask : ndarray of uint8
        Cameras that saw the sample (bit 0 = camera 1 ... bit 6 = camera 7): the high
        byte; 0 where invalid.
    valid : ndarray of bool
        The sample is valid (word not negative).

    Examples
    --------
    >>> r, m, v = decode_fourth_word([0x0A05, -1, 0x7F00], 0.1)
    >>> r.round(3).tolist(), m.tolist(), v.tolist()
    ([0.5, nan, 0.0], [10, 0, 127], [True, False, True])
    """
    w = np.asarray(word, dtype=np.float64)
    finite = np.isfinite(w)
    rounded = np.where(finite, np.round(w), 0.0)
    is_word = finite & (rounded >= -32768) & (rounded <= 65535)
    w16 = np.where(is_word, rounded, 0.0).astype(np.int64)
    w16 = np.where(w16 > 32767, w16 - 65536, w16)  # unsigned form of the same 16 bits
    valid = np.where(is_word, w16 >= 0, finite & (w > 0))
    good = is_word & valid
    mask = np.where(good, (w16 >> 8) & 0x7F, 0).astype(np.uint8)
    residual = np.where(good, (w16 & 0xFF) * abs(float(scale)), np.nan)
    return residual, mask, valid


# ============================================================================ reading


@dataclass(frozen=True)
class RawC3D:
    """What a C3D file holds, as plain arrays in file units (the output of reading).

    ``xyz`` (n_frames, n_points, 3) is in ``units`` with NaN where the reader flagged a
    gap; ``words`` (n_frames, n_points) are the stored fourth words (None when they could
    not be read in step with ``xyz``); ``labels`` has one (stripped, possibly empty)
    entry per point.  ``groups`` maps each model-output parameter of ``POINT`` to the
    labels it lists.  ``notes`` are remarks for :func:`format_info`.
    """

    name: str
    source: str
    header: Header
    labels: tuple[str, ...]
    xyz: np.ndarray
    words: np.ndarray | None
    units: str
    rate: float
    scale: float
    groups: dict = field(default_factory=dict)
    declares_model_outputs: bool = False
    manufacturer: tuple[tuple[str, str], ...] = ()
    notes: tuple[str, ...] = ()


def _clean(text) -> str:
    """A C3D string parameter without blanks and NULs at either end."""
    return str(text).replace("\x00", " ").strip()


def _strings(point: dict, key: str) -> list[str]:
    """``key``, ``key2``, ``key3``... of a parameter group, concatenated, stripped."""
    out: list[str] = []
    names = [k for k in point if re.fullmatch(re.escape(key) + r"(\d*)", k)]
    for k in sorted(names, key=lambda k: int(k[len(key) :] or 1)):
        value = point[k]
        if isinstance(value, (list, tuple)):
            out += [_clean(v) for v in value]
    return out


def _value_text(value) -> str:
    if isinstance(value, (list, tuple)):
        return " ".join(_clean(v) for v in value if _clean(v))
    arr = np.asarray(value).ravel()
    return ".".join(f"{v:g}" for v in arr)


def _read_bytes(path: Path, name: str) -> bytes:
    try:
        return path.read_bytes()
    except FileNotFoundError:
        raise C3DError(f"{name}: cannot read: no such file") from None
    except IsADirectoryError:
        raise C3DError(f"{name}: cannot read: is a directory") from None
    except OSError as e:
        raise C3DError(f"{name}: cannot read: {e.strerror or e}") from None


def _ezc3d_message(e: Exception) -> str:
    text = str(e).splitlines()[0] if str(e) else type(e).__name__
    text = text.replace(": iostream error", "").strip().rstrip(".")
    if "format is not standard" in text:
        return "ezc3d says the format is not standard"
    return f"ezc3d: {text}"


def _read_ezc3d(path: Path, name: str):
    """Parameters (plain dicts of lists/arrays) and points (n_frames, n_points, 3) via ezc3d."""
    try:
        import ezc3d

        c = ezc3d.c3d(str(path))
        params = {
            group: {k: v["value"] for k, v in c["parameters"][group].items() if k != "__METADATA__"}
            for group in ("POINT", "MANUFACTURER")
            if group in c["parameters"]
        }
        points = np.asarray(c["data"]["points"], dtype=np.float64)[:3].transpose(2, 1, 0)
    except Exception as e:  # ezc3d raises RuntimeError, OSError, ValueError...: never let one out
        raise C3DError(f"{name}: cannot read: {_ezc3d_message(e)}") from None
    return params, np.ascontiguousarray(points)


def _manufacturer(params: dict) -> tuple[tuple[str, str], ...]:
    group = params.get("MANUFACTURER", {})
    out = [(k.upper(), _value_text(v)) for k, v in group.items()]
    return tuple((k, v) for k, v in out if v)


def _model_groups(point: dict) -> tuple[dict, bool]:
    """Model-output parameters of ``POINT`` -> their labels; and whether any is declared."""
    type_groups = [g.upper() for g in _strings(point, "TYPE_GROUPS") if g]
    names = list(MODEL_OUTPUT_GROUPS) + [g for g in type_groups if g not in MODEL_OUTPUT_GROUPS]
    groups = {}
    for g in names:
        if g in point and isinstance(point[g], (list, tuple)):
            labels = tuple(s for s in _strings(point, g) if s)
            if labels:
                groups[g] = labels
    return groups, bool(groups) or bool(type_groups)


def _read(path) -> RawC3D:
    """Read a C3D file: header and fourth words from bytes, the rest through ezc3d."""
    path = Path(path)
    name = path.name or str(path)
    buf = _read_bytes(path, name)
    header = parse_header(buf, name)
    if header.processor == "mips":
        raise C3DError(f"{name}: cannot read: SGI/MIPS processor format is not supported by ezc3d")
    fit = frames_in_file(buf, header)
    if header.n_points and fit < header.n_frames:
        raise C3DError(f"{name}: cannot read: file is truncated (point data for {fit} of {header.n_frames} frames)")
    params, xyz = _read_ezc3d(path, name)
    point = params.get("POINT", {})
    n_points = xyz.shape[1]
    if n_points == 0 and header.n_points == 0:
        raise C3DError(f"{name}: no POINT data (the file stores 0 points per frame)")
    notes: list[str] = []
    if n_points != header.n_points:
        xyz, words = _read_header_layout(buf, header, n_points, name)
        notes.append(f"read with the header's layout ({header.n_points} points), not POINT:USED ({n_points})")
        n_points = header.n_points
    else:
        words = _words_in_step(buf, header, xyz, fit, name)
        if words is None:
            notes.append("fourth words not read: our layout disagrees with ezc3d's")
    labels = (_strings(point, "LABELS") + [""] * n_points)[:n_points]
    groups, declares = _model_groups(point)
    return RawC3D(
        name=name,
        source=str(path),
        header=header,
        labels=tuple(labels),
        xyz=xyz,
        words=words,
        units=_units_text(point, name),
        rate=_rate(point, header, name),
        scale=header.scale,
        groups=groups,
        declares_model_outputs=declares,
        manufacturer=_manufacturer(params),
        notes=tuple(notes),
    )


def _read_header_layout(buf: bytes, header: Header, n_used: int, name: str):
    # ezc3d lays frames out with POINT:USED points; when the header disagrees, the
    # header's layout is the one that fits the data (kyowadengyo.c3d: header 11 points,
    # POINT:USED 12; read with 12, every frame after the first is shifted).
    if header.n_points == 0:
        raise C3DError(f"{name}: cannot read: the header says 0 points per frame but POINT:USED says {n_used}")
    warnings.warn(
        f"{name}: the header says {header.n_points} points per frame but POINT:USED says {n_used}; "
        f"read with the header's layout",
        CamplaceWarning,
        stacklevel=4,
    )
    xyz, words = read_point_block(buf, header, header.n_frames)
    _, _, valid = decode_fourth_word(words, header.scale)
    xyz = np.where(valid[..., None], xyz, np.nan)
    return xyz, words


def _words_in_step(buf: bytes, header: Header, xyz: np.ndarray, fit: int, name: str):
    """The fourth words, if our reading of the data section matches ezc3d's coordinates."""
    n_frames = xyz.shape[0]
    if n_frames > fit:
        return None
    mine, words = read_point_block(buf, header, n_frames)
    seen = np.all(np.isfinite(xyz), axis=-1)
    tol = 1e-6 * max(1.0, float(np.abs(xyz[seen]).max(initial=0.0)))
    if not np.allclose(mine[seen], xyz[seen], rtol=1e-6, atol=tol):
        warnings.warn(
            f"{name}: camera masks not read: the data section does not decode as ezc3d reads it",
            CamplaceWarning,
            stacklevel=4,
        )
        return None
    return words


def _units_text(point: dict, name: str) -> str:
    units = _strings(point, "UNITS")
    if not units or not units[0]:
        warnings.warn(f"{name}: no POINT:UNITS, assuming mm", CamplaceWarning, stacklevel=4)
        return "mm"
    return units[0]


def unit_scale(units: str, name: str = "file") -> float:
    """Metres per unit of a ``POINT:UNITS`` value (``'mm'``, ``'cm'``, ``'m'``, any case,
    blanks and NULs ignored); :class:`C3DError` naming the file and the value otherwise."""
    key = re.sub(r"[\s\x00]+", "", str(units)).lower()
    if key not in UNIT_SCALE:
        raise C3DError(f"{name}: unknown POINT:UNITS {_clean(units)!r}; expected mm, cm or m")
    return UNIT_SCALE[key]


def _rate(point: dict, header: Header, name: str) -> float:
    rate = np.asarray(point.get("RATE", []), dtype=float).ravel()
    if rate.size and np.isfinite(rate[0]) and rate[0] > 0:
        return float(rate[0])
    if np.isfinite(header.rate) and header.rate > 0:
        return header.rate
    raise C3DError(f"{name}: no frame rate (POINT:RATE and the header rate are missing or 0)")


# ============================================================================ parsing

MASK_PER_SAMPLE = "per-sample mask"
MASK_ZERO = "none (all zero)"
MASK_NOT_WORDS = "none (non-standard fourth word)"
MASK_NOT_READ = "none (fourth words not read)"


def _placeholder(value: int) -> str:
    return f"constant placeholder 0x{value:02X}"


def _lab_value(lab: Lab | None, name: str):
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


def _frame_slice(frames) -> slice:
    from ..errors import ConfigError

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


def _slice_text(s: slice) -> str:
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
    xyz = raw.xyz * unit_scale(raw.units, raw.name)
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
    sel = _frame_slice(frames if frames is not None else _lab_value(lab, "frames"))
    n_stored = raw.xyz.shape[0]
    rows = np.arange(n_stored)[sel]
    if n_stored and not len(rows):
        raise C3DError(f"{raw.name}: frames {_slice_text(sel)} select no frame (the file has {n_stored})")
    xyz, decoded = _positions_m(raw, bool(_lab_value(lab, "zero_is_gap")))
    valid = np.all(np.isfinite(xyz), axis=-1)

    includes = _globs(_lab_value(lab, "include")) + _globs(include)
    excludes = _globs(_lab_value(lab, "exclude")) + _globs(exclude)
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
        return float(_lab_value(None, "marker_radius"))
    r = lab.radius_of(label)
    if ":" in label and r == lab.marker_radius:
        r = lab.radius_of(_short(label))
    return float(r)


# ============================================================================ public API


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
    raw = _read(path)
    trial, _ = parse_trial(raw, lab, frames=frames, include=include, exclude=exclude, stacklevel=2)
    if trial.n_markers == 0:
        raise C3DError(f"{raw.name}: no usable marker ({_exclusion_summary(trial.excluded, len(raw.labels))})")
    return trial


def _exclusion_summary(excluded, n_points: int) -> str:
    counts: dict[str, int] = {}
    for _, reason in excluded:
        key = reason.split(" (")[0] if reason.startswith(("model output", "not matched")) else reason
        key = "bone axis" if key.startswith("bone axis") else key
        key = "excluded by a glob" if key.startswith("excluded by") else key
        counts[key] = counts.get(key, 0) + 1
    parts = ", ".join(f"{n} {k}" for k, n in counts.items())
    return f"{n_points} points: {parts}" if parts else f"{n_points} points"


# ============================================================================ movement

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


def vertical_axis_guess(positions: np.ndarray) -> str:
    """The axis along which the body is tallest: largest median per-frame extent of the
    markers (a standing or walking person is taller than wide or deep)."""
    valid = np.all(np.isfinite(positions), axis=-1)
    frames = valid.sum(axis=1) >= 2
    if not frames.any():
        return ""
    p = np.where(valid[frames][..., None], positions[frames], np.nan)
    extent = np.nanmax(p, axis=1) - np.nanmin(p, axis=1)  # (frames, 3)
    return AXES[int(np.argmax(np.median(extent, axis=0)))]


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


# ============================================================================ info


@dataclass(frozen=True)
class MarkerInfo:
    """One marker used: ``n_valid`` samples seen, ``gap_fraction`` of the kept frames
    missing, ``longest_gap`` the longest run of missing frames (at the ends too)."""

    label: str
    n_valid: int
    gap_fraction: float
    longest_gap: int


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
    raw = _read(path)
    trial, parsed = parse_trial(raw, lab, frames=frames, stacklevel=2)
    h = raw.header
    sel = _frame_slice(frames if frames is not None else _lab_value(lab, "frames"))
    n_stored = raw.xyz.shape[0]
    return TrialInfo(
        name=raw.name,
        source=raw.source,
        format=f"{_PROCESSOR_NAMES[h.processor]} {'REAL' if h.is_float else 'INT'}",
        rate=trial.rate,
        n_frames_stored=n_stored,
        n_frames=trial.n_frames,
        selection=_slice_text(sel),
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
        movement=movement(trial, _lab_value(lab, "up")),
        notes=raw.notes,
    )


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
    lines.append(f"  units       {info.units!s} (read as metres)")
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
        lines.append(
            f"  movement    along {sign}{m.progression_axis}, {m.distance:.2f} m in {m.duration:.2f} s "
            f"({m.speed:.2f} m/s)"
        )
    vertical = f"  vertical    {m.up}"
    if m.vertical_guess and m.vertical_guess != m.up:
        vertical += f" (but the markers look vertical along {m.vertical_guess})"
    elif m.vertical_guess:
        vertical += " (the markers agree)"
    lines.append(vertical)
    for note in info.notes:
        lines.append(f"  note        {note}")
    return "\n".join(lines)
