"""Layout YAML files: the cameras of a layout, written by ``camplace solve`` and read by
``camplace solve --layout`` / ``camplace compare``.

A layout file needs no more than names and positions::

    cameras:
      - name: cam1
        position: [6.0, 1.2, 2.6]   # [m], lab coordinates
        surface: x_max              # optional: the room surface it is mounted on
      - name: cam2
        position: [-4.0, -1.0, 2.6]

Each camera may carry its camera model (``aim``, ``roll``, ``fov`` or ``focal_px`` with
``sensor_px``, ``max_range``, ``residual_mm``; docs/config.md): :func:`save_layout`
writes it at full precision, so that a calibration's rotation reads back (as
``aim: {pan, tilt}`` and ``roll``, read with the lab's up axis, or Z up without a lab).

Files written by camplace carry more, for people: per camera its height, pan and tilt,
where it is on its wall, its occlusion score and percentile, the angles to its
neighbours; the solver's status, objective, gap and time; the alternatives.  Those keys
are read back as information only.  A lab file (one with a ``room:``) is accepted too: its
``cameras:`` are the layout.
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from camplace.config import schema
from camplace.config.validate import Checker, kind_of, show
from camplace.errors import CamplaceWarning, ConfigError
from camplace.io.atomic import write_text
from camplace.io.lab import DEFAULT_UP, camera_model_entries, inside_room, obstacles_around, parse_cameras, parse_lab
from camplace.io.yamlfile import load_yaml, read_text
from camplace.model import AXES, Camera, Lab, Layout, RecordedInfo

#: Positions in layout files are rounded to 0.1 mm: a camera on a wall may sit this far [m]
#: outside the room of the lab.
POSITION_TOL = 1e-4


def _num(x, nd=4):
    x = float(x)
    return None if not math.isfinite(x) else round(x, nd)


def layout_document(
    layout: Layout, lab: Lab | None = None, inputs: dict | None = None, install: Mapping[str, Mapping] | None = None
) -> dict:
    """The layout as plain data (what :func:`save_layout` writes).  ``install``: camera
    name -> its installer information (:func:`camplace.optimise.installer_info`: height,
    pan and tilt, where it is on its wall, the installer's sentence), written beside
    each camera it names."""
    info = layout.info
    table = dict(info.cameras) if info is not None else {}
    install = install or {}
    cams = []
    for cam in layout.cameras:
        entry = {
            "name": cam.name,
            "position": [_num(x) for x in cam.position],
            "surface": cam.surface or None,
            "keep": bool(cam.kept),
        }
        entry.update(camera_model_entries(cam, lab.up if lab is not None else DEFAULT_UP))
        where = install.get(cam.name)
        if where is not None:
            for key in (
                "height_m",
                "pan_deg",
                "tilt_deg",
                "pan_from_wall_deg",
                "corner",
                "from_corner_m",
                "offset_m",
                "distance_to_target_m",
            ):
                if key in where:
                    entry[key] = _num(where[key], 2) if isinstance(where[key], float) else where[key]
            if "from_walls_m" in where:
                entry["from_walls_m"] = {k: _num(v, 2) for k, v in where["from_walls_m"].items()}
            entry["install"] = where["text"]
        row = table.get(cam.name)
        if row is not None:
            entry["azimuth_deg"] = _num(row.azimuth_deg, 1)
            entry["elevation_deg"] = _num(row.elevation_deg, 1)
            entry["neighbours"] = [{"name": n.name, "deg": _num(n.deg, 1)} for n in row.neighbours]
        entry["score"] = _num(cam.score, 6)
        entry["percentile"] = _num(cam.percentile, 1)
        cams.append(entry)
    doc: dict = {"layout": layout.name or "layout"}
    if layout.target is not None:
        doc["target"] = [_num(x) for x in layout.target]
    doc["cameras"] = cams
    solver = {k: v for k, v in (info.to_dict() if info is not None else {}).items() if k not in ("cameras", "alternatives")}
    if solver:
        doc["solver"] = _plain(solver)
    alts = info.alternatives if info is not None else ()
    if alts:
        doc["alternatives"] = [
            {
                "cost": _num(a.cost, 6),
                "relative": _num(a.relative, 6),
                "moved": list(a.moved),
                "cameras": [{"name": c.name, "position": [_num(x) for x in c.position], "surface": c.surface or None} for c in a.cameras],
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


def dump_layout(layout: Layout, lab: Lab | None = None, inputs: dict | None = None, install: Mapping[str, Mapping] | None = None) -> str:
    import yaml

    header = "# camplace layout: positions [m] in lab coordinates; angles [degrees]\n"
    return header + yaml.safe_dump(layout_document(layout, lab, inputs, install), sort_keys=False, allow_unicode=True, width=100)


def save_layout(
    layout: Layout, path, lab: Lab | None = None, inputs: dict | None = None, install: Mapping[str, Mapping] | None = None
) -> Path:
    """Write ``layout`` as YAML to ``path``, atomically (``install`` as for
    :func:`layout_document`)."""
    path = Path(path)
    write_text(path, dump_layout(layout, lab, inputs, install))
    return path


def load_layout(path, lab: Lab | None = None) -> Layout:
    """Read a layout file (or the ``cameras:`` of a lab file).

    The file is checked as a lab file is (:mod:`camplace.io.lab`: a bounded regular file,
    the same keys, types and messages); positions are checked against ``lab.room`` and
    surface names against ``lab.up`` when a lab is given.  Pass the lab whenever there is
    one: without it, any surface name of any lab is accepted.

    Raises
    ------
    ConfigError
        ``<file>: <key.path>: <what is wrong>; expected <what>``.
    """
    source = os.fspath(path)
    source = source.decode() if isinstance(source, bytes) else source
    what = "a layout YAML file (or a lab file with cameras)"
    data = load_yaml(read_text(source, what), source, what="a YAML mapping with a cameras: list")
    if isinstance(data, dict) and "room" in data:  # a lab file: its cameras are its current layout
        lab_here = parse_lab(data, source)
        if not lab_here.cameras:
            raise ConfigError(f"{source}: cameras: missing; expected the lab's cameras, a list of cameras, each with name and position")
        return Layout(cameras=lab_here.cameras, name=Path(source).stem)
    return parse_layout(data, source, lab)


def parse_layout(data, source: str = "<layout>", lab: Lab | None = None) -> Layout:
    """Validate a layout given as the mapping its YAML loads to (see :func:`load_layout`).

    Lengths are metres.  Keys camplace writes for people (heights, pan and tilt, the
    solver's report, the alternatives) are accepted and ignored.
    """
    r = Checker(source, file="layout")
    if data is None:
        raise ConfigError(f"{source}: no settings (empty, or only comments); expected a mapping with a cameras: list")
    if not isinstance(data, dict):
        raise ConfigError(
            f"{source}: the top level is {kind_of(data)} ({show(data)}); expected a mapping with a cameras: list "
            "(a layout file) or a room: (a lab file)"
        )
    top = r.mapping(data, "", "")
    room_raw = None if lab is None else {a: (float(lab.room.lo[k]), float(lab.room.hi[k])) for k, a in enumerate(AXES)}
    room_of = "" if lab is None else f" of {lab.source or 'the lab'}"
    if isinstance(top["cameras"], (list, tuple)) and not top["cameras"]:
        raise r.error("cameras", "[] is empty", schema.field("cameras", "layout").missing)
    cameras = parse_cameras(r, top["cameras"], room_raw, None if lab is None else lab.up, None, room_of=room_of, tol=POSITION_TOL)
    target = None
    if top.get("target") is not None:
        target = inside_room(r, top["target"], "target", room_raw, "the target", room_of, POSITION_TOL)
    name = r.string(top.get("layout") or Path(source).stem, "layout", "a name for the layout")
    if lab is not None:
        _warn_cameras_in_obstacles(r, cameras, lab)
    # the trials a solve used (information only): compare and evaluate tell them from held-out ones
    return Layout(cameras=cameras, target=target, name=name, info=RecordedInfo.from_dict(top.get("solver")))


def _warn_cameras_in_obstacles(r, cameras, lab: Lab) -> None:
    """A :class:`~camplace.errors.CamplaceWarning` for each camera inside one of the lab's
    obstacles (it could not stand there, and it would see nothing through it)."""
    for i, cam in enumerate(cameras):
        for ob in obstacles_around(cam.position, lab.obstacles):
            r.warn(
                f"cameras[{i}].position",
                f"camera {show(cam.name)} is inside obstacle {show(ob.name)} of {lab.source or 'the lab'}",
                "move the camera or check the obstacle's extent",
            )
    for note in r.notes:
        warnings.warn(note, CamplaceWarning, stacklevel=3)
    r.notes.clear()


def check_layout(layout: Layout, lab: Lab, source: str = "") -> Layout:
    """Check a layout read without its lab against the lab found later (the default lab
    of ``compare`` without ``--lab``): every camera's surface must be one of the lab's and
    its position inside the room (to the 0.1 mm the files are written to).

    Raises
    ------
    ConfigError
        ``<file>: cameras[i].<key>: <what is wrong>; expected <what>``, as :func:`load_layout`.
    """
    doc = {
        "cameras": [
            {
                "name": c.name,
                "position": [float(x) for x in c.position],
                "keep": bool(c.kept),
                **({"surface": c.surface} if c.surface else {}),
                **camera_model_entries(c, lab.up),
            }
            for c in layout.cameras
        ]
    }
    if layout.target is not None:
        doc["target"] = [float(x) for x in layout.target]
    parse_layout(doc, source or layout.name or "the layout", lab)
    return layout
