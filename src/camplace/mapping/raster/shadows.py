"""Count, for every cell of every surface, the body-segment and obstacle shadows that hold
its centre (the ``body`` and ``obstacles`` layers of the map).

This module applies the rules (which marker, segment and frame make a shadow, and its
radius) and packs the shadows into plain arrays; the numba kernel in
:mod:`camplace.mapping.raster._shadow_kernel` rasterises them.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from camplace.mapping.raster import _shadow_kernel
from camplace.mapping.raster.count import Batching, check_out, count_in_batches, pack_surfaces, surface_arrays
from camplace.model import Obstacle, Segments, Surface

# The private difference buffers are int32: no chunk may see 2**31 shadows.
_MAX_SHADOWS_PER_CALL = 2**31 - 1

# A shadow costs far more than a cone (it covers many rows): a few hundred per thread
# already pay for waking the pool.
_MIN_SHADOWS_PER_THREAD = 200

# Dynamic scheduling: workers claim chunks of shadows from an atomic counter; about this
# many chunks per worker lets a worker the machine slows down take fewer of them, and the
# bounds keep a claim's setup buffer small and its overhead negligible.
_CHUNKS_PER_WORKER = 32
_MIN_CHUNK = 8
_MAX_CHUNK = 1024

SHADOW_BATCHES = Batching(_MAX_SHADOWS_PER_CALL, _MIN_SHADOWS_PER_THREAD, _CHUNKS_PER_WORKER, _MIN_CHUNK, _MAX_CHUNK)

# Frames per block when listing the shadows of a trial (bounds the temporaries).
_FRAME_BLOCK = 256


def count_segment_shadows(
    positions,
    radius,
    segments: Segments,
    surfaces: Sequence[Surface],
    *,
    out: list[np.ndarray] | None = None,
) -> list[np.ndarray]:
    """Number of (frame, marker, segment) shadows holding each cell centre, per surface.

    Segment s is a capsule of ``segments.radius[s]`` around the straight segment between
    its two ends.  In a frame, a cell centre P counts marker m (radius r_m) and segment s
    when the straight segment from m's centre to P passes closer than::

        rho = min(radius_s, max(0, d - r_m))

    to the axis segment of s, d being the distance from m's centre to that axis segment
    (a marker on a limb is hidden from behind the limb, seen from in front of it).
    Markers that place an end of s (``segments.defines[s, m]``) are never hidden by s;
    frames where m is missing or s absent (NaN) count nothing; rho == 0 hides nothing.

    Parameters
    ----------
    positions : (n_frames, n_markers, 3) array_like
        Marker centres [m], NaN where missing.
    radius : (n_markers,) array_like or float
        Marker radii [m], >= 0.
    segments : Segments
        The trial's body segments, frame by frame (``n_frames`` and the markers of
        ``defines`` must match ``positions``).
    surfaces : sequence of Surface
        Grids to count on; ``u`` and ``v`` must be orthonormal, ``cell`` [m] > 0.
    out : list of (rows, cols) ndarray of int64, optional
        One array per surface; the counts are added into them and they are returned.

    Returns
    -------
    list of (rows, cols) ndarray of int64
        The counts of each surface, in the order of ``surfaces`` (``out`` if given).

    Raises
    ------
    TypeError
        If ``segments`` is not a :class:`~camplace.model.Segments` or a surface not a
        :class:`~camplace.model.Surface`.
    ValueError
        If the shapes disagree, a radius is negative or not finite, or ``out`` does not
        match the surfaces.

    Notes
    -----
    A cell centre is ``origin + (col + 0.5) * cell * u + (row + 0.5) * cell * v``.  Each
    shadow costs time in proportion to the rows of cells it touches; the counts are those
    of the predicate evaluated on every centre (see :mod:`camplace.mapping.raster._shadow_kernel`),
    except at ties: centres within rounding of a shadow's boundary.  A marker of radius 0
    whose centre is within ``radius_s`` of the axis makes rho = d, and then every centre
    behind it is such a tie (the segment's closest approach is the marker itself);
    markers of positive radius never do.

    Examples
    --------
    A 1 m long horizontal segment of radius 0.1 m at 1 m, a marker 1 m above its middle,
    on a 5 x 5 floor of 1 m cells: the shadow is the band under the segment, widening
    towards the floor (seen from 1 m above the segment it is twice as long and wide).

    >>> import numpy as np
    >>> from camplace.model import Segments, Surface
    >>> floor = Surface("floor", origin=(0, 0, 0), u=(1, 0, 0), v=(0, 1, 0), cell=1.0, shape=(5, 5))
    >>> seg = Segments(("bar",), start=[[[2.0, 2.5, 1.0]]], end=[[[3.0, 2.5, 1.0]]], radius=[0.1],
    ...                defines=[[False]])
    >>> print(count_segment_shadows([[[2.5, 2.5, 2.0]]], [0.0], seg, [floor])[0])
    [[0 0 0 0 0]
     [0 0 0 0 0]
     [0 1 1 1 0]
     [0 0 0 0 0]
     [0 0 0 0 0]]
    """
    pos, rad = _check_markers(positions, radius)
    if not isinstance(segments, Segments):
        raise TypeError(f"segments must be a camplace.model.Segments, got {type(segments).__name__}")
    n_frames, n_markers = pos.shape[:2]
    if segments.n_frames != n_frames:
        raise ValueError(f"segments have {segments.n_frames} frames, positions {n_frames}")
    if segments.defines.shape != (segments.n_segments, n_markers):
        raise ValueError(f"segments.defines has shape {segments.defines.shape}, expected ({segments.n_segments}, {n_markers})")
    seg_radius = np.asarray(segments.radius, dtype=np.float64)
    if not (np.all(np.isfinite(seg_radius)) and np.all(seg_radius >= 0)):
        raise ValueError(f"segment radii must be finite and >= 0 [m], got {seg_radius}")
    kinds, prm = segment_shadows(pos, rad, segments)
    return _count(kinds, prm, surfaces, out)


def count_obstacle_shadows(
    positions,
    radius,
    obstacles: Sequence[Obstacle],
    surfaces: Sequence[Surface],
    *,
    out: list[np.ndarray] | None = None,
) -> list[np.ndarray]:
    """Number of (frame, marker, obstacle) shadows holding each cell centre, per surface.

    A cell centre P counts marker m and obstacle o in a frame when the straight segment
    from m's centre to P passes through o's interior (an open set: touching its boundary
    does not hide).  Samples of a marker inside o (:meth:`Obstacle.contains`) are left
    out of o's shadow; :func:`samples_inside` counts them for the warning.

    Parameters
    ----------
    positions : (n_frames, n_markers, 3) array_like
        Marker centres [m], NaN where missing.
    radius : (n_markers,) array_like or float
        Marker radii [m] (the rule uses the centres; checked for shape only).
    obstacles : sequence of Obstacle
    surfaces : sequence of Surface
    out : list of (rows, cols) ndarray of int64, optional
        As for :func:`count_segment_shadows`.

    Returns
    -------
    list of (rows, cols) ndarray of int64

    Raises
    ------
    TypeError
        If an obstacle is not a :class:`~camplace.model.Obstacle`.
    ValueError
        If an obstacle is malformed (non-finite, ``lo`` not below ``hi``, a cylinder's
        radius not positive or its axis not 0, 1 or 2) or the shapes disagree.

    Examples
    --------
    A 2 x 2 x 1 m box standing on a 5 x 5 floor of 1 m cells, a marker 2 m above its
    top: the shadow is the top face seen from the marker, 3 m wide on the floor.

    >>> from camplace.model import Obstacle, Surface
    >>> floor = Surface("floor", origin=(0, 0, 0), u=(1, 0, 0), v=(0, 1, 0), cell=1.0, shape=(5, 5))
    >>> box = Obstacle("box", "box", lo=(1.5, 1.5, 0), hi=(3.5, 3.5, 1))
    >>> print(count_obstacle_shadows([[[2.5, 2.5, 3.0]]], [0.0], [box], [floor])[0])
    [[0 0 0 0 0]
     [0 1 1 1 0]
     [0 1 1 1 0]
     [0 1 1 1 0]
     [0 0 0 0 0]]
    """
    pos, _ = _check_markers(positions, radius)
    obstacles = _check_obstacles(obstacles)
    kinds, prm = obstacle_shadows(pos, obstacles)
    return _count(kinds, prm, surfaces, out)


def samples_inside(positions, obstacles: Sequence[Obstacle]) -> np.ndarray:
    """(n_obstacles,) int64: marker samples (frame, marker) strictly inside each obstacle,
    left out of its shadow (the map warns once per obstacle with this number)."""
    pos = np.asarray(positions, dtype=np.float64)
    if pos.ndim != 3 or pos.shape[-1] != 3:
        raise ValueError(f"positions must have shape (n_frames, n_markers, 3), got {pos.shape}")
    obstacles = _check_obstacles(obstacles)
    return np.array([int(np.count_nonzero(ob.contains(pos))) for ob in obstacles], dtype=np.int64)


def segment_shadows(pos: np.ndarray, rad: np.ndarray, segments: Segments) -> tuple[np.ndarray, np.ndarray]:
    """(kinds, prm) of every (frame, marker, segment) that casts a shadow, in that order:
    prm rows (M, A, B, rho) as :mod:`camplace.mapping.raster._shadow_kernel` reads them."""
    n_frames = pos.shape[0]
    parts = []
    for f0 in range(0, n_frames, _FRAME_BLOCK):
        f1 = min(f0 + _FRAME_BLOCK, n_frames)
        m = pos[f0:f1, :, None, :]  # (f, M, 1, 3)
        a = np.asarray(segments.start[f0:f1])[:, None]  # (f, 1, S, 3)
        b = np.asarray(segments.end[f0:f1])[:, None]
        w = b - a
        ww = np.einsum("...i,...i->...", w, w)
        with np.errstate(invalid="ignore", divide="ignore"):
            t = np.einsum("...i,...i->...", m - a, w) / ww
        t = np.where(ww > 0, np.clip(t, 0.0, 1.0), 0.0)
        foot = a + t[..., None] * w
        d = np.sqrt(np.einsum("...i,...i->...", m - foot, m - foot))  # (f, M, S)
        rho = np.minimum(np.asarray(segments.radius)[None, None, :], np.maximum(0.0, d - rad[None, :, None]))
        with np.errstate(invalid="ignore"):
            keep = np.isfinite(d) & (rho > 0) & ~np.asarray(segments.defines).T[None]
        fi, mi, si = np.nonzero(keep)
        block = np.empty((len(fi), 10))
        block[:, 0:3] = pos[f0 + fi, mi]
        block[:, 3:6] = segments.start[f0 + fi, si]
        block[:, 6:9] = segments.end[f0 + fi, si]
        block[:, 9] = rho[fi, mi, si]
        parts.append(block)
    prm = np.ascontiguousarray(np.concatenate(parts) if parts else np.zeros((0, 10)))
    return np.full(len(prm), _shadow_kernel.CAPSULE, dtype=np.int64), prm


def obstacle_shadows(pos: np.ndarray, obstacles: Sequence[Obstacle]) -> tuple[np.ndarray, np.ndarray]:
    """(kinds, prm) of every (frame, marker, obstacle) shadow (markers present and not
    inside the obstacle): prm rows (M, lo, hi, radius, axis)."""
    kinds, parts = [], []
    for ob in obstacles:
        present = np.all(np.isfinite(pos), axis=-1)
        keep = present & ~ob.contains(np.where(present[..., None], pos, 0.0))
        m = pos[keep]
        block = np.empty((len(m), 11))
        block[:, 0:3] = m
        block[:, 3:6] = ob.lo
        block[:, 6:9] = ob.hi
        block[:, 9] = ob.radius
        block[:, 10] = ob.axis
        parts.append(block)
        kind = _shadow_kernel.BOX if ob.kind == "box" else _shadow_kernel.CYLINDER
        kinds.append(np.full(len(m), kind, dtype=np.int64))
    if not parts:
        return np.zeros(0, dtype=np.int64), np.zeros((0, 11))
    return np.concatenate(kinds), np.ascontiguousarray(np.concatenate(parts))


def _count(kinds, prm, surfaces, out):
    packed = pack_surfaces(surfaces)
    out = check_out(out, packed["shapes"])
    flat, _ = _count_flat(kinds, prm, packed)
    for arr, off, shape in zip(out, packed["out_offsets"], packed["shapes"]):
        arr += flat[off : off + shape[0] * shape[1]].reshape(shape)
    return out


def _count_flat(kinds, prm, packed, n_threads: int | None = None, chunk: int | None = None):
    """Counts of all surfaces in one flat int64 array, and the (shadow, row) pairs visited.

    ``n_threads`` workers (each with a private difference buffer) claim chunks of
    ``chunk`` shadows until none is left (by default, enough chunks for each worker to
    take about ``_CHUNKS_PER_WORKER`` of them); the counts do not depend on either.
    """

    def call(start, stop, n_workers, size, flat):
        return _shadow_kernel.shadow_kernel(
            kinds[start:stop], prm[start:stop], *surface_arrays(packed), n_workers, size, np.zeros(2, dtype=np.int64), flat
        )

    return count_in_batches(len(kinds), packed, call, SHADOW_BATCHES, n_threads, chunk)


def _check_markers(positions, radius) -> tuple[np.ndarray, np.ndarray]:
    pos = np.ascontiguousarray(positions, dtype=np.float64)
    if pos.ndim != 3 or pos.shape[-1] != 3:
        raise ValueError(f"positions must have shape (n_frames, n_markers, 3), got {pos.shape}")
    rad = (
        np.broadcast_to(np.asarray(radius, dtype=np.float64), (pos.shape[1],))
        if np.ndim(radius) == 0
        else np.asarray(radius, dtype=np.float64)
    )
    if rad.shape != (pos.shape[1],):
        raise ValueError(f"radius must have shape ({pos.shape[1]},), got {rad.shape}")
    if not (np.all(np.isfinite(rad)) and np.all(rad >= 0)):
        raise ValueError(f"marker radii must be finite and >= 0 [m], got {rad}")
    # Infinite coordinates are as unusable as missing ones.
    pos = np.where(np.isfinite(pos).all(axis=-1, keepdims=True), pos, np.nan)
    return pos, np.ascontiguousarray(rad)


def _check_obstacles(obstacles) -> list[Obstacle]:
    obstacles = list(obstacles)
    for k, ob in enumerate(obstacles):
        if not isinstance(ob, Obstacle):
            raise TypeError(f"obstacle {k} must be a camplace.model.Obstacle, got {type(ob).__name__}")
        if not (np.all(np.isfinite(ob.lo)) and np.all(np.isfinite(ob.hi)) and np.all(ob.lo < ob.hi)):
            raise ValueError(f"obstacle {ob.name!r}: lo {ob.lo} must be finite and below hi {ob.hi} [m]")
        if ob.kind == "cylinder" and not (np.isfinite(ob.radius) and ob.radius > 0 and ob.axis in (0, 1, 2)):
            raise ValueError(
                f"obstacle {ob.name!r}: a cylinder needs radius > 0 [m] and axis 0, 1 or 2, got radius {ob.radius}, axis {ob.axis}"
            )
    return obstacles
