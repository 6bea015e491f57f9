"""Lab YAML files read into a :class:`~camplace.model.Lab`: one parser per section.

A lab file is read within bounds (:mod:`camplace.io.yamlfile`), then checked key by key
against the schema (:class:`camplace.config.validate.Checker`) while each section is
built into its model types; every problem is a :class:`~camplace.errors.ConfigError`
whose message is one line::

    <file>: <key.path>: <what is wrong>; expected <what>

for example ``lab.yaml: room.x: [8.0, -2.0] is inverted; expected [low, high] with
low < high``.  List items are named by their 0-based index (``cameras[2].position``).
Values that are valid but probably not what the user meant (a 7 m marker radius, a map
that may not fit in memory, an exclusion zone that excludes nothing) give a
:class:`~camplace.errors.CamplaceWarning` of the same shape.  A grid above
``grid.max_cells`` cells is refused before anything is allocated.  The full reference
of the format is ``docs/config.md``.
"""

from __future__ import annotations

import difflib
import math
import os
import re
import warnings

import numpy as np

from camplace.body import template_names
from camplace.config import schema
from camplace.config.validate import (
    SCHEDULER_EXPECTED,
    UNITS,
    Checker,
    check_scheduler,
    is_real,
    is_whole,
    kind_of,
    number_text,
    range_words,
    show,
    within,
)
from camplace.errors import CamplaceWarning, ConfigError
from camplace.io.yamlfile import load_yaml, read_text
from camplace.model import (
    AXES,
    Body,
    Box,
    Camera,
    CameraModel,
    Lab,
    Mounting,
    Obstacle,
    SegmentSpec,
    Zone,
    cells_message,
    face_axis,
    fov_from_lens,
    pan_tilt_rotation,
    surface_names,
    wall_names,
)

__all__ = [
    "load_lab",
    "parse_lab",
    "parse_cameras",
    "inside_room",
    "obstacles_around",
    "ANY_SURFACE",
    "DEFAULT_UP",
]

#: A marker radius above this [m] is almost certainly a unit slip.
MAX_MARKER_RADIUS = 0.05

#: A room side above this [m] is almost certainly a unit slip.
MAX_ROOM_SIDE = 100.0

#: A body segment radius above this [m] is almost certainly a unit slip (a trunk is ~0.15 m).
MAX_SEGMENT_RADIUS = 0.5

#: A camera further than this [m] (plus the setback) from its named surface is odd.
MOUNT_TOLERANCE = 0.5

_FRAMES_EXPECTED = "'START:STOP:STEP' with whole numbers (Python slice; any part may be empty), e.g. '100:500' or '::2'"
_WHOLE = re.compile(r"[-+]?[0-9]+")

#: The up axis a pan/tilt aim is read with when no lab says (the default lab's).
DEFAULT_UP = "z"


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
    text = read_text(source)
    lab, notes = _parse(load_yaml(text, source), source)
    for note in notes:
        warnings.warn(note, CamplaceWarning, stacklevel=2)
    return lab


def parse_lab(data: dict | str, source: str = "<string>") -> Lab:
    """Validate lab settings given as YAML text or as the mapping it would load to.

    ``source`` names the settings in messages and becomes ``Lab.source``.  A mapping may
    use tuples for lists and NumPy numbers; it is not modified.
    """
    if isinstance(data, str):
        data = load_yaml(data, source, hint_path=True)
    lab, notes = _parse(data, source)
    for note in notes:
        warnings.warn(note, CamplaceWarning, stacklevel=2)
    return lab


def _parse(data, source: str) -> tuple[Lab, list[str]]:
    r = Checker(source)
    if data is None:
        raise ConfigError(f"{source}: no settings (empty, or only comments); expected a mapping with at least room: x, y, z")
    if not isinstance(data, dict):
        raise ConfigError(
            f"{source}: the top level is {kind_of(data)} ({show(data)}); expected a mapping of lab settings (room, grid, markers, ...)"
        )
    top = r.mapping(data, "", "")
    r.unit, _ = r.value(top, "units")
    up, _ = r.value(top, "up")
    name = r.string(top.get("name", schema.default("name")), "name", "a label for the lab", allow_empty=True)

    room_raw = _boxes(r, top["room"], "room", "room")
    r.check_room_units("room", room_raw)
    for a, (lo, hi) in room_raw.items():  # no unit slipped: the room within a kilometre
        r.span([lo, hi], f"room.{a}", limit=schema.MAX_LENGTH_M * UNITS[r.unit])
    room = _box(r, room_raw)
    volume, map_volume = _volume(r, top.get("volume"), room_raw)
    grid = r.mapping(top.get("grid", schema.default("grid")), "grid", "grid")
    cell, cell_raw = r.value(grid, "grid.cell")
    max_cells, _ = r.value(grid, "grid.max_cells")
    shadow_cell, _ = r.value(grid, "grid.shadow_cell")
    shortest = float(np.min(room.size))
    if cell_raw is not None and cell > shortest:  # one cell wider than the room maps nothing (and draws at absurd scales)
        raise r.error(
            "grid.cell",
            f"{_cell_text(r, cell_raw)} is wider than the room's shortest side ({number_text(shortest * UNITS[r.unit])} {r.unit})",
            f"a cell side of at most {number_text(shortest * UNITS[r.unit])} {r.unit} (the default is {number_text(schema.default('grid.cell'))} m)",
        )
    # The grid's size is known now: refuse it before anything else is done or allocated.
    sized = Lab(room=room, volume=volume, up=up, cell=cell, map_volume=map_volume, max_cells=max_cells, source=source)
    n_cells = sized.check_cells(_cell_text(r, cell_raw))
    markers = _markers(r, top.get("markers", schema.default("markers")))
    frames = _frames(r, top.get("frames"))
    mounting = _mounting(r, top.get("mounting", schema.default("mounting")), room_raw, up, cell)
    camera = _camera_section(r, top.get("camera", schema.default("camera")))
    cameras = parse_cameras(r, top.get("cameras", schema.default("cameras")), room_raw, up, mounting.setback)
    target = None
    if top.get("target") is not None:
        target = inside_room(r, top["target"], "target", room_raw, "the target")
    min_deg, measure, objective, min_cameras, min_sight = _separation(r, top.get("separation", schema.default("separation")))
    weights, normalise = _trials(r, top.get("trials", schema.default("trials")))
    body = _body(r, top.get("body", schema.default("body")))
    obstacles = _obstacles(r, top.get("obstacles", schema.default("obstacles")), room_raw, up)
    scheduler = top.get("scheduler", schema.default("scheduler"))
    if scheduler is not None:
        scheduler = check_scheduler(r.string(scheduler, "scheduler", SCHEDULER_EXPECTED), f"{r.source}: scheduler")
    scheduler_timeout = _scheduler_timeout(r, top)
    for i, cam in enumerate(cameras):
        for ob in obstacles_around(cam.position, obstacles):
            r.warn(
                f"cameras[{i}].position",
                f"camera {show(cam.name)} is inside obstacle {show(ob.name)}",
                "move the camera or check the obstacle's extent",
            )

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
        shadow_cell=shadow_cell,
        body=body,
        obstacles=obstacles,
        camera=camera,
        scheduler=scheduler,
        scheduler_timeout=scheduler_timeout,
        **markers,
    )
    _check_cells(r, lab, cell_raw, n_cells)
    return lab, r.notes


def _cell_text(r: Checker, cell_raw) -> str:
    """grid.cell as the user gave it, for messages."""
    return f"{show(cell_raw)} {r.unit}" if cell_raw is not None else f"the default {number_text(schema.default('grid.cell'))} m"


def _boxes(r: Checker, value, path: str, section: str) -> dict[str, tuple[float, float]]:
    m = r.mapping(value, path, section)
    out = {}
    for a in AXES:
        lo, hi = out[a] = r.span(m[a], f"{path}.{a}")
        if not math.isfinite(hi - lo):
            raise r.error(f"{path}.{a}", f"{show(m[a])} spans more than a number can hold", f"[low, high] {r.u} of a room")
    return out


def _box(r: Checker, raw: dict[str, tuple[float, float]]) -> Box:
    return Box([r.metres(raw[a][0]) for a in AXES], [r.metres(raw[a][1]) for a in AXES])


def _volume(r: Checker, value, room_raw) -> tuple[Box | None, bool]:
    if value is None:
        return None, False
    raw = _boxes(r, value, "volume", "volume")
    for a in AXES:
        if raw[a][0] < room_raw[a][0] or raw[a][1] > room_raw[a][1]:
            raise r.error(
                f"volume.{a}",
                f"{show(value[a])} reaches outside the room ({a}: {show(list(room_raw[a]))})",
                "a capture volume inside the room",
            )
    map_volume, _ = r.value(value, "volume.map")
    return _box(r, raw), map_volume


def _markers(r: Checker, value) -> dict:
    m = r.mapping(value, "markers", "markers")
    radius, radius_raw = r.value(m, "markers.radius")
    _check_radius(r, "markers.radius", radius_raw, radius)
    overrides = []
    for glob, v in r.glob_map(m.get("radius_overrides", {}), "markers.radius_overrides", f"radius {r.u}"):
        path = f"markers.radius_overrides['{glob}']"
        overrides.append((glob, r.metres(r.length(v, path, "positive"))))
        _check_radius(r, path, v, overrides[-1][1])
    return dict(
        marker_radius=radius,
        radius_overrides=tuple(overrides),
        include=r.globs(m.get("include", []), "markers.include"),
        exclude=r.globs(m.get("exclude", []), "markers.exclude"),
        zero_is_gap=r.value(m, "markers.zero_is_gap")[0],
    )


def _check_radius(r: Checker, path: str, raw, radius: float) -> None:
    if radius > MAX_MARKER_RADIUS:
        r.warn(
            path,
            f"{show(raw)} {r.unit} is larger than any motion-capture marker",
            f"give the radius (not the diameter) in {r.unit}, or set units: mm if the file is in millimetres",
        )


def _frames(r: Checker, value) -> tuple[int | None, int | None, int | None] | None:
    if value is None:
        return None
    if isinstance(value, dict):
        m = r.mapping(value, "frames", "frames")
        parts = []
        for key in ("start", "stop", "step"):
            v = m.get(key)
            if v is not None and not is_whole(v):
                what = f"{show(v)} is not a whole number" if is_real(v) else f"{show(v)} is {kind_of(v)}"
                raise r.error(f"frames.{key}", what, "a whole number or null")
            parts.append(None if v is None else int(v))
        if parts[2] is not None and parts[2] <= 0:
            raise r.error("frames.step", f"{parts[2]} is not positive", "a positive whole number or null")
        shown = f"start {parts[0]}, stop {parts[1]}"
    elif isinstance(value, str):
        texts = [t.strip() for t in value.split(":")]
        if len(texts) not in (2, 3) or not all(t == "" or _WHOLE.fullmatch(t) for t in texts):
            raise r.error("frames", f"{show(value)} is not a frame range", _FRAMES_EXPECTED)
        parts = [int(t) if t else None for t in texts] + [None] * (3 - len(texts))
        if parts[2] is not None and parts[2] <= 0:
            raise r.error("frames", f"{show(value)} has step {parts[2]}", "a positive step (frames are read forwards)")
        shown = show(value)
    else:
        raise r.wrong_type(value, "frames", f"{_FRAMES_EXPECTED}, or a mapping with start, stop, step")
    start, stop, _ = parts
    if start is not None and stop is not None and (start >= 0) == (stop >= 0) and stop <= start:
        raise r.error("frames", f"{shown} selects no frames", "STOP after START")
    return tuple(parts)


#: Every room surface name, whichever axis is up (for a layout read without its lab).
ANY_SURFACE = ("floor", "ceiling") + tuple(f"{a}_{end}" for a in AXES for end in ("min", "max"))


def _surface(r: Checker, value, path: str, up: str | None) -> str:
    names = surface_names(up) if up is not None else ANY_SURFACE
    if isinstance(value, str) and value in names:
        return value
    if not isinstance(value, str):
        raise r.wrong_type(value, path, f"one of {', '.join(names)}")
    if up is None:
        raise r.error(path, f"{show(value)} is not a surface name", f"one of {', '.join(names)}")
    hint = ""
    if value in (f"{up}_min", f"{up}_max"):
        hint = f" ({up} is up: its faces are floor and ceiling)"
    elif value == "walls":
        hint = " ('walls' is only a shorthand in mounting.surfaces)"
    raise r.error(path, f"{show(value)} is not a surface of a {up.upper()}-up room{hint}", f"one of {', '.join(names)}")


def _mounting(r: Checker, value, room_raw, up: str, cell: float) -> Mounting:
    m = r.mapping(value, "mounting", "mounting")
    walls = wall_names(up)
    surfaces: list[str] = []
    names = r.items(m.get("surfaces", []), "mounting.surfaces", f"a list of surface names ({', '.join(surface_names(up))}, walls)")
    for i, s in enumerate(names):
        path = f"mounting.surfaces[{i}]"
        expanded = walls if s == "walls" else (_surface(r, s, path, up),)
        for name in expanded:
            if name in surfaces:
                raise r.error(path, f"{show(name)} is listed twice", "each surface once")
            surfaces.append(name)

    k = AXES.index(up)
    room_height = room_raw[AXES[k]][1] - room_raw[AXES[k]][0]
    height = None
    if m.get("height") is not None:
        lo, hi = r.span(m["height"], "mounting.height")
        within = f"a band within [0.0, {number_text(room_height)}] {r.u} above the floor"
        if lo < 0:
            raise r.error("mounting.height", f"{show(m['height'])} starts below the floor", within)
        if hi > room_height:
            raise r.error("mounting.height", f"{show(m['height'])} reaches above the ceiling", within)
        height = (r.metres(lo), r.metres(hi))
        # The band applies to every mountable surface: the floor and ceiling each sit at
        # one height, so a band that leaves them out leaves them without candidates.
        for face, level, outside in (("ceiling", room_height, hi < room_height), ("floor", 0.0, lo > 0)):
            if face in surfaces and outside:
                r.warn(
                    "mounting.height",
                    f"{show(m['height'])} leaves out the {face} ({number_text(level)} {r.unit} above the floor)",
                    f"the {face} gets no candidates: widen the band to {number_text(level)} or drop {face} from mounting.surfaces",
                )

    spacing, spacing_raw = r.value(m, "mounting.spacing")
    if spacing < cell:
        shown = f"{show(spacing_raw)} {r.unit}" if spacing_raw is not None else f"the default {number_text(spacing)} m"
        r.warn(
            "mounting.spacing",
            f"{shown} is finer than the map cell ({number_text(cell * UNITS[r.unit])} {r.unit})",
            "candidates closer than one cell share it: use a spacing of at least grid.cell",
        )
    setback, _ = r.value(m, "mounting.setback")
    tiers = _tiers(r, m.get("tiers", []), room_height, surfaces, walls)
    zones = r.items(m.get("exclude", []), "mounting.exclude", "a list of zones, each with name and x, y, z bounds")
    exclude = tuple(_zone(r, z, f"mounting.exclude[{i}]", room_raw, up) for i, z in enumerate(zones))
    return Mounting(surfaces=tuple(surfaces), height=height, spacing=spacing, exclude=exclude, setback=setback, tiers=tiers)


def _tiers(r: Checker, value, room_height: float, surfaces, walls) -> tuple:
    """mounting.tiers: [low, high] bands above the floor (in file units, kept in metres)
    inside [0, room height], not overlapping, and at most one ``ceiling``."""
    expected = "a list of [low, high] height bands above the floor and 'ceiling', e.g. [[1.8, 2.4], [2.4, 3.0], ceiling]"
    items = r.items(value, "mounting.tiers", expected)
    out: list = []
    for i, t in enumerate(items):
        path = f"mounting.tiers[{i}]"
        if isinstance(t, str):
            if t != "ceiling":
                raise r.error(path, f"{show(t)} is not a tier", "a [low, high] band or 'ceiling'")
            if "ceiling" in out:
                raise r.error(path, "'ceiling' is listed twice", "the ceiling once")
            if surfaces and "ceiling" not in surfaces:
                r.warn(path, "the ceiling is a tier but not in mounting.surfaces", "add ceiling to mounting.surfaces")
            out.append("ceiling")
            continue
        lo, hi = r.span(t, path)
        if lo < 0 or hi > room_height:
            raise r.error(path, f"{show(t)} is outside the walls", f"a band within [0.0, {number_text(room_height)}] {r.u} above the floor")
        band = (r.metres(lo), r.metres(hi))
        for j, other in enumerate(out):
            if not isinstance(other, str) and band[0] < other[1] - 1e-9 and other[0] < band[1] - 1e-9:
                raise r.error(path, f"{show(t)} overlaps mounting.tiers[{j}]", "bands that do not overlap")
        out.append(band)
    return tuple(out)


def _zone(r: Checker, value, path: str, room_raw, up: str) -> Zone:
    m = r.mapping(value, path, "mounting.exclude[]")
    name = r.string(m["name"], f"{path}.name", "a name for the zone")
    surface = _surface(r, m["surface"], f"{path}.surface", up) if m.get("surface") is not None else ""
    lo, hi = [], []
    for a in AXES:
        bounds = (
            [None, None]
            if m.get(a) is None
            else r.numbers(m[a], f"{path}.{a}", 2, f"[low, high] {r.u}, null for an open side", nullable=True)
        )
        b_lo = -math.inf if bounds[0] is None else bounds[0]
        b_hi = math.inf if bounds[1] is None else bounds[1]
        if b_lo > b_hi:
            raise r.error(f"{path}.{a}", f"{show(m[a])} is inverted", "[low, high] with low <= high")
        lo.append(b_lo)
        hi.append(b_hi)
    if not surface and all(m.get(a) is None for a in AXES):
        raise r.error(
            path,
            f"zone {show(name)} has no bounds and no surface, so it excludes every camera position",
            "at least one of x, y, z or surface",
        )
    # Does it touch the room (or its surface)?  A zone that does not excludes nothing.
    region = {a: list(room_raw[a]) for a in AXES}
    if surface:
        axis, level = _surface_plane(surface, up, room_raw)
        region[axis] = [level, level]
    if any(max(lo[k], region[a][0]) > min(hi[k], region[a][1]) for k, a in enumerate(AXES)):
        where = f"the {surface} surface" if surface else "the room"
        r.warn(path, f"zone {show(name)} does not touch {where}", "it excludes nothing: check its bounds and surface")
    return Zone(name=name, lo=[r.metres(x) for x in lo], hi=[r.metres(x) for x in hi], surface=surface)


def _surface_plane(surface: str, up: str, room_raw) -> tuple[str, float]:
    """The axis a room surface is normal to and its coordinate there (file units)."""
    axis, side = face_axis(surface, up)
    return AXES[axis], room_raw[AXES[axis]][0 if side == "min" else 1]


def _slip_hint(r: Checker, p: list[float], room_raw, tol: float) -> str:
    """For a point outside the room: that it is inside in the unit 1,000 times apart from
    the file's (a camera written in millimetres in a file in metres), or nothing.  Only a
    point far out, over 10 times the room's furthest corner from the origin (or, read the
    other way, 10 times closer), is taken for one: one just beyond a wall is a plain error."""
    other = r.slipped_unit()
    if other is None:
        return ""
    reach = max(abs(x) for a in AXES for x in room_raw[a])
    furthest = max(abs(x) for x in p)
    if not (furthest > 10.0 * reach if UNITS[other] > UNITS[r.unit] else furthest < reach / 10.0):
        return ""
    q = [x * UNITS[r.unit] / UNITS[other] for x in p]
    if all(room_raw[a][0] - tol <= q[k] <= room_raw[a][1] + tol for k, a in enumerate(AXES)):
        return f": did you write it in {other}? ({', '.join(f'{x:g}' for x in q)} {r.unit} is inside)"
    return ""


def inside_room(r: Checker, value, path: str, room_raw, what: str, room_of: str = "", tol: float = 0.0) -> list[float]:
    p = r.point(value, path)
    if room_raw is not None:
        for k, a in enumerate(AXES):
            lo, hi = room_raw[a]
            if not lo - tol <= p[k] <= hi + tol:
                # A lab file names what is outside; a layout file names the lab's room.
                verb = f"is outside the room{room_of}" if room_of else f"puts {what} outside the room"
                raise r.error(
                    path, f"{show(value)} {verb} ({a}: {show([lo, hi])})", "a point inside the room" + _slip_hint(r, p, room_raw, tol)
                )
    return [r.metres(x) for x in p]


def parse_cameras(
    r: Checker, value, room_raw, up: str | None, setback: float | None, *, room_of: str = "", tol: float = 0.0
) -> tuple[Camera, ...]:
    """The ``cameras:`` list of a lab or layout file.

    ``room_raw``: the room's [low, high] per axis in file units (None: positions are not
    checked against a room); ``up``: the lab's up axis (None: any surface name of any
    lab); ``setback`` [m]: warn about a camera far from its surface (None: do not).
    """
    items = r.items(value, "cameras", schema.field("cameras", "layout").missing)
    if len(items) > schema.MAX_CAMERAS:
        raise r.error("cameras", f"{len(items):,} cameras", f"at most {schema.MAX_CAMERAS} (schema.MAX_CAMERAS)")
    cameras: list[Camera] = []
    first: dict[str, int] = {}
    for i, item in enumerate(items):
        path = f"cameras[{i}]"
        m = r.mapping(item, path, "cameras[]")
        name = r.string(m["name"], f"{path}.name", "a name for the camera")
        r.unique_name(first, "cameras", i, name)
        raw = r.point(m["position"], f"{path}.position")
        position = inside_room(r, m["position"], f"{path}.position", room_raw, show(name), room_of, tol)
        surface = schema.default("cameras[].surface")
        if m.get("surface") is not None:
            surface = _surface(r, m["surface"], f"{path}.surface", up)
        if surface and setback is not None and room_raw is not None:
            axis, level = _surface_plane(surface, up, room_raw)
            distance = abs(raw[AXES.index(axis)] - level)
            if r.metres(distance) > setback + MOUNT_TOLERANCE:
                r.warn(
                    f"{path}.surface",
                    f"{show(name)} is {number_text(distance)} {r.unit} from the {surface} surface it is mounted on",
                    "check its position and surface",
                )
        keep, _ = r.value(m, "cameras[].keep", f"{path}.keep")
        model = _camera_model(r, m, path, position, up)
        cameras.append(Camera(name=name, position=position, surface=surface, kept=keep, **model))
    return tuple(cameras)


def _camera_model(r: Checker, m: dict, path: str, position: list[float], up: str | None) -> dict:
    """The camera-model keys of one camera entry (``aim``, ``roll``, ``fov`` or
    ``focal_px`` with ``sensor_px``, ``max_range``, ``residual_mm``) as
    :class:`~camplace.model.Camera` keyword arguments.

    ``{pan, tilt}`` with ``roll`` becomes a ``rotation`` (read with ``up``, or
    :data:`DEFAULT_UP` for a layout read without its lab); a point aim is kept as
    ``aim`` with ``roll_deg``.
    """
    out: dict = {}
    roll = 0.0
    if m.get("roll") is not None:
        roll = r.turn(m["roll"], f"{path}.roll", "an angle [degrees] about the optical axis")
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
            raise r.error(where, f"{show(aim)} is the camera's own position", "a point the camera looks at, away from it")
        out["aim"] = point
        out["roll_deg"] = roll
    else:
        out["roll_deg"] = roll
    out.update(_lens(r, m, path))
    if m.get("residual_mm") is not None:
        expected = "a residual [mm] >= 0"
        res = r.number(m["residual_mm"], f"{path}.residual_mm", expected)
        if res < 0:
            raise r.error(f"{path}.residual_mm", f"{show(m['residual_mm'])} is negative", expected)
        out["residual_mm"] = res
    if m.get("ray_error_deg") is not None:
        expected = "an angle [degrees] >= 0"
        err = r.number(m["ray_error_deg"], f"{path}.ray_error_deg", expected)
        if not 0 <= err < 90:
            raise r.error(f"{path}.ray_error_deg", f"{show(m['ray_error_deg'])} is outside [0, 90)", expected + " and below 90")
        out["ray_error_deg"] = err
    return out


def _pan_tilt(r: Checker, aim: dict, path: str) -> tuple[float, float]:
    expected = "{pan: DEG, tilt: DEG} (pan about the up axis from the first horizontal axis, tilt above the horizontal)"
    for key in aim:
        if key not in ("pan", "tilt"):
            raise r.error(f"{path}.{key}" if isinstance(key, str) else path, f"unknown key {show(key)}", expected)
    for key in ("pan", "tilt"):
        if key not in aim:
            raise r.error(f"{path}.{key}", "missing", expected)
    pan = r.turn(aim["pan"], f"{path}.pan", "an angle [degrees]")
    tilt = r.number(aim["tilt"], f"{path}.tilt", "an angle in [-90, 90] [degrees], negative looking down")
    if not -90 <= tilt <= 90:
        raise r.error(f"{path}.tilt", f"{show(aim['tilt'])} is outside [-90, 90]", "an angle in [-90, 90] [degrees], negative looking down")
    return pan, tilt


def _lens(r: Checker, m: dict, path: str, none: bool = False) -> dict:
    """``fov`` (or ``focal_px`` with ``sensor_px``) and ``max_range`` of a camera entry or
    of the ``camera:`` section, as ``fov_deg`` and ``max_range`` [m] (None when not given).

    ``none``: ``fov: none`` is allowed (the ``camera:`` section: the all-seeing camera)
    and gives ``fov_deg`` :data:`~camplace.config.schema.NO_LENS`, as ``fov: null`` does.
    """
    fov = None
    given = [k for k in ("fov", "focal_px", "sensor_px") if m.get(k) is not None]
    if "fov" in given and len(given) > 1:
        raise r.error(f"{path}.{given[1]}", "given with fov", "the field of view as fov: [h, v] or as focal_px with sensor_px, not both")
    if none and "fov" in m and (m["fov"] is None or m["fov"] == schema.NO_LENS):
        if given and given[0] != "fov":  # fov: null beside a lens in pixels
            raise r.error(
                f"{path}.{given[0]}",
                f"given with fov: {schema.NO_LENS}",
                "the lens as fov: [h, v], or as focal_px with sensor_px, or fov: none (every direction), not both",
            )
        fov = schema.NO_LENS
    elif m.get("fov") is not None:
        expected = "[h, v]: the full horizontal and vertical field of view, each in (0, 180) [degrees]"
        if none:
            expected += f", or {schema.NO_LENS} (every direction)"
        elif m["fov"] == schema.NO_LENS:
            raise r.error(
                f"{path}.fov",
                f"{schema.NO_LENS} is not one camera's lens",
                f"{expected}, or no fov for the lab's camera.fov (cameras that see in every direction: the lab's camera: {{fov: {schema.NO_LENS}}})",
            )
        fov = r.pair(m["fov"], f"{path}.fov", expected)
        for i, a in enumerate(fov):
            if not 0 < a < 180:
                raise r.error(f"{path}.fov[{i}]", f"{show(m['fov'][i])} is outside (0, 180)", expected)
    elif given:
        missing = ({"focal_px", "sensor_px"} - set(given)).pop() if len(given) == 1 else None
        if missing:
            raise r.error(
                f"{path}.{missing}",
                f"missing (needed with {given[0]})",
                "focal_px: [fx, fy] and sensor_px: [w, h], both in pixels (or fov: [h, v] [degrees])",
            )
        pixels = {}
        for key, what in (("focal_px", "[fx, fy]: the focal lengths"), ("sensor_px", "[w, h]: the sensor's width and height")):
            expected = f"{what} in pixels, each > 0"
            pixels[key] = r.pair(m[key], f"{path}.{key}", expected)
            for i, x in enumerate(pixels[key]):
                if not x > 0:
                    raise r.error(f"{path}.{key}[{i}]", f"{show(m[key][i])} is not positive", expected)
        fov = list(fov_from_lens(pixels["focal_px"], pixels["sensor_px"]))
    max_range = None
    if m.get("max_range") is not None:
        max_range = r.metres(r.length(m["max_range"], f"{path}.max_range", "positive"))
    return {"fov_deg": fov if fov is None or fov == schema.NO_LENS else tuple(fov), "max_range": max_range}


def _camera_section(r: Checker, value) -> CameraModel:
    """The ``camera:`` section: its lens, else the default lens (a camera has one);
    ``fov: none`` (or ``null``) the all-seeing camera."""
    m = r.mapping(value, "camera", "camera")
    lens = _lens(r, m, "camera", none=True)
    fov = lens["fov_deg"]
    if fov is None:  # left out: the default lens
        fov = schema.default("camera.fov")
    elif fov == schema.NO_LENS:
        fov = None
    pixels = {}
    for key in ("ray_error_px", "resolution_px"):
        pixels[key] = schema.default(f"camera.{key}")
        if m.get(key) is not None:
            expected = "a number of pixels > 0"
            x = r.number(m[key], f"camera.{key}", expected)
            if not x > 0:
                raise r.error(f"camera.{key}", f"{show(m[key])} is not positive", expected)
            pixels[key] = x
    return CameraModel(fov_deg=fov, max_range=lens["max_range"], **pixels)


def _separation(r: Checker, value) -> tuple[float, str, str, int, float]:
    m = r.mapping(value, "separation", "separation")
    min_deg, _ = r.value(m, "separation.min_deg")
    min_sight, _ = r.value(m, "separation.min_sight_deg")
    return (
        min_deg,
        r.value(m, "separation.measure")[0],
        r.value(m, "separation.objective")[0],
        r.value(m, "separation.min_cameras")[0],
        min_sight,
    )


def _trials(r: Checker, value) -> tuple[tuple[tuple[str, float], ...], bool]:
    m = r.mapping(value, "trials", "trials")
    weights = []
    for glob, v in r.glob_map(m.get("weights", {}), "trials.weights", "weight (a number >= 0)"):
        path = f"trials.weights['{glob}']"
        w = r.number(v, path, "a weight (a number >= 0)")
        if w < 0:
            raise r.error(path, f"{show(v)} is negative", "a weight (a number >= 0)")
        weights.append((glob, w))
    return tuple(weights), r.value(m, "trials.normalise")[0]


def _scheduler_timeout(r: Checker, top: dict) -> float:
    f = schema.field("scheduler_timeout")
    if f.name not in top:
        return f.default
    expected = f"a number of seconds {range_words(f.check)}"
    x = r.number(top[f.name], f.key, expected)
    if not within(f.check, x):
        raise r.error(f.key, f"{show(top[f.name])} is outside {f.check}", expected)
    return x


def _body(r: Checker, value) -> Body:
    m = r.mapping(value, "body", "body")
    template = schema.default("body.template")
    if "template" in m:
        names = tuple(template_names())
        expected = f"auto, none or one of: {', '.join(names)}"
        raw = m["template"]
        if not isinstance(raw, str):
            raise r.wrong_type(raw, "body.template", expected)
        if not raw.strip():
            raise r.error("body.template", f"{show(raw)} is empty", expected)
        if raw not in ("auto", "none", *names):
            close = difflib.get_close_matches(raw, ("auto", "none", *names), n=1, cutoff=0.6)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise r.error("body.template", f"{show(raw)} is not a template{hint}", expected)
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
        r.unique_name(first, "body.segments", i, name)
        ends = [r.labels(s[key], f"{path}.{key}") for key in ("from", "to")]
        radius_raw = s["radius"]
        radius = r.metres(r.length(radius_raw, f"{path}.radius", "positive"))
        if radius > MAX_SEGMENT_RADIUS:
            r.warn(
                f"{path}.radius",
                f"{show(radius_raw)} {r.unit} is larger than any body segment",
                f"give the radius (not the diameter) in {r.unit}, or set units: mm if the file is in millimetres",
            )
        segments.append(SegmentSpec(name=name, start=ends[0], end=ends[1], radius=radius))
    facing, _ = r.value(m, "body.facing_deg")
    hosts = []
    for label, seg in r.glob_map(m.get("hosts", {}), "body.hosts", "a segment name or none"):
        hosts.append((label, r.string(seg, f"body.hosts['{label}']", "a segment name or none")))
    return Body(template=template, segments=tuple(segments), facing_deg=facing, hosts=tuple(hosts))


def _obstacles(r: Checker, value, room_raw, up: str) -> tuple[Obstacle, ...]:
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
        r.unique_name(first, "obstacles", i, name)
        given = [kind for kind in ("box", "cylinder") if m.get(kind) is not None]
        if len(given) != 1:
            what = "has both box and cylinder" if len(given) == 2 else "has neither box nor cylinder"
            raise r.error(path, f"obstacle {show(name)} {what}", f"exactly one of box: {{x, y, z}} or cylinder: {{centre, radius, {up}}}")
        kind = given[0]
        where = f"{path}.{kind}"
        if kind == "box":
            raw = _boxes(r, m["box"], where, "obstacles[].box")
            radius = 0.0
        else:
            c = r.mapping(m["cylinder"], where, "obstacles[].cylinder")
            for a in flat:
                if a in c:
                    raise r.error(
                        f"{where}.{a}",
                        f"{a} is not the up axis (up: {up}); the cylinder is vertical",
                        f"its extent along the up axis as {up}: [low, high] {r.u}, and centre: [{', '.join(flat)}]",
                    )
            if up not in c:
                raise r.error(f"{where}.{up}", "missing", f"the cylinder's extent along the up axis, {up}: [low, high] {r.u}")
            centre = r.numbers(c["centre"], f"{where}.centre", 2, f"[{', '.join(flat)}] {r.u}, the two horizontal coordinates of its axis")
            rad = r.length(c["radius"], f"{where}.radius", "positive")
            raw = {up: r.span(c[up], f"{where}.{up}")}
            for a, x in zip(flat, centre):
                raw[a] = (x - rad, x + rad)
                if not math.isfinite(raw[a][1] - raw[a][0]):
                    raise r.error(f"{where}.radius", f"{show(c['radius'])} is too large", f"a radius {r.u} of an obstacle in a room")
            radius = r.metres(rad)
        outside = [a for a in AXES if raw[a][1] <= room_raw[a][0] or raw[a][0] >= room_raw[a][1]]
        if outside:
            a = outside[0]
            raise r.error(
                where,
                f"obstacle {show(name)} is outside the room ({a}: {_span_text(raw[a])}, the room's {a}: {_span_text(room_raw[a])})",
                "an obstacle inside the room",
            )
        partly = [a for a in AXES if raw[a][0] < room_raw[a][0] or raw[a][1] > room_raw[a][1]]
        if partly:
            a = partly[0]
            r.warn(
                where,
                f"obstacle {show(name)} reaches outside the room ({a}: {_span_text(raw[a])}, the room's {a}: {_span_text(room_raw[a])})",
                "only its part inside the room hides markers: check its extent",
            )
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
    return f"[{number_text(float(span[0]))}, {number_text(float(span[1]))}]"


def obstacles_around(point, obstacles) -> list[Obstacle]:
    """The obstacles whose interior holds ``point`` [m]."""
    p = np.asarray(point, dtype=float)
    return [ob for ob in obstacles if bool(ob.contains(p))]


def _check_cells(r: Checker, lab: Lab, cell_raw, n: float) -> None:
    """Warnings about size: a room side of more than any lab, a grid that may not fit.
    (A grid above ``grid.max_cells`` was refused already.)"""
    for k, a in enumerate(AXES):
        side = float(lab.room.size[k])
        if side > MAX_ROOM_SIDE:
            r.warn(
                f"room.{a}",
                f"spans {number_text(side)} m, more than any laboratory",
                "check the values, or set units: mm (or cm) if the file is not in metres",
            )
    if n > schema.WARN_CELLS:
        r.warn(
            "grid.cell",
            cells_message(n, _cell_text(r, cell_raw), lab.map_volume and lab.volume is not None),
            f"more than about {schema.WARN_CELLS:,} may not fit in memory: use a larger cell",
        )
