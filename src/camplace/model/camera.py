"""Cameras (position, aim, lens), their rotations, and a layout of cameras."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from camplace.config import schema
from camplace.model.arrays import ArrayEq, frozen_array
from camplace.model.geometry import AXES, horizontal_axes
from camplace.model.results import LayoutInfo


@dataclass(frozen=True, eq=False)
class Camera(ArrayEq):
    """One camera: where it is and, once solved, how well it sits.

    ``position`` [m] in lab coordinates; ``surface`` the name of the surface it is mounted
    on ('' if free-standing); ``kept`` marks a camera that stays where the lab has it.
    ``score`` is its occlusion cost (NaN if not evaluated).

    The camera model (all optional; None means "the lab's default"):
    ``aim`` (3,) a point [m] the optical axis passes through (None: the layout's target);
    ``rotation`` (3, 3) camera-to-lab rotation whose columns are the image's right, down
    and optical axes, as a calibration gives it (it overrides ``aim`` and fixes the roll);
    ``fov_deg`` the full horizontal and vertical field of view [degrees];
    ``max_range`` [m] beyond which the camera sees no marker;
    ``residual_mm`` the calibration's 3-D residual [mm] (NaN when not from a calibration);
    ``ray_error_deg`` the angular error of its rays [degrees] (NaN: the lab's
    ``camera.ray_error_px``), from a calibration's image residual where it has one;
    ``roll_deg`` the turn [degrees] about the optical axis when there is no ``rotation``
    (0: image rows parallel to the floor; see :func:`look_rotation`).

    :meth:`orientation` gives the camera-to-lab rotation the visibility test uses:
    ``rotation`` when given, else the camera aimed at ``aim`` (or the target) with
    ``roll_deg``.
    """

    name: str
    position: np.ndarray
    surface: str = schema.default("cameras[].surface")
    kept: bool = schema.default("cameras[].keep")
    score: float = float("nan")
    percentile: float = float("nan")
    aim: np.ndarray | None = None
    rotation: np.ndarray | None = None
    fov_deg: tuple[float, float] | None = None
    max_range: float | None = None
    residual_mm: float = float("nan")
    roll_deg: float = 0.0
    ray_error_deg: float = float("nan")

    def __post_init__(self):
        object.__setattr__(self, "position", frozen_array(self.position, shape=(3,)))
        if self.aim is not None:
            object.__setattr__(self, "aim", frozen_array(self.aim, shape=(3,)))
        if self.rotation is not None:
            object.__setattr__(self, "rotation", frozen_array(self.rotation, shape=(3, 3)))
        if self.fov_deg is not None:
            object.__setattr__(self, "fov_deg", tuple(float(v) for v in self.fov_deg))
            if len(self.fov_deg) != 2:
                raise ValueError(f"fov_deg must be (horizontal, vertical), got {self.fov_deg}")
        if self.max_range is not None:
            object.__setattr__(self, "max_range", float(self.max_range))
        object.__setattr__(self, "roll_deg", float(self.roll_deg))
        object.__setattr__(self, "ray_error_deg", float(self.ray_error_deg))

    @property
    def has_model(self) -> bool:
        """True when any part of the camera model is given (aim, rotation, roll, field of
        view or range): what reports show per camera."""
        return (
            self.aim is not None
            or self.rotation is not None
            or self.fov_deg is not None
            or self.max_range is not None
            or self.roll_deg != 0.0
        )

    def orientation(self, target=None, up: str = "z") -> np.ndarray:
        """The (3, 3) camera-to-lab rotation (columns: image right, image down, optical
        axis): ``rotation`` when given, else :func:`look_rotation` towards ``aim`` (or
        ``target`` [m] when the camera has no aim) with ``roll_deg``.

        Raises
        ------
        ValueError
            Without a rotation, an aim or a target, or when the camera sits on the point
            it should look at.
        """
        if self.rotation is not None:
            return np.array(self.rotation)
        point = self.aim if self.aim is not None else target
        if point is None:
            raise ValueError(f"camera {self.name}: no rotation, aim or target to orient it by")
        return look_rotation(self.position, point, up, self.roll_deg)

    def optical_axis(self, target=None, up: str = "z") -> np.ndarray:
        """The unit vector the camera looks along [-] (the last column of :meth:`orientation`)."""
        return self.orientation(target, up)[:, 2]


@dataclass(frozen=True, eq=False)
class CameraModel(ArrayEq):
    """The lab-wide default camera model (the lab file's ``camera:`` section): used for
    candidate positions and for every camera that has none of its own.

    ``fov_deg``: full horizontal and vertical field of view [degrees]; by default the
    schema's lens (:data:`camplace.config.schema.DEFAULT_LENS`, a camera has a lens),
    None: every direction (the paper's all-seeing camera, ``camera: {fov: none}``);
    ``max_range`` [m] beyond which no marker is seen (None: no limit);
    ``ray_error_px`` a marker's image-centre error [px] and ``resolution_px`` the pixels
    across the horizontal field of view, which make it an angle (the ray-error model of
    the predicted trajectory jumps, :mod:`camplace.visibility.jumps`).  Candidates and
    cameras without an aim look at the target with roll 0.

    >>> CameraModel().fov_deg, CameraModel(fov_deg=None).is_set
    ((44.8, 33.7), False)
    """

    fov_deg: tuple[float, float] | None = schema.default("camera.fov")
    max_range: float | None = schema.default("camera.max_range")
    ray_error_px: float = schema.default("camera.ray_error_px")
    resolution_px: float = schema.default("camera.resolution_px")

    def __post_init__(self):
        if self.fov_deg is not None:
            object.__setattr__(self, "fov_deg", tuple(float(v) for v in self.fov_deg))
        if self.max_range is not None:
            object.__setattr__(self, "max_range", float(self.max_range))
        object.__setattr__(self, "ray_error_px", float(self.ray_error_px))
        object.__setattr__(self, "resolution_px", float(self.resolution_px))

    @property
    def is_set(self) -> bool:
        return self.fov_deg is not None or self.max_range is not None


def fov_from_lens(focal_px, sensor_px) -> tuple[float, float]:
    """Full horizontal and vertical field of view [degrees] of a pinhole camera with focal
    lengths ``focal_px`` (fx, fy) [px] and a sensor of ``sensor_px`` (width, height) [px]:
    ``2 atan(size / (2 focal))``.

    >>> [round(a, 3) for a in fov_from_lens((1000, 1000), (2000, 1000))]
    [90.0, 53.13]
    """
    (fx, fy), (width, height) = focal_px, sensor_px
    return (
        math.degrees(2.0 * math.atan(float(width) / (2.0 * float(fx)))),
        math.degrees(2.0 * math.atan(float(height) / (2.0 * float(fy)))),
    )


def _level_frame(up: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Lab unit vectors of the two horizontal axes (right-handed order) and the up axis."""
    k = AXES.index(up)
    h1, h2 = horizontal_axes(up)
    e = np.eye(3)
    return e[h1], e[h2], e[k]


def pan_tilt_rotation(pan_deg: float, tilt_deg: float, roll_deg: float = 0.0, up: str = "z") -> np.ndarray:
    """The (3, 3) camera-to-lab rotation of a camera aimed by pan, tilt and roll.

    Parameters
    ----------
    pan_deg : float
        Direction of the optical axis about the up axis [degrees], counter-clockwise from
        the first horizontal axis towards the second (``x`` towards ``y`` in a Z-up lab;
        the report's ``pan_deg``).
    tilt_deg : float
        Elevation of the optical axis above the horizontal [degrees], negative looking
        down (the report's ``tilt_deg``), in [-90, 90].
    roll_deg : float
        Turn about the optical axis [degrees]: 0 keeps the image's rows (its x axis)
        parallel to the floor, the image upright; positive turns the camera clockwise as
        seen from behind it (the right-hand rule about the optical axis).
    up : {'x', 'y', 'z'}
        The lab's up axis.

    Returns
    -------
    (3, 3) ndarray
        Columns: image right, image down, optical axis, in lab coordinates.

    >>> np.round(pan_tilt_rotation(0.0, 0.0), 6).tolist()  # looking along +x, Z up
    [[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]
    """
    pan, tilt, roll = (math.radians(float(a)) for a in (pan_deg, tilt_deg, roll_deg))
    a, b, k = _level_frame(up)
    axis = math.cos(tilt) * (math.cos(pan) * a + math.sin(pan) * b) + math.sin(tilt) * k
    # Roll 0: the image's x axis is horizontal, to the right of the horizontal heading,
    # whatever the tilt (so that a camera looking straight down still has a defined roll).
    right0 = math.sin(pan) * a - math.cos(pan) * b
    down0 = np.cross(axis, right0)
    right = math.cos(roll) * right0 + math.sin(roll) * down0
    down = -math.sin(roll) * right0 + math.cos(roll) * down0
    return np.column_stack([right, down, axis])


def look_rotation(position, aim, up: str = "z", roll_deg: float = 0.0) -> np.ndarray:
    """The (3, 3) camera-to-lab rotation of a camera at ``position`` [m] looking at ``aim``
    [m] with ``roll_deg`` (:func:`pan_tilt_rotation`'s roll; a camera looking straight up
    or down takes pan 0).

    Raises
    ------
    ValueError
        When ``aim`` is (within 1e-9 m) the camera's position.
    """
    d = np.asarray(aim, dtype=float) - np.asarray(position, dtype=float)
    k = AXES.index(up)
    h1, h2 = horizontal_axes(up)
    if not np.all(np.isfinite(d)):
        raise ValueError(f"the aim {np.asarray(aim).tolist()} or the position is not finite; cannot aim at it")
    if not np.linalg.norm(d) > 1e-9:
        raise ValueError(f"the aim {np.asarray(aim).tolist()} is the camera's position; cannot aim at it")
    pan = math.degrees(math.atan2(d[h2], d[h1]))
    tilt = math.degrees(math.atan2(d[k], math.hypot(d[h1], d[h2])))
    return pan_tilt_rotation(pan, tilt, roll_deg, up)


def rotation_angles(rotation, up: str = "z") -> tuple[float, float, float]:
    """(pan, tilt, roll) [degrees] of a camera-to-lab rotation, the inverse of
    :func:`pan_tilt_rotation` (pan in (-180, 180], roll in (-180, 180]; a camera looking
    straight up or down takes pan 0 and carries its heading in the roll).

    >>> [round(x, 9) + 0.0 for x in rotation_angles(pan_tilt_rotation(30.0, -20.0, 5.0))]
    [30.0, -20.0, 5.0]
    """
    r = np.asarray(rotation, dtype=float)
    axis = r[:, 2]
    k = AXES.index(up)
    h1, h2 = horizontal_axes(up)
    pan = math.atan2(axis[h2], axis[h1])
    tilt = math.atan2(axis[k], math.hypot(axis[h1], axis[h2]))
    level = pan_tilt_rotation(math.degrees(pan), math.degrees(tilt), 0.0, up)
    right = r[:, 0]
    roll = math.atan2(float(right @ level[:, 1]), float(right @ level[:, 0]))
    return math.degrees(pan), math.degrees(tilt), math.degrees(roll)


@dataclass(frozen=True, eq=False)
class Layout(ArrayEq):
    """A set of cameras and, when it came from the optimiser or was scored, how it was
    found or scored (``info``; a layout read from a file has what the file records)."""

    cameras: tuple[Camera, ...]
    target: np.ndarray | None = None
    name: str = ""
    info: LayoutInfo | None = None

    def __post_init__(self):
        object.__setattr__(self, "cameras", tuple(self.cameras))
        if self.target is not None:
            object.__setattr__(self, "target", frozen_array(self.target, shape=(3,)))

    def __len__(self) -> int:
        return len(self.cameras)

    @property
    def positions(self) -> np.ndarray:
        return np.array([c.position for c in self.cameras]).reshape(-1, 3)


# ----------------------------------------------------------------------------- the lab
