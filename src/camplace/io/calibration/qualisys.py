"""Qualisys QTM calibration export (``.qca.txt``, or the same element inside a larger XML).

``<calibration>`` -> ``<cameras>`` -> ``<camera active calibrated serial model
avg-residual>`` with ``<transform x y z r11 ... r33>`` (millimetres, Z up) and ``<intrinsic
focalLengthU focalLengthV centerPointU centerPointV sensorMinU sensorMaxU sensorMinV
sensorMaxV>``.  The intrinsic values are in QTM's sub-pixel units of 1/64 pixel.  ``x y z``
is read as the camera's centre; the direction of the matrix (camera to lab or lab to
camera) and the way the camera looks are settled on the data by the loader.
"""

from __future__ import annotations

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

VENDOR = "qualisys"
WHAT = "a Qualisys calibration"

#: QTM writes sensor coordinates in sub-pixel units: this many per pixel.
SUBPIXELS = 64.0


def find(root):
    """The ``<calibration>`` element (the root, or one inside a larger XML), or None."""
    if local(root.tag) == "calibration":
        return root
    for elem in root.iter():
        if local(elem.tag) == "calibration" and any(local(c.tag) == "cameras" for c in elem):
            return elem
    return None


def read(root, source: str) -> VendorData:
    """The cameras of a ``<calibration>`` element, in file units and axes."""
    calibration = find(root)
    notes, warnings = [], []
    if not flag(calibration, "calibrated", default=True):
        warnings.append(
            f'{source}: the calibration says calibrated="{calibration.get("calibrated")}" '
            f"(QTM did not finish it); its cameras are read anyway"
        )
    cameras = [
        _camera(elem, i, Where(source, element="camera"))
        for i, elem in enumerate(e for c in calibration if local(c.tag) == "cameras" for e in c if local(e.tag) == "camera")
    ]
    # Pose2Sim reads <transform> as the camera's pose in the lab, then turns the camera 180°
    # about its x axis to reach OpenCV's +z: camera to world, looking along -z.
    return VendorData(
        VENDOR,
        WHAT,
        cameras,
        units="mm",
        up="z",
        preferred=("camera-to-world-z", "camera-to-world+z", "world-to-camera-z", "world-to-camera+z"),
        notes=notes,
        warnings=warnings,
    )


def _camera(elem, index: int, where: Where) -> RawCamera:
    name = f"cam{index + 1}"
    ident = name_text((elem.get("serial") or "").strip(), "serial", where.of(name)) or f"#{index + 1}"
    where = where.of(name)
    kind = VIDEO if "video" in (elem.get("model") or "").lower() else MARKER
    active = flag(elem, "active", default=True)
    if not flag(elem, "calibrated", default=True):
        return RawCamera(name, ident, kind=kind, active=active, usable=False, why='is not calibrated (calibrated="false")')
    children = {local(c.tag): c for c in elem}
    for needed in ("transform", "intrinsic"):
        if needed not in children:
            raise where.error(f"has no <{needed}> element", f"a <{needed} .../> inside each <camera>")
    t, k = children["transform"], children["intrinsic"]
    tw, kw = where.at("transform"), where.at("intrinsic")
    position = np.array([number(t, a, tw, what="coordinate [mm]") for a in "xyz"])
    matrix = np.array([[number(t, f"r{i}{j}", tw) for j in (1, 2, 3)] for i in (1, 2, 3)])
    check_rotation(matrix, "r11 ... r33", tw)

    def px(attr: str) -> float:
        return number(k, attr, kw, what="value [1/64 px]") / SUBPIXELS

    fx = positive(px("focalLengthU"), "focalLengthU", kw, "a focal length above zero")
    fy = positive(px("focalLengthV"), "focalLengthV", kw, "a focal length above zero")
    u_min, u_max, v_min, v_max = (px(a) for a in ("sensorMinU", "sensorMaxU", "sensorMinV", "sensorMaxV"))
    # the limits are the first and last sub-pixel: 0 ... 82943 on a 1296-pixel sensor
    width, height = u_max - u_min + 1 / SUBPIXELS, v_max - v_min + 1 / SUBPIXELS
    positive(width, "sensorMaxU - sensorMinU", kw, "sensorMaxU above sensorMinU")
    positive(height, "sensorMaxV - sensorMinV", kw, "sensorMaxV above sensorMinV")
    principal = (px("centerPointU") - u_min, px("centerPointV") - v_min)
    return RawCamera(
        name,
        ident,
        position=position,
        rotation=matrix,
        focal_px=(fx, fy),
        sensor_px=(width, height),
        principal_point=principal,
        residual_mm=number(elem, "avg-residual", where.at("camera"), required=False),
        kind=kind,
        active=active,
    )
