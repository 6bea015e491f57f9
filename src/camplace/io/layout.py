"""Layout YAML files: the cameras of a layout, written by ``camplace solve`` and read by
``camplace solve --layout`` / ``camplace compare``.

A layout file needs no more than names and positions::

    cameras:
      - name: cam1
        position: [6.0, 1.2, 2.6]   # [m], lab coordinates
        surface: x_max              # optional: the room surface it is mounted on
      - name: cam2
        position: [-4.0, -1.0, 2.6]

Files written by camplace carry more, for people: per camera its height, pan and tilt,
where it is on its wall, its occlusion score and percentile, the angles to its
neighbours; the solver's status, objective, gap and time; the alternatives.  Those keys
are read back as information only.  A lab file (one with a ``room:``) is accepted too: its
``cameras:`` are the layout.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from ..errors import ConfigError
from ..model import Camera, Lab, Layout
from .atomic import write_text

#: keys of a camera entry camplace reads; the informational ones it writes are ignored
CAMERA_KEYS = ("name", "position", "surface", "keep")
CAMERA_INFO_KEYS = (
    "height_m", "azimuth_deg", "elevation_deg", "pan_deg", "tilt_deg", "pan_from_wall_deg", "corner",
    "from_corner_m", "from_walls_m", "offset_m", "distance_to_target_m", "score", "percentile",
    "neighbours", "install",
)
TOP_KEYS = ("layout", "target", "cameras", "solver", "alternatives", "inputs")


def _num(x, nd=4):
    x = float(x)
    return None if not math.isfinite(x) else round(x, nd)


def layout_document(layout: Layout, lab: Lab | None = None, inputs: dict | None = None) -> dict:
    """The layout as plain data (what :func:`save_layout` writes)."""
    from ..optimise import installer_info

    table = dict(layout.solver.get("cameras", {})) if layout.solver else {}
    cams = []
    for cam in layout.cameras:
        entry = {
            "name": cam.name,
            "position": [_num(x) for x in cam.position],
            "surface": cam.surface or None,
            "keep": bool(cam.kept),
        }
        if lab is not None:
            info = installer_info(cam, lab, layout.target)
            for key in ("height_m", "pan_deg", "tilt_deg", "pan_from_wall_deg", "corner", "from_corner_m", "offset_m", "distance_to_target_m"):
                if key in info:
                    entry[key] = _num(info[key], 2) if isinstance(info[key], float) else info[key]
            if "from_walls_m" in info:
                entry["from_walls_m"] = {k: _num(v, 2) for k, v in info["from_walls_m"].items()}
            entry["install"] = info["text"]
        row = table.get(cam.name)
        if row:
            entry["azimuth_deg"] = _num(row["azimuth_deg"], 1)
            entry["elevation_deg"] = _num(row["elevation_deg"], 1)
            entry["neighbours"] = [{"name": n["name"], "deg": _num(n["deg"], 1)} for n in row["neighbours"]]
        entry["score"] = _num(cam.score, 6)
        entry["percentile"] = _num(cam.percentile, 1)
        cams.append(entry)
    doc: dict = {"layout": layout.name or "layout"}
    if layout.target is not None:
        doc["target"] = [_num(x) for x in layout.target]
    doc["cameras"] = cams
    solver = {k: v for k, v in (layout.solver or {}).items() if k not in ("cameras", "alternatives")}
    if solver:
        doc["solver"] = _plain(solver)
    alts = (layout.solver or {}).get("alternatives") or []
    if alts:
        doc["alternatives"] = [
            {
                "cost": _num(a["cost"], 6),
                "relative": _num(a["relative"], 6),
                "moved": list(a.get("moved", [])),
                "cameras": [{"name": c.name, "position": [_num(x) for x in c.position], "surface": c.surface or None} for c in a["cameras"]],
            }
            for a in alts
        ]
    if inputs:
        doc["inputs"] = _plain(inputs)
    return doc


def _plain(value):
    """Plain YAML-friendly Python values (NumPy scalars and arrays, tuples -> lists)."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return _num(value, 6)
    if isinstance(value, Camera):
        return value.name
    return value if value is None or isinstance(value, str) else str(value)


def dump_layout(layout: Layout, lab: Lab | None = None, inputs: dict | None = None) -> str:
    import yaml

    header = "# camplace layout: positions [m] in lab coordinates; angles [degrees]\n"
    return header + yaml.safe_dump(layout_document(layout, lab, inputs), sort_keys=False, allow_unicode=True, width=100)


def save_layout(layout: Layout, path, lab: Lab | None = None, inputs: dict | None = None) -> Path:
    """Write ``layout`` as YAML to ``path``, atomically."""
    path = Path(path)
    write_text(path, dump_layout(layout, lab, inputs))
    return path


def load_layout(path, lab: Lab | None = None) -> Layout:
    """Read a layout file (or the ``cameras:`` of a lab file).

    Positions are checked against ``lab.room`` when a lab is given.
    """
    from .lab import _load_yaml, _read_text

    source = os.fspath(path)
    data = _load_yaml(_read_text(source, "a layout YAML file (or a lab file with cameras)"), source)
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: a layout file is a mapping with a 'cameras:' list; got {type(data).__name__}")
    if "room" in data:  # a lab file: its cameras are its current layout
        from .lab import parse_lab

        lab_here = parse_lab(data, source)
        if not lab_here.cameras:
            raise ConfigError(f"{source}: cameras: missing; expected the lab's cameras, a list of {{name, position}}")
        return Layout(cameras=lab_here.cameras, name=Path(source).stem)
    return parse_layout(data, source, lab)


def parse_layout(data: dict, source: str = "<layout>", lab: Lab | None = None) -> Layout:
    for key in data:
        if key not in TOP_KEYS:
            raise ConfigError(f"{source}: {key}: unknown key; expected one of {', '.join(TOP_KEYS)}")
    items = data.get("cameras")
    if not isinstance(items, list) or not items:
        raise ConfigError(f"{source}: cameras: {'missing' if items is None else 'not a list of cameras'}; expected a list of {{name, position}}")
    cameras, seen = [], set()
    for i, item in enumerate(items):
        where = f"{source}: cameras[{i}]"
        if not isinstance(item, dict):
            raise ConfigError(f"{where}: not a mapping; expected {{name, position}}")
        for key in item:
            if key not in CAMERA_KEYS + CAMERA_INFO_KEYS:
                raise ConfigError(f"{where}.{key}: unknown key; expected one of {', '.join(CAMERA_KEYS)}")
        name = item.get("name")
        if not isinstance(name, (str, int)) or isinstance(name, bool) or str(name) == "":
            raise ConfigError(f"{where}.name: missing or not a string; expected a name, e.g. name: cam1")
        name = str(name)
        if name in seen:
            raise ConfigError(f"{where}.name: {name!r} is used twice; expected unique camera names")
        seen.add(name)
        pos = item.get("position")
        if (
            not isinstance(pos, (list, tuple))
            or len(pos) != 3
            or not all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in pos)
        ):
            raise ConfigError(f"{where}.position: {pos!r} is not a point; expected [x, y, z] [m]")
        if lab is not None and not lab.room.contains(np.asarray(pos, dtype=float), tol=1e-9):
            raise ConfigError(f"{where}.position: {list(pos)} is outside the room of {lab.source or 'the lab'}; expected a point inside it")
        surface = item.get("surface") or ""
        if not isinstance(surface, str):
            raise ConfigError(f"{where}.surface: {surface!r} is not a surface name; expected e.g. x_max")
        keep = item.get("keep", False)
        if not isinstance(keep, bool):
            raise ConfigError(f"{where}.keep: {keep!r} is not true or false")
        cameras.append(Camera(name=name, position=pos, surface=surface, kept=keep))
    target = data.get("target")
    return Layout(cameras=tuple(cameras), target=target, name=str(data.get("layout") or Path(source).stem))
