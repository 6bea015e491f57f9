"""What every calibration reader shares: the result types, safe XML, numbers, axes.

The vendor modules (:mod:`.vicon`, :mod:`.qualisys`, :mod:`.optitrack`) only pull raw
numbers out of their XML into :class:`RawCamera` records, in the file's own units and
axes and with the rotation exactly as written.  Everything that interprets those numbers
(which way the rotation goes, which way a camera looks, units, the up axis, the fields of
view) happens once, here and in :mod:`.loading`, so that the three formats cannot drift
apart.

Camera frames are returned in one convention whatever the file used (the OpenCV one): the
columns of :attr:`CalibratedCamera.rotation` are the camera's x (image right), y (image
down) and z (the optical axis, the way the camera looks) in lab coordinates.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from camplace.config import schema
from camplace.errors import ConfigError

__all__ = ["CalibratedCamera", "Calibration", "CalibrationError", "RawCamera", "VendorData", "MARKER", "VIDEO", "CONVENTIONS"]

#: ``CalibratedCamera.kind`` of a camera that tracks markers.
MARKER = "marker"
#: ``CalibratedCamera.kind`` of a reference video camera (tracks no markers).
VIDEO = "video"

#: The readings of a file's rotation that :func:`~.loading.load_calibration` tries:
#: key -> (the file's matrix maps camera to world?, the axis of the camera frame the camera
#: looks along: +1 for +z, -1 for -z).
CONVENTIONS: Mapping[str, tuple[bool, int]] = {
    "camera-to-world+z": (True, +1),
    "camera-to-world-z": (True, -1),
    "world-to-camera+z": (False, +1),
    "world-to-camera-z": (False, -1),
}

#: How many of each unit make a metre.
UNITS = {"m": 1.0, "cm": 100.0, "mm": 1000.0}

#: Numbers are held to the lab files' bounds (:mod:`camplace.config.schema`): each at
#: most ``MAX_NUMBER`` in size as it is read, before any arithmetic (a coordinate of
#: 1,000 km in millimetres, a focal length of a billion pixels), and a camera at most
#: ``MAX_LENGTH_M`` from the lab's origin (no capture room is a kilometre across).
MAX_NUMBER = schema.MAX_NUMBER
MAX_DISTANCE_M = schema.MAX_LENGTH_M
#: A sensor has at most this many pixels a side.
MAX_SENSOR_PX = 100_000.0
#: The fields of view a focal length and sensor may give [degrees]: motion-capture lenses
#: run from about 10° to 120°; beyond these a focal length is a typing or unit error.
FOV_RANGE_DEG = (1.0, 175.0)
#: The largest 3-D residual a calibration may report [mm].
MAX_RESIDUAL_MM = 1000.0
#: The longest camera name or identifier a calibration may give [characters]: a name is
#: shown in tables, pictures and layout files.
MAX_NAME_CHARS = 100


class CalibrationError(ConfigError):
    """A calibration file cannot be read, or holds no camera camplace can use.

    The message is one line: ``<file>: [camera <name>: ]<problem>; expected <what>``.
    """


def _frozen(a, shape) -> np.ndarray:
    arr = np.array(a, dtype=np.float64, copy=True)
    if arr.shape != shape:
        raise ValueError(f"expected an array of shape {shape}, got {arr.shape}")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class CalibratedCamera:
    """One camera of a calibration, in lab coordinates and units.

    Attributes
    ----------
    name : str
        Unique name in the calibration (``cam<number>``, or the name the file gives).
    id : str
        The vendor's identifier: Vicon ``DEVICEID``, Qualisys ``serial``, OptiTrack
        ``Serial``.
    vendor : str
        ``"vicon"``, ``"qualisys"`` or ``"optitrack"``.
    position : (3,) ndarray
        Centre of projection [m] in lab coordinates (the lab's up axis).
    rotation : (3, 3) ndarray
        Camera to lab rotation: its columns are the camera's x (image right), y (image
        down) and z (optical axis) axes in lab coordinates [unit vectors].
    focal_px : (2,) ndarray
        Horizontal and vertical focal lengths [px].
    sensor_px : (2,) ndarray
        Sensor width and height [px].
    principal_point : (2,) ndarray
        Where the optical axis meets the sensor, (u, v) [px] from the sensor's corner.
    pixel_aspect : float
        Horizontal over vertical focal length [-] (1 for square pixels).
    residual_mm : float
        The calibration's 3D residual for this camera [mm] (Vicon ``WORLD_ERROR``,
        Qualisys ``avg-residual``); NaN when the file has none.
    residual_px : float
        Its 2D reprojection residual [px] (Vicon ``IMAGE_ERROR``); NaN when the file has none.
    kind : str
        ``"marker"`` (a marker camera) or ``"video"`` (a reference video camera).
    active : bool
        False for a camera the file marks as inactive or disabled.
    """

    name: str
    id: str
    vendor: str
    position: np.ndarray
    rotation: np.ndarray
    focal_px: np.ndarray
    sensor_px: np.ndarray
    principal_point: np.ndarray
    pixel_aspect: float = 1.0
    residual_mm: float = float("nan")
    residual_px: float = float("nan")
    kind: str = MARKER
    active: bool = True

    def __post_init__(self):
        for name, shape in (("position", (3,)), ("rotation", (3, 3)), ("focal_px", (2,)), ("sensor_px", (2,)), ("principal_point", (2,))):
            object.__setattr__(self, name, _frozen(getattr(self, name), shape))

    @property
    def optical_axis(self) -> np.ndarray:
        """The unit vector the camera looks along, in lab coordinates [-]."""
        return self.rotation[:, 2].copy()

    @property
    def fov_deg(self) -> tuple[float, float]:
        """Horizontal and vertical field of view [degrees]: ``2 atan(size / (2 focal))``.

        The symmetric field of view about the optical axis; with the principal point off
        the sensor's centre the frustum is slightly skewed (see ``principal_point``).
        """
        return (
            math.degrees(2.0 * math.atan(self.sensor_px[0] / (2.0 * self.focal_px[0]))),
            math.degrees(2.0 * math.atan(self.sensor_px[1] / (2.0 * self.focal_px[1]))),
        )

    @property
    def horizontal_fov_deg(self) -> float:
        """Horizontal field of view [degrees]."""
        return self.fov_deg[0]

    @property
    def vertical_fov_deg(self) -> float:
        """Vertical field of view [degrees]."""
        return self.fov_deg[1]

    def __eq__(self, other):
        if other.__class__ is not self.__class__:
            return NotImplemented
        from dataclasses import fields

        def same(a, b):
            if isinstance(a, np.ndarray):
                return np.array_equal(a, b, equal_nan=True)
            if isinstance(a, float) and a != a:
                return b != b
            return a == b

        return all(same(getattr(self, f.name), getattr(other, f.name)) for f in fields(self))

    __hash__ = None  # type: ignore[assignment]


@dataclass(frozen=True, eq=False)
class Calibration:
    """The cameras of one calibration file and what was decided while reading it.

    Attributes
    ----------
    cameras : tuple of CalibratedCamera
        The active marker cameras, in file order: the lab's camera layout.
    vendor : str
        ``"vicon"``, ``"qualisys"`` or ``"optitrack"``.
    source : str
        The file read.
    convention : str
        The reading of the file's rotations used (a key of :data:`CONVENTIONS`).
    up : str
        The lab's up axis the cameras were rotated into.
    left_out : tuple of CalibratedCamera
        Cameras read but not in ``cameras`` (reference video and inactive cameras), for
        reports; cameras without a usable calibration are only named in ``notes``.
    notes : tuple of str
        One line per decision made (format, units, axes, convention and why) and per
        camera left out (and why).
    """

    cameras: tuple[CalibratedCamera, ...]
    vendor: str
    source: str
    convention: str
    up: str = "z"
    left_out: tuple[CalibratedCamera, ...] = ()
    notes: tuple[str, ...] = ()

    def __post_init__(self):
        object.__setattr__(self, "cameras", tuple(self.cameras))
        object.__setattr__(self, "left_out", tuple(self.left_out))
        object.__setattr__(self, "notes", tuple(self.notes))

    @property
    def names(self) -> tuple[str, ...]:
        """The cameras' names, in order."""
        return tuple(c.name for c in self.cameras)

    def __len__(self) -> int:
        return len(self.cameras)

    def outside(self, low, high, margin: float = 0.1) -> tuple[str, ...]:
        """Names of the cameras whose centre lies outside the box ``low``..``high`` [m].

        ``margin`` [m] of slack on every side (a camera body sits on the wall, its centre
        of projection a little in front of or behind it).  For the check that the
        calibration belongs to the lab: cameras outside the room mean another room, other
        units or another up axis.
        """
        low = np.asarray(low, dtype=float) - margin
        high = np.asarray(high, dtype=float) + margin
        return tuple(c.name for c in self.cameras if np.any(c.position < low) or np.any(c.position > high))


# ----------------------------------------------------------------------------- raw records


@dataclass
class RawCamera:
    """One camera as a vendor module read it: file units and axes, rotation as written.

    ``usable`` False (with ``why``) for a camera without a usable calibration (no Vicon
    KeyFrame, Qualisys ``calibrated="false"``): it is only named in the notes.
    """

    name: str
    id: str
    position: np.ndarray | None = None  # file units
    rotation: np.ndarray | None = None  # (3, 3) as written: meaning decided on the data
    focal_px: tuple[float, float] = (float("nan"), float("nan"))
    sensor_px: tuple[float, float] = (float("nan"), float("nan"))
    principal_point: tuple[float, float] = (float("nan"), float("nan"))
    residual_mm: float = float("nan")
    residual_px: float = float("nan")
    kind: str = MARKER
    active: bool = True
    usable: bool = True
    why: str = ""


@dataclass
class VendorData:
    """What a vendor module hands to the loader."""

    vendor: str
    what: str  # the format's name in messages, e.g. "a Vicon .xcp calibration"
    cameras: list[RawCamera]
    units: str  # the unit of the file's positions
    up: str  # the file's up axis
    preferred: tuple[str, ...]  # conventions in the order to prefer when the data cannot decide
    notes: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)  # also notes, and given as warnings


# ----------------------------------------------------------------------------- text and XML

_BOMS = (
    (b"\xef\xbb\xbf", "utf-8", "UTF-8"),
    (b"\xff\xfe", "utf-16-le", "UTF-16 little-endian"),
    (b"\xfe\xff", "utf-16-be", "UTF-16 big-endian"),
)

_EXPECTED = "a Vicon .xcp, a Qualisys .qca.txt or an OptiTrack .mcal calibration (XML)"


def decode(data: bytes, source: str) -> str:
    """The text of a calibration file: UTF-8, or UTF-16 with a byte-order mark that fits.

    Without a mark, UTF-16 is recognised by its ``<`` followed (or preceded) by a zero
    byte, as the XML specification's appendix F does.

    Raises
    ------
    CalibrationError
        A byte-order mark that does not match the text after it, bytes that are not text,
        or a C3D file.
    """
    for bom, codec, label in _BOMS:
        if data.startswith(bom):
            body = data[len(bom) :]
            actual = _sniff(body)
            if actual is not None and actual != codec:
                raise CalibrationError(
                    f"{source}: starts with a {label} byte-order mark but the text after it is "
                    f"{_label(actual)}; expected a mark that matches the text (save the file again as UTF-8 or UTF-16)"
                )
            text = _try(body, codec)
            if text is None:
                at = _bad_byte(body, codec) + len(bom)
                raise CalibrationError(f"{source}: byte {at} is not {label} text; expected {_EXPECTED}")
            return text
    if _is_c3d(data):
        raise CalibrationError(f"{source}: is a C3D file (a trial), not a calibration; expected {_EXPECTED}")
    codec = _sniff(data) or "utf-8"
    text = _try(data, codec)
    if text is None:
        at = _bad_byte(data, codec)
        raise CalibrationError(f"{source}: byte {at} is not {_label(codec)} text; expected {_EXPECTED}")
    return text


def _label(codec: str) -> str:
    return {"utf-8": "UTF-8", "utf-16-le": "UTF-16 little-endian", "utf-16-be": "UTF-16 big-endian"}[codec]


def _try(data: bytes, codec: str) -> str | None:
    try:
        return data.decode(codec)
    except UnicodeDecodeError:
        return None


def _bad_byte(data: bytes, codec: str) -> int:
    try:
        data.decode(codec)
    except UnicodeDecodeError as e:
        return e.start
    return 0  # pragma: no cover - only called after a failed decode


def _sniff(data: bytes) -> str | None:
    """The encoding the first bytes of an XML text show, without a mark (None: unknown)."""
    start = b" \t\r\n<"
    if len(data) >= 2 and data[1] == 0 and data[0] in start:
        return "utf-16-le"
    if len(data) >= 2 and data[0] == 0 and data[1] in start:
        return "utf-16-be"
    if data.lstrip(b" \t\r\n")[:1] == b"<":
        return "utf-8"
    return None


def _is_c3d(data: bytes) -> bool:
    # A C3D header: byte 1 is 0x50 ('P'), byte 0 the first parameter block (usually 2).
    return len(data) >= 512 and data[1] == 0x50 and 1 <= data[0] <= 127


#: Bounds on the XML tree: a calibration of a thousand cameras has some ten thousand
#: elements, five levels deep.
MAX_XML_ELEMENTS = 200_000
MAX_XML_DEPTH = 32
_CHUNK = 1 << 16

_DECLARATION = re.compile(r"<!\s*(DOCTYPE|ENTITY)", re.IGNORECASE)


def parse_xml(text: str, source: str):
    """The root element of an XML text, refusing document type and entity declarations.

    No calibration format declares a DTD; refusing one before expat sees it rules out
    entity expansion attacks ("billion laughs") and external entities whatever the expat
    version.

    Raises
    ------
    CalibrationError
        Not XML, malformed XML (with its line and column) or a DTD.
    """
    import xml.etree.ElementTree as ET

    stripped = text.lstrip("\ufeff \t\r\n")
    if not stripped.startswith("<"):
        first = stripped.splitlines()[0][:40] if stripped else ""
        content = [line for line in stripped.splitlines()[:50] if line.strip() and not line.lstrip().startswith("#")]
        yaml_like = content and re.match(r"^[A-Za-z_][\w.-]*\s*:", content[0])
        hint = " (it looks like YAML: a lab or layout file?)" if yaml_like else ""
        raise CalibrationError(f"{source}: is not XML{hint} (starts with {first!r}); expected {_EXPECTED}")
    match = _DECLARATION.search(text)
    if match:
        line = text.count("\n", 0, match.start()) + 1
        raise CalibrationError(
            f"{source}: line {line}: declares a document type or entity (<!{match.group(1).upper()}), "
            f"which calibration files never do and which is refused for safety; expected {_EXPECTED}"
        )
    parser = ET.XMLPullParser(events=("start", "end"))
    root, depth, count = None, 0, 0
    try:
        # Fed in pieces so that an absurd tree (far more elements, or deeper, than any
        # calibration) is refused before it fills memory.
        for start in range(0, max(len(stripped), 1), _CHUNK):
            parser.feed(stripped[start : start + _CHUNK])
            for event, elem in parser.read_events():
                if event == "end":
                    depth -= 1
                    continue
                root = elem if root is None else root
                depth, count = depth + 1, count + 1
                if depth > MAX_XML_DEPTH:
                    raise CalibrationError(f"{source}: XML nested more than {MAX_XML_DEPTH} elements deep; expected {_EXPECTED}")
                if count > MAX_XML_ELEMENTS:
                    raise CalibrationError(f"{source}: more than {MAX_XML_ELEMENTS:,} XML elements; expected {_EXPECTED}")
        parser.close()
    except ET.ParseError as e:
        line, column = e.position
        # expat counts from the stripped text: add back the lines stripped off the top
        line += text[: len(text) - len(stripped)].count("\n")
        reason = str(e).split(":")[0]
        raise CalibrationError(f"{source}: line {line}, column {column + 1}: malformed XML ({reason}); expected {_EXPECTED}") from None
    return root


def local(tag: str) -> str:
    """A tag without its XML namespace."""
    return tag.rsplit("}", 1)[-1]


# ----------------------------------------------------------------------------- numbers


class Where:
    """Names a place in a file for messages: ``<file>: camera <name>: <Element>``."""

    def __init__(self, source: str, camera: str = "", element: str = ""):
        self.source, self.camera, self.element = source, camera, element

    def at(self, element: str) -> Where:
        return Where(self.source, self.camera, element)

    def of(self, camera: str) -> Where:
        return Where(self.source, camera, self.element)

    def prefix(self) -> str:
        camera = f"camera {self.camera}: " if self.camera else ""
        return f"{self.source}: {camera}"

    def error(self, problem: str, expected: str) -> CalibrationError:
        element = f"<{self.element}> " if self.element else ""
        return CalibrationError(f"{self.prefix()}{element}{problem}; expected {expected}")


def numbers(elem, attr: str, count: int, where: Where, *, required: bool = True, what: str = "numbers") -> tuple[float, ...] | None:
    """``count`` finite numbers from a space-separated attribute (None when absent and optional).

    Raises
    ------
    CalibrationError
        Missing (when required), not numbers, the wrong count, NaN or infinite.
    """
    raw = elem.get(attr)
    expected = f"{count} {what}" if count > 1 else f"a {what.rstrip('s')}"
    if raw is None:
        if not required:
            return None
        raise where.error(f"has no {attr} attribute", f'{attr}="..." with {expected}')
    parts = raw.replace(",", " ").split()
    if len(parts) != count:
        raise where.error(f"{attr}={raw!r} has {len(parts)} values", expected)
    values = []
    for part in parts:
        try:
            value = float(part)
        except ValueError:
            raise where.error(f"{attr}={raw!r}: {part!r} is not a number", expected) from None
        if not math.isfinite(value):
            raise where.error(f"{attr}={raw!r} is not finite", f"{expected} (finite)")
        if abs(value) > MAX_NUMBER:
            raise where.error(
                f"{attr}={raw!r}: {part} is out of range", f"{expected}, {'each ' if count > 1 else ''}at most {MAX_NUMBER:g} in size"
            )
        values.append(value)
    return tuple(values)


def number(elem, attr: str, where: Where, *, required: bool = True, what: str = "number") -> float:
    """One finite number from an attribute (NaN when absent and optional)."""
    got = numbers(elem, attr, 1, where, required=required, what=what)
    return float("nan") if got is None else got[0]


def positive(value: float, attr: str, where: Where, what: str) -> float:
    """``value`` if above zero, else an error naming ``attr``."""
    if not value > 0:
        raise where.error(f"{attr}={value:g} is not above zero", what)
    return value


def name_text(value: str, attr: str, where: Where) -> str:
    """A camera's name or identifier from ``attr``, at most :data:`MAX_NAME_CHARS` long."""
    if len(value) > MAX_NAME_CHARS:
        raise where.error(f"{attr} is {len(value):,} characters long", f"a {attr} of at most {MAX_NAME_CHARS} characters")
    return value


def check_physical(cam: RawCamera, units: str, where: Where) -> None:
    """Refuse a usable camera whose numbers no real camera has: a position more than
    :data:`MAX_DISTANCE_M` from the origin, a sensor over :data:`MAX_SENSOR_PX`, a focal
    length that makes a field of view outside :data:`FOV_RANGE_DEG`, a residual below 0 or
    over :data:`MAX_RESIDUAL_MM`.  One line naming the file, the camera and the value."""
    if not cam.usable:
        return
    where = where.of(cam.name)
    assert cam.position is not None
    distance = float(np.sqrt(np.sum((np.asarray(cam.position, dtype=float) / UNITS[units]) ** 2)))
    if distance > MAX_DISTANCE_M:
        shown = ", ".join(f"{x:g}" for x in cam.position)
        raise where.error(
            f"position ({shown}) {units} is {distance:,.0f} m from the lab's origin",
            f"a camera within {MAX_DISTANCE_M:,.0f} m of the origin (is the file's unit {units}?)",
        )
    lo, hi = FOV_RANGE_DEG
    for axis, focal, size in zip(("horizontal", "vertical"), cam.focal_px, cam.sensor_px):
        if not size <= MAX_SENSOR_PX:
            raise where.error(
                f"the sensor is {size:g} px {'wide' if axis == 'horizontal' else 'high'}",
                f"a sensor of at most {MAX_SENSOR_PX:,.0f} px a side",
            )
        fov = math.degrees(2.0 * math.atan(size / (2.0 * focal)))
        if not lo <= fov <= hi:
            raise where.error(
                f"the {axis} focal length {focal:g} px on a {size:g} px sensor gives a field of view of {fov:.3g}°",
                f"a focal length that gives {lo:g}° to {hi:g}° (from {size / (2 * math.tan(math.radians(hi) / 2)):.4g} to "
                f"{size / (2 * math.tan(math.radians(lo) / 2)):.4g} px on this sensor)",
            )
    if cam.residual_mm == cam.residual_mm and not 0 <= cam.residual_mm <= MAX_RESIDUAL_MM:
        raise where.error(f"a 3-D residual of {cam.residual_mm:g} mm", f"a residual from 0 to {MAX_RESIDUAL_MM:g} mm")
    if cam.residual_px == cam.residual_px and not 0 <= cam.residual_px <= MAX_SENSOR_PX:
        raise where.error(f"an image residual of {cam.residual_px:g} px", f"a residual from 0 to {MAX_SENSOR_PX:,.0f} px")


def flag(elem, attr: str, default: bool = True) -> bool:
    """A boolean attribute: ``1``/``true``/``yes`` or ``0``/``false``/``no`` (else ``default``)."""
    raw = (elem.get(attr) or "").strip().lower()
    if raw in ("1", "true", "yes", "on"):
        return True
    if raw in ("0", "false", "no", "off"):
        return False
    return default


def check_rotation(matrix: np.ndarray, attr: str, where: Where) -> np.ndarray:
    """``matrix`` if it is a rotation (orthonormal within 1e-3, determinant +1)."""
    off = float(np.abs(matrix @ matrix.T - np.eye(3)).max())
    if off > 1e-3:
        raise where.error(f"{attr} is not a rotation matrix (R Rᵀ differs from I by {off:.3g})", "an orthonormal 3 x 3 matrix")
    if np.linalg.det(matrix) < 0:
        raise where.error(f"{attr} is a reflection (determinant -1), not a rotation", "a rotation matrix (determinant +1)")
    return matrix


def quaternion_matrix(q: tuple[float, float, float, float], attr: str, where: Where) -> np.ndarray:
    """The rotation matrix of a quaternion given as (x, y, z, w), normalised.

    The matrix rotates vectors actively (``R @ v``), as SciPy's ``Rotation.from_quat``.
    """
    x, y, z, w = q
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if n < 1e-9:
        raise where.error(f"{attr} is the zero quaternion", "a unit quaternion x y z w")
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


# ----------------------------------------------------------------------------- axes


def up_rotation(source_up: str, up: str) -> np.ndarray:
    """The rotation taking a file's axes with ``source_up`` up to a lab's with ``up`` up.

    The identity when they agree; otherwise a quarter turn about the third axis, the one
    that turns ``source_up`` into ``up`` and leaves that third axis where it is.  For
    Motive's Y-up files read into a Z-up lab that is +90° about x:
    ``(x, y, z) -> (x, -z, y)`` (Motive's own "Z up" export does the same).

    >>> up_rotation("y", "z").astype(int).tolist()
    [[1, 0, 0], [0, 0, -1], [0, 1, 0]]
    >>> (up_rotation("z", "y") @ [0, 0, 1]).astype(int).tolist()
    [0, 1, 0]
    """
    a, b = "xyz".index(source_up), "xyz".index(up)
    if a == b:
        return np.eye(3)
    ea, eb = np.eye(3)[a], np.eye(3)[b]
    k = np.cross(ea, eb)  # unit: the two axes are orthogonal
    skew = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + skew + skew @ skew  # Rodrigues at 90°: sin = 1, 1 - cos = 1
