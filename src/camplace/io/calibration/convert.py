"""A calibration as a camplace :class:`~camplace.model.Layout`, and layout inputs read by content.

:func:`to_layout` turns a :class:`~.common.Calibration` into the cameras every command
works with (position, camera-to-lab rotation, field of view, residual, the lab surface
each camera is nearest); :func:`read_layout` reads whatever a user passes where a layout
is expected (a calibration file of any vendor, recognised by its content, else a layout
or lab YAML file).  Both live here, beside the readers, so that ``evaluate``,
``compare``, ``solve --keep-from`` and ``layout convert`` turn a calibration into
cameras in one way.
"""

from __future__ import annotations

import math
import os
import stat
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from camplace.errors import CamplaceWarning, ConfigError
from camplace.io.calibration.common import CalibratedCamera, Calibration, CalibrationError
from camplace.io.calibration.loading import load_calibration
from camplace.io.layout import load_layout
from camplace.io.yamlfile import load_yaml, read_text
from camplace.model import Camera, Layout

__all__ = [
    "to_layout",
    "calibration_layout",
    "read_layout",
    "cameras_outside",
    "LayoutInput",
    "sniff",
    "nearest_surface",
    "OUTSIDE_MARGIN",
    "MASK_CAMERAS",
]

#: A camera whose centre is further than this [m] outside the room is "outside the room"
#: (a camera body hangs in front of its wall; its centre of projection may sit a little
#: behind the wall's plane in a recess).
OUTSIDE_MARGIN = 0.1

#: A C3D camera mask has this many camera bits (bit 0 = camera 1).
MASK_CAMERAS = 7

#: Words for the kinds :func:`sniff` tells apart.
_LAYOUT_KINDS = "a layout YAML file, a lab file with cameras, or a calibration file (Vicon .xcp, Qualisys .qca.txt, OptiTrack .mcal)"


def sniff(path) -> str:
    """What a file holds, from its first bytes: ``"calibration"`` (XML, in any of the
    encodings a calibration may use, a wrong byte-order mark included, so that the
    calibration reader can say what is wrong), ``"c3d"`` (a trial) or ``"yaml"``
    (anything else, including a path that is not a regular file: the YAML reader says why).
    """
    source = os.fspath(path)
    try:
        if not stat.S_ISREG(os.stat(source).st_mode):
            return "yaml"
        with open(source, "rb") as f:
            head = f.read(512)
    except OSError:
        return "yaml"
    if head.startswith((b"\xff\xfe", b"\xfe\xff")):
        return "calibration"  # a UTF-16 mark: YAML layout files are UTF-8
    body = head[3:] if head.startswith(b"\xef\xbb\xbf") else head
    stripped = body.lstrip(b" \t\r\n")
    if stripped.startswith(b"<") or (len(body) >= 2 and b"<" in body[:2] and b"\x00" in body[:2]):
        return "calibration"
    if len(head) >= 512 and head[1] == 0x50 and 1 <= head[0] <= 127:
        return "c3d"
    return "yaml"


def nearest_surface(position, lab) -> tuple[str, float]:
    """The room surface of ``lab`` nearest to ``position`` [m] and the signed distance
    [m] to it (positive in front of it, inside the room; negative behind it)."""
    p = np.asarray(position, dtype=float)
    faces = lab.room.faces(lab.up)
    face = min(faces, key=lambda f: abs(float(f.distance(p))))
    return face.name, float(face.distance(p))


def _aim(cam: CalibratedCamera, target: np.ndarray | None) -> np.ndarray:
    """A point on the optical axis: the one nearest ``target`` (at least 0.5 m in front),
    else 3 m in front.  For people and for writers that give a camera's aim as a point;
    the rotation stays the camera's orientation."""
    axis = cam.optical_axis
    depth = 3.0 if target is None else max(0.5, float(np.dot(np.asarray(target, float) - cam.position, axis)))
    return cam.position + depth * axis


def to_layout(calibration: Calibration, lab=None, *, name: str | None = None, kept: bool = False):
    """The cameras of ``calibration`` as a :class:`~camplace.model.Layout`.

    Parameters
    ----------
    calibration : Calibration
        From :func:`~camplace.io.calibration.load_calibration`, read with the lab's up
        axis (positions [m] in lab coordinates).
    lab : Lab, optional
        Gives each camera its ``surface``: the nearest of the room's six surfaces (walls,
        floor or ceiling) whatever its distance; without a lab, ``""``.  The layout's
        target is ``lab.aim_point()`` (None without a lab).
    name : str, optional
        The layout's name; default the file's stem (``lab`` for ``lab.qca.txt``).
    kept : bool
        Mark every camera ``kept`` (they stay where they are when solving).

    Returns
    -------
    Layout
        One :class:`~camplace.model.Camera` per active marker camera, in file order, with
        ``position`` [m], ``rotation`` (camera to lab; columns image right, image down,
        optical axis), ``aim`` (the point of the optical axis nearest the target),
        ``fov_deg`` (horizontal, vertical) [degrees] from ``2 atan(sensor_px / (2 focal_px))``
        ``residual_mm`` (NaN when the file has none) and ``ray_error_deg``
        (:func:`ray_error_deg`).
    """
    if calibration.cameras and lab is not None and calibration.up != lab.up:
        raise CalibrationError(
            f"{calibration.source}: read with {calibration.up.upper()} up, but the lab is "
            f"{lab.up.upper()} up; expected the calibration read with up={lab.up!r}"
        )
    target = None if lab is None else lab.aim_point()
    cams = []
    for c in calibration.cameras:
        surface = nearest_surface(c.position, lab)[0] if lab is not None else ""
        cams.append(
            Camera(
                name=c.name,
                position=c.position,
                surface=surface,
                kept=kept,
                aim=_aim(c, target),
                rotation=c.rotation,
                fov_deg=c.fov_deg,
                residual_mm=float(c.residual_mm),
                ray_error_deg=ray_error_deg(c),
            )
        )
    stem = Path(calibration.source).name.split(".")[0] or "calibration"
    return Layout(cameras=tuple(cams), target=target, name=name or stem)


def ray_error_deg(camera) -> float:
    """The angular error of a calibrated camera's rays [degrees]: its 2-D image residual
    [px] (Vicon ``IMAGE_ERROR``) over its focal length [px], NaN when the file gives no
    image residual (Qualisys and OptiTrack files: their cameras take the lab's
    ``camera.ray_error_px``)."""
    px = float(camera.residual_px)
    if not math.isfinite(px):
        return float("nan")
    return math.degrees(math.atan(px / float(np.mean(camera.focal_px))))


#: ``camplace.calibration_layout``: :func:`to_layout` under a name that says what it takes.
calibration_layout = to_layout


@dataclass(frozen=True)
class LayoutInput:
    """A layout as read from what the user gave: the ``layout``, the ``calibration`` it
    came from (None for a YAML file or a Layout), where it came from (``source``) and
    ``notes`` (the calibration's decisions, cameras outside the room)."""

    layout: object
    source: str
    calibration: Calibration | None = None
    notes: tuple[str, ...] = ()
    #: a layout file converted from a calibration (``inputs: calibration:``): its cameras
    #: keep the calibration's file order
    from_calibration: bool = False

    @property
    def mask_order(self) -> tuple[str, ...]:
        """The camera names matched to a C3D camera mask's cameras 1, 2, ... 7: the first
        seven cameras of a calibration, in file order (also of a layout file that
        ``camplace layout convert`` wrote, in its order); none for other layouts."""
        if self.calibration is not None:
            return tuple(c.name for c in self.calibration.cameras[:MASK_CAMERAS])
        if self.from_calibration:
            return tuple(c.name for c in self.layout.cameras[:MASK_CAMERAS])
        return ()


def read_layout(path, lab=None, *, kept: bool = False, outside: str = "warn", axes_from=None) -> LayoutInput:
    """A layout from a calibration file (recognised by content) or a layout / lab YAML file.

    Parameters
    ----------
    path : str, os.PathLike or Layout
        The file (a Layout passes through).
    lab : Lab, optional
        The lab: its up axis and target for reading a calibration, its room to check
        positions against, its surfaces for the cameras' ``surface``.
    kept : bool
        Mark a calibration's cameras kept.
    outside : {"warn", "error", "ignore"}
        A calibration camera more than :data:`OUTSIDE_MARGIN` outside the lab's room: a
        :class:`~camplace.errors.CamplaceWarning` naming the file and the camera (the
        camera is still scored, on the surface nearest to it), a
        :class:`~.common.CalibrationError`, or nothing (the caller checks).  A YAML
        layout's positions are always checked by its reader (an error).
    axes_from : Lab, optional
        Without ``lab``: a lab whose up axis and target a calibration is read with (the
        default lab around the movement, before it is grown to hold the cameras);
        positions are not checked and surfaces not set.

    Raises
    ------
    ConfigError
        One line naming the file (and the camera): a C3D file, a file of another kind,
        anything the calibration or layout readers refuse.
    """
    if isinstance(path, Layout):
        return LayoutInput(path, path.name)
    source = os.fspath(path)
    source = source.decode() if isinstance(source, bytes) else source
    kind = sniff(source)
    if kind == "c3d":
        raise ConfigError(f"{source}: is a C3D file (a trial), not a layout; expected {_LAYOUT_KINDS}")
    if kind == "yaml":
        layout = load_layout(source, lab)
        return LayoutInput(layout, source, from_calibration=_converted(source))

    axes = lab if lab is not None else axes_from
    kw = {} if axes is None else {"up": axes.up, "target": axes.aim_point()}
    cal = load_calibration(source, **kw)
    layout = to_layout(cal, lab, kept=kept)
    notes = [f"{source}: {n}" for n in cal.notes if not n.startswith("warning: ")]
    if lab is not None:
        far = cameras_outside(layout, lab)
        if far and outside != "ignore":
            where = lab.source or "the lab"
            first, d = far[0]
            what = (
                f"{source}: camera{'s' if len(far) > 1 else ''} "
                + ", ".join(f"{n} ({x:.2f} m)" for n, x in far[:6])
                + (", ..." if len(far) > 6 else "")
                + f" {'are' if len(far) > 1 else 'is'} outside the room of {where}"
            )
            if outside == "error":
                raise CalibrationError(f"{what}; expected cameras inside it (is the file from this lab, in its units and up axis?)")
            warnings.warn(f"{what} (scored on the surface nearest each); is the file from this lab?", CamplaceWarning, stacklevel=2)
    return LayoutInput(layout, source, cal, tuple(notes))


def _converted(source: str) -> bool:
    """True for a layout file ``camplace layout convert`` wrote (its ``inputs:`` name a
    calibration), whose cameras are in the calibration's order."""
    try:
        data = load_yaml(read_text(source, "a layout YAML file"), source, what="a YAML mapping")
    except ConfigError:
        return False
    inputs = data.get("inputs") if isinstance(data, dict) else None
    return isinstance(inputs, dict) and bool(inputs.get("calibration"))


def cameras_outside(layout, lab, margin: float = OUTSIDE_MARGIN) -> list[tuple[str, float]]:
    """(name, distance [m] outside the room) of the cameras more than ``margin`` outside
    ``lab.room``, furthest first."""
    out = []
    for cam in layout.cameras:
        gap = np.maximum(lab.room.lo - cam.position, cam.position - lab.room.hi)
        d = float(np.linalg.norm(np.maximum(gap, 0.0)))
        if d > margin:
            out.append((cam.name, d))
    return sorted(out, key=lambda t: -t[1])
