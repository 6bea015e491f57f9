"""The C3D parameter section, bytes -> parameters, and the checks that protect ezc3d.

:func:`parse_parameters` walks the section the way ezc3d 1.7 reads it -- one record after
the other, each record's "offset to next" pointing exactly where the record ends -- and
refuses, with one line naming the file, the parameter (``GROUP:NAME``, or the byte offset
of the record when no name can be read) and the problem, every record that ezc3d would
read past, crash on or allocate without bound for.  What ezc3d trusts (its
``Parameters.cpp``, ``Group.cpp``, ``Parameter.cpp`` and ``ezc3d.cpp``):

- a description length is read as a *signed* byte and then as an unsigned count: a
  length of 128 or more asks for about 4 GiB and overflows its buffer (segfault);
- the number of dimensions is a signed byte: a negative count, or no dimension for a
  character parameter, leaves the dimension list empty and ezc3d indexes it (segfault);
- dimensions are read one byte each and their product is read value by value with no
  end-of-file check: ``POINT:LABELS`` with 7 dimensions of 255 asks for 255**7 strings
  (gigabytes, then ``std::bad_alloc``; shorter products just take minutes);
- ``POINT:USED``, ``POINT:SCALE``, ``POINT:RATE``, ``POINT:FRAMES``, ``ANALOG:USED``,
  ``ANALOG:RATE`` and ``ANALOG:GEN_SCALE`` are read as ``values[0]``, and
  ``ANALOG:SCALE``/``ANALOG:OFFSET`` as one value per used channel, with no size check.

:func:`check_data_section` then works out what ezc3d will allocate for the data section
(points and analog values per frame, frames) from the header and these parameters, and
refuses what the file's size cannot hold.

Values come back as ezc3d gives them (:meth:`Parameter.value`): a character parameter is
a list of strings (one per entry of its first dimension, trailing blanks removed), a
numeric one a flat float64 array; so SGI/MIPS files, which ezc3d refuses, are read from
here with the same code downstream.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from camplace.errors import C3DError
from camplace.io.c3d.header import BLOCK, Header, numbers

__all__ = ["Parameter", "ParameterSection", "parse_parameters", "check_data_section", "MAX_DIMENSIONS"]

#: Most dimensions a parameter may have (the C3D format allows 7).
MAX_DIMENSIONS = 7

#: ``type`` byte of a parameter record -> bytes per value (-1 = character).
_TYPES = {-1: 1, 1: 1, 2: 2, 4: 4}

#: Parameters ezc3d reads as ``values[0]`` (absent ones get defaults).
_FIRST_VALUE = (
    ("POINT", "USED"),
    ("POINT", "SCALE"),
    ("POINT", "RATE"),
    ("POINT", "FRAMES"),
    ("POINT", "DATA_START"),
    ("ANALOG", "USED"),
    ("ANALOG", "RATE"),
    ("ANALOG", "GEN_SCALE"),
)

#: Frames ezc3d may loop over when a frame holds no byte (it then never meets the end).
_MAX_EMPTY_FRAMES = 65535


@dataclass(frozen=True)
class Parameter:
    """One parameter record: ``type`` -1 (character), 1 (byte), 2 (16-bit integer) or 4
    (float); ``dims`` as stored; ``data`` the raw value bytes; ``offset`` [bytes] where
    the record starts in the file."""

    group: str
    name: str
    type: int
    dims: tuple[int, ...]
    data: bytes
    offset: int
    description: str = ""
    locked: bool = False

    @property
    def key(self) -> str:
        return f"{self.group}:{self.name}"

    @property
    def count(self) -> int:
        """Number of values (characters for a character parameter)."""
        return math.prod(self.dims) if self.dims else (0 if self.type == -1 else 1)

    def value(self, processor: str):
        """The value as ezc3d gives it: list of str (character) or flat float64 array."""
        if self.type == -1:
            # ezc3d reads one character at a time into C strings: a NUL adds nothing
            text = self.data.decode("latin-1")
            if len(self.dims) <= 1:
                return [_chars(text)] if self.dims and self.dims[0] else []
            width, n = self.dims[0], math.prod(self.dims[1:])
            return [_chars(text[i * width : (i + 1) * width]) for i in range(n)]
        if self.type == 4:
            return numbers(self.data, processor, True)
        if self.type == 1:
            return np.frombuffer(self.data, dtype=np.int8).astype(np.float64)
        return numbers(self.data, processor, False)

    def first(self, processor: str) -> float:
        """The first value as a number (callers check :attr:`count` first)."""
        return float(self.value(processor)[0])


def _cut(text: str) -> str:
    # ezc3d reads a name as one C string: it ends at the first NUL
    return text.split("\x00", 1)[0]


def _chars(text: str) -> str:
    # ezc3d reads a value one character at a time, each a C string (a NUL adds
    # nothing), then removes trailing blanks
    return text.replace("\x00", "").rstrip(" ")


@dataclass(frozen=True)
class ParameterSection:
    """The parameters of a file by group name, then parameter name (as stored)."""

    processor: str
    groups: dict = field(default_factory=dict)  # group name -> {parameter name -> Parameter}
    n_records: int = 0

    def get(self, group: str, name: str) -> Parameter | None:
        return self.groups.get(group, {}).get(name)

    def values(self, *groups: str) -> dict:
        """``{group: {name: value}}`` as :func:`~camplace.io.c3d.reading._read_ezc3d` gives it."""
        return {g: {k: p.value(self.processor) for k, p in self.groups[g].items()} for g in groups if g in self.groups}

    def numbers_of(self, group: str, name: str) -> np.ndarray:
        """All values of ``group:name`` then ``name2``, ``name3``... (ezc3d's channel lists)."""
        out = []
        for i, key in enumerate([name] + [f"{name}{k}" for k in range(2, 100)]):
            p = self.get(group, key)
            if p is None:
                if i:
                    break
                continue
            if p.type != -1:
                out.append(np.asarray(p.value(self.processor), dtype=np.float64))
        return np.concatenate(out) if out else np.zeros(0)


def _int8(b: int) -> int:
    return b - 256 if b > 127 else b


def parse_parameters(buf: bytes, header: Header, name: str = "file") -> ParameterSection:
    """Walk the parameter section of ``buf`` (the whole file) record by record.

    Raises
    ------
    C3DError
        One line naming ``name``, the parameter (or the byte offset of its record) and
        what is wrong: a record past the end of the file, a negative or oversized length,
        an unknown type, more than :data:`MAX_DIMENSIONS` dimensions, data that do not
        fit in the file, or an offset to the next record that does not point where the
        record ends (which also rules out loops).
    """
    order = ">" if header.processor == "mips" else "<"
    size = len(buf)
    start = (header.param_block - 1) * BLOCK
    pos = start + 4  # the preamble: first block, key 0x50, number of blocks, processor
    group_names: dict[int, str] = {}
    group_shown: dict[int, str] = {}  # the names as messages show them
    records: list[tuple[int, str, int, tuple[int, ...], bytes, int, str, bool]] = []
    n_records = 0

    def fail(where: str, problem: str):
        raise C3DError(f"{name}: cannot read: {where}: {problem}")

    def need(where: str, at: int, n: int, what: str) -> None:
        if at + n > size:
            fail(where, f"{what} runs past the end of the file (byte {at + n} of {size})")

    while True:
        where = f"parameter record at byte {pos}"
        need(where, pos, 2, "the record")
        n_name, gid = _int8(buf[pos]), _int8(buf[pos + 1])
        if n_name == 0:
            break  # the end of the section
        need(where, pos + 2, abs(n_name), "its name")
        # kept as stored: ezc3d looks names up by exact match too
        pname = _cut(buf[pos + 2 : pos + 2 + abs(n_name)].decode("latin-1"))
        shown = pname if pname.isprintable() and pname.isascii() else ascii(pname)
        p = pos + 2 + abs(n_name)
        if gid == 0:
            fail(where, f"record {shown!r} has group id 0 (groups are numbered from 1)")
        if gid < 0:
            where = f"group {shown or '(no name)'} (byte {pos})"
        else:
            where = f"{group_shown.get(gid, f'group {gid}')}:{shown or '(no name)'} (byte {pos})"
        need(where, p, 2, "the offset to the next record")
        step = _word(order, buf, p)
        next_pos = 0 if step == 0 else p + step
        p += 2
        if gid < 0:
            p, description = _description(buf, p, where, fail, need)
            group_names[-gid], group_shown[-gid] = pname, shown
        else:
            need(where, p, 2, "the type and dimension count")
            kind, n_dims = _int8(buf[p]), _int8(buf[p + 1])
            p += 2
            if kind not in _TYPES:
                fail(where, f"parameter type {kind}, expected -1 (character), 1 (byte), 2 (integer) or 4 (float)")
            if not 0 <= n_dims <= MAX_DIMENSIONS:
                fail(where, f"{n_dims} dimensions, expected 0 to {MAX_DIMENSIONS}")
            if n_dims == 0 and kind == -1:
                fail(where, "a character parameter with no dimension (ezc3d cannot read it)")
            need(where, p, n_dims, "its dimensions")
            dims = tuple(buf[p : p + n_dims])
            p += n_dims
            n_bytes = (math.prod(dims) if dims else 1) * _TYPES[kind]
            if p + n_bytes > size:
                shape = "x".join(map(str, dims)) or "scalar"
                fail(where, f"dimensions {shape} need {n_bytes} bytes of data, past the end of the file ({size} bytes)")
            data = bytes(buf[p : p + n_bytes])
            p += n_bytes
            p, description = _description(buf, p, where, fail, need)
            records.append((gid, pname, kind, dims, data, pos, description, n_name < 0))
        n_records += 1
        if next_pos == 0:
            break  # the last record says so
        if next_pos != p:
            # ezc3d reads the records one after the other and stops with 'Bad c3d
            # formatting' when a pointer disagrees; a pointer backwards would loop
            fail(where, f"its offset to the next record points to byte {next_pos}, but the record ends at byte {p}")
        pos = next_pos

    groups: dict[str, dict[str, Parameter]] = {}
    for gid, pname, kind, dims, data, offset, description, locked in records:
        group = group_names.get(gid, "")
        groups.setdefault(group, {})[pname] = Parameter(group, pname, kind, dims, data, offset, description, locked)
    return ParameterSection(header.processor, groups, n_records)


def _word(order: str, buf: bytes, at: int) -> int:
    """The unsigned 16-bit word at ``at``."""
    return int.from_bytes(buf[at : at + 2], "big" if order == ">" else "little")


def _description(buf, p, where, fail, need):
    need(where, p, 1, "the description length")
    n = _int8(buf[p])
    if n < 0:
        # ezc3d turns a negative length into a 4 GiB read into a 1-byte buffer
        fail(where, f"description length {buf[p]}, expected 0 to 127")
    need(where, p + 1, n, "its description")
    return p + 1 + n, _cut(buf[p + 1 : p + 1 + n].decode("latin-1")).strip()


# ============================================================================ data section


def _first_values(section: ParameterSection, name: str) -> dict[str, float]:
    """The ``values[0]`` that ezc3d reads without a size check, each checked here."""
    out = {}
    for group, pname in _FIRST_VALUE:
        p = section.get(group, pname)
        if p is None:
            continue
        if p.type == -1:
            raise C3DError(f"{name}: cannot read: {p.key}: a character parameter, expected a number")
        if p.count == 0:
            raise C3DError(f"{name}: cannot read: {p.key}: no value (dimensions {'x'.join(map(str, p.dims))})")
        value = p.first(section.processor)
        if not math.isfinite(value):
            raise C3DError(f"{name}: cannot read: {p.key}: {value}, expected a finite number")
        out[p.key] = value
    return out


def check_data_section(section: ParameterSection, header: Header, size: int, name: str = "file") -> dict:
    """Refuse a file whose data section would make ezc3d allocate more than it holds.

    Works out, as ezc3d does (its ``updateHeader`` and ``Data`` constructor), the points
    per frame (``POINT:USED``), analog values per frame (``ANALOG:USED`` times
    ``ANALOG:RATE / POINT:RATE``) and frames (``POINT:FRAMES``, else the header's), and
    checks them against ``size`` [bytes], the file's size.  Returns what it found:
    ``points``, ``analogs`` (per frame), ``frames``, ``frame_bytes``.
    """
    v = _first_values(section, name)
    points = v.get("POINT:USED", 0.0)
    channels = v.get("ANALOG:USED", 0.0)
    for key, value in (("POINT:USED", points), ("ANALOG:USED", channels)):
        if value < 0 or value != int(value):
            raise C3DError(f"{name}: cannot read: {key}: {value:g}, expected a whole number of 0 or more")
    points, channels = int(points), int(channels)
    point_rate = v.get("POINT:RATE", 0.0)
    analog_rate = v.get("ANALOG:RATE", 0.0)
    for key, value in (("POINT:RATE", point_rate), ("ANALOG:RATE", analog_rate)):
        if value < 0:
            raise C3DError(f"{name}: cannot read: {key}: {value:g}, expected a rate of 0 or more [Hz]")
    subframes = 1 if int(point_rate) == 0 else int(analog_rate / point_rate)
    if channels:
        for pname in ("SCALE", "OFFSET"):
            n = section.numbers_of("ANALOG", pname).size
            if n < channels:
                raise C3DError(f"{name}: cannot read: ANALOG:{pname}: {n} value(s) for the {channels} channels of ANALOG:USED")
    # ezc3d: header frames are 1-based unless the first frame is 0; POINT:FRAMES wins
    first, last = header.first_frame, header.last_frame
    if first:
        first, last = first - 1, (last - 1 if last else last)
    frames_param = v.get("POINT:FRAMES", 0.0)
    if frames_param < 0:
        frames_param += 65536  # a 16-bit count past 32767 stored as a signed integer
    from_parameter = bool(frames_param) and int(frames_param) != last - first + 1
    if from_parameter:
        last = int(frames_param) + first - 1
    rotation = "ROTATION" in section.groups
    frames = 0 if (points == 0 and channels == 0 and not rotation) else last - first + 1
    point_size = 4 if v.get("POINT:SCALE", -1.0) < 0 else 2
    analog_size = 4 if header.scale < 0 else 2
    analogs = channels * subframes
    frame_bytes = 4 * points * point_size + analogs * analog_size
    start = (header.data_start - 1) * BLOCK
    data_bytes = size - start
    found = {"points": points, "analogs": analogs, "frames": max(frames, 0), "frame_bytes": frame_bytes}
    if frames == 0:
        return found
    layout = f"{points} points and {analogs} analog values per frame"
    if frames < 0:
        raise C3DError(f"{name}: cannot read: the header's last frame {header.last_frame} is before its first frame {header.first_frame}")
    if header.data_start < 1:
        raise C3DError(f"{name}: cannot read: the header puts the data section at block {header.data_start}")
    if frame_bytes == 0:
        if frames > _MAX_EMPTY_FRAMES:
            raise C3DError(f"{name}: cannot read: {frames} frames of no data ({layout})")
        return found
    if frame_bytes > data_bytes:
        raise C3DError(
            f"{name}: cannot read: one frame of {layout} takes {frame_bytes} bytes, "
            f"more than the {max(data_bytes, 0)} bytes of the data section"
        )
    if rotation and frames * frame_bytes > data_bytes:
        # ezc3d would then read rotations into frames it never made (out of bounds)
        said = "POINT:FRAMES says" if from_parameter else "the header says"
        raise C3DError(
            f"{name}: cannot read: {said} {frames} frames, but the data section holds {data_bytes // frame_bytes} frames of {layout}"
        )
    return found
