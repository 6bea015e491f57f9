"""The lab: room, mounting, exclusion zones, the body's segments, obstacles."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from camplace.config import schema
from camplace.errors import ConfigError
from camplace.model.arrays import ArrayEq, frozen_array
from camplace.model.camera import Camera, CameraModel
from camplace.model.geometry import AXES, VOLUME_PREFIX, Box, Surface
from camplace.model.sizes import cells_along, cells_message, memory_budget, memory_text, metres_text


@dataclass(frozen=True, eq=False)
class Zone(ArrayEq):
    """A region where no camera may be mounted (a door, a window, a one-way mirror).

    ``lo``/``hi`` bound it in lab coordinates [m] (use -inf/inf for an open side);
    ``surface`` restricts it to one surface ('' = any surface).
    """

    name: str
    lo: np.ndarray
    hi: np.ndarray
    surface: str = schema.default("mounting.exclude[].surface")

    def __post_init__(self):
        object.__setattr__(self, "lo", frozen_array(self.lo, shape=(3,)))
        object.__setattr__(self, "hi", frozen_array(self.hi, shape=(3,)))

    def contains(self, points: np.ndarray, surface: str = "") -> np.ndarray:
        p = np.asarray(points, dtype=float)
        inside = np.all((p >= self.lo) & (p <= self.hi), axis=-1)
        if self.surface and surface != self.surface:
            return np.zeros(inside.shape, dtype=bool)
        return inside


@dataclass(frozen=True, eq=False)
class SegmentSpec(ArrayEq):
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
class Body(ArrayEq):
    """The subject's body as occluder (the lab file's ``body:`` section).

    ``template``: ``"auto"`` (segments for the marker set recognised in each trial),
    ``"none"`` (no body: merges only, the paper's method) or a built-in template's name.
    ``segments``: added to the template's, replacing a template segment of the same name.
    ``facing_deg``: the facing rule's widening delta [degrees]: a marker on the skin is not
    imaged by a camera whose direction from it makes more than 90 + delta degrees with
    its outward normal (:mod:`camplace.body.facing`); 0 = the tangent plane, a negative
    value turns the rule off.  ``hosts``: (marker label, segment name or ``"none"``)
    pairs overriding the segment each marker sits on.
    """

    template: str = "auto"
    segments: tuple[SegmentSpec, ...] = ()
    facing_deg: float = schema.default("body.facing_deg")
    hosts: tuple[tuple[str, str], ...] = ()

    def __post_init__(self):
        object.__setattr__(self, "segments", tuple(self.segments))
        object.__setattr__(self, "facing_deg", float(self.facing_deg))
        object.__setattr__(self, "hosts", tuple((str(m), str(s)) for m, s in self.hosts))


@dataclass(frozen=True, eq=False)
class Segments(ArrayEq):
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
    host : (n_markers,) ndarray of int, optional
        The segment each marker sits on (-1: none); None = no marker has one.
    normals : (n_frames, n_markers, 3) ndarray, optional
        Each marker's outward unit normal in each frame (from the nearest point of its
        host's axis to the marker); NaN where it has none (no host, the host absent, the
        marker on the axis).  None = no normals.
    facing_deg : float
        The facing rule's widening delta [degrees] (:mod:`camplace.body.facing`);
        negative = the rule is off.
    """

    names: tuple[str, ...]
    start: np.ndarray
    end: np.ndarray
    radius: np.ndarray
    defines: np.ndarray
    template: str = ""
    not_formed: tuple[tuple[str, str], ...] = ()
    host: np.ndarray | None = None
    normals: np.ndarray | None = None
    facing_deg: float = -1.0

    def __post_init__(self):
        object.__setattr__(self, "names", tuple(self.names))
        start = frozen_array(self.start)
        if start.ndim != 3 or start.shape[1:] != (len(self.names), 3):
            raise ValueError(f"start must have shape (n_frames, {len(self.names)}, 3), got {start.shape}")
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "end", frozen_array(self.end, shape=start.shape))
        object.__setattr__(self, "radius", frozen_array(self.radius, shape=(len(self.names),)))
        defines = np.asarray(self.defines, dtype=bool)
        if defines.ndim != 2 or defines.shape[0] != len(self.names):
            raise ValueError(f"defines must have shape ({len(self.names)}, n_markers), got {defines.shape}")
        defines = defines.copy()
        defines.setflags(write=False)
        object.__setattr__(self, "defines", defines)
        object.__setattr__(self, "not_formed", tuple(tuple(x) for x in self.not_formed))
        n_markers = defines.shape[1]
        if self.host is not None:
            host = np.asarray(self.host, dtype=np.int64)
            if host.shape != (n_markers,) or np.any((host < -1) | (host >= len(self.names))):
                raise ValueError(f"host must have shape ({n_markers},) with values in -1 .. {len(self.names) - 1}")
            host = host.copy()
            host.setflags(write=False)
            object.__setattr__(self, "host", host)
        if self.normals is not None:
            object.__setattr__(self, "normals", frozen_array(self.normals, shape=(start.shape[0], n_markers, 3)))
        object.__setattr__(self, "facing_deg", float(self.facing_deg))
        if not self.facing_deg < 90.0:
            raise ValueError(f"facing_deg must be below 90 degrees, got {self.facing_deg!r}")

    @property
    def n_segments(self) -> int:
        return len(self.names)

    @property
    def facing(self) -> bool:
        """The facing rule applies: delta >= 0 and some marker has a normal."""
        return self.facing_deg >= 0.0 and self.normals is not None and bool(np.isfinite(self.normals).any())

    def frames(self, index) -> Segments:
        """The same segments in the frames ``index`` (a slice or an index array)."""
        return replace(
            self,
            start=self.start[index],
            end=self.end[index],
            normals=None if self.normals is None else self.normals[index],
        )

    @property
    def n_frames(self) -> int:
        return self.start.shape[0]

    @property
    def present(self) -> np.ndarray:
        """(n_frames, S) bool: both ends of the segment exist in that frame."""
        return np.all(np.isfinite(self.start), axis=-1) & np.all(np.isfinite(self.end), axis=-1)

    @classmethod
    def empty(cls, n_frames: int, n_markers: int) -> Segments:
        """No segments (``body: {template: none}``)."""
        return cls((), np.zeros((n_frames, 0, 3)), np.zeros((n_frames, 0, 3)), np.zeros(0), np.zeros((0, n_markers), bool))


#: The kinds of static obstacle a lab file can declare.
OBSTACLE_KINDS = ("box", "cylinder")


@dataclass(frozen=True, eq=False)
class Obstacle(ArrayEq):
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
        object.__setattr__(self, "lo", frozen_array(self.lo, shape=(3,)))
        object.__setattr__(self, "hi", frozen_array(self.hi, shape=(3,)))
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
class Mounting(ArrayEq):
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
class Lab(ArrayEq):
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
    shadow_cell : float
        Cell side [m] the body, facing and obstacle layers are counted on (a whole number
        of map cells, :meth:`shadow_ratio`; default 0.05), brought to the map cell for the
        composite (:meth:`shadow_surfaces`).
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
        Address of a Dask scheduler that maps the trials (:mod:`camplace.mapping.parallel`);
        None = on this machine.
    scheduler_timeout : float
        Seconds that scheduler has to take the connection and answer [s].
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
    shadow_cell: float = schema.default("grid.shadow_cell")
    body: Body = field(default_factory=Body)
    obstacles: tuple[Obstacle, ...] = ()
    camera: CameraModel = field(default_factory=CameraModel)
    scheduler: str | None = schema.default("scheduler")
    scheduler_timeout: float = schema.default("scheduler_timeout")

    def __post_init__(self):
        if self.up not in AXES:
            raise ValueError(f"up must be one of x, y, z, got {self.up!r}")
        if self.target is not None:
            object.__setattr__(self, "target", frozen_array(self.target, shape=(3,)))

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

    def shadow_ratio(self) -> int:
        """How many map cells a shadow cell spans along each side: ``shadow_cell / cell``
        rounded to a whole number, at least 1."""
        return max(1, int(round(float(self.shadow_cell) / float(self.cell))))

    def shadow_surfaces(self, surfaces: tuple[Surface, ...] | None = None) -> tuple[Surface, ...]:
        """The grids the shadow layers are counted on: each of :meth:`surfaces` with cells
        :meth:`shadow_ratio` times as wide, from the same origin, covering it (the last
        row and column may reach past its edge).  The map's own surfaces when the ratio is 1."""
        surfaces = self.surfaces() if surfaces is None else surfaces
        k = self.shadow_ratio()
        if k == 1:
            return surfaces
        return tuple(Surface(s.name, s.origin, s.u, s.v, s.cell * k, (-(-s.shape[0] // k), -(-s.shape[1] // k))) for s in surfaces)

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
            n = [cells_along(x, float(self.cell)) for x in size]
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
            raise ConfigError(
                f"{where}: grid.cell: {cells_message(n, shown_cell or metres_text(cell), self.map_volume and self.volume is not None)}; "
                f"expected at most {int(self.max_cells):,} cells (grid.max_cells): use a larger grid.cell, "
                f"or raise grid.max_cells on a machine with the memory"
            )
        budget, what = memory_budget()
        if n * schema.BYTES_PER_CELL > budget:
            raise ConfigError(
                f"{where}: grid.cell: {cells_message(n, shown_cell or metres_text(cell), self.map_volume and self.volume is not None)}; "
                f"expected at most {memory_text(budget)}, {what}: use a larger grid.cell"
            )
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
