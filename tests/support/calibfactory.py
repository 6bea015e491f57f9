"""Small calibration files of each vendor's kind, written from known cameras.

The cameras are given in a Z-up lab in metres with OpenCV frames (columns: image right,
image down, optical axis, in lab coordinates).  Each writer encodes them the way its
vendor could: in the file's units and axes, with the rotation written under any of the
four readings the loader considers (``convention``), so that a test can check that the
loader finds the reading back and returns the cameras it started from.  The formulas here
(look-at frames, matrix -> quaternion, Z up -> Motive's Y up) are written out again on
purpose rather than taken from camplace.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from xml.sax.saxutils import quoteattr

import numpy as np

#: Convention key -> (matrix written maps camera to world?, camera looks along +z (1) or -z (-1)).
READINGS = {
    "camera-to-world+z": (True, 1),
    "camera-to-world-z": (True, -1),
    "world-to-camera+z": (False, 1),
    "world-to-camera-z": (False, -1),
}


@dataclass
class Known:
    """A camera whose truth the tests know (lab: Z up, metres)."""

    name: str
    id: str
    position: np.ndarray
    rotation: np.ndarray  # OpenCV camera -> lab
    sensor: tuple[float, float] = (2048.0, 1088.0)
    focal: tuple[float, float] = (1500.0, 1500.0)
    principal: tuple[float, float] = (1024.0, 544.0)
    residual_mm: float = 0.25
    residual_px: float = 0.12
    kind: str = "marker"
    active: bool = True
    number: int = 1

    @property
    def axis(self) -> np.ndarray:
        return self.rotation[:, 2]

    @property
    def fov(self) -> tuple[float, float]:
        return tuple(math.degrees(2 * math.atan(s / (2 * f))) for s, f in zip(self.sensor, self.focal))


def look_at(position, target, roll_deg: float = 0.0) -> np.ndarray:
    """OpenCV frame of a camera at ``position`` looking at ``target`` (Z-up lab), rolled."""
    z = np.asarray(target, float) - np.asarray(position, float)
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    r = math.radians(roll_deg)
    x, y = math.cos(r) * x + math.sin(r) * y, -math.sin(r) * x + math.cos(r) * y
    return np.column_stack([x, y, z])


def ring(n: int = 8, *, radius: float = 4.0, height: float = 2.6, target=(0.3, -0.2, 0.9),
         hfov: float = 60.0, sensor=(2048.0, 1088.0), outward: bool = False, sideways: bool = False,
         seed: int = 1) -> list[Known]:
    """``n`` cameras on an ellipse around the room, aimed near ``target`` with ``hfov`` [°].

    Each camera's aim point and roll vary a little so that no two frames are alike.
    ``outward``: aim them away from the volume instead; ``sideways``: level, along the
    ellipse (the traps).
    """
    rng = np.random.default_rng(seed)
    focal = sensor[0] / (2 * math.tan(math.radians(hfov) / 2))
    cams = []
    for i in range(n):
        a = 2 * math.pi * i / n + 0.1
        pos = np.array([radius * math.cos(a), 0.7 * radius * math.sin(a), height + 0.3 * math.sin(3 * a)])
        aim = np.asarray(target, float) + rng.uniform(-0.6, 0.6, 3)
        if outward:
            aim = 2 * pos - aim
            aim[2] = pos[2] - 0.8
        if sideways:
            aim = pos + np.array([-math.sin(a), 0.7 * math.cos(a), 0.0])
        cams.append(Known(
            name=f"cam{i + 1}", id=str(2100 + i), position=pos,
            rotation=look_at(pos, aim, roll_deg=float(rng.uniform(-8, 8))),
            sensor=tuple(sensor), focal=(focal, focal), principal=(sensor[0] / 2 + 3.5, sensor[1] / 2 - 2.25),
            residual_mm=round(0.2 + 0.01 * i, 4), residual_px=round(0.1 + 0.01 * i, 4), number=i + 1))
    return cams


def quaternion_xyzw(m: np.ndarray) -> tuple[float, float, float, float]:
    """Unit quaternion (x, y, z, w) of a rotation matrix (Shepperd's method)."""
    t = np.trace(m)
    if t > 0:
        s = 2 * math.sqrt(1 + t)
        w, x, y, z = s / 4, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2 * math.sqrt(1 + m[0, 0] - m[1, 1] - m[2, 2])
        w, x, y, z = (m[2, 1] - m[1, 2]) / s, s / 4, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s
    elif m[1, 1] > m[2, 2]:
        s = 2 * math.sqrt(1 + m[1, 1] - m[0, 0] - m[2, 2])
        w, x, y, z = (m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, s / 4, (m[1, 2] + m[2, 1]) / s
    else:
        s = 2 * math.sqrt(1 + m[2, 2] - m[0, 0] - m[1, 1])
        w, x, y, z = (m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, s / 4
    return x, y, z, w


def file_matrix(rotation: np.ndarray, convention: str, to_file=lambda v: v) -> np.ndarray:
    """The matrix a file holds for an OpenCV camera -> lab ``rotation`` under ``convention``."""
    camera_to_world, look = READINGS[convention]
    frame = np.column_stack([to_file(rotation[:, k]) for k in range(3)])  # lab axes -> file axes
    if look < 0:
        frame = frame @ np.diag([1.0, -1.0, -1.0])  # the camera's own z points backwards
    return frame if camera_to_world else frame.T


def _f(x: float) -> str:
    return repr(float(x))


# ----------------------------------------------------------------------------- Vicon


def vicon_xcp(cams: list[Known], convention: str = "world-to-camera+z") -> str:
    """An ``.xcp`` text: positions in mm, Z up, quaternion x y z w."""
    lines = ['<?xml version="1.0" encoding="UTF-8" standalone="no" ?>', '<Cameras NUMCAMERAS="%d" VERSION="1.0">' % len(cams)]
    for c in cams:
        ctype = "Vue" if c.kind == "video" else "Vantage"
        lines.append(
            f'  <Camera DEVICEID="{c.id}" DISPLAY_TYPE="{ctype}" NAME="" PIXEL_ASPECT_RATIO="{_f(c.focal[0] / c.focal[1])}" '
            f'SENSOR="{ctype}" SENSOR_SIZE="{int(c.sensor[0])} {int(c.sensor[1])}" SKEW="0" SYSTEM="" '
            f'TYPE="{"VIDEO" if c.kind == "video" else "MARKER"}" USERID="{c.number}">')
        lines.append("    <ControlFrames/>")
        if c.active:
            q = quaternion_xyzw(file_matrix(c.rotation, convention))
            p = c.position * 1000.0
            lines.append("    <KeyFrames>")
            lines.append(
                f'      <KeyFrame FOCAL_LENGTH="{_f(c.focal[0])}" IMAGE_ERROR="{_f(c.residual_px)}" '
                f'ORIENTATION="{" ".join(map(_f, q))}" POSITION="{" ".join(map(_f, p))}" '
                f'PRINCIPAL_POINT="{_f(c.principal[0])} {_f(c.principal[1])}" '
                f'VICON_RADIAL2="0 0 0 0 0 0" WORLD_ERROR="{_f(c.residual_mm)}"/>')
            lines.append("    </KeyFrames>")
        else:
            lines.append("    <KeyFrames/>")
        lines.append("  </Camera>")
    lines.append("</Cameras>")
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------- Qualisys


def qualisys_qca(cams: list[Known], convention: str = "camera-to-world-z", *, calibrated: bool = True) -> str:
    """A ``.qca.txt`` text: positions in mm, Z up, intrinsics in 1/64 px."""
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             f'<calibration calibrated="{"true" if calibrated else "false"}" source="factory.qtm" '
             'created="2026-12-16 10:00:00" qtm-version="2024.1" type="regular" wandLength="601.0">',
             '  <results std-dev="0.31" min-max-diff="0.9"/>', "  <cameras>"]
    for c in cams:
        model = "Miqus Video" if c.kind == "video" else "Miqus M3"
        m = file_matrix(c.rotation, convention)
        p = c.position * 1000.0
        w, h = c.sensor
        lines.append(f'    <camera active="{1 if c.active else 0}" calibrated="true" message="" point-count="4000" '
                     f'avg-residual="{_f(c.residual_mm)}" serial="{c.id}" model={quoteattr(model)} viewrotation="0" '
                     f'video_resolution="{int(w)}x{int(h)}">')
        for tag in ("fov_marker", "fov_marker_max", "fov_video", "fov_video_max"):
            lines.append(f'      <{tag} left="0" top="0" right="{int(w) - 1}" bottom="{int(h) - 1}"/>')
        rs = " ".join(f'r{i + 1}{j + 1}="{_f(m[i, j])}"' for i in range(3) for j in range(3))
        lines.append(f'      <transform x="{_f(p[0])}" y="{_f(p[1])}" z="{_f(p[2])}" {rs}/>')
        lines.append(
            f'      <intrinsic focallength="8.0" sensorMinU="0" sensorMaxU="{int(w * 64) - 1}" sensorMinV="0" '
            f'sensorMaxV="{int(h * 64) - 1}" focalLengthU="{_f(c.focal[0] * 64)}" focalLengthV="{_f(c.focal[1] * 64)}" '
            f'centerPointU="{_f(c.principal[0] * 64)}" centerPointV="{_f(c.principal[1] * 64)}" skew="0" '
            'radialDistortion1="0" radialDistortion2="0" radialDistortion3="0" '
            'tangentalDistortion1="0" tangentalDistortion2="0"/>')
        lines.append("    </camera>")
    lines += ["  </cameras>", "</calibration>"]
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------- OptiTrack


def motive_from_lab(v) -> np.ndarray:
    """A Z-up lab vector in Motive's Y-up axes: (x, y, z) -> (x, z, -y)."""
    return np.array([v[0], v[2], -v[1]])


def optitrack_mcal(cams: list[Known], convention: str = "camera-to-world-z") -> str:
    """An ``.mcal`` text (encode it as UTF-16LE): metres, Y up, OrientMatrix row by row."""
    lines = ['<?xml version="1.0" encoding="UTF-16"?>', '<calibrationProfile version="1.0">',
             '  <MotiveBuildInfo AppVersion="3.2.0"/>', "  <Calibration>", f'    <Cameras Count="{len(cams)}">']
    for c in cams:
        m = file_matrix(c.rotation, convention, motive_from_lab).reshape(-1)
        p = motive_from_lab(c.position)
        video = ' VideoType="MJPEG"' if c.kind == "video" else ' VideoType="Object"'
        lines.append(f'      <Camera Serial="M{c.id}">')
        lines.append(f'        <Properties CameraID="{c.number}" ImagerIndex="0" Exposure="250" Threshold="200"{video} '
                     f'Enabled="{"true" if c.active else "false"}"/>')
        lines.append(f'        <Attributes ImagerPixelWidth="{int(c.sensor[0])}" ImagerPixelHeight="{int(c.sensor[1])}"/>')
        lines.append(f'        <Intrinsic LensCenterX="{_f(c.principal[0])}" LensCenterY="{_f(c.principal[1])}" '
                     f'HorizontalFocalLength="{_f(c.focal[0])}" VerticalFocalLength="{_f(c.focal[1])}" k1="0" k2="0" '
                     'k3="0" TangentialX="0" TangentialY="0"/>')
        lines.append(f'        <IntrinsicStandardCameraModel LensCenterX="{_f(c.principal[0])}" '
                     f'LensCenterY="{_f(c.principal[1])}" HorizontalFocalLength="{_f(c.focal[0])}" '
                     f'VerticalFocalLength="{_f(c.focal[1])}"/>')
        orient = " ".join(f'OrientMatrix{i}="{_f(m[i])}"' for i in range(9))
        lines.append(f'        <Extrinsic X="{_f(p[0])}" Y="{_f(p[1])}" Z="{_f(p[2])}" {orient}/>')
        lines.append("      </Camera>")
    lines += ["    </Cameras>", "  </Calibration>", "</calibrationProfile>"]
    return "\n".join(lines) + "\n"


WRITERS = {"vicon": vicon_xcp, "qualisys": qualisys_qca, "optitrack": optitrack_mcal}
SUFFIXES = {"vicon": ".xcp", "qualisys": ".qca.txt", "optitrack": ".mcal"}


def encode(text: str, encoding: str = "utf-8", bom: bytes | None = None) -> bytes:
    """``text`` as bytes; ``bom`` written first (the right one, a wrong one, or none)."""
    return (bom or b"") + text.encode(encoding)


def write(folder, name: str, text: str, encoding: str = "utf-8", bom: bytes | None = None):
    """Write ``text`` to ``folder/name``; returns the path."""
    path = folder / name
    path.write_bytes(encode(text, encoding, bom))
    return path


def with_kind(cam: Known, **changes) -> Known:
    """A copy of ``cam`` with fields changed (e.g. ``kind="video"``, ``active=False``)."""
    return replace(cam, **changes)


__all__ = ["Known", "READINGS", "ring", "look_at", "quaternion_xyzw", "file_matrix", "motive_from_lab",
           "vicon_xcp", "qualisys_qca", "optitrack_mcal", "WRITERS", "SUFFIXES", "encode", "write", "with_kind"]
