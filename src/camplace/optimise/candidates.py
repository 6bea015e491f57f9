"""Candidate camera positions and their occlusion cost.

A candidate is a point of a coarse grid (``spacing``, default 0.1 m) on a surface where
cameras can be mounted.  Its cost is a statistic of the occlusion map over its *patch*:
the ``spacing`` x ``spacing`` square of map cells centred on it, so the candidates of a
surface tile it and every map cell belongs to exactly one candidate.

Which statistic (``statistic=``)
--------------------------------
``"mean"`` (default)
    The mean occlusion over the patch.  A candidate stands for its whole patch: the
    installer puts the camera somewhere in it, give or take a few centimetres, so the
    cost is the *expected* occlusion (in the map's units: cones per cell, or their
    weighted composite) of a camera dropped anywhere in the patch.  It is additive in
    the same units as the map, so the objective of a layout is simply the summed
    expected occlusion of its cameras, and it is the least noisy of the three.
``"max"``
    The worst cell of the patch: the occlusion if the camera ends up on the worst spot.
    Robust but noisy (one cone's rim crossing the patch sets the cost), and it ties
    often, since whole regions share the same maximum.
``"mean+max"``
    ``mean + MAX_WEIGHT * max`` (``MAX_WEIGHT = 0.1``): the expected occlusion, with a
    small penalty for a patch that hides a dark line (a cone's rim) that a camera
    mounted a few centimetres off would sit on.  Patches of equal mean are ranked by
    their worst cell.

Conventions
-----------
- ``height`` is measured along the up axis from ``lab.floor_level`` [m]; the
  ``mounting.height`` band and the exclusion zones are tested at the mounting point on
  the surface (before the setback), which is where a bracket goes.
- A candidate whose camera centre (``position``) is inside one of ``lab.obstacles`` or
  no farther than ``mounting.setback`` from it is dropped: a camera cannot stand inside
  the stairs, and one on a wall the stairs stand against would sit in them.
- ``position`` is that mounting point moved ``mounting.setback`` [m] along the surface's
  inward normal (towards the room's centre): where the camera's centre is.
- ``azimuth`` [degrees, 0..360) is the horizontal direction from the target point to the
  candidate about the up axis, counter-clockwise from the first horizontal axis (from +x
  towards +y for a Z-up lab).
- ``direction`` is the unit vector from the candidate to the target (its line of sight).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from camplace.config import schema
from camplace.errors import ConfigError, InfeasibleError
from camplace.model import (
    AXES,
    CEILING,
    FLOOR,
    VOLUME_PREFIX,
    Box,
    Face,
    Lab,
    Obstacle,
    OcclusionMap,
    Surface,
    count_text,
    horizontal_axes,
    memory_text,
    surface_names,
)

#: Weight of the patch maximum in the ``"mean+max"`` statistic.
MAX_WEIGHT = 0.1

STATISTICS = schema.choices("--statistic")

# Metres: lengths closer than this are equal (grid sizes, height-band edges).
_LENGTH_TOL = 1e-9


def _frozen(a, dtype=np.float64) -> np.ndarray:
    arr = np.ascontiguousarray(a, dtype=dtype)
    arr = arr.copy()
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class Candidates:
    """Candidate camera positions, one row per candidate.

    Attributes
    ----------
    position : (n, 3) ndarray
        Camera centre [m] in lab coordinates (mounting point plus setback).
    surface : (n,) ndarray of int
        Index into ``surface_names`` of the surface the candidate is mounted on.
    surface_names : tuple of str
        Names of the mountable surfaces, in map order.
    cost : (n,) ndarray
        Occlusion cost (the ``statistic`` of the map over the patch) [map units].
    rows, cols : (n, 2) ndarray of int
        Half-open ranges ``[start, stop)`` of map rows and columns of the patch.
    height : (n,) ndarray
        Height of the mounting point above the floor [m].
    azimuth : (n,) ndarray
        Horizontal direction from the target to the candidate [degrees, 0..360).
    direction : (n, 3) ndarray
        Unit vector from the candidate to the target.
    target : (3,) ndarray
        The target point [m].
    up : str
        The vertical axis.
    spacing : float
        Candidate grid spacing [m].
    statistic : str
        How ``cost`` was computed from the patch.
    """

    position: np.ndarray
    surface: np.ndarray
    surface_names: tuple[str, ...]
    cost: np.ndarray
    rows: np.ndarray
    cols: np.ndarray
    height: np.ndarray
    azimuth: np.ndarray
    direction: np.ndarray
    target: np.ndarray
    up: str = "z"
    spacing: float = schema.default("mounting.spacing")
    statistic: str = schema.default("--statistic")

    def __post_init__(self):
        n = len(np.asarray(self.cost))
        for name, dtype, shape in (
            ("position", np.float64, (n, 3)),
            ("surface", np.int64, (n,)),
            ("cost", np.float64, (n,)),
            ("rows", np.int64, (n, 2)),
            ("cols", np.int64, (n, 2)),
            ("height", np.float64, (n,)),
            ("azimuth", np.float64, (n,)),
            ("direction", np.float64, (n, 3)),
        ):
            arr = _frozen(np.reshape(getattr(self, name), shape), dtype)
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "target", _frozen(np.reshape(self.target, (3,))))
        object.__setattr__(self, "surface_names", tuple(self.surface_names))

    def __len__(self) -> int:
        return len(self.cost)

    @property
    def n(self) -> int:
        return len(self.cost)

    @property
    def sight(self) -> np.ndarray:
        """(n, 3) unit vectors from the target to each candidate."""
        return -self.direction

    def surface_of(self, i: int) -> str:
        """Name of the surface candidate ``i`` is mounted on."""
        return self.surface_names[int(self.surface[i])]

    @classmethod
    def from_directions(
        cls,
        sight: np.ndarray,
        cost: np.ndarray,
        *,
        target=(0.0, 0.0, 0.0),
        distance: float = 4.0,
        up: str = "z",
        surface_name: str = "",
    ) -> Candidates:
        """Candidates at ``distance`` [m] from ``target`` along unit ``sight`` vectors
        (from the target outwards), with the given costs: for tests and experiments
        without a map."""
        sight = np.asarray(sight, dtype=float).reshape(-1, 3)
        sight = sight / np.linalg.norm(sight, axis=1, keepdims=True)
        target = np.asarray(target, dtype=float)
        position = target + distance * sight
        n = len(sight)
        k = AXES.index(up)
        return cls(
            position=position,
            surface=np.zeros(n, dtype=np.int64),
            surface_names=(surface_name,),
            cost=np.asarray(cost, dtype=float),
            rows=np.zeros((n, 2), dtype=np.int64),
            cols=np.zeros((n, 2), dtype=np.int64),
            height=position[:, k],
            azimuth=azimuth_deg(position, target, up),
            direction=-sight,
            target=target,
            up=up,
            spacing=0.0,
            statistic="given",
        )


def azimuth_deg(points: np.ndarray, target: np.ndarray, up: str = "z") -> np.ndarray:
    """Horizontal direction [degrees, 0..360) from ``target`` to each of ``points`` (..., 3)
    about the ``up`` axis, counter-clockwise from the first horizontal axis.

    Rounded to 1e-9 degree, so that points straight above one another (a wall's column
    of candidates) share exactly the same azimuth.

    >>> azimuth_deg(np.array([[1.0, 1.0, 2.0], [0.0, -1.0, 0.0]]), np.zeros(3)).tolist()
    [45.0, 270.0]
    """
    h1, h2 = horizontal_axes(up)
    d = np.asarray(points, dtype=float) - np.asarray(target, dtype=float)
    az = np.degrees(np.arctan2(d[..., h2], d[..., h1]))
    az = np.round(az, 9) % 360.0
    return np.where(az >= 360.0, 0.0, az) + 0.0  # + 0.0: no negative zero


def check_statistic(statistic: str) -> str:
    if statistic not in STATISTICS:
        raise ConfigError(f"statistic must be one of {', '.join(STATISTICS)}, got {statistic!r}")
    return statistic


def check_spacing(spacing) -> float:
    try:
        s = float(spacing)
    except (TypeError, ValueError):
        raise ConfigError(f"mounting.spacing must be a length in metres, got {spacing!r}") from None
    if not (np.isfinite(s) and s > 0):
        raise ConfigError(f"mounting.spacing must be positive, got {spacing!r}")
    return s


def mountable_surfaces(omap: OcclusionMap, lab: Lab) -> tuple[str, ...]:
    """Names of the mapped surfaces cameras can go on, in map order.

    ``lab.mounting.surfaces`` if given (each must be in the map), else every mapped wall
    of the room (the four room surfaces that are neither floor nor ceiling).
    """
    names = tuple(omap.surfaces)
    wanted = tuple(lab.mounting.surfaces)
    if wanted:
        missing = [w for w in wanted if w not in omap.surfaces]
        if missing:
            raise ConfigError(
                f"mounting.surfaces: {', '.join(map(repr, missing))} "
                f"{'is' if len(missing) == 1 else 'are'} not in the occlusion map "
                f"(it has {', '.join(names)})"
            )
        return tuple(n for n in names if n in wanted)
    walls = tuple(n for n in names if not n.startswith(VOLUME_PREFIX) and n not in (FLOOR, CEILING))
    if not walls:
        raise InfeasibleError(
            f"no candidate left: the occlusion map has no walls to mount cameras on "
            f"(it has {', '.join(names) or 'no surfaces'}); list surfaces in mounting.surfaces"
        )
    return walls


def _box_of(surface: Surface, lab: Lab) -> Box | None:
    """The lab's box a mapped surface is a face of: the capture volume for ``volume.*``
    surfaces (None when the lab has none), else the room."""
    return lab.volume if surface.name.startswith(VOLUME_PREFIX) else lab.room


def _face_of(surface: Surface, box: Box, up: str) -> Face:
    """The face of ``box`` that a mapped surface lies on, found by its name."""
    try:
        return box.face(surface.name.removeprefix(VOLUME_PREFIX), up)
    except ValueError:
        raise ConfigError(
            f"the occlusion map's surface {surface.name!r} is not a surface of a {up.upper()}-up room; "
            f"expected one of {', '.join(surface_names(up))} (or volume.NAME)"
        ) from None


def _face_lengths(surface: Surface, lab: Lab) -> tuple[float, float]:
    """Lengths [m] of the face along ``u`` and ``v``: the grid's extent, trimmed to the room
    (or capture volume) when the grid overhangs it by a fraction of a cell."""
    ext_u, ext_v = surface.extent
    box = _box_of(surface, lab)
    if box is not None:
        face = _face_of(surface, box, lab.up)
        ext_u = min(ext_u, face.length_u)
        ext_v = min(ext_v, face.length_v)
    return ext_u, ext_v


def _grid_1d(length: float, spacing: float) -> np.ndarray:
    """Centres of a spacing grid over [0, length], centred so the patches stay on the face."""
    n = max(1, int(np.floor(length / spacing + 1e-9)))
    margin = 0.5 * (length - n * spacing)
    return margin + (np.arange(n) + 0.5) * spacing


def _inward_normal(surface: Surface, lab: Lab) -> np.ndarray:
    """Unit normal (3,) of the surface pointing into its box (the room's face of the same
    name for a ``volume.*`` surface of a lab without a capture volume)."""
    box = _box_of(surface, lab) or lab.room
    return _face_of(surface, box, lab.up).inward


def obstacle_distance(points: np.ndarray, obstacle: Obstacle) -> np.ndarray:
    """Distance [m] from each point to the (closed) obstacle; 0 on or inside it.

    Parameters
    ----------
    points : (..., 3) array_like
        Points [m].
    obstacle : Obstacle
        A box, or a cylinder along coordinate axis ``obstacle.axis``.

    Returns
    -------
    (...) ndarray
        For a box, the length of the per-axis excess beyond ``lo`` .. ``hi``; for a
        cylinder, the hypotenuse of the excess along its axis and the excess of the
        radial distance over its radius.
    """
    p = np.asarray(points, dtype=float)
    excess = np.maximum(np.maximum(obstacle.lo - p, p - obstacle.hi), 0.0)
    if obstacle.kind == "box":
        return np.sqrt(np.einsum("...i,...i->...", excess, excess))
    k = obstacle.axis
    off = p - obstacle.centre
    off[..., k] = 0.0
    radial = np.maximum(np.sqrt(np.einsum("...i,...i->...", off, off)) - obstacle.radius, 0.0)
    return np.hypot(excess[..., k], radial)


def patch_bounds(a: np.ndarray, b: np.ndarray, spacing: float, cell: float, shape: tuple[int, int]):
    """Map rows and columns ``[start, stop)`` of the patches centred at local coordinates
    ``a`` (along u) and ``b`` (along v) [m]: the cells whose centres fall in the
    ``spacing`` square, at least the one cell under the point, clipped to the grid."""

    def bounds(x, n):
        x = np.asarray(x, dtype=float)
        lo = np.ceil((x - 0.5 * spacing) / cell - 0.5 - 1e-9).astype(np.int64)
        hi = np.ceil((x + 0.5 * spacing) / cell - 0.5 - 1e-9).astype(np.int64)
        under = np.floor(x / cell).astype(np.int64)
        empty = hi <= lo
        lo = np.where(empty, under, lo)
        hi = np.where(empty, under + 1, hi)
        lo = np.clip(lo, 0, n - 1)
        hi = np.clip(hi, lo + 1, n)
        return np.stack([lo, hi], axis=-1)

    return bounds(b, shape[0]), bounds(a, shape[1])


def patch_cost(occlusion: np.ndarray, rows: np.ndarray, cols: np.ndarray, statistic: str) -> np.ndarray:
    """The ``statistic`` of ``occlusion`` over each patch (``rows``, ``cols``: (n, 2) ranges)."""
    occ = np.asarray(occlusion, dtype=np.float64)
    rows = np.asarray(rows).reshape(-1, 2)
    cols = np.asarray(cols).reshape(-1, 2)
    out = np.zeros(len(rows))
    if len(rows) == 0:
        return out
    if statistic in ("mean", "mean+max"):
        # Integral image: any rectangle's sum in four look-ups.
        sat = np.zeros((occ.shape[0] + 1, occ.shape[1] + 1))
        sat[1:, 1:] = occ.cumsum(0).cumsum(1)
        r0, r1, c0, c1 = rows[:, 0], rows[:, 1], cols[:, 0], cols[:, 1]
        total = sat[r1, c1] - sat[r0, c1] - sat[r1, c0] + sat[r0, c0]
        mean = total / ((r1 - r0) * (c1 - c0))
        # Rounding in the cumulative sums must not turn an all-zero patch into 1e-17.
        out = np.where(np.abs(mean) < 1e-12 * max(1.0, float(np.abs(occ).max())), 0.0, mean)
    if statistic in ("max", "mean+max"):
        peak = np.array([occ[r0:r1, c0:c1].max() for (r0, r1), (c0, c1) in zip(rows, cols)])
        out = peak if statistic == "max" else out + MAX_WEIGHT * peak
    return out


def _fmt_m(x: float) -> str:
    """A length for a message: 3.5 -> '3.5', 4 -> '4.0', 1.25 -> '1.25'."""
    s = f"{x:.3f}".rstrip("0")
    return s + "0" if s.endswith(".") else s


def build_candidates(
    omap: OcclusionMap,
    lab: Lab,
    spacing: float | None = None,
    *,
    statistic: str = schema.default("--statistic"),
    target: np.ndarray | None = None,
    view=None,
) -> Candidates:
    """Candidate camera positions on the mountable surfaces, with their occlusion cost.

    Parameters
    ----------
    omap : OcclusionMap
        The occlusion maps; candidates are made on ``mountable_surfaces(omap, lab)``.
    lab : Lab
        Mounting rules (surfaces, height band, setback, exclusion zones) and the target.
    spacing : float, optional
        Candidate grid spacing [m]; default ``lab.mounting.spacing`` (0.1 m).
    statistic : {'mean', 'max', 'mean+max'}
        How a candidate's cost summarises its patch (see the module docstring).
    target : (3,) array_like, optional
        Point the cameras aim at [m]; default ``lab.aim_point()``.
    view : ViewCost, optional
        A field of view and the marker samples: each candidate, aimed at the target,
        also pays for the samples outside its view (:mod:`camplace.optimise.fov`).

    Returns
    -------
    Candidates
        In map surface order, then row by row (bottom up) and column by column.

    Raises
    ------
    InfeasibleError
        When no candidate survives the height band and the exclusion zones; the message
        says which of the two removed them.
    ConfigError
        For a bad spacing, statistic or surface name, or a spacing that would make more
        than ``schema.MAX_CANDIDATES`` candidates (checked before any is made).
    """
    statistic = check_statistic(statistic)
    s = check_spacing(lab.mounting.spacing if spacing is None else spacing)
    if omap.up != lab.up:
        raise ConfigError(f"the occlusion map was made with up={omap.up!r} but the lab has up={lab.up!r}")
    target = lab.aim_point() if target is None else np.asarray(target, dtype=float)
    k = AXES.index(lab.up)
    band = lab.mounting.height
    if band is not None:
        band = (float(band[0]), float(band[1]))
        if not band[0] <= band[1]:
            raise ConfigError(f"mounting.height must be [low, high] with low <= high, got [{band[0]:g}, {band[1]:g}]")
    names = mountable_surfaces(omap, lab)
    _check_candidate_count(omap, lab, names, s, "mounting.spacing" if spacing is None else "spacing")

    parts = []
    n_grid = n_band = 0
    zone_hits: dict[str, int] = {}
    obstacle_hits: dict[str, int] = {}
    for si, name in enumerate(names):
        smap = omap.surfaces[name]
        surf = smap.surface
        len_u, len_v = _face_lengths(surf, lab)
        a1, b1 = _grid_1d(len_u, s), _grid_1d(len_v, s)
        b, a = (g.ravel() for g in np.meshgrid(b1, a1, indexing="ij"))
        mount = surf.origin + a[:, None] * surf.u + b[:, None] * surf.v
        height = mount[:, k] - lab.floor_level
        n_grid += len(a)
        keep = np.ones(len(a), dtype=bool)
        if band is not None:
            keep &= (height >= band[0] - _LENGTH_TOL) & (height <= band[1] + _LENGTH_TOL)
        n_band += int(keep.sum())
        for zone in lab.mounting.exclude:
            inside = keep & zone.contains(mount, surface=name)
            if inside.any():
                zone_hits[zone.name] = zone_hits.get(zone.name, 0) + int(inside.sum())
            keep &= ~inside
        position = mount + lab.mounting.setback * _inward_normal(surf, lab)
        for obstacle in lab.obstacles:
            # closed: with no setback a camera on the obstacle's face (flush with the wall) is in it
            blocked = keep & (obstacle_distance(position, obstacle) <= lab.mounting.setback + _LENGTH_TOL)
            if blocked.any():
                obstacle_hits[obstacle.name] = obstacle_hits.get(obstacle.name, 0) + int(blocked.sum())
            keep &= ~blocked
        if not keep.any():
            continue
        a, b, mount, height, position = a[keep], b[keep], mount[keep], height[keep], position[keep]
        if not np.all(np.isfinite(smap.occlusion)):
            raise ConfigError(f"the occlusion map of {name} holds NaN or infinite values; expected finite numbers")
        rows, cols = patch_bounds(a, b, s, surf.cell, surf.shape)
        cost = patch_cost(smap.occlusion, rows, cols, statistic)
        parts.append((np.full(len(a), si), position, cost, rows, cols, height))

    if not parts:
        raise InfeasibleError(_no_candidate_message(omap, lab, names, band, n_grid, n_band, zone_hits, s, obstacle_hits))

    surface, position, cost, rows, cols, height = (np.concatenate(p) for p in zip(*parts))
    sight = position - target
    norm = np.linalg.norm(sight, axis=1, keepdims=True)
    if np.any(norm < 1e-9):
        raise ConfigError("the target point lies on a candidate camera position")
    if view is not None:
        cost = cost + view.events(position, target)
    return Candidates(
        position=position,
        surface=surface,
        surface_names=names,
        cost=cost,
        rows=rows,
        cols=cols,
        height=height,
        azimuth=azimuth_deg(position, target, lab.up),
        direction=-sight / norm,
        target=target,
        up=lab.up,
        spacing=s,
        statistic=statistic,
    )


def _check_candidate_count(omap, lab, names, spacing: float, key: str) -> None:
    """Refuse, before anything is allocated, a spacing that makes more candidates than
    ``schema.MAX_CANDIDATES`` (counted as :func:`_grid_1d` will make them, without overflow)."""
    n = 0.0
    for name in names:
        len_u, len_v = _face_lengths(omap.surfaces[name].surface, lab)
        per_axis = []
        for length in (len_u, len_v):
            q = length / spacing
            per_axis.append(max(1, math.floor(q + 1e-9)) if math.isfinite(q) else math.inf)
        n += float(per_axis[0]) * float(per_axis[1])
    if n <= schema.MAX_CANDIDATES:
        return
    count = "more than 1e308" if math.isinf(n) else count_text(n)
    need = "" if math.isinf(n) else f" (about {memory_text(n * schema.BYTES_PER_CANDIDATE)} to build them)"
    raise ConfigError(
        f"{lab.source or 'the lab'}: {key}: {spacing!r} m makes {count} candidate positions on "
        f"{', '.join(names)}{need}; expected at most {schema.MAX_CANDIDATES:,} candidates: use a larger {key}"
    )


def _no_candidate_message(omap, lab, names, band, n_grid, n_band, zone_hits, spacing, obstacle_hits=None) -> str:
    if n_band == 0 and band is not None:
        k = AXES.index(lab.up)
        room_height = float(lab.room.hi[k] - lab.room.lo[k])
        where = f"mounting.height [{_fmt_m(band[0])}, {_fmt_m(band[1])}]"
        if band[0] > room_height + _LENGTH_TOL:
            return f"no candidate left: {where} is above the room's ceiling ({_fmt_m(room_height)} m above the floor)"
        if band[1] < -_LENGTH_TOL:
            return f"no candidate left: {where} is below the floor"
        return (
            f"no candidate left: {where} holds no point of the {_fmt_m(spacing)} m candidate grid "
            f"on {', '.join(names)}; widen the band or use a finer spacing"
        )
    zones = ", ".join(sorted(zone_hits))
    if obstacle_hits:
        near = f" or within mounting.setback ({_fmt_m(lab.mounting.setback)} m) of" if lab.mounting.setback > 0 else ""
        also = f" (the others are in the exclusion zones {zones})" if zones else ""
        return (
            f"{lab.source or 'the lab'}: obstacles: no candidate left: every candidate position on "
            f"{', '.join(names)} is inside{near} the obstacles {', '.join(sorted(obstacle_hits))}{also}; expected "
            f"obstacles that leave some of mounting.surfaces free (check their extents, or mount cameras on more "
            f"surfaces)"
        )
    return (
        f"{lab.source or 'the lab'}: mounting.exclude: no candidate left: every candidate position on "
        f"{', '.join(names)} is inside the exclusion zones {zones}; expected zones that leave some of "
        f"mounting.surfaces free (shrink or remove a zone, or mount cameras on more surfaces)"
    )


# ----------------------------------------------------------------------------- mounting

#: How far [m] a given camera may stray past a mounting rule before it is reported: the
#: millimetres a calibration file or a hand-written layout rounds to are not a violation.
MOUNTING_TOL = 0.01

#: A camera farther than this [m] beyond the setback from the surface it is nearest
#: stands free (a tripod): the installer's sheet says so, and the mounting rules of a
#: surface (which surfaces, the band) do not apply to it; the exclusion zones do.
FREE_STANDING = 0.05


def mounting_problems(cameras, omap: OcclusionMap, lab: Lab) -> list[str]:
    """What the lab's mounting rules say of each given camera (a layout's, a calibration
    file's), as one sentence per problem: on a surface that is not mountable, outside the
    ``mounting.height`` band, inside an exclusion zone (``mounting.exclude``).

    As for candidates, the band and the zones are tested at the camera's mounting point:
    its centre projected onto its surface (and, for a zone, the centre itself too: a
    camera standing in a door's box is in the door).  A camera on no surface of the map,
    or standing free of it (more than :data:`FREE_STANDING` beyond the setback), is
    tested for the zones only.
    """
    k = AXES.index(lab.up)
    try:
        mountable = set(mountable_surfaces(omap, lab))
    except ConfigError:
        mountable = set()
    band = lab.mounting.height
    source = lab.source or "the lab"
    out = []
    for cam in cameras:
        p = np.asarray(cam.position, dtype=float)
        name = cam.surface or ""
        points = [p]
        smap = omap.surfaces.get(name)
        if smap is not None:
            n = _inward_normal(smap.surface, lab)
            offset = float(np.dot(p - smap.surface.origin, n))
            if abs(offset) <= lab.mounting.setback + FREE_STANDING:  # on its surface, not a tripod
                mount = p - offset * n
                points.append(mount)
                if mountable and name not in mountable:
                    out.append(
                        f"camera {cam.name} is on the {name}, not a mountable surface of {source} "
                        f"(mounting.surfaces: {', '.join(sorted(mountable))})"
                    )
                elif band is not None:
                    height = float(mount[k] - lab.floor_level)
                    if not band[0] - MOUNTING_TOL <= height <= band[1] + MOUNTING_TOL:
                        out.append(
                            f"camera {cam.name} is mounted {height:.2f} m above the floor, outside the mounting band "
                            f"{band[0]:g}-{band[1]:g} m of {source} (mounting.height)"
                        )
        for zone in lab.mounting.exclude:
            if any(bool(zone.contains(q, surface=name)) for q in points):
                out.append(f"camera {cam.name} is inside the exclusion zone {zone.name!r} of {source} (mounting.exclude)")
    return out
