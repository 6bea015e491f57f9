"""The room's geometry: boxes, their faces and the surface grids of cells.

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

from dataclasses import dataclass

import numpy as np

from camplace.model.arrays import ArrayEq, frozen_array

AXES = "xyz"

#: The two faces across the up axis; the other four faces of a box are its walls.
FLOOR, CEILING = "floor", "ceiling"

#: Prefix of the surface names of the capture volume (``volume.floor`` ...).
VOLUME_PREFIX = "volume."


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
class Box(ArrayEq):
    """An axis-aligned box [m]: ``lo`` and ``hi`` corners, (3,) arrays, ``lo < hi``."""

    lo: np.ndarray
    hi: np.ndarray

    def __post_init__(self):
        object.__setattr__(self, "lo", frozen_array(self.lo, shape=(3,)))
        object.__setattr__(self, "hi", frozen_array(self.hi, shape=(3,)))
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

    def face(self, name: str, up: str = "z") -> Face:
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
            origin=(float(origin[0]), float(origin[1]), float(origin[2])),
            length_u=float(self.hi[u_axis] - self.lo[u_axis]),
            length_v=float(self.hi[v_axis] - self.lo[v_axis]),
        )

    def faces(self, up: str = "z") -> tuple[Face, ...]:
        """The six faces of the box, in :func:`surface_names` order."""
        return tuple(self.face(name, up) for name in surface_names(up))

    def surfaces(self, cell: float, up: str = "z", prefix: str = "") -> tuple[Surface, ...]:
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

    def surface(self, cell: float, prefix: str = "") -> Surface:
        """The face as a grid of ``cell`` [m] square cells, named ``prefix + name``."""
        return _surface(prefix + self.name, np.array(self.origin), self.u, self.v, self.length_u, self.length_v, cell)


def _n_cells(length: float, cell: float) -> int:
    # A face that is a whole number of cells long (up to rounding) gets exactly that many.
    return max(1, int(np.ceil(length / cell - 1e-6)))


def _surface(name, origin, u, v, len_u, len_v, cell) -> Surface:
    return Surface(name=name, origin=origin, u=u, v=v, cell=cell, shape=(_n_cells(len_v, cell), _n_cells(len_u, cell)))


@dataclass(frozen=True, eq=False)
class Surface(ArrayEq):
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
        object.__setattr__(self, "origin", frozen_array(self.origin, shape=(3,)))
        object.__setattr__(self, "u", frozen_array(self.u, shape=(3,)))
        object.__setattr__(self, "v", frozen_array(self.v, shape=(3,)))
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
        return self.origin + ((cols + 0.5) * c)[..., None] * self.u + ((rows + 0.5) * c)[..., None] * self.v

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
