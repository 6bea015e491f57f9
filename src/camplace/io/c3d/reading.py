"""File -> bytes -> :class:`RawC3D`: what a C3D file holds, before any interpretation.

:func:`read_raw` opens: it refuses anything but a regular file (a FIFO, a device, a
directory, a link to one) before opening it for reading, opens it without blocking and
reads no more bytes than the file's size.  :func:`parse_raw` parses those bytes: the
header (:mod:`.header`), the parameter section with the checks that keep ezc3d from
crashing, hanging or allocating without bound (:mod:`.parameters`), then either ezc3d
(Intel and DEC files: parameters and positions) or camplace's own reader (SGI/MIPS files,
which ezc3d refuses; long trials, see :data:`OWN_READER_SAMPLES`; or any file when no
ezc3d call is given).
"""

from __future__ import annotations

import contextlib
import os
import re
import stat
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from camplace.errors import C3DError, CamplaceWarning
from camplace.io.c3d.header import BLOCK, Header, decode_fourth_word, frames_in_file, parse_header, read_point_block
from camplace.io.c3d.parameters import check_data_section, parse_parameters

__all__ = ["RawC3D", "read_raw", "MODEL_OUTPUT_GROUPS"]

#: ``POINT`` parameters that list model outputs (labels that are not markers).
MODEL_OUTPUT_GROUPS = ("ANGLES", "FORCES", "MOMENTS", "POWERS", "SCALARS", "REACTIONS", "MODELED_MARKERS")

#: Point samples (frames x points) above which camplace reads the file with its own
#: reader rather than ezc3d: ezc3d builds an object per point per frame, about 190 MB a
#: minute of a 200 Hz, 60-marker trial (12 times the positions it returns), so a long
#: trial's reading memory would grow with its length.  The own reader gives what ezc3d
#: gives on every real file (tests/test_c3d_hostile.py) and holds arrays only.
OWN_READER_SAMPLES = 500_000

#: Bytes a file may hold past the end of the data its header and parameters declare: the
#: real recordings of ../shared/data/c3d end at most one 512-byte block past it.  A file
#: longer than this (a damaged size, a huge tail of zeros) is refused unread past the
#: declared data.
TAIL_BYTES = 64 * 1024
#: ... or this share of the declared size, when that is more.
TAIL_SHARE = 0.05
#: The first read of a file [bytes]: smaller files are read in one go; a larger one has its
#: declared size checked on this first part (header and parameters) before the rest.
_FIRST_READ = 1 << 24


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


def clean_text(text) -> str:
    """A C3D string parameter without blanks and NULs at either end."""
    return str(text).replace("\x00", " ").strip()


def _strings(point: dict, key: str) -> list[str]:
    """``key``, ``key2``, ``key3``... of a parameter group, concatenated, stripped."""
    out: list[str] = []
    names = [k for k in point if re.fullmatch(re.escape(key) + r"(\d*)", k)]
    for k in sorted(names, key=lambda k: int(k[len(key) :] or 1)):
        value = point[k]
        if isinstance(value, (list, tuple)):
            out += [clean_text(v) for v in value]
    return out


def _value_text(value) -> str:
    if isinstance(value, (list, tuple)):
        return " ".join(clean_text(v) for v in value if clean_text(v))
    arr = np.asarray(value).ravel()
    return ".".join(f"{v:g}" for v in arr)


_NOT_REGULAR = (
    (stat.S_ISDIR, "is a directory"),
    (stat.S_ISFIFO, "is a FIFO (named pipe), not a regular file"),
    (stat.S_ISCHR, "is a character device, not a regular file"),
    (stat.S_ISBLK, "is a block device, not a regular file"),
    (stat.S_ISSOCK, "is a socket, not a regular file"),
)


def _refuse_not_regular(mode: int, name: str) -> None:
    for test, what in _NOT_REGULAR:
        if test(mode):
            raise C3DError(f"{name}: cannot read: {what}")
    if not stat.S_ISREG(mode):
        raise C3DError(f"{name}: cannot read: not a regular file")


def _os_error(e: OSError, name: str) -> C3DError:
    if isinstance(e, (FileNotFoundError, NotADirectoryError)):
        return C3DError(f"{name}: cannot read: no such file")
    if isinstance(e, IsADirectoryError):
        return C3DError(f"{name}: cannot read: is a directory")
    return C3DError(f"{name}: cannot read: {e.strerror or e}")


@contextlib.contextmanager
def _open_regular(path: Path, name: str):
    """``(file descriptor, bytes)`` of a regular file, read whole but never past its size.

    ``os.stat`` comes first (it follows links: a link to ``/dev/zero`` is a device), so a
    FIFO is refused before anything opens it; the open is non-blocking, and the opened
    file is checked again, in case the path was swapped in between.
    """
    try:
        mode = os.stat(path).st_mode
    except OSError as e:
        raise _os_error(e, name) from None
    _refuse_not_regular(mode, name)
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0))
    except OSError as e:
        raise _os_error(e, name) from None
    try:
        st = os.fstat(fd)
        _refuse_not_regular(st.st_mode, name)
        try:
            chunks, left = [], st.st_size
            while left > 0:
                chunk = os.read(fd, min(left, _FIRST_READ))
                if not chunk:
                    break  # the file shrank meanwhile: what is there is read
                chunks.append(chunk)
                left -= len(chunk)
                if len(chunks) == 1 and len(chunk) >= 2 and chunk[1] != 0x50:
                    break  # not a C3D file: the first bytes say so, read no further
                if len(chunks) == 1 and left > 0:
                    _check_declared_size(chunk, st.st_size, name)  # before reading the rest
            buf = b"".join(chunks)
        except C3DError:
            raise
        except OSError as e:
            raise _os_error(e, name) from None
        except MemoryError:
            raise C3DError(f"{name}: cannot read: not enough memory for its {st.st_size} bytes") from None
        yield fd, buf
    finally:
        os.close(fd)


def _fd_path(fd: int, path: Path) -> str:
    """A path that opens the file behind ``fd`` (Linux), else ``path``: ezc3d then reads
    the very file checked here, even if the name was swapped for a FIFO meanwhile."""
    proc = f"/proc/self/fd/{fd}"
    return proc if os.path.exists(proc) else str(path)


def _ezc3d_message(e: Exception) -> str:
    text = str(e).splitlines()[0] if str(e) else type(e).__name__
    text = text.replace(": iostream error", "").strip().rstrip(".")
    if "format is not standard" in text:
        return "ezc3d says the format is not standard"
    return f"ezc3d: {text}"


def _read_ezc3d(path: str, name: str):
    """Parameters (plain dicts of lists/arrays) and points (n_frames, n_points, 3) via ezc3d."""
    try:
        import ezc3d

        c = ezc3d.c3d(path)
        params = {
            group: {k: v["value"] for k, v in c["parameters"][group].items() if k != "__METADATA__"}
            for group in ("POINT", "MANUFACTURER")
            if group in c["parameters"]
        }
        points = np.asarray(c["data"]["points"], dtype=np.float64)[:3].transpose(2, 1, 0)
    except Exception as e:  # ezc3d raises RuntimeError, OSError, ValueError...: never let one out
        raise C3DError(f"{name}: cannot read: {_ezc3d_message(e)}") from None
    return params, np.ascontiguousarray(points)


def _read_own(buf: bytes, header: Header, section, frames: int):
    """What :func:`_read_ezc3d` gives, read by camplace: parameters from the walked
    section, points laid out with ``POINT:USED`` points per frame (as ezc3d does), NaN
    where the fourth word is negative; and the fourth words read with them."""
    params = section.values("POINT", "MANUFACTURER")
    used = section.get("POINT", "USED")
    n_points = int(used.first(section.processor)) if used is not None and used.count else 0
    n_frames = min(frames, frames_in_file(buf, header, n_points)) if n_points else 0
    if n_points == 0:
        return params, np.zeros((n_frames, 0, 3)), np.zeros((n_frames, 0))
    xyz, words = read_point_block(buf, header, n_frames, n_points)
    _, _, valid = decode_fourth_word(words, header.scale)
    xyz = np.array(xyz, dtype=np.float64)  # its own contiguous copy, not a view of every value read
    xyz[~valid] = np.nan
    return params, xyz, words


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


def _declared_end(header: Header, layout: dict) -> int:
    """Where the data the header and parameters declare ends [bytes]."""
    return (max(header.data_start, 1) - 1) * BLOCK + layout["frames"] * layout["frame_bytes"]


def _refuse_tail(size: int, end: int, name: str) -> None:
    if size > end + max(TAIL_BYTES, TAIL_SHARE * end):
        raise C3DError(
            f"{name}: cannot read: the file is {size:,} bytes but its header and parameters declare {end:,}; "
            "expected a C3D file of the size it declares (is it damaged, or joined to other data?)"
        )


def _check_declared_size(head: bytes, size: int, name: str) -> None:
    """Refuse a file larger than its first part (header and parameters) declares, before
    the rest is read; a first part that cannot be parsed is left to the full parse."""
    try:
        header = parse_header(head, name)
        layout = check_data_section(parse_parameters(head, header, name), header, size, name)
    except C3DError:
        return
    _refuse_tail(size, _declared_end(header, layout), name)


def read_raw(path) -> RawC3D:
    """Read a C3D file: refuse what is not a regular file, then :func:`parse_raw`."""
    path = Path(path)
    name = path.name or str(path)
    with _open_regular(path, name) as (fd, buf):
        ez_path = _fd_path(fd, path)
        return parse_raw(buf, name, str(path), ezc3d=lambda: _read_ezc3d(ez_path, name))


def parse_raw(buf: bytes, name: str = "file", source: str = "", ezc3d=None) -> RawC3D:
    """Parse the bytes of a whole C3D file.

    ``ezc3d`` is a callable returning ``(parameters, points)`` (see :func:`_read_ezc3d`),
    called only after the header and the parameter section passed every check; None, or
    an SGI/MIPS file, reads everything with camplace's own reader.
    """
    header = parse_header(buf, name)
    fit = frames_in_file(buf, header)
    if header.n_points and fit < header.n_frames:
        raise C3DError(f"{name}: cannot read: file is truncated (point data for {fit} of {header.n_frames} frames)")
    section = parse_parameters(buf, header, name)
    layout = check_data_section(section, header, len(buf), name)
    _refuse_tail(len(buf), _declared_end(header, layout), name)
    long_trial = layout["frames"] * max(header.n_points, 0) > OWN_READER_SAMPLES
    own_words = None
    if ezc3d is None or header.processor == "mips" or long_trial:
        params, xyz, own_words = _read_own(buf, header, section, layout["frames"])
    else:
        params, xyz = ezc3d()
    point = params.get("POINT", {})
    n_points = xyz.shape[1]
    if n_points == 0 and header.n_points == 0:
        raise C3DError(f"{name}: no POINT data (the file stores 0 points per frame)")
    notes: list[str] = []
    if n_points != header.n_points:
        xyz, words = _read_header_layout(buf, header, n_points, name)
        notes.append(f"read with the header's layout ({header.n_points} points), not POINT:USED ({n_points})")
        n_points = header.n_points
    elif own_words is not None:
        words = own_words  # read in step with xyz by construction
    else:
        words = words_in_step(buf, header, xyz, fit, name)
        if words is None:
            notes.append("fourth words not read: our layout disagrees with ezc3d's")
    labels = (_strings(point, "LABELS") + [""] * n_points)[:n_points]
    groups, declares = _model_groups(point)
    return RawC3D(
        name=name,
        source=source or name,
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
        f"{name}: the header says {header.n_points} points per frame but POINT:USED says {n_used}; read with the header's layout",
        CamplaceWarning,
        stacklevel=5,
    )
    xyz, words = read_point_block(buf, header, header.n_frames)
    _, _, valid = decode_fourth_word(words, header.scale)
    xyz = np.where(valid[..., None], xyz, np.nan)
    return xyz, words


def words_in_step(buf: bytes, header: Header, xyz: np.ndarray, fit: int, name: str):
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
            stacklevel=5,
        )
        return None
    return words


def _units_text(point: dict, name: str) -> str:
    units = _strings(point, "UNITS")
    if not units or not units[0]:
        warnings.warn(f"{name}: no POINT:UNITS, assuming mm", CamplaceWarning, stacklevel=5)
        return "mm"
    return units[0]


def _rate(point: dict, header: Header, name: str) -> float:
    rate = np.asarray(point.get("RATE", []), dtype=float).ravel()
    if rate.size and np.isfinite(rate[0]) and rate[0] > 0:
        return float(rate[0])
    if np.isfinite(header.rate) and header.rate > 0:
        return header.rate
    raise C3DError(f"{name}: no frame rate (POINT:RATE and the header rate are missing or 0)")
