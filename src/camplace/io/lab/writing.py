"""Lab YAML files written: :func:`dump_lab`, and the camera-model keys a lab or layout
file's camera entry holds (:func:`camera_model_entries`).

The text is written by walking :data:`camplace.config.schema.LAB_FIELDS` (each key with
its comment, lengths in metres); :func:`camplace.io.lab.load_lab` reads it back to an
equal lab.
"""

from __future__ import annotations

import math

from camplace.config import schema
from camplace.config.validate import float_text
from camplace.model import AXES, Camera, Lab, rotation_angles

__all__ = ["dump_lab", "camera_model_entries", "camera_model_yaml"]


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
        if f.key == "camera.fov":  # written always: left out, it would read as the default lens
            fov = lab.camera.fov_deg
            if fov is None:
                out.append(f"{indent}{f.name}: {schema.NO_LENS}  # {_NONE_COMMENT[f.key]}")
            else:
                default = " (the default lens)" if tuple(fov) == tuple(f.default) else ""
                out.append(
                    f"{indent}{f.name}: {_list(float_text(c) for c in fov)}  # [h, v] [degrees]{default}; {schema.NO_LENS} = every direction"
                )
            continue
        out += _dump_field(f, _attr(lab, f.key), indent, lab.up)
    return "\n".join(out) + "\n"


# The comment after an optional setting written as null.
_NONE_COMMENT = {
    "volume": "no capture volume",
    "frames": "every frame",
    "mounting.height": "the whole surface",
    "target": "the capture-volume centre",
    "camera.fov": "every direction: the paper's all-seeing camera",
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
        return [f"{head} {float_text(value)}{comment}"]
    if kind == "whole":
        return [f"{head} {int(value)}{comment}"]
    if kind == "span":
        if f.key == "mounting.height":
            comment = "  # above the floor [m]"
        return [f"{head} {_list(float_text(x) for x in value)}{comment}"]
    if kind == "point":
        return [f"{head} {_list(float_text(c) for c in value)}  # [m]"]
    if kind == "angles":
        return [f"{head} {_list(float_text(c) for c in value)}  # [h, v] [degrees]"]
    if kind == "frames":
        return [f"{head} {_q(_frames_text(value))}  # START:STOP:STEP, Python slice"]
    if kind == "globs":
        return [f"{head} {_list(_q(g) for g in value)}{comment}"]
    if kind == "marker-segments":
        if not value:
            return [f"{indent}{f.name}: {{}}  # {f.comment}"]
        return [f"{indent}{f.name}:  # {f.comment}"] + [f"{indent}  {_q(m)}: {_q(s)}" for m, s in value]
    if kind in ("glob-lengths", "glob-weights"):
        return _dump_glob_map(f"{indent}{f.name}", value, f.comment)
    if kind == "surfaces":
        return [f"{head} {_list(value)}" + ("  # [] = every wall" if not value else "")]
    if kind == "list" and f.key == "mounting.tiers":
        shown = ", ".join(t if isinstance(t, str) else _list(float_text(x) for x in t) for t in value)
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
    return [f"{head}:  # {comment}"] + [f"    {_q(g)}: {float_text(v)}" for g, v in pairs]


def _frames_text(frames) -> str:
    """A frame selection as ``START:STOP:STEP`` (empty parts for None)."""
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
            ends = ["null" if lo == -math.inf else float_text(lo), "null" if hi == math.inf else float_text(hi)]
            out.append(f"{indent}    {a}: {_list(ends)}")
    return out


def _dump_cameras(cameras, up: str = "z") -> list[str]:
    if not cameras:
        return ["cameras: []  # the cameras the lab has now"]
    out = ["cameras:  # the cameras the lab has now; keep: true ones stay where they are"]
    for c in cameras:
        out.append(f"  - name: {_q(c.name)}")
        out.append(f"    position: {_list(float_text(x) for x in c.position)}")
        if c.surface:
            out.append(f"    surface: {c.surface}")
        out.append(f"    keep: {_b(c.kept)}")
        out += [f"    {key}: {text}" for key, text in camera_model_yaml(c, up)]
    return out


def camera_model_entries(camera: Camera, up: str = "z") -> dict:
    """A camera's model as the keys of its file entry, full precision (so that reading
    them back gives the same model; angles from a rotation to 1e-10 degrees): ``aim`` (a point, or ``{pan, tilt}`` [degrees] when
    the camera has a ``rotation``, then with its ``roll``), ``roll`` [degrees], ``fov``
    [degrees], ``max_range`` [m], ``residual_mm``, ``ray_error_deg``; keys left out where not given.

    A camera with both a rotation and an aim point is written by its rotation (which
    overrides the aim).
    """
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
    if math.isfinite(camera.ray_error_deg):
        out["ray_error_deg"] = float(camera.ray_error_deg)
    return out


def camera_model_yaml(camera: Camera, up: str = "z") -> list[tuple[str, str]]:
    """(key, YAML text) of :func:`camera_model_entries`, as :func:`dump_lab` writes them."""
    rows = []
    for key, value in camera_model_entries(camera, up).items():
        if isinstance(value, dict):
            text = "{" + ", ".join(f"{k}: {float_text(v)}" for k, v in value.items()) + "}  # [degrees]"
        elif isinstance(value, list):
            text = _list(float_text(x) for x in value) + ("  # [h, v] [degrees]" if key == "fov" else "  # [m]")
        else:
            text = (
                float_text(value)
                + {"roll": "  # [degrees]", "max_range": "  # [m]", "residual_mm": "  # [mm]", "ray_error_deg": "  # [degrees]"}[key]
            )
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
        out.append(f"{indent}    radius: {float_text(seg.radius)}  # [m]")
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
            c = math.nextafter(c, math.inf)
        c = start
        for _ in range(4):
            if c - radius == lo and c + radius == hi:
                return c
            c = math.nextafter(c, -math.inf)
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
                out.append(f"      {a}: {_list(float_text(x) for x in (ob.lo[k], ob.hi[k]))}")
            continue
        up = AXES[ob.axis]
        flat = [j for j in range(3) if j != ob.axis]
        centre = [_cylinder_centre(float(ob.lo[j]), float(ob.hi[j]), ob.radius) for j in flat]
        out.append(f"    cylinder:  # vertical: centre = [{', '.join(AXES[j] for j in flat)}]")
        out.append(f"      centre: {_list(float_text(c) for c in centre)}")
        out.append(f"      radius: {float_text(ob.radius)}")
        out.append(f"      {up}: {_list(float_text(x) for x in (ob.lo[ob.axis], ob.hi[ob.axis]))}")
    return out
