"""Calibration files of each vendor's kind (Vicon ``.xcp``, Qualisys ``.qca.txt``,
OptiTrack ``.mcal``), written from known cameras.

The cameras are given in a Z-up lab in metres with OpenCV frames (columns: image right,
image down, optical axis, in lab coordinates).  Each writer encodes them the way its
vendor could: in the file's units and axes, with the rotation written under any of the
four readings camplace's loader considers (``convention``).  The formulas here (look-at
frames, matrix -> quaternion, Z up -> Motive's Y up) are written out on purpose rather
than taken from camplace, so that the tests (``tests/support/calibfactory.py`` builds on
this module) can check that the loader finds the reading back and returns the cameras it
started from.

Numbers are written with every digit by default (``repr``); ``rounded=True`` writes them
to fixed decimals instead (rotations 6, millimetres 3, metres 6, pixels 3), well above
floating-point error, so that the text cannot depend on the last bit of the maths (which
differs between CPUs): ``examples/make_calibration.py`` writes the committed example
files that way.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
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
    """Every digit: the shortest text that reads back to the same float."""
    return repr(float(x))


def _fixed(decimals: int):
    def fmt(x: float) -> str:
        return repr(round(float(x), decimals) + 0.0)  # + 0.0: a rounded -0.0 is written 0.0

    return fmt


class _Numbers:
    """How a writer spells its numbers: every digit, or rounded to fixed decimals."""

    def __init__(self, rounded: bool):
        self.rotation = _fixed(6) if rounded else _f  # matrix entries, quaternion components [-]
        self.mm = _fixed(3) if rounded else _f  # positions [mm], residuals [mm]
        self.m = _fixed(6) if rounded else _f  # positions [m]
        self.px = _fixed(3) if rounded else _f  # focal lengths, principal points, residuals [px]
        self.ratio = _fixed(6) if rounded else _f  # pixel aspect ratio [-]


# ----------------------------------------------------------------------------- Vicon


def vicon_xcp(cams: list[Known], convention: str = "world-to-camera+z", *, rounded: bool = False) -> str:
    """An ``.xcp`` text: positions in mm, Z up, quaternion x y z w."""
    n = _Numbers(rounded)
    lines = ['<?xml version="1.0" encoding="UTF-8" standalone="no" ?>', f'<Cameras NUMCAMERAS="{len(cams)}" VERSION="1.0">']
    for c in cams:
        ctype = "Vue" if c.kind == "video" else "Vantage"
        lines.append(
            f'  <Camera DEVICEID="{c.id}" DISPLAY_TYPE="{ctype}" NAME="" PIXEL_ASPECT_RATIO="{n.ratio(c.focal[0] / c.focal[1])}" '
            f'SENSOR="{ctype}" SENSOR_SIZE="{int(c.sensor[0])} {int(c.sensor[1])}" SKEW="0" SYSTEM="" '
            f'TYPE="{"VIDEO" if c.kind == "video" else "MARKER"}" USERID="{c.number}">'
        )
        lines.append("    <ControlFrames/>")
        if c.active:
            q = quaternion_xyzw(file_matrix(c.rotation, convention))
            p = c.position * 1000.0
            lines.append("    <KeyFrames>")
            lines.append(
                f'      <KeyFrame FOCAL_LENGTH="{n.px(c.focal[0])}" IMAGE_ERROR="{n.px(c.residual_px)}" '
                f'ORIENTATION="{" ".join(map(n.rotation, q))}" POSITION="{" ".join(map(n.mm, p))}" '
                f'PRINCIPAL_POINT="{n.px(c.principal[0])} {n.px(c.principal[1])}" '
                f'VICON_RADIAL2="0 0 0 0 0 0" WORLD_ERROR="{n.mm(c.residual_mm)}"/>'
            )
            lines.append("    </KeyFrames>")
        else:
            lines.append("    <KeyFrames/>")
        lines.append("  </Camera>")
    lines.append("</Cameras>")
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------- Qualisys


def qualisys_qca(cams: list[Known], convention: str = "camera-to-world-z", *, calibrated: bool = True, rounded: bool = False) -> str:
    """A ``.qca.txt`` text: positions in mm, Z up, intrinsics in 1/64 px."""
    n = _Numbers(rounded)
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<calibration calibrated="{"true" if calibrated else "false"}" source="factory.qtm" '
        'created="2026-12-16 10:00:00" qtm-version="2024.1" type="regular" wandLength="601.0">',
        '  <results std-dev="0.31" min-max-diff="0.9"/>',
        "  <cameras>",
    ]
    for c in cams:
        model = "Miqus Video" if c.kind == "video" else "Miqus M3"
        m = file_matrix(c.rotation, convention)
        p = c.position * 1000.0
        w, h = c.sensor
        lines.append(
            f'    <camera active="{1 if c.active else 0}" calibrated="true" message="" point-count="4000" '
            f'avg-residual="{n.mm(c.residual_mm)}" serial="{c.id}" model={quoteattr(model)} viewrotation="0" '
            f'video_resolution="{int(w)}x{int(h)}">'
        )
        for tag in ("fov_marker", "fov_marker_max", "fov_video", "fov_video_max"):
            lines.append(f'      <{tag} left="0" top="0" right="{int(w) - 1}" bottom="{int(h) - 1}"/>')
        rs = " ".join(f'r{i + 1}{j + 1}="{n.rotation(m[i, j])}"' for i in range(3) for j in range(3))
        lines.append(f'      <transform x="{n.mm(p[0])}" y="{n.mm(p[1])}" z="{n.mm(p[2])}" {rs}/>')
        lines.append(
            f'      <intrinsic focallength="8.0" sensorMinU="0" sensorMaxU="{int(w * 64) - 1}" sensorMinV="0" '
            f'sensorMaxV="{int(h * 64) - 1}" focalLengthU="{n.px(c.focal[0] * 64)}" focalLengthV="{n.px(c.focal[1] * 64)}" '
            f'centerPointU="{n.px(c.principal[0] * 64)}" centerPointV="{n.px(c.principal[1] * 64)}" skew="0" '
            'radialDistortion1="0" radialDistortion2="0" radialDistortion3="0" '
            'tangentalDistortion1="0" tangentalDistortion2="0"/>'
        )
        lines.append("    </camera>")
    lines += ["  </cameras>", "</calibration>"]
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------- OptiTrack


def motive_from_lab(v) -> np.ndarray:
    """A Z-up lab vector in Motive's Y-up axes: (x, y, z) -> (x, z, -y)."""
    return np.array([v[0], v[2], -v[1]])


def optitrack_mcal(cams: list[Known], convention: str = "camera-to-world-z", *, rounded: bool = False) -> str:
    """An ``.mcal`` text (encode it as UTF-16LE): metres, Y up, OrientMatrix row by row."""
    n = _Numbers(rounded)
    lines = [
        '<?xml version="1.0" encoding="UTF-16"?>',
        '<calibrationProfile version="1.0">',
        '  <MotiveBuildInfo AppVersion="3.2.0"/>',
        "  <Calibration>",
        f'    <Cameras Count="{len(cams)}">',
    ]
    for c in cams:
        m = file_matrix(c.rotation, convention, motive_from_lab).reshape(-1)
        p = motive_from_lab(c.position)
        video = ' VideoType="MJPEG"' if c.kind == "video" else ' VideoType="Object"'
        lines.append(f'      <Camera Serial="M{c.id}">')
        lines.append(
            f'        <Properties CameraID="{c.number}" ImagerIndex="0" Exposure="250" Threshold="200"{video} '
            f'Enabled="{"true" if c.active else "false"}"/>'
        )
        lines.append(f'        <Attributes ImagerPixelWidth="{int(c.sensor[0])}" ImagerPixelHeight="{int(c.sensor[1])}"/>')
        lines.append(
            f'        <Intrinsic LensCenterX="{n.px(c.principal[0])}" LensCenterY="{n.px(c.principal[1])}" '
            f'HorizontalFocalLength="{n.px(c.focal[0])}" VerticalFocalLength="{n.px(c.focal[1])}" k1="0" k2="0" '
            'k3="0" TangentialX="0" TangentialY="0"/>'
        )
        lines.append(
            f'        <IntrinsicStandardCameraModel LensCenterX="{n.px(c.principal[0])}" '
            f'LensCenterY="{n.px(c.principal[1])}" HorizontalFocalLength="{n.px(c.focal[0])}" '
            f'VerticalFocalLength="{n.px(c.focal[1])}"/>'
        )
        orient = " ".join(f'OrientMatrix{i}="{n.rotation(m[i])}"' for i in range(9))
        lines.append(f'        <Extrinsic X="{n.m(p[0])}" Y="{n.m(p[1])}" Z="{n.m(p[2])}" {orient}/>')
        lines.append("      </Camera>")
    lines += ["    </Cameras>", "  </Calibration>", "</calibrationProfile>"]
    return "\n".join(lines) + "\n"


WRITERS = {"vicon": vicon_xcp, "qualisys": qualisys_qca, "optitrack": optitrack_mcal}
SUFFIXES = {"vicon": ".xcp", "qualisys": ".qca.txt", "optitrack": ".mcal"}


def encode(text: str, encoding: str = "utf-8", bom: bytes | None = None) -> bytes:
    """``text`` as bytes; ``bom`` written first (the right one, a wrong one, or none)."""
    return (bom or b"") + text.encode(encoding)


__all__ = [
    "Known",
    "READINGS",
    "look_at",
    "quaternion_xyzw",
    "file_matrix",
    "motive_from_lab",
    "vicon_xcp",
    "qualisys_qca",
    "optitrack_mcal",
    "WRITERS",
    "SUFFIXES",
    "encode",
]
