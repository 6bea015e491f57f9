"""Vicon ``.xcp`` (Nexus, Tracker, Shogun): ``<Cameras>`` of ``<Camera>`` with a ``<KeyFrame>``.

Fields used (see ``docs/calibration.md``): ``<Camera DEVICEID TYPE DISPLAY_TYPE SENSOR_SIZE
PIXEL_ASPECT_RATIO USERID NAME>`` and its ``<KeyFrames><KeyFrame POSITION ORIENTATION
FOCAL_LENGTH PRINCIPAL_POINT WORLD_ERROR IMAGE_ERROR>``.  Positions are in millimetres,
the lab is Z up, ``ORIENTATION`` is a quaternion ``x y z w`` whose direction (world to
camera or camera to world) the loader settles on the data.
"""

from __future__ import annotations

import numpy as np

from camplace.io.calibration.common import (
    MARKER,
    VIDEO,
    RawCamera,
    VendorData,
    Where,
    local,
    name_text,
    number,
    numbers,
    positive,
    quaternion_matrix,
)

VENDOR = "vicon"
WHAT = "a Vicon .xcp calibration"


def detect(root) -> bool:
    """True for a Vicon ``.xcp``: the root element is ``<Cameras>``."""
    return local(root.tag) == "Cameras"


def read(root, source: str) -> VendorData:
    """The cameras of an ``.xcp`` root element, in file units and axes."""
    cameras, notes = [], []
    for i, elem in enumerate(e for e in root if local(e.tag) == "Camera"):
        cameras.append(_camera(elem, i, Where(source, element="Camera"), notes))
    # Public readers take translation = -R POSITION (world to camera, looking along +z): the
    # preferred reading when the data cannot decide.
    return VendorData(
        VENDOR,
        WHAT,
        cameras,
        units="mm",
        up="z",
        preferred=("world-to-camera+z", "camera-to-world+z", "world-to-camera-z", "camera-to-world-z"),
        notes=notes,
    )


def _camera(elem, index: int, where: Where, notes: list[str]) -> RawCamera:
    ident = name_text((elem.get("DEVICEID") or "").strip(), "DEVICEID", where.of(f"#{index + 1}"))
    if not ident:
        raise where.of(f"#{index + 1}").error("has no DEVICEID attribute", 'DEVICEID="<the camera\'s id>"')
    user = name_text((elem.get("USERID") or "").strip(), "USERID", where.of(ident))
    name = name_text((elem.get("NAME") or "").strip(), "NAME", where.of(ident)) or (f"cam{user}" if user else f"cam{ident}")
    where = where.of(name)
    kind = VIDEO if "VIDEO" in (elem.get("TYPE") or "").upper() else MARKER
    frames = [k for f in elem if local(f.tag) == "KeyFrames" for k in f if local(k.tag) == "KeyFrame"]
    if not frames:
        return RawCamera(name, ident, kind=kind, usable=False, why="has no KeyFrame (deactivated during calibration)")
    if len(frames) > 1:
        notes.append(f"camera {name}: {len(frames)} KeyFrames; the last one is used")
    key = frames[-1]
    kw = where.at("KeyFrame")
    sensor = numbers(elem, "SENSOR_SIZE", 2, where.at("Camera"), what="pixel counts")
    for attr, value in zip(("SENSOR_SIZE width", "SENSOR_SIZE height"), sensor):
        positive(value, attr, where.at("Camera"), "a sensor of more than zero pixels")
    aspect = number(elem, "PIXEL_ASPECT_RATIO", where.at("Camera"), required=False)
    aspect = 1.0 if aspect != aspect else positive(aspect, "PIXEL_ASPECT_RATIO", where.at("Camera"), "a ratio above zero")
    focal = positive(number(key, "FOCAL_LENGTH", kw, what="focal length [px]"), "FOCAL_LENGTH", kw, "a focal length above zero [px]")
    principal = numbers(key, "PRINCIPAL_POINT", 2, kw, required=False, what="pixel coordinates")
    if principal is None:
        principal = (sensor[0] / 2.0, sensor[1] / 2.0)
    orientation = numbers(key, "ORIENTATION", 4, kw, what="quaternion components x y z w")
    return RawCamera(
        name,
        ident,
        position=np.array(numbers(key, "POSITION", 3, kw, what="coordinates [mm]")),
        rotation=quaternion_matrix(orientation, "ORIENTATION", kw),
        # the doc's vertical field of view: 2 atan(height aspect / (2 f)), so f_v = f / aspect
        focal_px=(focal, focal / aspect),
        sensor_px=sensor,
        principal_point=principal,
        residual_mm=number(key, "WORLD_ERROR", kw, required=False),
        residual_px=number(key, "IMAGE_ERROR", kw, required=False),
        kind=kind,
    )
