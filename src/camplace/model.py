"""Plain data types that cross module boundaries.

Frozen dataclasses of NumPy arrays and scalars: no I/O and no heavy imports here.
Lengths are metres, angles degrees (radians only inside kernels).

Geometry conventions
--------------------
The room (laboratory volume) and the optional capture volume are axis-aligned boxes in
the C3D's own lab coordinates.  ``up`` names the vertical axis (``"z"`` for most labs,
``"y"`` for Y-up data).  A box has six surfaces: ``floor`` and ``ceiling`` (the faces at
the low and high end of the up axis) and four walls named by their axis and end, e.g.
``x_min``, ``x_max``, ``y_min``, ``y_max`` for a Z-up lab.

A box's faces are described once, by :class:`Face` (:meth:`Box.face`, :meth:`Box.faces`):
the axis it is normal to, its side (``min``/``max``), its plane coordinate, its inward
normal and its in-plane axes.  Every module that needs a face's plane, side or normal
(the surface grids, the candidates' setback, the installer's offsets, the unfolded map
picture) asks it, rather than working it out from the name.

Each surface is a grid of square cells of side ``cell``.  Cell (row, col) has its centre at
``origin + (col + 0.5) * cell * u + (row + 0.5) * cell * v``.  For the floor and ceiling,
``u`` and ``v`` are the two horizontal axes in right-handed order (``x`` then ``y`` for a
Z-up lab); for a wall, ``u`` is the other horizontal axis and ``v`` is up.  The grid
covers the face from ``origin``; when the face length is not a whole number of cells the
last column (row) overhangs the face by less than one cell.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from camplace import schema
from camplace.errors import ConfigError

AXES = "xyz"

#: The two faces across the up axis; the other four faces of a box are its walls.
FLOOR, CEILING = "floor", "ceiling"

#: Prefix of the surface names of the capture volume (``volume.floor`` ...).
VOLUME_PREFIX = "volume."


def _frozen_array(a, dtype=np.float64, shape=None) -> np.ndarray:
    arr = np.array(a, dtype=dtype, copy=True)
    if shape is not None and arr.shape != shape:
        raise ValueError(f"expected an array of shape {shape}, got {arr.shape}")
    arr.setflags(write=False)
    return arr


def _equal(a, b) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return isinstance(a, np.ndarray) and isinstance(b, np.ndarray) and np.array_equal(a, b, equal_nan=a.dtype.kind == "f")
    if isinstance(a, (tuple, list)) and isinstance(b, (tuple, list)):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_equal(a[k], b[k]) for k in a)
    if isinstance(a, float) and isinstance(b, float) and a != a and b != b:
        return True  # NaN means "not evaluated" in both
    return bool(a == b)


class _ArrayEq:
    """Value equality for dataclasses holding NumPy arrays (field by field, arrays by
    content).  Instances are not hashable: they hold arrays."""

    __hash__ = None  # type: ignore[assignment]

    def __eq__(self, other):
        if other.__class__ is not self.__class__:
            return NotImplemented
        from dataclasses import fields

        return all(_equal(getattr(self, f.name), getattr(other, f.name)) for f in fields(self))


def horizontal_axes(up: str) -> tuple[int, int]:
    """Indices of the two horizontal axes in right-handed order for the ``up`` axis.

    >>> horizontal_axes("z"), horizontal_axes("y")
    ((0, 1), (2, 0))
    """
    k = AXES.index(up)
    return (k + 1) % 3, (k + 2) % 3


def surface_names(up: str = "z") -> tuple[str, ...]:
    """Names of a box's six surfaces for the ``up`` axis, in :meth:`Box.surfaces` order:
    floor, ceiling, then the walls of the first and second horizontal axes.

    >>> surface_names("y")
    ('floor', 'ceiling', 'z_min', 'z_max', 'x_min', 'x_max')
    """
    return (FLOOR, CEILING) + wall_names(up)


def wall_names(up: str = "z") -> tuple[str, ...]:
    """The four walls of a box with the given up axis, named by axis and end.

    >>> wall_names("z")
    ('x_min', 'x_max', 'y_min', 'y_max')
    """
    return tuple(f"{AXES[h]}_{end}" for h in horizontal_axes(up) for end in ("min", "max"))


SURFACE_NAMES_Z_UP = surface_names("z")


def face_axis(name: str, up: str = "z") -> tuple[int, str]:
    """(index of the axis the face is normal to, ``"min"`` or ``"max"``) of a face name.

    Raises ValueError for a name that is not one of :func:`surface_names` ``(up)``.

    >>> face_axis("ceiling", "y"), face_axis("x_min", "y")
    ((1, 'max'), (0, 'min'))
    """
    k = AXES.index(up)
    if name == FLOOR:
        return k, "min"
    if name == CEILING:
        return k, "max"
    if name in wall_names(up):
        axis, end = name.split("_")
        return AXES.index(axis), end
    raise ValueError(f"{name!r} is not a surface of a {up.upper()}-up box; expected one of {', '.join(surface_names(up))}")


# ----------------------------------------------------------------------------- geometry


@dataclass(frozen=True, eq=False)
class Box(_ArrayEq):
    """An axis-aligned box [m]: ``lo`` and ``hi`` corners, (3,) arrays, ``lo < hi``."""

    lo: np.ndarray
    hi: np.ndarray

    def __post_init__(self):
        object.__setattr__(self, "lo", _frozen_array(self.lo, shape=(3,)))
        object.__setattr__(self, "hi", _frozen_array(self.hi, shape=(3,)))
        if not np.all(self.hi > self.lo):
            raise ValueError(f"box corners must satisfy lo < hi, got lo={self.lo}, hi={self.hi}")

    @property
    def size(self) -> np.ndarray:
        return self.hi - self.lo

    @property
    def centre(self) -> np.ndarray:
        return 0.5 * (self.lo + self.hi)

    def contains(self, points: np.ndarray, tol: float = 0.0) -> np.ndarray:
        """Boolean mask of the points (..., 3) inside the box grown by ``tol`` [m]."""
        p = np.asarray(points, dtype=float)
        return np.all((p >= self.lo - tol) & (p <= self.hi + tol), axis=-1)

    def face(self, name: str, up: str = "z") -> "Face":
        """The face ``name`` (``floor``, ``ceiling``, ``x_min`` ...; no ``volume.`` prefix)
        of the box with vertical axis ``up``.  ValueError for an unknown name."""
        axis, side = face_axis(name, up)
        k = AXES.index(up)
        h1, h2 = horizontal_axes(up)
        if axis == k:
            u_axis, v_axis = h1, h2
        else:
            # a wall: along it the other horizontal axis, then up
            u_axis, v_axis = (h2 if axis == h1 else h1), k
        level = float(self.lo[axis] if side == "min" else self.hi[axis])
        origin = [float(x) for x in self.lo]
        origin[axis] = level
        return Face(
            name=name,
            axis=axis,
            side=side,
            level=level,
            u_axis=u_axis,
            v_axis=v_axis,
            origin=tuple(origin),
            length_u=float(self.hi[u_axis] - self.lo[u_axis]),
            length_v=float(self.hi[v_axis] - self.lo[v_axis]),
        )

    def faces(self, up: str = "z") -> tuple["Face", ...]:
        """The six faces of the box, in :func:`surface_names` order."""
        return tuple(self.face(name, up) for name in surface_names(up))

    def surfaces(self, cell: float, up: str = "z", prefix: str = "") -> tuple["Surface", ...]:
        """The six surfaces of the box as grids of ``cell`` [m] square cells.

        Order: floor, ceiling, then the walls of the first and second horizontal axes
        (``x_min, x_max, y_min, y_max`` for a Z-up lab).
        """
        return tuple(face.surface(cell, prefix) for face in self.faces(up))


@dataclass(frozen=True)
class Face:
    """One face of an axis-aligned :class:`Box`: where its plane is and which way the box
    lies from it.  Made by :meth:`Box.face`; hashable (scalars only).

    Attributes
    ----------
    name : str
        ``floor``, ``ceiling`` or a wall (``x_min`` ...).
    axis : int
        Index (0, 1, 2 for x, y, z) of the axis the face is normal to.
    side : {'min', 'max'}
        Which end of that axis the face closes: the box lies on the high side of a
        ``min`` face and on the low side of a ``max`` face.
    level : float
        Coordinate of the face's plane along ``axis`` [m].
    u_axis, v_axis : int
        Axes along the columns and the rows of its surface grid: the two horizontal axes
        in right-handed order for the floor and ceiling; for a wall, the other
        horizontal axis, then up.
    origin : (float, float, float)
        The face's corner with the lowest coordinates [m]: where its grid starts.
    length_u, length_v : float
        The face's extent along ``u_axis`` and ``v_axis`` [m].
    """

    name: str
    axis: int
    side: str
    level: float
    u_axis: int
    v_axis: int
    origin: tuple[float, float, float]
    length_u: float
    length_v: float

    @property
    def sign(self) -> int:
        """+1 when the box lies towards higher coordinates along ``axis``, else -1."""
        return 1 if self.side == "min" else -1

    @property
    def inward(self) -> np.ndarray:
        """Unit normal (3,) pointing into the box."""
        n = np.zeros(3)
        n[self.axis] = self.sign
        return n

    @property
    def u(self) -> np.ndarray:
        """Unit vector (3,) along the grid's columns."""
        return np.eye(3)[self.u_axis]

    @property
    def v(self) -> np.ndarray:
        """Unit vector (3,) along the grid's rows."""
        return np.eye(3)[self.v_axis]

    @property
    def is_wall(self) -> bool:
        """True for the four faces that are neither floor nor ceiling."""
        return self.name not in (FLOOR, CEILING)

    def distance(self, points) -> np.ndarray:
        """Signed distance [m] of the points (..., 3) from the face's plane, positive on the
        box's side (in front of the face)."""
        p = np.asarray(points, dtype=float)
        return self.sign * (p[..., self.axis] - self.level)

    def surface(self, cell: float, prefix: str = "") -> "Surface":
        """The face as a grid of ``cell`` [m] square cells, named ``prefix + name``."""
        return _surface(prefix + self.name, np.array(self.origin), self.u, self.v, self.length_u, self.length_v, cell)


def _n_cells(length: float, cell: float) -> int:
    # A face that is a whole number of cells long (up to rounding) gets exactly that many.
    return max(1, int(np.ceil(length / cell - 1e-6)))


def _surface(name, origin, u, v, len_u, len_v, cell) -> "Surface":
    return Surface(name=name, origin=origin, u=u, v=v, cell=cell, shape=(_n_cells(len_v, cell), _n_cells(len_u, cell)))


@dataclass(frozen=True, eq=False)
class Surface(_ArrayEq):
    """A planar grid of square cells.

    Attributes
    ----------
    name : str
        ``floor``, ``ceiling``, ``x_min`` ... (``volume.floor`` ... for the capture volume).
    origin : (3,) ndarray
        Corner of cell (0, 0) [m].
    u, v : (3,) ndarray
        Unit vectors along the columns and the rows.
    cell : float
        Cell side [m].
    shape : (int, int)
        Number of (rows, cols).
    """

    name: str
    origin: np.ndarray
    u: np.ndarray
    v: np.ndarray
    cell: float
    shape: tuple[int, int]

    def __post_init__(self):
        object.__setattr__(self, "origin", _frozen_array(self.origin, shape=(3,)))
        object.__setattr__(self, "u", _frozen_array(self.u, shape=(3,)))
        object.__setattr__(self, "v", _frozen_array(self.v, shape=(3,)))
        object.__setattr__(self, "cell", float(self.cell))
        object.__setattr__(self, "shape", (int(self.shape[0]), int(self.shape[1])))
        if not self.cell > 0:
            raise ValueError(f"cell must be positive, got {self.cell}")

    @property
    def normal(self) -> np.ndarray:
        return np.cross(self.u, self.v)

    @property
    def extent(self) -> tuple[float, float]:
        """Length covered along ``u`` and along ``v`` [m]."""
        return self.shape[1] * self.cell, self.shape[0] * self.cell

    def cell_centres(self, rows=None, cols=None) -> np.ndarray:
        """Centres [m] of the cells, shape (rows, cols, 3) (or of the given index arrays)."""
        if rows is None and cols is None:
            rows, cols = np.meshgrid(np.arange(self.shape[0]), np.arange(self.shape[1]), indexing="ij")
        rows = np.asarray(rows, dtype=float)
        cols = np.asarray(cols, dtype=float)
        c = self.cell
        return (
            self.origin
            + ((cols + 0.5) * c)[..., None] * self.u
            + ((rows + 0.5) * c)[..., None] * self.v
        )

    def locate(self, point) -> tuple[float, float, float]:
        """Where ``point`` (3,) [m] is relative to the grid: (distance [m] from it to the
        grid's rectangle, and the coordinates [m] along ``u`` and ``v`` of its foot in the
        plane, from ``origin``)."""
        d = np.asarray(point, dtype=float) - self.origin
        a, b = float(d @ self.u), float(d @ self.v)
        n = self.normal / np.linalg.norm(self.normal)
        ext_u, ext_v = self.extent
        out_a = max(0.0, -a, a - ext_u)
        out_b = max(0.0, -b, b - ext_v)
        return float(np.sqrt((d @ n) ** 2 + out_a**2 + out_b**2)), a, b

    def to_cell(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(row, col) indices of the cells under the points (..., 3) (not clipped)."""
        d = np.asarray(points, dtype=float) - self.origin
        return np.floor(d @ self.v / self.cell).astype(int), np.floor(d @ self.u / self.cell).astype(int)


# ----------------------------------------------------------------------------- markers


@dataclass(frozen=True, eq=False)
class Trial(_ArrayEq):
    """Marker trajectories of one recording, ready for the ray projection method.

    Attributes
    ----------
    name : str
        Short name (the file stem).
    source : str
        Path the trial was read from ('' if built in memory).
    labels : tuple of str
        Marker labels, unique, one per column of ``positions``.
    positions : (n_frames, n_markers, 3) ndarray
        Marker centres [m] in lab coordinates; NaN where the marker is missing.
    rate : float
        Frame rate [Hz].
    frames : (n_frames,) ndarray of int
        Index of each kept frame in the file (0 = first frame stored).
    radius : (n_markers,) ndarray
        Marker radius [m] of each marker.
    excluded : tuple of (str, str)
        Labels left out, with the reason.
    units : str
        ``POINT:UNITS`` as the file gave it.
    camera_mask : (n_frames, n_markers) ndarray of uint8, or None
        Cameras that contributed (bit 0 = camera 1), decoded from the C3D fourth word, or
        None when the file carries no usable mask.
    """

    name: str
    labels: tuple[str, ...]
    positions: np.ndarray
    rate: float
    frames: np.ndarray
    radius: np.ndarray
    source: str = ""
    excluded: tuple[tuple[str, str], ...] = ()
    units: str = "m"
    camera_mask: np.ndarray | None = None
    first_frame: int = 1

    def __post_init__(self):
        pos = _frozen_array(self.positions)
        if pos.ndim != 3 or pos.shape[2] != 3:
            raise ValueError(f"positions must have shape (n_frames, n_markers, 3), got {pos.shape}")
        object.__setattr__(self, "positions", pos)
        object.__setattr__(self, "labels", tuple(self.labels))
        if len(self.labels) != pos.shape[1]:
            raise ValueError(f"{len(self.labels)} labels for {pos.shape[1]} markers")
        object.__setattr__(self, "frames", _frozen_array(self.frames, dtype=np.int64, shape=(pos.shape[0],)))
        radius = np.broadcast_to(np.asarray(self.radius, dtype=float), (pos.shape[1],))
        object.__setattr__(self, "radius", _frozen_array(radius))
        if self.camera_mask is not None:
            object.__setattr__(self, "camera_mask", _frozen_array(self.camera_mask, dtype=np.uint8, shape=pos.shape[:2]))
        object.__setattr__(self, "rate", float(self.rate))

    @property
    def n_frames(self) -> int:
        return self.positions.shape[0]

    @property
    def n_markers(self) -> int:
        return self.positions.shape[1]

    @property
    def valid(self) -> np.ndarray:
        """(n_frames, n_markers) bool: the marker was seen in that frame."""
        return np.all(np.isfinite(self.positions), axis=-1)


@dataclass(frozen=True, eq=False)
class Cones(_ArrayEq):
    """Occlusion cones: a camera inside cone k is blind to what it hides.

    Attributes
    ----------
    apex : (n, 3) ndarray
        Apex [m].
    axis : (n, 3) ndarray
        Unit axis (the nappe that counts opens along it).
    cos_half : (n,) ndarray
        Cosine of the half-angle, in (0, 1].
    """

    apex: np.ndarray
    axis: np.ndarray
    cos_half: np.ndarray

    def __post_init__(self):
        apex = np.ascontiguousarray(self.apex, dtype=np.float64).reshape(-1, 3)
        axis = np.ascontiguousarray(self.axis, dtype=np.float64).reshape(-1, 3)
        cos_half = np.ascontiguousarray(self.cos_half, dtype=np.float64).reshape(-1)
        if not (len(apex) == len(axis) == len(cos_half)):
            raise ValueError("apex, axis and cos_half must have the same length")
        for name, a in (("apex", apex), ("axis", axis), ("cos_half", cos_half)):
            a.setflags(write=False)
            object.__setattr__(self, name, a)

    def __len__(self) -> int:
        return len(self.cos_half)


# ----------------------------------------------------------------------------- maps


#: The kinds of event an occlusion map counts, one layer each: ``merges`` (the paper's
#: cones: a marker merged with or hidden behind another), ``body`` (one event per frame,
#: marker and body segment whose shadow holds the cell centre) and ``obstacles`` (one per
#: frame, marker and obstacle).  Their order is the order maps and reports give them.
LAYERS = ("merges", "body", "obstacles")


def check_layers(layers, what: str = "--layers") -> tuple[str, ...]:
    """Layer names as given (a comma-separated string or a sequence) -> a tuple in
    :data:`LAYERS` order; a one-line :class:`ConfigError` for an unknown or empty one."""
    if isinstance(layers, str):
        layers = layers.split(",")
    try:
        items = [str(x).strip() for x in layers]
    except TypeError:
        raise ConfigError(f"{what}: {layers!r} is not a list of layers; expected some of {', '.join(LAYERS)}") from None
    items = [x for x in items if x]
    for x in items:
        if x not in LAYERS:
            raise ConfigError(f"{what}: {x!r} is not a layer; expected some of {', '.join(LAYERS)} (comma-separated)")
    if not items:
        raise ConfigError(f"{what}: no layer given; expected some of {', '.join(LAYERS)} (comma-separated)")
    return tuple(k for k in LAYERS if k in items)


@dataclass(frozen=True, eq=False)
class SurfaceMap(_ArrayEq):
    """Occlusion on one surface, layer by layer.

    Attributes
    ----------
    surface : Surface
    counts : (rows, cols) ndarray of int64
        Events at each cell centre, summed over the counted layers (see
        :attr:`OcclusionMap.layers`) and over all trials: what is drawn and optimised.
        With the ``merges`` layer alone, the number of cones whose nappe contains the
        cell centre (the paper's map).
    occlusion : (rows, cols) ndarray of float64
        The weighted composite of the counted layers: ``sum_t w_t * counts_t`` (divided
        by each trial's frame count when normalised).  Equal to ``counts`` by default.
    layers : mapping of str to (rows, cols) ndarray of int64
        The events of each kind of :data:`LAYERS` that was computed (``merges``,
        ``body``, ``obstacles``); default ``{"merges": counts}`` (a map of the paper's
        method).  May hold more layers than are counted.
    layer_occlusion : mapping of str to (rows, cols) ndarray of float64
        The weighted composite of each layer; default the layers themselves when
        ``layers`` is given, ``{"merges": occlusion}`` otherwise.
    """

    surface: Surface
    counts: np.ndarray
    occlusion: np.ndarray
    layers: Mapping[str, np.ndarray] | None = None
    layer_occlusion: Mapping[str, np.ndarray] | None = None

    def __post_init__(self):
        shape = self.surface.shape
        object.__setattr__(self, "counts", _frozen_array(self.counts, dtype=np.int64, shape=shape))
        object.__setattr__(self, "occlusion", _frozen_array(self.occlusion, dtype=np.float64, shape=shape))
        layers, occ = self.layers, self.layer_occlusion
        if layers is None:
            layers = {"merges": self.counts}
            occ = {"merges": self.occlusion} if occ is None else occ
        elif occ is None:
            occ = layers
        if set(layers) - set(LAYERS):
            raise ValueError(f"unknown layers {sorted(set(layers) - set(LAYERS))}; expected some of {LAYERS}")
        if set(occ) != set(layers):
            raise ValueError(f"layer_occlusion has layers {sorted(occ)}, layers has {sorted(layers)}; expected the same")
        order = [k for k in LAYERS if k in layers]
        object.__setattr__(self, "layers", {k: _frozen_array(layers[k], dtype=np.int64, shape=shape) for k in order})
        object.__setattr__(self, "layer_occlusion", {k: _frozen_array(occ[k], dtype=np.float64, shape=shape) for k in order})

    @classmethod
    def from_layers(cls, surface: Surface, layers: Mapping[str, np.ndarray], layer_occlusion=None, counted=None) -> "SurfaceMap":
        """A surface map whose ``counts`` and ``occlusion`` are the sums of the
        ``counted`` layers (default: all of ``layers``)."""
        counted = tuple(layers) if counted is None else tuple(counted)
        occ = layers if layer_occlusion is None else layer_occlusion
        missing = [k for k in counted if k not in layers]
        if missing:
            raise KeyError(missing[0])
        counts = np.zeros(surface.shape, dtype=np.int64)
        total = np.zeros(surface.shape, dtype=np.float64)
        for k in counted:
            counts += np.asarray(layers[k], dtype=np.int64)
            total += np.asarray(occ[k], dtype=np.float64)
        return cls(surface, counts, total, layers, occ)

    @property
    def name(self) -> str:
        return self.surface.name

    def cell_centres(self) -> np.ndarray:
        return self.surface.cell_centres()


@dataclass(frozen=True, eq=False)
class OcclusionMap(_ArrayEq):
    """Occlusion maps of a lab's surfaces, with what made them.

    ``surfaces`` maps each surface name to its :class:`SurfaceMap`, in drawing order.
    ``trials`` holds (name, source, n_frames, weight) of each trial used.
    ``path`` is the movement's centroid path [m] (n, 3), for drawing the walking
    direction, or None.  ``layers`` names the layers summed into each surface's
    ``counts`` and ``occlusion`` (default: every layer the surfaces hold; a map of the
    paper's method counts ``("merges",)``).  ``body`` is the body template of each trial
    ('' where it got no segments), ``notes`` what the user should be told about how the
    map was made (the template chosen, segments that could not be formed).
    """

    surfaces: Mapping[str, SurfaceMap]
    trials: tuple[tuple[str, str, int, float], ...]
    marker_radius: float
    n_cones: int
    normalised: bool = False
    up: str = "z"
    room: Box | None = None
    volume: Box | None = None
    version: str = ""
    path: np.ndarray | None = None
    layers: tuple[str, ...] | None = None
    body: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()

    def __post_init__(self):
        object.__setattr__(self, "surfaces", dict(self.surfaces))
        if self.path is not None:
            object.__setattr__(self, "path", _frozen_array(self.path).reshape(-1, 3))
        object.__setattr__(self, "body", tuple(self.body))
        object.__setattr__(self, "notes", tuple(self.notes))
        held = self.held_layers
        layers = held if self.layers is None else tuple(k for k in LAYERS if k in tuple(self.layers))
        if self.layers is not None and len(layers) != len(set(self.layers)):
            raise ValueError(f"unknown layers in {tuple(self.layers)}; expected some of {LAYERS}")
        for name, smap in self.surfaces.items():
            missing = [k for k in layers if k not in smap.layers]
            if missing:
                raise ValueError(f"surface {name!r} has no {missing[0]!r} layer; it holds {', '.join(smap.layers)}")
        object.__setattr__(self, "layers", layers)

    def __getitem__(self, name: str) -> SurfaceMap:
        return self.surfaces[name]

    def __iter__(self):
        return iter(self.surfaces.values())

    @property
    def max_occlusion(self) -> float:
        return max((float(s.occlusion.max()) for s in self.surfaces.values()), default=0.0)

    @property
    def held_layers(self) -> tuple[str, ...]:
        """The layers every surface holds (computed, counted or not), in :data:`LAYERS` order."""
        held = [set(s.layers) for s in self.surfaces.values()]
        common = set.intersection(*held) if held else {"merges"}
        return tuple(k for k in LAYERS if k in common)

    def with_layers(self, layers=None, what: str = "--layers") -> "OcclusionMap":
        """The same map counting only ``layers`` (names or a comma-separated string;
        None: every layer it holds): ``counts`` and ``occlusion`` re-summed.

        Raises :class:`ConfigError` (naming ``what``) for an unknown layer or one the
        map was not made with.
        """
        from dataclasses import replace

        wanted = self.held_layers if layers is None else check_layers(layers, what)
        missing = [k for k in wanted if k not in self.held_layers]
        if missing:
            raise ConfigError(
                f"{what}: the map has no {missing[0]!r} layer (it holds {', '.join(self.held_layers)}); "
                "expected one of those, or a map made with that layer"
            )
        if wanted == self.layers:
            return self
        surfaces = {
            name: SurfaceMap.from_layers(s.surface, s.layers, s.layer_occlusion, counted=wanted) for name, s in self.surfaces.items()
        }
        return replace(self, surfaces=surfaces, layers=wanted)


# ----------------------------------------------------------------------------- cameras


@dataclass(frozen=True, eq=False)
class Camera(_ArrayEq):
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

    def __post_init__(self):
        object.__setattr__(self, "position", _frozen_array(self.position, shape=(3,)))
        if self.aim is not None:
            object.__setattr__(self, "aim", _frozen_array(self.aim, shape=(3,)))
        if self.rotation is not None:
            object.__setattr__(self, "rotation", _frozen_array(self.rotation, shape=(3, 3)))
        if self.fov_deg is not None:
            object.__setattr__(self, "fov_deg", tuple(float(v) for v in self.fov_deg))
            if len(self.fov_deg) != 2:
                raise ValueError(f"fov_deg must be (horizontal, vertical), got {self.fov_deg}")
        if self.max_range is not None:
            object.__setattr__(self, "max_range", float(self.max_range))
        object.__setattr__(self, "roll_deg", float(self.roll_deg))

    @property
    def has_model(self) -> bool:
        """True when any part of the camera model is given (aim, rotation, roll, field of
        view or range): what reports show per camera."""
        return (self.aim is not None or self.rotation is not None or self.fov_deg is not None
                or self.max_range is not None or self.roll_deg != 0.0)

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
class CameraModel(_ArrayEq):
    """The lab-wide default camera model (the lab file's ``camera:`` section): used for
    candidate positions and for every camera that has none of its own.

    ``fov_deg``: full horizontal and vertical field of view [degrees] (None: every
    direction); ``max_range`` [m] beyond which no marker is seen (None: no limit).
    Candidates and cameras without an aim look at the target with roll 0.
    """

    fov_deg: tuple[float, float] | None = None
    max_range: float | None = None

    def __post_init__(self):
        if self.fov_deg is not None:
            object.__setattr__(self, "fov_deg", tuple(float(v) for v in self.fov_deg))
        if self.max_range is not None:
            object.__setattr__(self, "max_range", float(self.max_range))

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
    return tuple(math.degrees(2.0 * math.atan(float(s) / (2.0 * float(f)))) for f, s in zip(focal_px, sensor_px))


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
class Layout(_ArrayEq):
    """A set of cameras and, when it came from the optimiser, how it was found."""

    cameras: tuple[Camera, ...]
    target: np.ndarray | None = None
    name: str = ""
    solver: Mapping[str, object] = field(default_factory=dict)

    def __post_init__(self):
        object.__setattr__(self, "cameras", tuple(self.cameras))
        if self.target is not None:
            object.__setattr__(self, "target", _frozen_array(self.target, shape=(3,)))

    def __len__(self) -> int:
        return len(self.cameras)

    @property
    def positions(self) -> np.ndarray:
        return np.array([c.position for c in self.cameras]).reshape(-1, 3)


# ----------------------------------------------------------------------------- the lab


@dataclass(frozen=True, eq=False)
class Zone(_ArrayEq):
    """A region where no camera may be mounted (a door, a window, a one-way mirror).

    ``lo``/``hi`` bound it in lab coordinates [m] (use -inf/inf for an open side);
    ``surface`` restricts it to one surface ('' = any surface).
    """

    name: str
    lo: np.ndarray
    hi: np.ndarray
    surface: str = schema.default("mounting.exclude[].surface")

    def __post_init__(self):
        object.__setattr__(self, "lo", _frozen_array(self.lo, shape=(3,)))
        object.__setattr__(self, "hi", _frozen_array(self.hi, shape=(3,)))

    def contains(self, points: np.ndarray, surface: str = "") -> np.ndarray:
        p = np.asarray(points, dtype=float)
        inside = np.all((p >= self.lo) & (p <= self.hi), axis=-1)
        if self.surface and surface != self.surface:
            return np.zeros(inside.shape, dtype=bool)
        return inside


@dataclass(frozen=True, eq=False)
class SegmentSpec(_ArrayEq):
    """One body segment as a template or a lab file declares it: a capsule of ``radius``
    [m] around the straight segment between two ends, each end the mean of the listed
    markers in that frame (``from`` / ``to`` in the lab file)."""

    name: str
    start: tuple[str, ...]
    end: tuple[str, ...]
    radius: float

    def __post_init__(self):
        object.__setattr__(self, "start", tuple(self.start))
        object.__setattr__(self, "end", tuple(self.end))
        object.__setattr__(self, "radius", float(self.radius))


@dataclass(frozen=True, eq=False)
class Body(_ArrayEq):
    """The subject's body as occluder (the lab file's ``body:`` section).

    ``template``: ``"auto"`` (segments for the marker set recognised in each trial),
    ``"none"`` (no body: merges only, the paper's method) or a built-in template's name.
    ``segments``: added to the template's, replacing a template segment of the same name.
    """

    template: str = "auto"
    segments: tuple[SegmentSpec, ...] = ()

    def __post_init__(self):
        object.__setattr__(self, "segments", tuple(self.segments))


@dataclass(frozen=True, eq=False)
class Segments(_ArrayEq):
    """Body segments of one trial, frame by frame (what the body layer and the visibility
    test consume).

    Attributes
    ----------
    names : tuple of str
        (S,) segment names.
    start, end : (n_frames, S, 3) ndarray
        The two ends of each segment's axis [m]; NaN in frames where an end cannot be
        formed (one of its markers is missing): the segment is absent in that frame.
    radius : (S,) ndarray
        Capsule radius [m] of each segment, > 0.
    defines : (S, n_markers) ndarray of bool
        Marker m is one of the markers that place an end of segment s; such a marker is
        never hidden by s.
    template : str
        The template the segments came from ('' when only the lab's own segments).
    not_formed : tuple of (str, str)
        Template segments that could not be formed for this trial, with the reason
        (e.g. the missing markers).
    """

    names: tuple[str, ...]
    start: np.ndarray
    end: np.ndarray
    radius: np.ndarray
    defines: np.ndarray
    template: str = ""
    not_formed: tuple[tuple[str, str], ...] = ()

    def __post_init__(self):
        object.__setattr__(self, "names", tuple(self.names))
        start = _frozen_array(self.start)
        if start.ndim != 3 or start.shape[1:] != (len(self.names), 3):
            raise ValueError(f"start must have shape (n_frames, {len(self.names)}, 3), got {start.shape}")
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "end", _frozen_array(self.end, shape=start.shape))
        object.__setattr__(self, "radius", _frozen_array(self.radius, shape=(len(self.names),)))
        defines = np.asarray(self.defines, dtype=bool)
        if defines.ndim != 2 or defines.shape[0] != len(self.names):
            raise ValueError(f"defines must have shape ({len(self.names)}, n_markers), got {defines.shape}")
        defines = defines.copy()
        defines.setflags(write=False)
        object.__setattr__(self, "defines", defines)
        object.__setattr__(self, "not_formed", tuple(tuple(x) for x in self.not_formed))

    @property
    def n_segments(self) -> int:
        return len(self.names)

    @property
    def n_frames(self) -> int:
        return self.start.shape[0]

    @property
    def present(self) -> np.ndarray:
        """(n_frames, S) bool: both ends of the segment exist in that frame."""
        return np.all(np.isfinite(self.start), axis=-1) & np.all(np.isfinite(self.end), axis=-1)

    @classmethod
    def empty(cls, n_frames: int, n_markers: int) -> "Segments":
        """No segments (``body: {template: none}``)."""
        return cls((), np.zeros((n_frames, 0, 3)), np.zeros((n_frames, 0, 3)), np.zeros(0), np.zeros((0, n_markers), bool))


#: The kinds of static obstacle a lab file can declare.
OBSTACLE_KINDS = ("box", "cylinder")


@dataclass(frozen=True, eq=False)
class Obstacle(_ArrayEq):
    """A static obstacle in the lab (stairs, a chair, parallel bars, a pillar) [m].

    ``kind`` ``"box"``: the axis-aligned box ``lo`` .. ``hi``.  ``kind`` ``"cylinder"``: a
    cylinder of ``radius`` whose axis is parallel to coordinate axis ``axis`` (the up axis,
    index 0..2) through the centre of ``lo`` .. ``hi``, which is its bounding box (so
    ``hi - lo`` is ``2 * radius`` across the axis).

    A camera at P cannot see marker m when the straight segment from m's centre to P
    passes through the obstacle's interior.  Samples of a marker inside an obstacle are
    left out of that obstacle's shadow (the obstacle is probably mis-specified; the map
    warns once per obstacle with the count).
    """

    name: str
    kind: str
    lo: np.ndarray
    hi: np.ndarray
    radius: float = 0.0
    axis: int = 2

    def __post_init__(self):
        if self.kind not in OBSTACLE_KINDS:
            raise ValueError(f"obstacle kind {self.kind!r}; expected one of {', '.join(OBSTACLE_KINDS)}")
        object.__setattr__(self, "lo", _frozen_array(self.lo, shape=(3,)))
        object.__setattr__(self, "hi", _frozen_array(self.hi, shape=(3,)))
        object.__setattr__(self, "radius", float(self.radius))
        object.__setattr__(self, "axis", int(self.axis))

    @property
    def centre(self) -> np.ndarray:
        """(3,) centre of the bounding box [m] (a point on a cylinder's axis)."""
        return (self.lo + self.hi) / 2

    def contains(self, points: np.ndarray) -> np.ndarray:
        """(...) bool: points strictly inside the obstacle."""
        p = np.asarray(points, dtype=float)
        inside = np.all((p > self.lo) & (p < self.hi), axis=-1)
        if self.kind == "cylinder":
            off = p - self.centre
            off[..., self.axis] = 0.0
            inside &= np.einsum("...i,...i->...", off, off) < self.radius**2
        return inside


@dataclass(frozen=True, eq=False)
class Mounting(_ArrayEq):
    """Where cameras can go.

    ``surfaces``: names of the room surfaces cameras can be mounted on (empty = every wall).
    ``height``: (low, high) band [m] above the floor; None = the whole surface.
    ``spacing``: candidate grid spacing [m].  ``exclude``: zones without cameras.
    ``setback``: how far in front of the surface the camera centre sits [m].
    ``tiers``: height tiers for many cameras, each a ``(low, high)`` band [m] or
    ``"ceiling"`` (:mod:`camplace.optimise.separation`); empty = none.
    """

    surfaces: tuple[str, ...] = schema.default("mounting.surfaces")
    height: tuple[float, float] | None = schema.default("mounting.height")
    spacing: float = schema.default("mounting.spacing")
    exclude: tuple[Zone, ...] = schema.default("mounting.exclude")
    setback: float = schema.default("mounting.setback")
    tiers: tuple = schema.default("mounting.tiers")


@dataclass(frozen=True, eq=False)
class Lab(_ArrayEq):
    """Everything camplace knows about a laboratory (a lab YAML file, or the default lab).

    Attributes
    ----------
    room : Box
        The laboratory volume [m], in the C3D's coordinates.
    volume : Box or None
        The motion-capture volume [m], if given.
    up : {'x', 'y', 'z'}
        Vertical axis of the data.
    cell : float
        Map cell side [m] (default 0.01).
    max_cells : int
        Most map cells :meth:`surfaces` makes (all mapped surfaces together); above it,
        :meth:`surfaces` refuses before anything is allocated (default 500 million).
    marker_radius : float
        Default marker radius [m] (default 0.007).
    radius_overrides : tuple of (str, float)
        (label glob, radius [m]) pairs; the first that matches a label wins.
    include, exclude : tuple of str
        Label globs: markers used (empty = all real markers) and markers left out.
    frames : (start, stop, step) or None
        Python-slice frame selection applied to every trial.
    zero_is_gap : bool
        Treat samples at exactly (0, 0, 0) as gaps (Qualisys-style).
    map_volume : bool
        Also map the capture volume's surfaces.
    mounting : Mounting
    cameras : tuple of Camera
        The cameras the lab has now (``kept`` ones stay where they are when solving).
    target : (3,) ndarray or None
        Point the cameras aim at; None = capture-volume centre (or the movement's centre).
    min_separation_deg : float
        Minimum angle between adjacent cameras [degrees] (default 45).
    separation : {'azimuth', '3d'}
        How that angle is measured.
    min_sight_deg : float
        With height tiers: least angle between any two lines of sight [degrees] (15).
    objective : {'summed-occlusion', 'coverage'}
        What the solve optimises (``separation.objective``).
    min_cameras : int
        Cameras a marker needs to be reconstructed (``separation.min_cameras``, default 2).
    trial_weights : tuple of (str, float)
        (trial-name glob, weight) pairs for composite maps.
    normalise : bool
        Divide each trial's counts by its frame count in composite maps.
    camera : CameraModel
        The default camera model (field of view, range) of candidates and of cameras
        without their own (the ``camera:`` section).
    name, source : str
        Label of the lab and the file it came from ('' for the default lab).
    is_default : bool
        True when derived from the trajectories because no lab file was given.
    scheduler : str or None
        Address of a Dask scheduler that maps the trials (:mod:`camplace.parallel`);
        None = on this machine.
    """

    room: Box
    volume: Box | None = schema.default("volume")
    up: str = schema.default("up")
    cell: float = schema.default("grid.cell")
    marker_radius: float = schema.default("markers.radius")
    radius_overrides: tuple[tuple[str, float], ...] = schema.default("markers.radius_overrides")
    include: tuple[str, ...] = schema.default("markers.include")
    exclude: tuple[str, ...] = schema.default("markers.exclude")
    frames: tuple[int | None, int | None, int | None] | None = schema.default("frames")
    zero_is_gap: bool = schema.default("markers.zero_is_gap")
    map_volume: bool = schema.default("volume.map")
    mounting: Mounting = field(default_factory=Mounting)
    cameras: tuple[Camera, ...] = schema.default("cameras")
    target: np.ndarray | None = schema.default("target")
    min_separation_deg: float = schema.default("separation.min_deg")
    separation: str = schema.default("separation.measure")
    min_sight_deg: float = schema.default("separation.min_sight_deg")
    objective: str = schema.default("separation.objective")
    min_cameras: int = schema.default("separation.min_cameras")
    trial_weights: tuple[tuple[str, float], ...] = schema.default("trials.weights")
    normalise: bool = schema.default("trials.normalise")
    name: str = schema.default("name")
    source: str = ""
    is_default: bool = False
    max_cells: int = schema.default("grid.max_cells")
    body: Body = field(default_factory=Body)
    obstacles: tuple[Obstacle, ...] = ()
    camera: CameraModel = field(default_factory=CameraModel)
    scheduler: str | None = schema.default("scheduler")

    def __post_init__(self):
        if self.up not in AXES:
            raise ValueError(f"up must be one of x, y, z, got {self.up!r}")
        if self.target is not None:
            object.__setattr__(self, "target", _frozen_array(self.target, shape=(3,)))

    @property
    def floor_level(self) -> float:
        return float(self.room.lo[AXES.index(self.up)])

    def surfaces(self) -> tuple[Surface, ...]:
        """The surfaces to map: the room's six, then the capture volume's if requested.

        Raises
        ------
        ConfigError
            When they would hold more than ``max_cells`` cells (or ``cell`` is not a
            positive length): the message says how many cells and how much memory.
        """
        self.check_cells()
        out = self.room.surfaces(self.cell, self.up)
        if self.map_volume and self.volume is not None:
            out = out + self.volume.surfaces(self.cell, self.up, prefix=VOLUME_PREFIX)
        return out

    def mapped_boxes(self) -> tuple[Box, ...]:
        """The boxes whose surfaces :meth:`surfaces` maps: the room, and the capture volume
        when ``map_volume`` is set."""
        return (self.room,) + ((self.volume,) if self.map_volume and self.volume is not None else ())

    def n_cells(self) -> float:
        """How many map cells :meth:`surfaces` makes, computed without making them.

        A whole number (as a float, exact below 2**53), or ``inf`` when the count is
        beyond what a float holds.  ``cell`` must be positive.
        """
        total = 0
        for box in self.mapped_boxes():
            size = [float(x) for x in box.size]
            n = [_cells_along(x, float(self.cell)) for x in size]
            # Each pair of axes spans two faces (floor and ceiling, two opposite walls).
            total += 2 * (n[0] * n[1] + n[1] * n[2] + n[0] * n[2])
        try:
            return float(total)
        except OverflowError:  # a whole number beyond the float range
            return math.inf

    def check_cells(self, shown_cell: str | None = None) -> float:
        """Refuse a grid above ``max_cells`` cells before anything is allocated.

        ``shown_cell`` is the cell as the user wrote it (default: ``cell`` in metres).
        Returns the number of cells.
        """
        where = self.source or "the lab"
        cell = float(self.cell)
        if not (math.isfinite(cell) and cell > 0):
            raise ConfigError(f"{where}: grid.cell: {self.cell!r} is not a positive length; expected a positive number [m]")
        n = self.n_cells()
        if n > self.max_cells:
            raise ConfigError(f"{where}: grid.cell: {cells_message(n, shown_cell or _m(cell), self.map_volume and self.volume is not None)}; "
                              f"expected at most {int(self.max_cells):,} cells (grid.max_cells): use a larger grid.cell, "
                              f"or raise grid.max_cells on a machine with the memory")
        return n

    def aim_point(self) -> np.ndarray:
        """The target point: ``target``, else the capture-volume centre, else the room's
        centre at 1 m above the floor."""
        if self.target is not None:
            return np.array(self.target)
        if self.volume is not None:
            return self.volume.centre
        p = self.room.centre.copy()
        p[AXES.index(self.up)] = self.floor_level + 1.0
        return p

    def radius_of(self, label: str) -> float:
        """Marker radius [m] for ``label`` (first matching override, else the default)."""
        from fnmatch import fnmatchcase

        for pattern, r in self.radius_overrides:
            if fnmatchcase(label, pattern):
                return float(r)
        return float(self.marker_radius)


def _cells_along(length: float, cell: float):
    """Cells along one side: :func:`_n_cells` without overflow (``inf`` when huge)."""
    q = length / cell if math.isfinite(length) else math.inf
    if not math.isfinite(q):
        return math.inf
    return max(1, math.ceil(q - 1e-6))


def _m(cell: float) -> str:
    text = repr(float(cell))
    return f"{text} m"


def cells_message(n: float, shown_cell: str, with_volume: bool) -> str:
    """``<cell> makes <n> map cells on <surfaces> (about <memory>)``, for errors and warnings."""
    where = "the room's and the capture volume's surfaces" if with_volume else "the room's surfaces"
    if math.isinf(n):
        return f"{shown_cell} makes more than 1e308 map cells on {where} (more memory than any machine has)"
    return (f"{shown_cell} makes {count_text(n)} map cells on {where} (about {memory_text(n * schema.BYTES_PER_CELL)} "
            f"for the counts and the occlusion map alone)")


def count_text(n: float) -> str:
    """A count for a message: ``268,000,000``; beyond 1e15, ``2.2e+305``."""
    return f"{int(n):,}" if n < 1e15 else f"{n:.3g}"


def memory_text(n_bytes: float) -> str:
    """Bytes for a message: ``0.1 MB``, ``4.3 GB``, ``4,288 TB``; beyond a million TB, ``3.5e+303 TB``."""
    gb = n_bytes / 1e9
    if gb < 0.1:
        return f"{n_bytes / 1e6:.1f} MB"
    if gb < 1000:
        return f"{gb:.1f} GB"
    return f"{gb / 1000:,.0f} TB" if gb < 1e9 else f"{gb / 1000:.2g} TB"
