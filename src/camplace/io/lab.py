"""Lab YAML files: read, validate, write.

The only module that imports ``yaml`` (lazily, inside the functions).  A lab file is read
with a safe loader, then validated key by key; every problem is a
:class:`~camplace.errors.ConfigError` whose message is one line::

    <file>: <key.path>: <what is wrong>; expected <what>

for example ``lab.yaml: room.x: [8.0, -2.0] is inverted; expected [low, high] with
low < high``.  List items are named by their 0-based index (``cameras[2].position``).
Values that are valid but probably not what the user meant (a 7 m marker radius, a map
that may not fit in memory, an exclusion zone that excludes nothing) give a
:class:`~camplace.errors.CamplaceWarning` of the same shape.  The keys, their defaults,
choices and checks are declared once in :mod:`camplace.config.schema`; the reader walks that
table.  The full reference of the format is ``docs/config.md``.

Nothing read can exhaust the machine: only regular files are read (a FIFO, a device or a
folder is refused before it is opened for reading), at most
:data:`~camplace.config.schema.MAX_FILE_BYTES` of them, nested at most
:data:`~camplace.config.schema.MAX_DEPTH` deep, and a grid above ``grid.max_cells`` cells is
refused before anything is allocated.

The YAML dialect is YAML 1.1 as PyYAML reads it, with fixes that matter for lab
files: ``1e-5`` is a number (not a string), ``1:30`` is a string (not the sexagesimal
integer 90, so ``frames: 1:30`` means what it says), ``010`` is ten (not octal eight),
and ``2024-05-01`` stays a string.  A key given twice in one mapping is an error.
"""

from __future__ import annotations

import difflib
import functools
import math
import numbers
import os
import re
import stat
import warnings
from typing import Any

import numpy as np

from camplace.config import schema
from camplace.errors import CamplaceWarning, ConfigError
from camplace.model import (
    AXES, Body, Box, Camera, CameraModel, Lab, Mounting, Obstacle, SegmentSpec, Zone, cells_message, face_axis, surface_names,
    wall_names,
)

__all__ = ["load_lab", "parse_lab", "dump_lab", "surface_names", "MAX_CELLS"]

#: Unit name -> how many of them make a metre (divide by it: exact for whole numbers).
UNITS = {"m": 1.0, "cm": 100.0, "mm": 1000.0}

#: Above this many map cells (all mapped surfaces together) loading warns about memory.
MAX_CELLS = schema.WARN_CELLS

#: Bytes held per map cell: the int64 counts and the float64 occlusion.
BYTES_PER_CELL = schema.BYTES_PER_CELL

#: A marker radius above this [m] is almost certainly a unit slip.
MAX_MARKER_RADIUS = 0.05

#: A room side above this [m] is almost certainly a unit slip.
MAX_ROOM_SIDE = 100.0

#: A body segment radius above this [m] is almost certainly a unit slip (a trunk is ~0.15 m).
MAX_SEGMENT_RADIUS = 0.5

#: A camera further than this [m] (plus the setback) from its named surface is odd.
MOUNT_TOLERANCE = 0.5

# The keys each mapping accepts, in the order the reference documents them (from the
# schema).  Keys of list items are under "<list>[]".
SCHEMA: dict[str, tuple[str, ...]] = {section: schema.keys(section) for section in schema.sections("lab")}
LAYOUT_SCHEMA: dict[str, tuple[str, ...]] = {section: schema.keys(section, "layout") for section in schema.sections("layout")}

SEPARATION_MEASURES = schema.choices("separation.measure")

_FRAMES_EXPECTED = "'START:STOP:STEP' with whole numbers (Python slice; any part may be empty), e.g. '100:500' or '::2'"
_WHOLE = re.compile(r"[-+]?[0-9]+")


# ----------------------------------------------------------------------------- public API


def load_lab(path) -> Lab:
    """Read and validate a lab YAML file.

    Parameters
    ----------
    path : str or os.PathLike
        The lab file.  Its name starts every error message.

    Returns
    -------
    Lab
        Lengths in metres whatever ``units`` the file used; ``source`` is ``str(path)``.

    Raises
    ------
    ConfigError
        The file is missing, unreadable, not YAML, or has a bad key, type or value.
    """
    source = os.fspath(path)
    source = source.decode() if isinstance(source, bytes) else source
    text = _read_text(source)
    lab, notes = _parse(_load_yaml(text, source), source)
    for note in notes:
        warnings.warn(note, CamplaceWarning, stacklevel=2)
    return lab


def parse_lab(data: dict | str, source: str = "<string>") -> Lab:
    """Validate lab settings given as YAML text or as the mapping it would load to.

    ``source`` names the settings in messages and becomes ``Lab.source``.  A mapping may
    use tuples for lists and NumPy numbers; it is not modified.
    """
    if isinstance(data, str):
        data = _load_yaml(data, source, hint_path=True)
    lab, notes = _parse(data, source)
    for note in notes:
        warnings.warn(note, CamplaceWarning, stacklevel=2)
    return lab


def dump_lab(lab: Lab) -> str:
    """The lab as commented YAML text, every key written out, lengths in metres.

    Written by walking :data:`camplace.config.schema.LAB_FIELDS`, so a new key is written as soon
    as it is declared.  :func:`load_lab` reads the text back to an equal lab (``source``
    and ``is_default`` aside, which are not settings).  ``map_volume`` is kept only when
    there is a volume.
    """
    out = ["# camplace lab: lengths in metres, angles in degrees; reference: docs/config.md"]
    skip: tuple[str, ...] = ("units",)  # lengths are written in metres, the default unit
    for f in schema.LAB_FIELDS:
        if f.key in skip or f.parent.startswith(skip) or "[]" in f.key:
            continue
        indent = "  " * f.key.count(".")
        if f.kind == "section":
            if f.default is None and _attr(lab, f.key) is None:  # an optional section left out
                out.append(f"{indent}{f.name}: null  # {_NONE_COMMENT[f.key]}")
                skip += (f.key,)
                continue
            out.append(f"{indent}{f.name}:" + (f"  # {f.comment}" if f.comment else ""))
            continue
        if f.parent == "frames":  # frames is written as one 'START:STOP:STEP' string
            continue
        if f.key in ("camera.focal_px", "camera.sensor_px"):  # the lens is written as its fov
            out.append(f"{indent}{f.name}: null  # {_NONE_COMMENT[f.key]}")
            continue
        out += _dump_field(f, _attr(lab, f.key), indent, lab.up)
    return "\n".join(out) + "\n"


# The comment after an optional setting written as null.
_NONE_COMMENT = {
    "volume": "no capture volume",
    "frames": "every frame",
    "mounting.height": "the whole surface",
    "target": "the capture-volume centre",
    "camera.fov": "every direction",
    "camera.focal_px": "or give the lens: focal_px: [fx, fy] with sensor_px: [w, h] [px]",
    "camera.sensor_px": "the sensor's [w, h] [px], with focal_px",
    "camera.max_range": "no limit",
    "scheduler": "map on this machine",
}


def _attr(lab: Lab, key: str):
    """The lab's value of a key (``volume``: the box; ``room.x``: [low, high])."""
    if key in ("room", "volume"):
        return getattr(lab, key)
    if key.startswith(("room.", "volume.")) and key != "volume.map":
        box = getattr(lab, key.split(".")[0])
        k = AXES.index(key[-1])
        return [box.lo[k], box.hi[k]]
    obj = lab
    for part in schema.field(key).attr.split("."):
        obj = getattr(obj, part)
    return obj


def _dump_field(f: schema.Field, value, indent: str, lab_up: str = "z") -> list[str]:
    comment = f"  # {f.comment}" if f.comment else ""
    head = f"{indent}{f.name}:"
    if value is None:
        return [f"{head} null  # {_NONE_COMMENT[f.key]}"]
    kind = f.kind
    if kind == "string":
        return [f"{head} {_q(value)}{comment}"]
    if kind == "choice":
        return [f"{head} {value}{comment}"]
    if kind == "bool":
        return [f"{head} {_b(value)}{comment}"]
    if kind in ("length", "number"):
        return [f"{head} {_f(value)}{comment}"]
    if kind == "whole":
        return [f"{head} {int(value)}{comment}"]
    if kind == "span":
        if f.key == "mounting.height":
            comment = "  # above the floor [m]"
        return [f"{head} {_list(_f(x) for x in value)}{comment}"]
    if kind == "point":
        return [f"{head} {_list(_f(c) for c in value)}  # [m]"]
    if kind == "angles":
        return [f"{head} {_list(_f(c) for c in value)}  # [h, v] [degrees]"]
    if kind == "frames":
        return [f"{head} {_q(_frames_text(value))}  # START:STOP:STEP, Python slice"]
    if kind == "globs":
        return [f"{head} {_list(_q(g) for g in value)}{comment}"]
    if kind in ("glob-lengths", "glob-weights"):
        return _dump_glob_map(f"{indent}{f.name}", value, f.comment)
    if kind == "surfaces":
        return [f"{head} {_list(value)}" + ("  # [] = every wall" if not value else "")]
    if kind == "list" and f.key == "mounting.tiers":
        shown = ", ".join(t if isinstance(t, str) else _list(_f(x) for x in t) for t in value)
        return [f"{head} [{shown}]" + (f"  # {f.comment}" if f.comment else "")]
    if kind == "list" and f.key == "mounting.exclude":
        return _dump_zones(value, indent)
    if kind == "list" and f.key == "cameras":
        return _dump_cameras(value, lab_up)
    if kind == "list" and f.key == "body.segments":
        return _dump_segments(value, indent)
    if kind == "list" and f.key == "obstacles":
        return _dump_obstacles(value)
    raise TypeError(f"dump_lab cannot write {f.key} ({kind})")  # pragma: no cover - a new kind


# ----------------------------------------------------------------------------- reading YAML


def _read_text(source: str, what: str = "a lab YAML file") -> str:
    """The file's text: a regular file of at most ``schema.MAX_FILE_BYTES``, UTF-8."""
    data = read_bounded(source, what)
    bom = b"\xef\xbb\xbf"
    skip = len(bom) if data.startswith(bom) else 0
    try:
        return data[skip:].decode("utf-8")
    except UnicodeDecodeError as e:
        raise ConfigError(f"{source}: byte {e.start + skip} is not UTF-8 text; expected a UTF-8 YAML file") from None


_SPECIAL = (
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def _not_regular(mode: int) -> str:
    for test, name in _SPECIAL:
        if test(mode):
            return name
    return "not a regular file"


def read_bounded(source: str, what: str, limit: int | None = None) -> bytes:
    """The bytes of a regular file, refusing anything else or anything longer than ``limit``.

    A FIFO, a device (or a link to one) and a folder are refused without reading from
    them, and never more than ``limit`` + 1 bytes are read, so a file that grows while it
    is read cannot exhaust memory either.

    Raises
    ------
    ConfigError
        ``<file>: <problem>; expected the path of <what>``.
    """
    limit = schema.MAX_FILE_BYTES if limit is None else limit
    try:
        info = os.stat(source)
    except FileNotFoundError:
        raise ConfigError(f"{source}: no such file; expected the path of {what}") from None
    except OSError as e:
        raise ConfigError(f"{source}: cannot be read ({e.strerror}); expected {what} that can be read") from None
    if stat.S_ISDIR(info.st_mode):
        raise ConfigError(f"{source}: is a folder; expected the path of {what}")
    if not stat.S_ISREG(info.st_mode):
        raise ConfigError(f"{source}: is {_not_regular(info.st_mode)}, not a file; expected the path of {what}")
    too_big = f"expected {what} of at most {limit:,} bytes"
    if info.st_size > limit:
        raise ConfigError(f"{source}: is {info.st_size:,} bytes; {too_big}")
    try:
        # O_NONBLOCK: should the path have become a FIFO since the stat, opening it must not
        # wait for a writer; the fstat below then refuses it.
        fd = os.open(source, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0))
    except FileNotFoundError:
        raise ConfigError(f"{source}: no such file; expected the path of {what}") from None
    except IsADirectoryError:
        raise ConfigError(f"{source}: is a folder; expected the path of {what}") from None
    except OSError as e:
        raise ConfigError(f"{source}: cannot be read ({e.strerror}); expected {what} that can be read") from None
    with os.fdopen(fd, "rb") as fh:
        mode = os.fstat(fh.fileno()).st_mode
        if not stat.S_ISREG(mode):
            raise ConfigError(f"{source}: is {_not_regular(mode)}, not a file; expected the path of {what}")
        try:
            data = fh.read(limit + 1)
        except OSError as e:
            raise ConfigError(f"{source}: cannot be read ({e.strerror}); expected {what} that can be read") from None
    if len(data) > limit:
        raise ConfigError(f"{source}: is more than {limit:,} bytes; {too_big}")
    return data


@functools.lru_cache(maxsize=1)
def _loader_class():
    import yaml

    int_tag, float_tag = "tag:yaml.org,2002:int", "tag:yaml.org,2002:float"
    dropped = {int_tag, float_tag, "tag:yaml.org,2002:timestamp"}

    class Loader(yaml.SafeLoader):
        """Safe loader: YAML 1.2 numbers, no sexagesimal or timestamps, no duplicate keys,
        nesting at most ``schema.MAX_DEPTH`` deep."""

        _depth = 0

        def compose_node(self, parent, index):
            # The composer recurses once per level: stop long before Python's recursion limit.
            self._depth += 1
            try:
                if self._depth > schema.MAX_DEPTH:
                    raise _TooDeep(self.peek_event().start_mark)
                return super().compose_node(parent, index)
            finally:
                self._depth -= 1

        yaml_implicit_resolvers = {
            first: [(tag, rx) for tag, rx in resolvers if tag not in dropped]
            for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
        }

        def construct_yaml_int(self, node):
            text = self.construct_scalar(node).replace("_", "")
            if len(text) > _MAX_DIGITS:
                raise _TooLong(node.start_mark, len(text))
            sign = -1 if text.startswith("-") else 1
            digits = text.lstrip("+-")
            if digits[:2] in ("0x", "0o"):
                return sign * int(digits[2:], 16 if digits[1] == "x" else 8)
            return sign * int(digits, 10)

        def construct_mapping(self, node, deep=False):
            seen = set()
            for key_node, _ in node.value:
                if not isinstance(key_node, yaml.ScalarNode) or key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node)
                try:
                    duplicate = key in seen
                    seen.add(key)
                except TypeError:  # unhashable key: the base class reports it
                    continue
                if duplicate:
                    raise _DuplicateKey(key, key_node.start_mark)
            return super().construct_mapping(node, deep=deep)

    Loader.add_implicit_resolver(
        int_tag, re.compile(r"^(?:[-+]?[0-9][0-9_]*|[-+]?0x[0-9a-fA-F_]+|[-+]?0o[0-7_]+)$"), list("-+0123456789")
    )
    Loader.add_implicit_resolver(
        float_tag,
        re.compile(
            r"^(?:[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)(?:[eE][-+]?[0-9]+)?"
            r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$"
        ),
        list("-+0123456789."),
    )
    Loader.add_constructor(int_tag, Loader.construct_yaml_int)
    return Loader


class _DuplicateKey(Exception):
    def __init__(self, key, mark):
        super().__init__(key)
        self.key, self.mark = key, mark


#: Longest whole number read [digits] (Python refuses to convert more than 4,300).
_MAX_DIGITS = 1000


class _TooLong(Exception):
    def __init__(self, mark, n):
        super().__init__("too long")
        self.mark, self.n = mark, n


class _TooDeep(Exception):
    def __init__(self, mark):
        super().__init__("too deep")
        self.mark = mark


def _load_yaml(text: str, source: str, hint_path: bool = False, what: str = "a YAML mapping of lab settings") -> Any:
    import yaml

    if len(text) > schema.MAX_FILE_BYTES:
        raise ConfigError(f"{source}: is {len(text):,} characters; expected YAML text of at most {schema.MAX_FILE_BYTES:,}")
    try:
        data = yaml.load(text, Loader=_loader_class())  # noqa: S506 - a SafeLoader subclass
    except _TooDeep as e:
        raise ConfigError(
            f"{source}: line {e.mark.line + 1}: nested more than {schema.MAX_DEPTH} levels deep; "
            f"expected {what}, a few levels deep"
        ) from None
    except RecursionError:  # a deep structure the depth count did not see (e.g. in a flow scalar key)
        raise ConfigError(f"{source}: nested too deeply to read; expected {what}, a few levels deep") from None
    except _TooLong as e:
        raise ConfigError(
            f"{source}: line {e.mark.line + 1}: a whole number of {e.n:,} digits; "
            f"expected numbers of at most {_MAX_DIGITS:,} digits"
        ) from None
    except _DuplicateKey as e:
        raise ConfigError(
            f"{source}: line {e.mark.line + 1}: duplicate key {_show(e.key)}; expected each key once in a mapping"
        ) from None
    except yaml.MarkedYAMLError as e:
        mark = e.problem_mark or e.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""
        problem = e.problem or e.context or "unreadable"
        raise ConfigError(f"{source}: {where}not valid YAML ({problem}); expected {what}") from None
    except yaml.YAMLError as e:
        problem = " ".join(str(e).split())[:200]
        raise ConfigError(f"{source}: not valid YAML ({problem}); expected {what}") from None
    if hint_path and isinstance(data, str) and "\n" not in text.strip() and data.endswith((".yaml", ".yml")):
        raise ConfigError(
            f"{source}: the text {_show(data)} looks like a file name; expected YAML text (use load_lab to read a file)"
        )
    return data


# ----------------------------------------------------------------------------- validation


def _join(path: str, key) -> str:
    return f"{path}.{key}" if path else str(key)


def _kind(value) -> str:
    if value is None:
        return "empty"
    if isinstance(value, bool) or isinstance(value, np.bool_):
        return "a boolean"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, numbers.Number):
        return "a number"
    if isinstance(value, (list, tuple)):
        return "a list"
    if isinstance(value, dict):
        return "a mapping"
    return f"a {type(value).__name__}"


def _show(value, limit: int = 60) -> str:
    """A value as the user would have written it in YAML, shortened."""
    parts: list[str] = []
    _show_into(value, parts, [limit + 1])
    text = "".join(parts)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _show_full(value) -> str:
    parts: list[str] = []
    _show_into(value, parts, [math.inf])
    return "".join(parts)


def _show_into(value, parts: list[str], budget: list) -> None:
    """Append the text of ``value`` to ``parts`` until ``budget[0]`` characters are spent,
    so that a huge or alias-laden value costs no more than the text shown."""
    if budget[0] <= 0:
        return

    def put(text: str) -> None:
        parts.append(text)
        budget[0] -= len(text)

    if value is None:
        put("null")
    elif isinstance(value, (bool, np.bool_)):
        put("true" if value else "false")
    elif isinstance(value, numbers.Integral):
        v = int(value)
        # str() of a huge whole number is slow (and refused above 4,300 digits): show its size
        put(str(v) if abs(v) < 10**50 else f"{'-' * (v < 0)}~1e{int(abs(v).bit_length() * 0.30103)}")
    elif isinstance(value, numbers.Real):
        put(_f(value))
    elif isinstance(value, str):
        put(repr(value[: int(min(budget[0], len(value))) + 1]) if len(value) > budget[0] else repr(value))
    elif isinstance(value, (list, tuple)):
        put("[")
        for i, v in enumerate(value):
            if budget[0] <= 0:
                return
            if i:
                put(", ")
            _show_into(v, parts, budget)
        put("]")
    elif isinstance(value, dict):
        put("{")
        for i, (k, v) in enumerate(value.items()):
            if budget[0] <= 0:
                return
            if i:
                put(", ")
            _show_into(k, parts, budget)
            put(": ")
            _show_into(v, parts, budget)
        put("}")
    else:
        put(repr(value)[: int(min(budget[0], 1000))])


def _g(x: float) -> str:
    """A computed length for a message: 6 significant digits, always with a point."""
    text = f"{x:.6g}"
    return text if any(c in text for c in ".einf") else text + ".0"


def _is_real(value) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def _is_whole(value) -> bool:
    return isinstance(value, numbers.Integral) and not isinstance(value, (bool, np.bool_))


class _Reader:
    """Validates one lab's settings: knows the file name and the file's length unit."""

    def __init__(self, source: str, file: str = "lab"):
        self.source = source
        self.file = file  # which schema table: "lab" or "layout"
        self.unit = "m"
        self.notes: list[str] = []

    # -- messages

    def error(self, path: str, what: str, expected: str) -> ConfigError:
        where = f"{path}: " if path else ""
        return ConfigError(f"{self.source}: {where}{what}; expected {expected}")

    def warn(self, path: str, what: str, advice: str) -> None:
        self.notes.append(f"{self.source}: {path}: {what}; {advice}")

    def wrong_type(self, value, path: str, expected: str) -> ConfigError:
        return self.error(path, f"{_show(value)} is {_kind(value)}", expected)

    # -- units

    def metres(self, x: float) -> float:
        return float(x) / UNITS[self.unit]

    @property
    def u(self) -> str:
        return f"[{self.unit}]"

    # -- structure

    def mapping(self, value, path: str, section: str) -> dict:
        """``value`` as the mapping of a schema section: known keys only, required ones given."""
        table = LAYOUT_SCHEMA if self.file == "layout" else SCHEMA
        info = {f.name for f in schema.LAYOUT_FIELDS if f.kind == "info" and f.parent == section} if self.file == "layout" else set()
        known = tuple(k for k in table[section] if k not in info)
        if not isinstance(value, dict):
            raise self.wrong_type(value, path, f"a mapping with key{'s' * (len(known) > 1)} {', '.join(known)}")
        for key in value:
            if key not in known and key not in info:
                raise self.error(_join(path, key), f"unknown key{_suggest(str(key), section, table)}", f"one of {', '.join(known)}")
        for key in schema.required(section, self.file):
            if key not in value:
                missing = schema.field(_join(section, key), self.file).missing
                raise self.error(_join(path, key), "missing", missing.format(u=self.u))
        return value

    def value(self, m: dict, key: str, path: str | None = None) -> tuple[Any, Any]:
        """The value of schema key ``key`` in mapping ``m``, checked and in metres, and the
        raw value (None when left out, which gives the default)."""
        f = schema.field(key, self.file)
        path = path or key
        if f.name not in m:
            return f.default, None
        raw = m[f.name]
        if f.kind == "length":
            kw = {"positive": f.check == "positive", "nonnegative": f.check == "non-negative"}
            return self.metres(self.length(raw, path, **kw)), raw
        if f.kind == "bool":
            return self.boolean(raw, path), raw
        if f.kind == "choice":
            return self.choice(raw, path, f.choices), raw
        if f.kind == "whole":
            return self.whole(raw, path, f), raw
        raise TypeError(f"{key}: a {f.kind} is read by its own function")  # pragma: no cover - programming error

    def whole(self, value, path: str, f: schema.Field) -> int:
        expected = f"a {'positive ' if f.check == 'positive' else ''}whole number"
        if not _is_whole(value):
            what = f"{_show(value)} is not a whole number" if _is_real(value) else f"{_show(value)} is {_kind(value)}"
            raise self.error(path, what, expected)
        if f.check == "positive" and value <= 0:
            raise self.error(path, f"{_show(value)} is not positive", expected)
        return int(value)

    def items(self, value, path: str, expected: str) -> list:
        if not isinstance(value, (list, tuple)):
            raise self.wrong_type(value, path, expected)
        return list(value)

    def glob_map(self, value, path: str, expected_value: str) -> list[tuple[str, Any]]:
        if not isinstance(value, dict):
            raise self.wrong_type(value, path, f"a mapping of label glob: {expected_value}")
        out = []
        for key, item in value.items():
            if not isinstance(key, str) or not key:
                raise self.error(path, f"the key {_show(key)} is {'an empty string' if key == '' else _kind(key)}",
                                 "a glob (a non-empty string; quote globs that start with *)")
            out.append((key, item))
        return out

    # -- scalars

    def number(self, value, path: str, expected: str) -> float:
        if not _is_real(value):
            raise self.wrong_type(value, path, expected)
        try:
            x = float(value)
        except OverflowError:  # a whole number beyond the float range
            raise self.error(path, f"{_show(value)} is too large", expected) from None
        if not math.isfinite(x):
            raise self.error(path, f"{_show(value)} is not finite", expected)
        return x

    def length(self, value, path: str, positive: bool = False, nonnegative: bool = False) -> float:
        expected = f"a {'positive ' if positive else 'non-negative ' if nonnegative else ''}number {self.u}"
        x = self.number(value, path, expected)
        if positive and not x > 0:
            raise self.error(path, f"{_show(value)} is not positive", expected)
        if nonnegative and x < 0:
            raise self.error(path, f"{_show(value)} is negative", expected)
        return x

    def string(self, value, path: str, what: str, allow_empty: bool = False) -> str:
        if _is_whole(value):
            return str(int(value))
        if not isinstance(value, str):
            raise self.wrong_type(value, path, f"{what} (a string; quote it)")
        if not value and not allow_empty:
            raise self.error(path, "'' is empty", what)
        return value

    def boolean(self, value, path: str) -> bool:
        if not isinstance(value, (bool, np.bool_)):
            raise self.wrong_type(value, path, "true or false")
        return bool(value)

    def choice(self, value, path: str, options: tuple[str, ...]) -> str:
        if not isinstance(value, str) or value not in options:
            raise self.error(path, f"{_show(value)} is not recognised", f"one of {', '.join(options)}")
        return value

    def globs(self, value, path: str) -> tuple[str, ...]:
        items = self.items(value, path, "a list of label globs, e.g. ['*ASI', 'C7']")
        return tuple(self.string(g, f"{path}[{i}]", "a label glob") for i, g in enumerate(items))

    # -- vectors, in file units

    def numbers(self, value, path: str, n: int, expected: str, nullable: bool = False) -> list:
        if not isinstance(value, (list, tuple)):
            raise self.wrong_type(value, path, expected)
        if len(value) != n:
            raise self.error(path, f"{_show(value)} has {len(value)} value{'s' * (len(value) != 1)}", expected)
        out = []
        for i, x in enumerate(value):
            if nullable and x is None:
                out.append(None)
            elif nullable and isinstance(x, numbers.Real) and not _is_whole(x) and math.isinf(x):
                out.append(float(x))
            else:
                out.append(self.number(x, f"{path}[{i}]", f"a number {self.u}" + (" or null" if nullable else "")))
        return out

    def span(self, value, path: str) -> tuple[float, float]:
        """[low, high] with low < high, in file units."""
        expected = f"[low, high] {self.u} with low < high"
        lo, hi = self.numbers(value, path, 2, expected)
        if lo > hi:
            raise self.error(path, f"{_show(value)} is inverted", "[low, high] with low < high")
        if lo == hi:
            raise self.error(path, f"{_show(value)} is empty", "[low, high] with low < high")
        return lo, hi

    def labels(self, value, path: str) -> tuple[str, ...]:
        """A non-empty list of marker labels (strings)."""
        expected = "a non-empty list of marker labels, e.g. [LKNE]"
        items = self.items(value, path, expected)
        if not items:
            raise self.error(path, "[] is empty", expected)
        for j, label in enumerate(items):
            if not isinstance(label, str):
                raise self.wrong_type(label, f"{path}[{j}]", "a marker label (a string; quote it)")
            if not label.strip():
                raise self.error(f"{path}[{j}]", f"{_show(label)} is empty", "a marker label")
        return tuple(items)

    def point(self, value, path: str) -> list[float]:
        return self.numbers(value, path, 3, f"[x, y, z] {self.u}")


def _suggest(key: str, section: str, table: dict[str, tuple[str, ...]] | None = None) -> str:
    table = SCHEMA if table is None else table
    close = difflib.get_close_matches(key, table[section], n=1, cutoff=0.6)
    if close:
        return f" (did you mean '{close[0]}'?)"
    elsewhere = [
        _join(other, key) for other, keys in table.items() if other != section and "[" not in other and key in keys
    ]
    if elsewhere:
        return f" (did you mean {' or '.join(elsewhere)}?)"
    return ""


# ----------------------------------------------------------------------------- sections


def _parse(data, source: str) -> tuple[Lab, list[str]]:
    r = _Reader(source)
    if data is None:
        raise ConfigError(f"{source}: no settings (empty, or only comments); expected a mapping with at least room: x, y, z")
    if not isinstance(data, dict):
        raise ConfigError(
            f"{source}: the top level is {_kind(data)} ({_show(data)}); expected a mapping of lab settings (room, grid, markers, ...)"
        )
    top = r.mapping(data, "", "")
    r.unit, _ = r.value(top, "units")
    up, _ = r.value(top, "up")
    name = r.string(top.get("name", schema.default("name")), "name", "a label for the lab", allow_empty=True)

    room_raw = _boxes(r, top["room"], "room", "room")
    room = _box(r, room_raw)
    volume, map_volume = _volume(r, top.get("volume"), room_raw)
    grid = r.mapping(top.get("grid", schema.default("grid")), "grid", "grid")
    cell, cell_raw = r.value(grid, "grid.cell")
    max_cells, _ = r.value(grid, "grid.max_cells")
    shortest = float(np.min(room.size))
    if cell_raw is not None and cell > shortest:  # one cell wider than the room maps nothing (and draws at absurd scales)
        raise r.error("grid.cell", f"{_cell_text(r, cell_raw)} is wider than the room's shortest side ({_g(shortest * UNITS[r.unit])} {r.unit})",
                      f"a cell side of at most {_g(shortest * UNITS[r.unit])} {r.unit} (the default is {_g(schema.default('grid.cell'))} m)")
    # The grid's size is known now: refuse it before anything else is done or allocated.
    sized = Lab(room=room, volume=volume, up=up, cell=cell, map_volume=map_volume, max_cells=max_cells, source=source)
    n_cells = sized.check_cells(_cell_text(r, cell_raw))
    markers = _markers(r, top.get("markers", schema.default("markers")))
    frames = _frames(r, top.get("frames"))
    mounting = _mounting(r, top.get("mounting", schema.default("mounting")), room_raw, up, cell)
    camera = _camera_section(r, top.get("camera", schema.default("camera")))
    cameras = _cameras(r, top.get("cameras", schema.default("cameras")), room_raw, up, mounting.setback)
    target = None
    if top.get("target") is not None:
        target = _inside_room(r, top["target"], "target", room_raw, "the target")
    min_deg, measure, objective, min_cameras, min_sight = _separation(r, top.get("separation", schema.default("separation")))
    weights, normalise = _trials(r, top.get("trials", schema.default("trials")))
    body = _body(r, top.get("body", schema.default("body")))
    obstacles = _obstacles(r, top.get("obstacles", schema.default("obstacles")), room_raw, up)
    scheduler = top.get("scheduler", schema.default("scheduler"))
    if scheduler is not None:
        scheduler = r.string(scheduler, "scheduler", "a Dask scheduler's address, e.g. tcp://10.0.0.5:8786")
    for i, cam in enumerate(cameras):
        for ob in obstacles_around(cam.position, obstacles):
            r.warn(f"cameras[{i}].position", f"camera {_show(cam.name)} is inside obstacle {_show(ob.name)}",
                   "move the camera or check the obstacle's extent")

    lab = Lab(
        room=room,
        volume=volume,
        up=up,
        cell=cell,
        mounting=mounting,
        cameras=cameras,
        target=target,
        frames=frames,
        map_volume=map_volume,
        min_separation_deg=min_deg,
        min_sight_deg=min_sight,
        separation=measure,
        objective=objective,
        min_cameras=min_cameras,
        trial_weights=weights,
        normalise=normalise,
        name=name,
        source=source,
        max_cells=max_cells,
        body=body,
        obstacles=obstacles,
        camera=camera,
        scheduler=scheduler,
        **markers,
    )
    _check_cells(r, lab, cell_raw, n_cells)
    return lab, r.notes


def _cell_text(r: _Reader, cell_raw) -> str:
    """grid.cell as the user gave it, for messages."""
    return f"{_show(cell_raw)} {r.unit}" if cell_raw is not None else f"the default {_g(schema.default('grid.cell'))} m"


def _boxes(r: _Reader, value, path: str, section: str) -> dict[str, tuple[float, float]]:
    m = r.mapping(value, path, section)
    out = {}
    for a in AXES:
        lo, hi = out[a] = r.span(m[a], f"{path}.{a}")
        if not math.isfinite(hi - lo):
            raise r.error(f"{path}.{a}", f"{_show(m[a])} spans more than a number can hold", f"[low, high] {r.u} of a room")
    return out


def _box(r: _Reader, raw: dict[str, tuple[float, float]]) -> Box:
    return Box([r.metres(raw[a][0]) for a in AXES], [r.metres(raw[a][1]) for a in AXES])


def _volume(r: _Reader, value, room_raw) -> tuple[Box | None, bool]:
    if value is None:
        return None, False
    raw = _boxes(r, value, "volume", "volume")
    for a in AXES:
        if raw[a][0] < room_raw[a][0] or raw[a][1] > room_raw[a][1]:
            raise r.error(
                f"volume.{a}", f"{_show(value[a])} reaches outside the room ({a}: {_show(list(room_raw[a]))})",
                "a capture volume inside the room",
            )
    map_volume, _ = r.value(value, "volume.map")
    return _box(r, raw), map_volume


def _markers(r: _Reader, value) -> dict:
    m = r.mapping(value, "markers", "markers")
    radius, radius_raw = r.value(m, "markers.radius")
    _check_radius(r, "markers.radius", radius_raw, radius)
    overrides = []
    for glob, v in r.glob_map(m.get("radius_overrides", {}), "markers.radius_overrides", f"radius {r.u}"):
        path = f"markers.radius_overrides['{glob}']"
        overrides.append((glob, r.metres(r.length(v, path, positive=True))))
        _check_radius(r, path, v, overrides[-1][1])
    return dict(
        marker_radius=radius,
        radius_overrides=tuple(overrides),
        include=r.globs(m.get("include", []), "markers.include"),
        exclude=r.globs(m.get("exclude", []), "markers.exclude"),
        zero_is_gap=r.value(m, "markers.zero_is_gap")[0],
    )


def _check_radius(r: _Reader, path: str, raw, radius: float) -> None:
    if radius > MAX_MARKER_RADIUS:
        r.warn(
            path, f"{_show(raw)} {r.unit} is larger than any motion-capture marker",
            f"give the radius (not the diameter) in {r.unit}, or set units: mm if the file is in millimetres",
        )


def _frames(r: _Reader, value) -> tuple[int | None, int | None, int | None] | None:
    if value is None:
        return None
    if isinstance(value, dict):
        m = r.mapping(value, "frames", "frames")
        parts = []
        for key in ("start", "stop", "step"):
            v = m.get(key)
            if v is not None and not _is_whole(v):
                what = f"{_show(v)} is not a whole number" if _is_real(v) else f"{_show(v)} is {_kind(v)}"
                raise r.error(f"frames.{key}", what, "a whole number or null")
            parts.append(None if v is None else int(v))
        if parts[2] is not None and parts[2] <= 0:
            raise r.error("frames.step", f"{parts[2]} is not positive", "a positive whole number or null")
        shown = f"start {parts[0]}, stop {parts[1]}"
    elif isinstance(value, str):
        texts = [t.strip() for t in value.split(":")]
        if len(texts) not in (2, 3) or not all(t == "" or _WHOLE.fullmatch(t) for t in texts):
            raise r.error("frames", f"{_show(value)} is not a frame range", _FRAMES_EXPECTED)
        parts = [int(t) if t else None for t in texts] + [None] * (3 - len(texts))
        if parts[2] is not None and parts[2] <= 0:
            raise r.error("frames", f"{_show(value)} has step {parts[2]}", "a positive step (frames are read forwards)")
        shown = _show(value)
    else:
        raise r.wrong_type(value, "frames", f"{_FRAMES_EXPECTED}, or a mapping with start, stop, step")
    start, stop, _ = parts
    if start is not None and stop is not None and (start >= 0) == (stop >= 0) and stop <= start:
        raise r.error("frames", f"{shown} selects no frames", "STOP after START")
    return tuple(parts)


#: Every room surface name, whichever axis is up (for a layout read without its lab).
ANY_SURFACE = ("floor", "ceiling") + tuple(f"{a}_{end}" for a in AXES for end in ("min", "max"))


def _surface(r: _Reader, value, path: str, up: str | None) -> str:
    names = surface_names(up) if up is not None else ANY_SURFACE
    if isinstance(value, str) and value in names:
        return value
    if not isinstance(value, str):
        raise r.wrong_type(value, path, f"one of {', '.join(names)}")
    if up is None:
        raise r.error(path, f"{_show(value)} is not a surface name", f"one of {', '.join(names)}")
    hint = ""
    if value in (f"{up}_min", f"{up}_max"):
        hint = f" ({up} is up: its faces are floor and ceiling)"
    elif value == "walls":
        hint = " ('walls' is only a shorthand in mounting.surfaces)"
    raise r.error(path, f"{_show(value)} is not a surface of a {up.upper()}-up room{hint}", f"one of {', '.join(names)}")


def _mounting(r: _Reader, value, room_raw, up: str, cell: float) -> Mounting:
    m = r.mapping(value, "mounting", "mounting")
    walls = wall_names(up)
    surfaces: list[str] = []
    names = r.items(m.get("surfaces", []), "mounting.surfaces", f"a list of surface names ({', '.join(surface_names(up))}, walls)")
    for i, s in enumerate(names):
        path = f"mounting.surfaces[{i}]"
        expanded = walls if s == "walls" else (_surface(r, s, path, up),)
        for name in expanded:
            if name in surfaces:
                raise r.error(path, f"{_show(name)} is listed twice", "each surface once")
            surfaces.append(name)

    k = AXES.index(up)
    room_height = room_raw[AXES[k]][1] - room_raw[AXES[k]][0]
    height = None
    if m.get("height") is not None:
        lo, hi = r.span(m["height"], "mounting.height")
        within = f"a band within [0.0, {_g(room_height)}] {r.u} above the floor"
        if lo < 0:
            raise r.error("mounting.height", f"{_show(m['height'])} starts below the floor", within)
        if hi > room_height:
            raise r.error("mounting.height", f"{_show(m['height'])} reaches above the ceiling", within)
        height = (r.metres(lo), r.metres(hi))
        # The band applies to every mountable surface: the floor and ceiling each sit at
        # one height, so a band that leaves them out leaves them without candidates.
        for face, level, outside in (("ceiling", room_height, hi < room_height), ("floor", 0.0, lo > 0)):
            if face in surfaces and outside:
                r.warn(
                    "mounting.height", f"{_show(m['height'])} leaves out the {face} ({_g(level)} {r.unit} above the floor)",
                    f"the {face} gets no candidates: widen the band to {_g(level)} or drop {face} from mounting.surfaces",
                )

    spacing, spacing_raw = r.value(m, "mounting.spacing")
    if spacing < cell:
        shown = f"{_show(spacing_raw)} {r.unit}" if spacing_raw is not None else f"the default {_g(spacing)} m"
        r.warn(
            "mounting.spacing", f"{shown} is finer than the map cell ({_g(cell * UNITS[r.unit])} {r.unit})",
            "candidates closer than one cell share it: use a spacing of at least grid.cell",
        )
    setback, _ = r.value(m, "mounting.setback")
    tiers = _tiers(r, m.get("tiers", []), room_height, surfaces, walls)
    zones = r.items(m.get("exclude", []), "mounting.exclude", "a list of zones, each with name and x, y, z bounds")
    exclude = tuple(_zone(r, z, f"mounting.exclude[{i}]", room_raw, up) for i, z in enumerate(zones))
    return Mounting(surfaces=tuple(surfaces), height=height, spacing=spacing, exclude=exclude, setback=setback,
                    tiers=tiers)


def _tiers(r: _Reader, value, room_height: float, surfaces, walls) -> tuple:
    """mounting.tiers: [low, high] bands above the floor (in file units, kept in metres)
    inside [0, room height], not overlapping, and at most one ``ceiling``."""
    expected = "a list of [low, high] height bands above the floor and 'ceiling', e.g. [[1.8, 2.4], [2.4, 3.0], ceiling]"
    items = r.items(value, "mounting.tiers", expected)
    out: list = []
    for i, t in enumerate(items):
        path = f"mounting.tiers[{i}]"
        if isinstance(t, str):
            if t != "ceiling":
                raise r.error(path, f"{_show(t)} is not a tier", "a [low, high] band or 'ceiling'")
            if "ceiling" in out:
                raise r.error(path, "'ceiling' is listed twice", "the ceiling once")
            if surfaces and "ceiling" not in surfaces:
                r.warn(path, "the ceiling is a tier but not in mounting.surfaces", "add ceiling to mounting.surfaces")
            out.append("ceiling")
            continue
        lo, hi = r.span(t, path)
        if lo < 0 or hi > room_height:
            raise r.error(path, f"{_show(t)} is outside the walls", f"a band within [0.0, {_g(room_height)}] {r.u} above the floor")
        band = (r.metres(lo), r.metres(hi))
        for j, other in enumerate(out):
            if not isinstance(other, str) and band[0] < other[1] - 1e-9 and other[0] < band[1] - 1e-9:
                raise r.error(path, f"{_show(t)} overlaps mounting.tiers[{j}]", "bands that do not overlap")
        out.append(band)
    return tuple(out)


def _zone(r: _Reader, value, path: str, room_raw, up: str) -> Zone:
    m = r.mapping(value, path, "mounting.exclude[]")
    name = r.string(m["name"], f"{path}.name", "a name for the zone")
    surface = _surface(r, m["surface"], f"{path}.surface", up) if m.get("surface") is not None else ""
    lo, hi = [], []
    for a in AXES:
        bounds = [None, None] if m.get(a) is None else r.numbers(m[a], f"{path}.{a}", 2, f"[low, high] {r.u}, null for an open side", nullable=True)
        b_lo = -math.inf if bounds[0] is None else bounds[0]
        b_hi = math.inf if bounds[1] is None else bounds[1]
        if b_lo > b_hi:
            raise r.error(f"{path}.{a}", f"{_show(m[a])} is inverted", "[low, high] with low <= high")
        lo.append(b_lo)
        hi.append(b_hi)
    if not surface and all(m.get(a) is None for a in AXES):
        raise r.error(path, f"zone {_show(name)} has no bounds and no surface, so it excludes every camera position",
                      "at least one of x, y, z or surface")
    # Does it touch the room (or its surface)?  A zone that does not excludes nothing.
    region = {a: list(room_raw[a]) for a in AXES}
    if surface:
        axis, level = _surface_plane(surface, up, room_raw)
        region[axis] = [level, level]
    if any(max(lo[k], region[a][0]) > min(hi[k], region[a][1]) for k, a in enumerate(AXES)):
        where = f"the {surface} surface" if surface else "the room"
        r.warn(path, f"zone {_show(name)} does not touch {where}", "it excludes nothing: check its bounds and surface")
    return Zone(name=name, lo=[r.metres(x) for x in lo], hi=[r.metres(x) for x in hi], surface=surface)


def _surface_plane(surface: str, up: str, room_raw) -> tuple[str, float]:
    """The axis a room surface is normal to and its coordinate there (file units)."""
    axis, side = face_axis(surface, up)
    return AXES[axis], room_raw[AXES[axis]][0 if side == "min" else 1]


def _inside_room(r: _Reader, value, path: str, room_raw, what: str, room_of: str = "", tol: float = 0.0) -> list[float]:
    p = r.point(value, path)
    if room_raw is not None:
        for k, a in enumerate(AXES):
            lo, hi = room_raw[a]
            if not lo - tol <= p[k] <= hi + tol:
                # A lab file names what is outside; a layout file names the lab's room.
                verb = f"is outside the room{room_of}" if room_of else f"puts {what} outside the room"
                raise r.error(path, f"{_show(value)} {verb} ({a}: {_show([lo, hi])})", "a point inside the room")
    return [r.metres(x) for x in p]


def _cameras(
    r: _Reader, value, room_raw, up: str | None, setback: float | None, *, room_of: str = "", tol: float = 0.0
) -> tuple[Camera, ...]:
    """The ``cameras:`` list of a lab or layout file.

    ``room_raw``: the room's [low, high] per axis in file units (None: positions are not
    checked against a room); ``up``: the lab's up axis (None: any surface name of any
    lab); ``setback`` [m]: warn about a camera far from its surface (None: do not).
    """
    items = r.items(value, "cameras", schema.field("cameras", "layout").missing)
    cameras: list[Camera] = []
    first: dict[str, int] = {}
    for i, item in enumerate(items):
        path = f"cameras[{i}]"
        m = r.mapping(item, path, "cameras[]")
        name = r.string(m["name"], f"{path}.name", "a name for the camera")
        if name in first:
            raise r.error(f"{path}.name", f"{_show(name)} is already the name of cameras[{first[name]}]", "a unique name")
        first[name] = i
        raw = r.point(m["position"], f"{path}.position")
        position = _inside_room(r, m["position"], f"{path}.position", room_raw, _show(name), room_of, tol)
        surface = schema.default("cameras[].surface")
        if m.get("surface") is not None:
            surface = _surface(r, m["surface"], f"{path}.surface", up)
        if surface and setback is not None and room_raw is not None:
            axis, level = _surface_plane(surface, up, room_raw)
            distance = abs(raw[AXES.index(axis)] - level)
            if r.metres(distance) > setback + MOUNT_TOLERANCE:
                r.warn(
                    f"{path}.surface", f"{_show(name)} is {_g(distance)} {r.unit} from the {surface} surface it is mounted on",
                    "check its position and surface",
                )
        keep, _ = r.value(m, "cameras[].keep", f"{path}.keep")
        model = _camera_model(r, m, path, position, up)
        cameras.append(Camera(name=name, position=position, surface=surface, kept=keep, **model))
    return tuple(cameras)


#: The up axis a pan/tilt aim is read with when no lab says (the default lab's).
DEFAULT_UP = "z"


def _camera_model(r: _Reader, m: dict, path: str, position: list[float], up: str | None) -> dict:
    """The camera-model keys of one camera entry (``aim``, ``roll``, ``fov`` or
    ``focal_px`` with ``sensor_px``, ``max_range``, ``residual_mm``) as
    :class:`~camplace.model.Camera` keyword arguments.

    ``{pan, tilt}`` with ``roll`` becomes a ``rotation`` (read with ``up``, or
    :data:`DEFAULT_UP` for a layout read without its lab); a point aim is kept as
    ``aim`` with ``roll_deg``.
    """
    from camplace.model import pan_tilt_rotation

    out: dict = {}
    roll = 0.0
    if m.get("roll") is not None:
        roll = r.number(m["roll"], f"{path}.roll", "an angle [degrees] about the optical axis")
    aim = m.get("aim")
    if isinstance(aim, dict):
        pan, tilt = _pan_tilt(r, aim, f"{path}.aim")
        out["rotation"] = pan_tilt_rotation(pan, tilt, roll, up or DEFAULT_UP)
    elif aim is not None:
        where = f"{path}.aim"
        expected = f"a point [x, y, z] {r.u} the camera looks at, or {{pan: DEG, tilt: DEG}}"
        if not isinstance(aim, (list, tuple)):
            raise r.wrong_type(aim, where, expected)
        point = [r.metres(x) for x in r.point(aim, where)]
        if math.dist(point, position) <= 1e-9:
            raise r.error(where, f"{_show(aim)} is the camera's own position", "a point the camera looks at, away from it")
        out["aim"] = point
        out["roll_deg"] = roll
    else:
        out["roll_deg"] = roll
    out.update(_lens(r, m, path))
    if m.get("residual_mm") is not None:
        expected = "a residual [mm] >= 0"
        res = r.number(m["residual_mm"], f"{path}.residual_mm", expected)
        if res < 0:
            raise r.error(f"{path}.residual_mm", f"{_show(m['residual_mm'])} is negative", expected)
        out["residual_mm"] = res
    return out


def _pan_tilt(r: _Reader, aim: dict, path: str) -> tuple[float, float]:
    expected = "{pan: DEG, tilt: DEG} (pan about the up axis from the first horizontal axis, tilt above the horizontal)"
    for key in aim:
        if key not in ("pan", "tilt"):
            raise r.error(f"{path}.{key}" if isinstance(key, str) else path, f"unknown key {_show(key)}", expected)
    for key in ("pan", "tilt"):
        if key not in aim:
            raise r.error(f"{path}.{key}", "missing", expected)
    pan = r.number(aim["pan"], f"{path}.pan", "an angle [degrees]")
    tilt = r.number(aim["tilt"], f"{path}.tilt", "an angle in [-90, 90] [degrees], negative looking down")
    if not -90 <= tilt <= 90:
        raise r.error(f"{path}.tilt", f"{_show(aim['tilt'])} is outside [-90, 90]", "an angle in [-90, 90] [degrees], negative looking down")
    return pan, tilt


def _pair(r: _Reader, value, path: str, expected: str) -> list[float]:
    """Two finite numbers (a field of view, focal lengths, a sensor's size)."""
    if not isinstance(value, (list, tuple)):
        raise r.wrong_type(value, path, expected)
    if len(value) != 2:
        raise r.error(path, f"{_show(value)} has {len(value)} value{'s' * (len(value) != 1)}", expected)
    return [r.number(x, f"{path}[{i}]", expected) for i, x in enumerate(value)]


def _lens(r: _Reader, m: dict, path: str) -> dict:
    """``fov`` (or ``focal_px`` with ``sensor_px``) and ``max_range`` of a camera entry or
    of the ``camera:`` section, as ``fov_deg`` and ``max_range`` [m] (None when not given)."""
    from camplace.model import fov_from_lens

    fov = None
    given = [k for k in ("fov", "focal_px", "sensor_px") if m.get(k) is not None]
    if "fov" in given and len(given) > 1:
        raise r.error(f"{path}.{given[1]}", "given with fov", "the field of view as fov: [h, v] or as focal_px with sensor_px, not both")
    if m.get("fov") is not None:
        expected = "[h, v]: the full horizontal and vertical field of view, each in (0, 180) [degrees]"
        fov = _pair(r, m["fov"], f"{path}.fov", expected)
        for i, a in enumerate(fov):
            if not 0 < a < 180:
                raise r.error(f"{path}.fov[{i}]", f"{_show(m['fov'][i])} is outside (0, 180)", expected)
    elif given:
        missing = ({"focal_px", "sensor_px"} - set(given)).pop() if len(given) == 1 else None
        if missing:
            raise r.error(f"{path}.{missing}", f"missing (needed with {given[0]})",
                          "focal_px: [fx, fy] and sensor_px: [w, h], both in pixels (or fov: [h, v] [degrees])")
        pixels = {}
        for key, what in (("focal_px", "[fx, fy]: the focal lengths"), ("sensor_px", "[w, h]: the sensor's width and height")):
            expected = f"{what} in pixels, each > 0"
            pixels[key] = _pair(r, m[key], f"{path}.{key}", expected)
            for i, x in enumerate(pixels[key]):
                if not x > 0:
                    raise r.error(f"{path}.{key}[{i}]", f"{_show(m[key][i])} is not positive", expected)
        fov = list(fov_from_lens(pixels["focal_px"], pixels["sensor_px"]))
    max_range = None
    if m.get("max_range") is not None:
        max_range = r.metres(r.length(m["max_range"], f"{path}.max_range", positive=True))
    return {"fov_deg": None if fov is None else tuple(fov), "max_range": max_range}


def _camera_section(r: _Reader, value) -> CameraModel:
    m = r.mapping(value, "camera", "camera")
    lens = _lens(r, m, "camera")
    return CameraModel(fov_deg=lens["fov_deg"], max_range=lens["max_range"])


def _separation(r: _Reader, value) -> tuple[float, str]:
    m = r.mapping(value, "separation", "separation")
    expected = "an angle [degrees], at least 0 and below 180"
    min_deg = r.number(m.get("min_deg", schema.default("separation.min_deg")), "separation.min_deg", expected)
    if not 0 <= min_deg < 180:
        raise r.error("separation.min_deg", f"{_show(m['min_deg'])} is outside [0, 180)", expected)
    min_sight = r.number(m.get("min_sight_deg", schema.default("separation.min_sight_deg")), "separation.min_sight_deg", expected)
    if not 0 <= min_sight < 180:
        raise r.error("separation.min_sight_deg", f"{_show(m['min_sight_deg'])} is outside [0, 180)", expected)
    return (min_deg, r.value(m, "separation.measure")[0], r.value(m, "separation.objective")[0],
            r.value(m, "separation.min_cameras")[0], min_sight)


def _trials(r: _Reader, value) -> tuple[tuple[tuple[str, float], ...], bool]:
    m = r.mapping(value, "trials", "trials")
    weights = []
    for glob, v in r.glob_map(m.get("weights", {}), "trials.weights", "weight (a number >= 0)"):
        path = f"trials.weights['{glob}']"
        w = r.number(v, path, "a weight (a number >= 0)")
        if w < 0:
            raise r.error(path, f"{_show(v)} is negative", "a weight (a number >= 0)")
        weights.append((glob, w))
    return tuple(weights), r.value(m, "trials.normalise")[0]


def _template_names() -> tuple[str, ...]:
    """The built-in body templates' names (imported when a lab names one: the templates
    are data the reader does not otherwise need)."""
    from camplace.body import template_names

    return tuple(template_names())


def _body(r: _Reader, value) -> Body:
    m = r.mapping(value, "body", "body")
    template = schema.default("body.template")
    if "template" in m:
        names = _template_names()
        expected = f"auto, none or one of: {', '.join(names)}"
        raw = m["template"]
        if not isinstance(raw, str):
            raise r.wrong_type(raw, "body.template", expected)
        if not raw.strip():
            raise r.error("body.template", f"{_show(raw)} is empty", expected)
        if raw not in ("auto", "none", *names):
            close = difflib.get_close_matches(raw, ("auto", "none", *names), n=1, cutoff=0.6)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise r.error("body.template", f"{_show(raw)} is not a template{hint}", expected)
        template = raw
    items = r.items(m.get("segments", []), "body.segments", "a list of segments, each with name, from, to, radius")
    if len(items) > schema.MAX_SEGMENTS:
        raise r.error("body.segments", f"{len(items):,} segments", f"at most {schema.MAX_SEGMENTS:,} segments")
    segments: list[SegmentSpec] = []
    first: dict[str, int] = {}
    for i, item in enumerate(items):
        path = f"body.segments[{i}]"
        s = r.mapping(item, path, "body.segments[]")
        name = r.string(s["name"], f"{path}.name", "a name for the segment")
        if name in first:
            raise r.error(f"{path}.name", f"{_show(name)} is already the name of body.segments[{first[name]}]",
                          "a unique name")
        first[name] = i
        ends = [r.labels(s[key], f"{path}.{key}") for key in ("from", "to")]
        radius_raw = s["radius"]
        radius = r.metres(r.length(radius_raw, f"{path}.radius", positive=True))
        if radius > MAX_SEGMENT_RADIUS:
            r.warn(
                f"{path}.radius", f"{_show(radius_raw)} {r.unit} is larger than any body segment",
                f"give the radius (not the diameter) in {r.unit}, or set units: mm if the file is in millimetres",
            )
        segments.append(SegmentSpec(name=name, start=ends[0], end=ends[1], radius=radius))
    return Body(template=template, segments=tuple(segments))


def _obstacles(r: _Reader, value, room_raw, up: str) -> tuple[Obstacle, ...]:
    items = r.items(value, "obstacles", "a list of obstacles, each with name and a box or a cylinder")
    if len(items) > schema.MAX_OBSTACLES:
        raise r.error("obstacles", f"{len(items):,} obstacles", f"at most {schema.MAX_OBSTACLES:,} obstacles")
    out: list[Obstacle] = []
    first: dict[str, int] = {}
    k_up = AXES.index(up)
    flat = [a for a in AXES if a != up]  # the two horizontal axes, alphabetical: centre's order
    for i, item in enumerate(items):
        path = f"obstacles[{i}]"
        m = r.mapping(item, path, "obstacles[]")
        name = r.string(m["name"], f"{path}.name", "a name for the obstacle")
        if name in first:
            raise r.error(f"{path}.name", f"{_show(name)} is already the name of obstacles[{first[name]}]", "a unique name")
        first[name] = i
        given = [kind for kind in ("box", "cylinder") if m.get(kind) is not None]
        if len(given) != 1:
            what = "has both box and cylinder" if len(given) == 2 else "has neither box nor cylinder"
            raise r.error(path, f"obstacle {_show(name)} {what}", "exactly one of box: {x, y, z} or cylinder: "
                          f"{{centre, radius, {up}}}")
        kind = given[0]
        where = f"{path}.{kind}"
        if kind == "box":
            raw = _boxes(r, m["box"], where, "obstacles[].box")
            radius = 0.0
        else:
            c = r.mapping(m["cylinder"], where, "obstacles[].cylinder")
            for a in flat:
                if a in c:
                    raise r.error(f"{where}.{a}", f"{a} is not the up axis (up: {up}); the cylinder is vertical",
                                  f"its extent along the up axis as {up}: [low, high] {r.u}, and centre: [{', '.join(flat)}]")
            if up not in c:
                raise r.error(f"{where}.{up}", "missing", f"the cylinder's extent along the up axis, {up}: [low, high] {r.u}")
            centre = r.numbers(c["centre"], f"{where}.centre", 2, f"[{', '.join(flat)}] {r.u}, the two horizontal coordinates of its axis")
            rad = r.length(c["radius"], f"{where}.radius", positive=True)
            raw = {up: r.span(c[up], f"{where}.{up}")}
            for a, x in zip(flat, centre):
                raw[a] = (x - rad, x + rad)
                if not math.isfinite(raw[a][1] - raw[a][0]):
                    raise r.error(f"{where}.radius", f"{_show(c['radius'])} is too large", f"a radius {r.u} of an obstacle in a room")
            radius = r.metres(rad)
        outside = [a for a in AXES if raw[a][1] <= room_raw[a][0] or raw[a][0] >= room_raw[a][1]]
        if outside:
            a = outside[0]
            raise r.error(
                where, f"obstacle {_show(name)} is outside the room ({a}: {_span_text(raw[a])}, the room's {a}: "
                f"{_span_text(room_raw[a])})", "an obstacle inside the room",
            )
        partly = [a for a in AXES if raw[a][0] < room_raw[a][0] or raw[a][1] > room_raw[a][1]]
        if partly:
            a = partly[0]
            r.warn(where, f"obstacle {_show(name)} reaches outside the room ({a}: {_span_text(raw[a])}, the room's {a}: "
                   f"{_span_text(room_raw[a])})", "only its part inside the room hides markers: check its extent")
        if kind == "box":
            lo = [r.metres(raw[a][0]) for a in AXES]
            hi = [r.metres(raw[a][1]) for a in AXES]
        else:
            # centre +- radius in metres (not (centre +- radius) in file units), so that
            # dump_lab's centre and radius give back the same bounding box
            lo, hi = [0.0] * 3, [0.0] * 3
            lo[k_up], hi[k_up] = r.metres(raw[up][0]), r.metres(raw[up][1])
            for a, x in zip(flat, centre):
                j = AXES.index(a)
                lo[j], hi[j] = r.metres(x) - radius, r.metres(x) + radius
        if kind == "box":  # a box has no axis: the model's default
            out.append(Obstacle(name=name, kind=kind, lo=lo, hi=hi))
        else:
            out.append(Obstacle(name=name, kind=kind, lo=lo, hi=hi, radius=radius, axis=k_up))
    return tuple(out)


def _span_text(span) -> str:
    """[low, high] for a message (computed ends, e.g. a cylinder's centre - radius, at 6 digits)."""
    return f"[{_g(float(span[0]))}, {_g(float(span[1]))}]"


def obstacles_around(point, obstacles) -> list[Obstacle]:
    """The obstacles whose interior holds ``point`` [m]."""
    p = np.asarray(point, dtype=float)
    return [ob for ob in obstacles if bool(ob.contains(p))]


def _check_cells(r: _Reader, lab: Lab, cell_raw, n: float) -> None:
    """Warnings about size: a room side of more than any lab, a grid that may not fit.
    (A grid above ``grid.max_cells`` was refused already.)"""
    for k, a in enumerate(AXES):
        side = float(lab.room.size[k])
        if side > MAX_ROOM_SIDE:
            r.warn(
                f"room.{a}", f"spans {_g(side)} m, more than any laboratory",
                "check the values, or set units: mm (or cm) if the file is not in metres",
            )
    if n > MAX_CELLS:
        r.warn(
            "grid.cell", cells_message(n, _cell_text(r, cell_raw), lab.map_volume and lab.volume is not None),
            f"more than about {MAX_CELLS:,} may not fit in memory: use a larger cell",
        )


# ----------------------------------------------------------------------------- writing YAML


def _f(x) -> str:
    """A float as YAML that PyYAML's own safe loader also reads as a float."""
    x = float(x)
    if math.isnan(x):
        return ".nan"
    if math.isinf(x):
        return ".inf" if x > 0 else "-.inf"
    text = repr(x)
    mantissa, e, exponent = text.partition("e")
    if e and "." not in mantissa:
        text = f"{mantissa}.0e{exponent}"
    return text


def _q(s: str) -> str:
    import yaml

    return yaml.safe_dump(str(s), default_style='"', width=float("inf"), allow_unicode=True).rstrip("\n")


def _b(x) -> str:
    return "true" if x else "false"


def _list(items) -> str:
    return "[" + ", ".join(items) + "]"


def _dump_glob_map(head: str, pairs, comment: str) -> list[str]:
    if not pairs:
        return [f"{head}: {{}}  # {comment}"]
    return [f"{head}:  # {comment}"] + [f"    {_q(g)}: {_f(v)}" for g, v in pairs]


def _frames_text(frames) -> str:
    start, stop, step = ("" if v is None else str(int(v)) for v in frames)
    return f"{start}:{stop}" + (f":{step}" if step else "")


def _dump_zones(zones, indent: str) -> list[str]:
    if not zones:
        return [f"{indent}exclude: []  # zones without cameras (doors, windows)"]
    out = [f"{indent}exclude:  # zones without cameras; an omitted axis or a null end is open"]
    for z in zones:
        out.append(f"{indent}  - name: {_q(z.name)}")
        if z.surface:
            out.append(f"{indent}    surface: {z.surface}")
        for k, a in enumerate(AXES):
            lo, hi = float(z.lo[k]), float(z.hi[k])
            if lo == -math.inf and hi == math.inf:
                continue
            ends = ["null" if lo == -math.inf else _f(lo), "null" if hi == math.inf else _f(hi)]
            out.append(f"{indent}    {a}: {_list(ends)}")
    return out


def _dump_cameras(cameras, up: str = "z") -> list[str]:
    if not cameras:
        return ["cameras: []  # the cameras the lab has now"]
    out = ["cameras:  # the cameras the lab has now; keep: true ones stay where they are"]
    for c in cameras:
        out.append(f"  - name: {_q(c.name)}")
        out.append(f"    position: {_list(_f(x) for x in c.position)}")
        if c.surface:
            out.append(f"    surface: {c.surface}")
        out.append(f"    keep: {_b(c.kept)}")
        out += [f"    {key}: {text}" for key, text in camera_model_yaml(c, up)]
    return out


def camera_model_entries(camera: Camera, up: str = "z") -> dict:
    """A camera's model as the keys of its file entry, full precision (so that reading
    them back gives the same model; angles from a rotation to 1e-10 degrees): ``aim`` (a point, or ``{pan, tilt}`` [degrees] when
    the camera has a ``rotation``, then with its ``roll``), ``roll`` [degrees], ``fov``
    [degrees], ``max_range`` [m], ``residual_mm``; keys left out where not given.

    A camera with both a rotation and an aim point is written by its rotation (which
    overrides the aim).
    """
    from camplace.model import rotation_angles

    out: dict = {}
    if camera.rotation is not None:
        # 1e-10 degrees (2e-12 rad): far below any calibration's accuracy, and a file
        # written, read and written again is the same text
        pan, tilt, roll = (round(a, 10) + 0.0 for a in rotation_angles(camera.rotation, up))
        out["aim"] = {"pan": pan, "tilt": tilt}
        out["roll"] = roll
    else:
        if camera.aim is not None:
            out["aim"] = [float(x) for x in camera.aim]
        if camera.roll_deg != 0.0:
            out["roll"] = float(camera.roll_deg)
    if camera.fov_deg is not None:
        out["fov"] = [float(x) for x in camera.fov_deg]
    if camera.max_range is not None:
        out["max_range"] = float(camera.max_range)
    if math.isfinite(camera.residual_mm):
        out["residual_mm"] = float(camera.residual_mm)
    return out


def camera_model_yaml(camera: Camera, up: str = "z") -> list[tuple[str, str]]:
    """(key, YAML text) of :func:`camera_model_entries`, as :func:`dump_lab` writes them."""
    rows = []
    for key, value in camera_model_entries(camera, up).items():
        if isinstance(value, dict):
            text = "{" + ", ".join(f"{k}: {_f(v)}" for k, v in value.items()) + "}  # [degrees]"
        elif isinstance(value, list):
            text = _list(_f(x) for x in value) + ("  # [h, v] [degrees]" if key == "fov" else "  # [m]")
        else:
            text = _f(value) + {"roll": "  # [degrees]", "max_range": "  # [m]", "residual_mm": "  # [mm]"}[key]
        rows.append((key, text))
    return rows


def _dump_segments(segments, indent: str) -> list[str]:
    if not segments:
        return [f"{indent}segments: []  # added to the template's, or replacing one of the same name"]
    out = [f"{indent}segments:  # added to the template's, or replacing one of the same name"]
    for seg in segments:
        out.append(f"{indent}  - name: {_q(seg.name)}")
        out.append(f"{indent}    from: {_list(_q(x) for x in seg.start)}  # each end: the mean of these markers")
        out.append(f"{indent}    to: {_list(_q(x) for x in seg.end)}")
        out.append(f"{indent}    radius: {_f(seg.radius)}  # [m]")
    return out


def _cylinder_centre(lo: float, hi: float, radius: float) -> float:
    """A centre c with c - radius == lo and c + radius == hi in floating point (what the
    reader computes), so that the written cylinder reads back to the same bounding box;
    the midpoint where no nearby float does."""
    mid = (lo + hi) / 2
    for start in (mid, lo + radius, hi - radius):
        c = start
        for _ in range(4):
            if c - radius == lo and c + radius == hi:
                return c
            c = float(np.nextafter(c, math.inf))
        c = start
        for _ in range(4):
            if c - radius == lo and c + radius == hi:
                return c
            c = float(np.nextafter(c, -math.inf))
    return mid


def _dump_obstacles(obstacles) -> list[str]:
    if not obstacles:
        return ["obstacles: []  # static obstacles: stairs, parallel bars, a treadmill's frame"]
    out = ["obstacles:  # static obstacles [m], in lab coordinates"]
    for ob in obstacles:
        out.append(f"  - name: {_q(ob.name)}")
        if ob.kind == "box":
            out.append("    box:")
            for k, a in enumerate(AXES):
                out.append(f"      {a}: {_list(_f(x) for x in (ob.lo[k], ob.hi[k]))}")
            continue
        up = AXES[ob.axis]
        flat = [j for j in range(3) if j != ob.axis]
        centre = [_cylinder_centre(float(ob.lo[j]), float(ob.hi[j]), ob.radius) for j in flat]
        out.append(f"    cylinder:  # vertical: centre = [{', '.join(AXES[j] for j in flat)}]")
        out.append(f"      centre: {_list(_f(c) for c in centre)}")
        out.append(f"      radius: {_f(ob.radius)}")
        out.append(f"      {up}: {_list(_f(x) for x in (ob.lo[ob.axis], ob.hi[ob.axis]))}")
    return out
