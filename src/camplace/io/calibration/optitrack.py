"""OptiTrack Motive 3.2+ ``.mcal``: XML (UTF-16LE in the files seen), metres, Y up.

``<calibrationProfile>`` -> ``<Calibration>`` -> ``<Cameras>`` -> ``<Camera Serial>`` with
``<Properties CameraID Enabled>``, ``<Attributes ImagerPixelWidth ImagerPixelHeight>``,
``<Intrinsic LensCenterX LensCenterY HorizontalFocalLength VerticalFocalLength>`` [px]
and ``<Extrinsic X Y Z OrientMatrix0 ... OrientMatrix8>`` (the matrix read row by row;
whether it is camera to world or its transpose is settled on the data by the loader).
OptiTrack cameras look along their -z axis.  Motive 3.1's binary ``.cal`` is not readable.
"""

from __future__ import annotations

import re

import numpy as np

from camplace.io.calibration.common import (
    MARKER,
    VIDEO,
    RawCamera,
    VendorData,
    Where,
    check_rotation,
    flag,
    local,
    name_text,
    number,
    positive,
)

VENDOR = "optitrack"
WHAT = "an OptiTrack .mcal calibration"

#: A camera whose video type or model says this records reference video, not markers.
_VIDEO_VALUE = re.compile(r"color|mjpeg|grayscale|video", re.IGNORECASE)
_VIDEO_KEY = re.compile(r"type|mode|model", re.IGNORECASE)


def detect(root) -> bool:
    """True for a Motive ``.mcal``: the root element is ``<calibrationProfile>``."""
    return local(root.tag) == "calibrationProfile"


def read(root, source: str) -> VendorData:
    """The cameras of a ``<calibrationProfile>`` root element, in file units and axes."""
    notes = []
    build = next((e for e in root.iter() if local(e.tag) == "MotiveBuildInfo"), None)
    if build is not None and build.get("AppVersion"):
        notes.append(f"written by Motive {build.get('AppVersion')}")
    elems = [e for c in root.iter() if local(c.tag) == "Cameras" for e in c if local(e.tag) == "Camera"]
    cameras = [_camera(e, i, Where(source, element="Camera")) for i, e in enumerate(elems)]
    # OptiTrack documents cameras looking along -z; Extrinsic is the camera's pose.
    return VendorData(
        VENDOR,
        WHAT,
        cameras,
        units="m",
        up="y",
        preferred=("camera-to-world-z", "world-to-camera-z", "camera-to-world+z", "world-to-camera+z"),
        notes=notes,
    )


def _camera(elem, index: int, where: Where) -> RawCamera:
    children = {local(c.tag): c for c in elem}
    props = children.get("Properties")
    ident = name_text((elem.get("Serial") or "").strip(), "Serial", where.of(f"#{index + 1}")) or f"#{index + 1}"
    number_id = name_text((props.get("CameraID") or "").strip(), "CameraID", where.of(ident)) if props is not None else ""
    name = f"cam{number_id}" if number_id else f"cam{index + 1}"
    where = where.of(name)
    active = flag(props, "Enabled", default=True) if props is not None else True
    kind = (
        VIDEO
        if any(
            _VIDEO_KEY.search(key) and _VIDEO_VALUE.search(value)
            for e in (elem, props, children.get("Attributes"))
            if e is not None
            for key, value in e.attrib.items()
        )
        else MARKER
    )
    for needed in ("Attributes", "Intrinsic", "Extrinsic"):
        if needed not in children:
            raise where.error(f"has no <{needed}> element", f"an <{needed} .../> inside each <Camera>")
    a, k, x = children["Attributes"], children["Intrinsic"], children["Extrinsic"]
    aw, kw, xw = where.at("Attributes"), where.at("Intrinsic"), where.at("Extrinsic")
    width = positive(number(a, "ImagerPixelWidth", aw), "ImagerPixelWidth", aw, "a sensor width above zero [px]")
    height = positive(number(a, "ImagerPixelHeight", aw), "ImagerPixelHeight", aw, "a sensor height above zero [px]")
    fx = positive(number(k, "HorizontalFocalLength", kw), "HorizontalFocalLength", kw, "a focal length above zero [px]")
    fy = positive(number(k, "VerticalFocalLength", kw), "VerticalFocalLength", kw, "a focal length above zero [px]")
    principal = (number(k, "LensCenterX", kw), number(k, "LensCenterY", kw))
    position = np.array([number(x, axis, xw, what="coordinate [m]") for axis in "XYZ"])
    matrix = np.array([number(x, f"OrientMatrix{i}", xw) for i in range(9)]).reshape(3, 3)
    check_rotation(matrix, "OrientMatrix0 ... OrientMatrix8", xw)
    return RawCamera(
        name,
        ident,
        position=position,
        rotation=matrix,
        focal_px=(fx, fy),
        sensor_px=(width, height),
        principal_point=principal,
        kind=kind,
        active=active,
    )
