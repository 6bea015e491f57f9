"""Lab YAML files: read, validate, write.

The only module that imports ``yaml`` (lazily, inside the functions).  A lab file is read
with a safe loader, then validated key by key; every problem is a
:class:`~camplace.errors.ConfigError` whose message is one line::

    <file>: <key.path>: <what is wrong>; expected <what>

for example ``lab.yaml: room.x: [8.0, -2.0] is inverted; expected [low, high] with
low < high``.  List items are named by their 0-based index (``cameras[2].position``).
Values that are valid but probably not what the user meant (a 7 m marker radius, a map
too large for memory, an exclusion zone that excludes nothing) give a
:class:`~camplace.errors.CamplaceWarning` of the same shape.  The full reference of the
format is ``docs/config.md``.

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
import warnings
from typing import Any

import numpy as np

from camplace.errors import CamplaceWarning, ConfigError
from camplace.model import AXES, Box, Camera, Lab, Mounting, Zone, horizontal_axes

__all__ = ["load_lab", "parse_lab", "dump_lab", "surface_names", "MAX_CELLS"]

#: Unit name -> how many of them make a metre (divide by it: exact for whole numbers).
UNITS = {"m": 1.0, "cm": 100.0, "mm": 1000.0}

#: Above this many map cells (all mapped surfaces together) loading warns about memory.
MAX_CELLS = 50_000_000

#: Bytes held per map cell: the int64 counts and the float64 occlusion.
BYTES_PER_CELL = 16

#: A marker radius above this [m] is almost certainly a unit slip.
MAX_MARKER_RADIUS = 0.05

#: A room side above this [m] is almost certainly a unit slip.
MAX_ROOM_SIDE = 100.0

#: A camera further than this [m] (plus the setback) from its named surface is odd.
MOUNT_TOLERANCE = 0.5

# The keys each mapping accepts, in the order the reference documents them.  Keys of
# list items are under "<list>[]".
SCHEMA: dict[str, tuple[str, ...]] = {
    "": (
        "name", "units", "up", "room", "volume", "grid", "markers", "frames",
        "mounting", "cameras", "target", "separation", "trials",
    ),
    "room": ("x", "y", "z"),
    "volume": ("x", "y", "z", "map"),
    "grid": ("cell",),
    "markers": ("radius", "radius_overrides", "include", "exclude", "zero_is_gap"),
    "frames": ("start", "stop", "step"),
    "mounting": ("surfaces", "height", "spacing", "setback", "exclude"),
    "mounting.exclude[]": ("name", "surface", "x", "y", "z"),
    "cameras[]": ("name", "position", "surface", "keep"),
    "separation": ("min_deg", "measure"),
    "trials": ("weights", "normalise"),
}

SEPARATION_MEASURES = ("azimuth", "3d")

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

    :func:`load_lab` reads the text back to an equal lab (``source`` and ``is_default``
    aside, which are not settings).  ``map_volume`` is kept only when there is a volume.
    """
    out = ["# camplace lab: lengths in metres, angles in degrees; reference: docs/config.md"]
    out.append(f"name: {_q(lab.name)}")
    out.append(f"up: {lab.up}  # vertical axis of the data")
    out.append("room:  # the laboratory volume [m], in the C3D's coordinates")
    out += _dump_box(lab.room)
    if lab.volume is None:
        out.append("volume: null  # no capture volume")
    else:
        out.append("volume:  # the motion-capture volume [m]")
        out += _dump_box(lab.volume)
        out.append(f"  map: {_b(lab.map_volume)}  # also map the capture volume's surfaces")
    out.append("grid:")
    out.append(f"  cell: {_f(lab.cell)}  # map cell side [m]")
    out.append("markers:")
    out.append(f"  radius: {_f(lab.marker_radius)}  # [m]")
    out += _dump_glob_map("  radius_overrides", lab.radius_overrides, "label glob: radius [m], first match wins")
    out.append(f"  include: {_list(_q(g) for g in lab.include)}  # label globs; [] = every real marker")
    out.append(f"  exclude: {_list(_q(g) for g in lab.exclude)}  # label globs left out")
    out.append(f"  zero_is_gap: {_b(lab.zero_is_gap)}  # samples at exactly (0, 0, 0) are gaps")
    if lab.frames is None:
        out.append("frames: null  # every frame")
    else:
        out.append(f"frames: {_q(_frames_text(lab.frames))}  # START:STOP:STEP, Python slice")
    out += _dump_mounting(lab.mounting)
    out += _dump_cameras(lab.cameras)
    if lab.target is None:
        out.append("target: null  # the capture-volume centre")
    else:
        out.append(f"target: {_list(_f(c) for c in lab.target)}  # [m]")
    out.append("separation:")
    out.append(f"  min_deg: {_f(lab.min_separation_deg)}  # between adjacent cameras [degrees]")
    out.append(f"  measure: {lab.separation}")
    out.append("trials:")
    out += _dump_glob_map("  weights", lab.trial_weights, "trial-name glob: weight, first match wins")
    out.append(f"  normalise: {_b(lab.normalise)}  # divide each trial by its frame count")
    return "\n".join(out) + "\n"


def surface_names(up: str = "z") -> tuple[str, ...]:
    """Names of a room's six surfaces for the ``up`` axis, in :meth:`Box.surfaces` order.

    >>> surface_names("y")
    ('floor', 'ceiling', 'z_min', 'z_max', 'x_min', 'x_max')
    """
    names = ["floor", "ceiling"]
    for h in horizontal_axes(up):
        names += [f"{AXES[h]}_min", f"{AXES[h]}_max"]
    return tuple(names)


# ----------------------------------------------------------------------------- reading YAML


def _read_text(source: str, what: str = "a lab YAML file") -> str:
    try:
        with open(source, encoding="utf-8-sig") as fh:
            return fh.read()
    except FileNotFoundError:
        raise ConfigError(f"{source}: no such file; expected the path of {what}") from None
    except IsADirectoryError:
        raise ConfigError(f"{source}: is a folder; expected the path of {what}") from None
    except UnicodeDecodeError as e:
        raise ConfigError(f"{source}: byte {e.start} is not UTF-8 text; expected a UTF-8 YAML file") from None
    except OSError as e:
        raise ConfigError(f"{source}: cannot be read ({e.strerror}); expected {what} that can be read") from None


@functools.lru_cache(maxsize=1)
def _loader_class():
    import yaml

    int_tag, float_tag = "tag:yaml.org,2002:int", "tag:yaml.org,2002:float"
    dropped = {int_tag, float_tag, "tag:yaml.org,2002:timestamp"}

    class Loader(yaml.SafeLoader):
        """Safe loader: YAML 1.2 numbers, no sexagesimal or timestamps, no duplicate keys."""

        yaml_implicit_resolvers = {
            first: [(tag, rx) for tag, rx in resolvers if tag not in dropped]
            for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
        }

        def construct_yaml_int(self, node):
            text = self.construct_scalar(node).replace("_", "")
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


def _load_yaml(text: str, source: str, hint_path: bool = False) -> Any:
    import yaml

    try:
        data = yaml.load(text, Loader=_loader_class())  # noqa: S506 - a SafeLoader subclass
    except _DuplicateKey as e:
        raise ConfigError(
            f"{source}: line {e.mark.line + 1}: duplicate key {_show(e.key)}; expected each key once in a mapping"
        ) from None
    except yaml.MarkedYAMLError as e:
        mark = e.problem_mark or e.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""
        problem = e.problem or e.context or "unreadable"
        raise ConfigError(f"{source}: {where}not valid YAML ({problem}); expected a YAML mapping of lab settings") from None
    except yaml.YAMLError as e:
        problem = " ".join(str(e).split())
        raise ConfigError(f"{source}: not valid YAML ({problem}); expected a YAML mapping of lab settings") from None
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
    text = _show_full(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _show_full(value) -> str:
    if value is None:
        return "null"
    if isinstance(value, (bool, np.bool_)):
        return "true" if value else "false"
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        return _f(value)
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_show_full(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{_show_full(k)}: {_show_full(v)}" for k, v in value.items()) + "}"
    return repr(value)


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

    def __init__(self, source: str):
        self.source = source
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

    def mapping(self, value, path: str, section: str, required: tuple[str, ...] = ()) -> dict:
        known = SCHEMA[section]
        if not isinstance(value, dict):
            raise self.wrong_type(value, path, f"a mapping with key{'s' * (len(known) > 1)} {', '.join(known)}")
        for key in value:
            if key not in known:
                raise self.error(_join(path, key), f"unknown key{_suggest(str(key), section)}", f"one of {', '.join(known)}")
        for key in required:
            if key not in value:
                raise self.error(_join(path, key), "missing", _REQUIRED[f"{section}.{key}"].format(u=self.u))
        return value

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
        if not math.isfinite(value):
            raise self.error(path, f"{_show(value)} is not finite", expected)
        return float(value)

    def length(self, value, path: str, positive: bool = False, nonnegative: bool = False) -> float:
        expected = f"a {'positive ' if positive else 'non-negative ' if nonnegative else ''}number {self.u}"
        x = self.number(value, path, expected)
        if positive and not x > 0:
            raise self.error(path, f"{_show(value)} is not positive", expected)
        if nonnegative and x < 0:
            raise self.error(path, f"{_show(value)} is negative", expected)
        return x

    def length_or(self, m: dict, key: str, path: str, default: float, **kw) -> tuple[float, Any]:
        """The length under ``key`` in metres (``default`` [m] when absent), and its raw value."""
        if key not in m:
            return default, None
        return self.metres(self.length(m[key], path, **kw)), m[key]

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
            elif nullable and _is_real(x) and math.isinf(x):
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

    def point(self, value, path: str) -> list[float]:
        return self.numbers(value, path, 3, f"[x, y, z] {self.u}")


_REQUIRED = {
    ".room": "the laboratory volume, a mapping with x, y, z: [low, high] {u}",
    "room.x": "[low, high] {u}",
    "room.y": "[low, high] {u}",
    "room.z": "[low, high] {u}",
    "volume.x": "[low, high] {u}",
    "volume.y": "[low, high] {u}",
    "volume.z": "[low, high] {u}",
    "mounting.exclude[].name": "a name for the zone, e.g. name: door",
    "cameras[].name": "a name for the camera, e.g. name: cam1",
    "cameras[].position": "the camera centre, position: [x, y, z] {u}",
}


def _suggest(key: str, section: str) -> str:
    close = difflib.get_close_matches(key, SCHEMA[section], n=1, cutoff=0.6)
    if close:
        return f" (did you mean '{close[0]}'?)"
    elsewhere = [
        _join(other, key) for other, keys in SCHEMA.items() if other != section and "[" not in other and key in keys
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
    top = r.mapping(data, "", "", required=("room",))
    r.unit = r.choice(top.get("units", "m"), "units", tuple(UNITS)[::-1])
    up = r.choice(top.get("up", "z"), "up", tuple(AXES))
    name = r.string(top.get("name", ""), "name", "a label for the lab", allow_empty=True)

    room_raw = _boxes(r, top["room"], "room", "room")
    room = _box(r, room_raw)
    volume, map_volume = _volume(r, top.get("volume"), room_raw)
    grid = r.mapping(top.get("grid", {}), "grid", "grid")
    cell, cell_raw = r.length_or(grid, "cell", "grid.cell", 0.01, positive=True)
    markers = _markers(r, top.get("markers", {}))
    frames = _frames(r, top.get("frames"))
    mounting = _mounting(r, top.get("mounting", {}), room_raw, up, cell)
    cameras = _cameras(r, top.get("cameras", []), room_raw, up, mounting)
    target = None
    if top.get("target") is not None:
        target = _inside_room(r, top["target"], "target", room_raw, "the target")
    min_deg, measure = _separation(r, top.get("separation", {}))
    weights, normalise = _trials(r, top.get("trials", {}))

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
        separation=measure,
        trial_weights=weights,
        normalise=normalise,
        name=name,
        source=source,
        **markers,
    )
    _check_cells(r, lab, cell_raw)
    return lab, r.notes


def _boxes(r: _Reader, value, path: str, section: str) -> dict[str, tuple[float, float]]:
    m = r.mapping(value, path, section, required=("x", "y", "z"))
    return {a: r.span(m[a], f"{path}.{a}") for a in AXES}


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
    map_volume = r.boolean(value.get("map", False), "volume.map")
    return _box(r, raw), map_volume


def _markers(r: _Reader, value) -> dict:
    m = r.mapping(value, "markers", "markers")
    radius, radius_raw = r.length_or(m, "radius", "markers.radius", 0.007, positive=True)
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
        zero_is_gap=r.boolean(m.get("zero_is_gap", True), "markers.zero_is_gap"),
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


def _surface(r: _Reader, value, path: str, up: str) -> str:
    names = surface_names(up)
    if isinstance(value, str) and value in names:
        return value
    if not isinstance(value, str):
        raise r.wrong_type(value, path, f"one of {', '.join(names)}")
    hint = ""
    if value in (f"{up}_min", f"{up}_max"):
        hint = f" ({up} is up: its faces are floor and ceiling)"
    elif value == "walls":
        hint = " ('walls' is only a shorthand in mounting.surfaces)"
    raise r.error(path, f"{_show(value)} is not a surface of a {up.upper()}-up room{hint}", f"one of {', '.join(names)}")


def _mounting(r: _Reader, value, room_raw, up: str, cell: float) -> Mounting:
    m = r.mapping(value, "mounting", "mounting")
    walls = surface_names(up)[2:]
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

    spacing, spacing_raw = r.length_or(m, "spacing", "mounting.spacing", 0.1, positive=True)
    if spacing < cell:
        shown = f"{_show(spacing_raw)} {r.unit}" if spacing_raw is not None else "the default 0.1 m"
        r.warn(
            "mounting.spacing", f"{shown} is finer than the map cell ({_g(cell * UNITS[r.unit])} {r.unit})",
            "candidates closer than one cell share it: use a spacing of at least grid.cell",
        )
    setback, _ = r.length_or(m, "setback", "mounting.setback", 0.0, nonnegative=True)
    zones = r.items(m.get("exclude", []), "mounting.exclude", "a list of zones, each with name and x, y, z bounds")
    exclude = tuple(_zone(r, z, f"mounting.exclude[{i}]", room_raw, up) for i, z in enumerate(zones))
    return Mounting(surfaces=tuple(surfaces), height=height, spacing=spacing, exclude=exclude, setback=setback)


def _zone(r: _Reader, value, path: str, room_raw, up: str) -> Zone:
    m = r.mapping(value, path, "mounting.exclude[]", required=("name",))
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
    if surface in ("floor", "ceiling"):
        return up, room_raw[up][0 if surface == "floor" else 1]
    axis, end = surface.split("_")
    return axis, room_raw[axis][0 if end == "min" else 1]


def _inside_room(r: _Reader, value, path: str, room_raw, what: str) -> list[float]:
    p = r.point(value, path)
    for k, a in enumerate(AXES):
        lo, hi = room_raw[a]
        if not lo <= p[k] <= hi:
            raise r.error(path, f"{_show(value)} puts {what} outside the room ({a}: {_show([lo, hi])})", "a point inside the room")
    return [r.metres(x) for x in p]


def _cameras(r: _Reader, value, room_raw, up: str, mounting: Mounting) -> tuple[Camera, ...]:
    items = r.items(value, "cameras", "a list of cameras, each with name and position")
    cameras: list[Camera] = []
    first: dict[str, int] = {}
    for i, item in enumerate(items):
        path = f"cameras[{i}]"
        m = r.mapping(item, path, "cameras[]", required=("name", "position"))
        name = r.string(m["name"], f"{path}.name", "a name for the camera")
        if name in first:
            raise r.error(f"{path}.name", f"{_show(name)} is already the name of cameras[{first[name]}]", "a unique name")
        first[name] = i
        raw = r.point(m["position"], f"{path}.position")
        position = _inside_room(r, m["position"], f"{path}.position", room_raw, _show(name))
        surface = _surface(r, m["surface"], f"{path}.surface", up) if m.get("surface") is not None else ""
        if surface:
            axis, level = _surface_plane(surface, up, room_raw)
            distance = abs(raw[AXES.index(axis)] - level)
            if r.metres(distance) > mounting.setback + MOUNT_TOLERANCE:
                r.warn(
                    f"{path}.surface", f"{_show(name)} is {_g(distance)} {r.unit} from the {surface} surface it is mounted on",
                    "check its position and surface",
                )
        keep = r.boolean(m.get("keep", False), f"{path}.keep")
        cameras.append(Camera(name=name, position=position, surface=surface, kept=keep))
    return tuple(cameras)


def _separation(r: _Reader, value) -> tuple[float, str]:
    m = r.mapping(value, "separation", "separation")
    expected = "an angle [degrees], at least 0 and below 180"
    min_deg = r.number(m.get("min_deg", 45.0), "separation.min_deg", expected)
    if not 0 <= min_deg < 180:
        raise r.error("separation.min_deg", f"{_show(m['min_deg'])} is outside [0, 180)", expected)
    return min_deg, r.choice(m.get("measure", "azimuth"), "separation.measure", SEPARATION_MEASURES)


def _trials(r: _Reader, value) -> tuple[tuple[tuple[str, float], ...], bool]:
    m = r.mapping(value, "trials", "trials")
    weights = []
    for glob, v in r.glob_map(m.get("weights", {}), "trials.weights", "weight (a number >= 0)"):
        path = f"trials.weights['{glob}']"
        w = r.number(v, path, "a weight (a number >= 0)")
        if w < 0:
            raise r.error(path, f"{_show(v)} is negative", "a weight (a number >= 0)")
        weights.append((glob, w))
    return tuple(weights), r.boolean(m.get("normalise", False), "trials.normalise")


def _check_cells(r: _Reader, lab: Lab, cell_raw) -> None:
    for k, a in enumerate(AXES):
        side = float(lab.room.size[k])
        if side > MAX_ROOM_SIDE:
            r.warn(
                f"room.{a}", f"spans {_g(side)} m, more than any laboratory",
                "check the values, or set units: mm (or cm) if the file is not in metres",
            )
    n = sum(s.shape[0] * s.shape[1] for s in lab.surfaces())
    if n > MAX_CELLS:
        shown = f"{_show(cell_raw)} {r.unit}" if cell_raw is not None else "the default 0.01 m"
        where = "the room's and the capture volume's surfaces" if lab.map_volume and lab.volume is not None else "the room's surfaces"
        r.warn(
            "grid.cell",
            f"{shown} makes {n:,} map cells on {where} (about {n * BYTES_PER_CELL / 1e9:.1f} GB for the counts "
            f"and the occlusion map alone)",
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


def _dump_box(box: Box) -> list[str]:
    return [f"  {a}: {_list([_f(box.lo[k]), _f(box.hi[k])])}" for k, a in enumerate(AXES)]


def _dump_glob_map(head: str, pairs, comment: str) -> list[str]:
    if not pairs:
        return [f"{head}: {{}}  # {comment}"]
    return [f"{head}:  # {comment}"] + [f"    {_q(g)}: {_f(v)}" for g, v in pairs]


def _frames_text(frames) -> str:
    start, stop, step = ("" if v is None else str(int(v)) for v in frames)
    return f"{start}:{stop}" + (f":{step}" if step else "")


def _dump_mounting(m: Mounting) -> list[str]:
    out = ["mounting:  # where cameras can go"]
    out.append(f"  surfaces: {_list(m.surfaces)}" + ("  # [] = every wall" if not m.surfaces else ""))
    height = "null  # the whole surface" if m.height is None else f"{_list(_f(h) for h in m.height)}  # above the floor [m]"
    out.append(f"  height: {height}")
    out.append(f"  spacing: {_f(m.spacing)}  # candidate grid [m]")
    out.append(f"  setback: {_f(m.setback)}  # camera centre in front of the surface [m]")
    if not m.exclude:
        out.append("  exclude: []  # zones without cameras (doors, windows)")
        return out
    out.append("  exclude:  # zones without cameras; an omitted axis or a null end is open")
    for z in m.exclude:
        out.append(f"    - name: {_q(z.name)}")
        if z.surface:
            out.append(f"      surface: {z.surface}")
        for k, a in enumerate(AXES):
            lo, hi = float(z.lo[k]), float(z.hi[k])
            if lo == -math.inf and hi == math.inf:
                continue
            ends = ["null" if lo == -math.inf else _f(lo), "null" if hi == math.inf else _f(hi)]
            out.append(f"      {a}: {_list(ends)}")
    return out


def _dump_cameras(cameras) -> list[str]:
    if not cameras:
        return ["cameras: []  # the cameras the lab has now"]
    out = ["cameras:  # the cameras the lab has now; keep: true ones stay where they are"]
    for c in cameras:
        out.append(f"  - name: {_q(c.name)}")
        out.append(f"    position: {_list(_f(x) for x in c.position)}")
        if c.surface:
            out.append(f"    surface: {c.surface}")
        out.append(f"    keep: {_b(c.kept)}")
    return out
