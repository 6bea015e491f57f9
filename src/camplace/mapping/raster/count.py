"""Count, for every cell of every surface, the occlusion cones that contain its centre.

This module validates the inputs and packs them into plain arrays; the work is done by
the numba kernel in :mod:`camplace.mapping.raster._kernel`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numba
import numpy as np

from camplace.mapping.raster import _kernel
from camplace.model import Cones, Surface

# Tolerance on |axis| = 1 and on u, v being orthonormal: the arrays come from
# normalisations and axis-aligned boxes, so anything beyond rounding is a caller's bug.
_UNIT_TOL = 1e-6

# The private difference buffers are int32: no chunk may see 2**31 cones.
_MAX_CONES_PER_CALL = 2**31 - 1

# Below this many cones per thread, waking the thread pool costs more than it saves
# (and on a busy machine a parallel region can wait milliseconds for a thread).
_MIN_CONES_PER_THREAD = 1000

# Cones per claim of a worker: enough claims for a busy thread to fall behind without
# holding up the others, few enough that claiming costs nothing (a claim is one atomic
# add; a chunk of 4096 cones takes a few milliseconds).
_CHUNKS_PER_WORKER = 16
_MIN_CHUNK = 256
_MAX_CHUNK = 4096


def count_cones(cones: Cones, surfaces: Sequence[Surface], *, out: list[np.ndarray] | None = None) -> list[np.ndarray]:
    """Number of cones whose nappe contains each cell centre, per surface.

    A cell with centre ``P`` counts cone ``k`` (apex ``A``, unit axis ``a``, cosine of
    the half-angle ``c``) when, with ``w = P - A`` and ``d = w . a``::

        d >= 0  and  d * d >= c * c * (w . w)

    that is, when ``P`` lies in the nappe that opens along ``a`` (the other nappe never
    counts).  A centre is ``origin + (col + 0.5) * cell * u + (row + 0.5) * cell * v``.

    Parameters
    ----------
    cones : Cones
        ``apex`` (n, 3) [m], unit ``axis`` (n, 3), ``cos_half`` (n,) in [0, 1] (0: a half-space)
        (half-angles below 90 degrees).
    surfaces : sequence of Surface
        Grids to count on; ``u`` and ``v`` must be orthonormal, ``cell`` [m] > 0.
    out : list of (rows, cols) ndarray of int64, optional
        One array per surface, in order.  The counts are added into them and they are
        returned, so that cones can be counted chunk by chunk.

    Returns
    -------
    list of (rows, cols) ndarray of int64
        The counts of each surface, in the order of ``surfaces`` (``out`` if given).

    Raises
    ------
    TypeError
        If ``cones`` is not a :class:`~camplace.model.Cones` or a surface not a
        :class:`~camplace.model.Surface`.
    ValueError
        If a cone or a surface is malformed (non-finite values, axis not of unit length,
        ``cos_half`` outside [0, 1], ``u``/``v`` not orthonormal) or ``out`` does not
        match the surfaces.

    Notes
    -----
    Each cone costs time in proportion to the rows of cells its section touches, not
    to the cells it covers.  The result is exactly that of evaluating the predicate on
    every cell, except where rounding makes the predicate itself non-convex along a
    row, which takes centres lying exactly on a cone's boundary (see
    :mod:`camplace.mapping.raster`).  Runs on as many threads as numba may use
    (``numba.set_num_threads``); small jobs run on one thread.

    Examples
    --------
    A cone looking straight down on a 5 x 5 floor of 1 m cells, apex 1 m above the
    centre cell, with a half-angle whose footprint has a radius of 1.2 m:

    >>> import numpy as np
    >>> from camplace.model import Cones, Surface
    >>> floor = Surface("floor", origin=(0, 0, 0), u=(1, 0, 0), v=(0, 1, 0), cell=1.0, shape=(5, 5))
    >>> cone = Cones(apex=[[2.5, 2.5, 1.0]], axis=[[0, 0, -1]], cos_half=[1 / np.hypot(1, 1.2)])
    >>> print(count_cones(cone, [floor])[0])
    [[0 0 0 0 0]
     [0 0 1 0 0]
     [0 1 1 1 0]
     [0 0 1 0 0]
     [0 0 0 0 0]]
    """
    apex, axis, cos_half = _check_cones(cones)
    packed = pack_surfaces(surfaces)
    out = check_out(out, packed["shapes"])
    flat, _ = _count_flat(apex, axis, cos_half, packed)
    for arr, off, shape in zip(out, packed["out_offsets"], packed["shapes"]):
        arr += flat[off : off + shape[0] * shape[1]].reshape(shape)
    return out


def _count_flat(apex, axis, cos_half, packed, n_threads: int | None = None, chunk: int | None = None):
    """Counts of all surfaces in one flat int64 array, and the (cone, row) pairs visited.

    ``n_threads`` workers (each with a private difference buffer) claim chunks of
    ``chunk`` cones until none is left (by default, enough chunks for each worker to take
    about ``_CHUNKS_PER_WORKER`` of them); the counts do not depend on either.
    """

    def call(start, stop, n_workers, size, flat):
        return _kernel.count_kernel(
            apex[start:stop],
            axis[start:stop],
            cos_half[start:stop],
            *surface_arrays(packed),
            n_workers,
            size,
            np.zeros(2, dtype=np.int64),
            flat,
        )

    return count_in_batches(len(cos_half), packed, call, CONE_BATCHES, n_threads, chunk)


@dataclass(frozen=True)
class Batching:
    """How a raster kernel's shapes are handed out: at most ``max_per_call`` shapes a
    kernel call (its indices are int32); one thread below ``min_per_thread`` shapes per
    thread; chunks of ``min_chunk`` to ``max_chunk`` shapes, about ``chunks_per_worker``
    of them for each worker."""

    max_per_call: int
    min_per_thread: int
    chunks_per_worker: int
    min_chunk: int
    max_chunk: int


CONE_BATCHES = Batching(_MAX_CONES_PER_CALL, _MIN_CONES_PER_THREAD, _CHUNKS_PER_WORKER, _MIN_CHUNK, _MAX_CHUNK)

#: The surface arrays every raster kernel takes, in its argument order (:func:`pack_surfaces`).
SURFACE_ARRAYS = (
    "origins",
    "us",
    "vs",
    "normals",
    "cells",
    "rows",
    "cols",
    "col_points",
    "col_offsets",
    "diff_offsets",
    "out_offsets",
    "row_surface",
    "row_index",
)


def surface_arrays(packed: dict) -> tuple:
    """The packed surfaces as a raster kernel's arguments (:data:`SURFACE_ARRAYS`)."""
    return tuple(packed[k] for k in SURFACE_ARRAYS)


def count_in_batches(n: int, packed: dict, call, batching: Batching, n_threads: int | None = None, chunk: int | None = None):
    """Run a raster kernel over ``n`` shapes: ``call(start, stop, n_workers, chunk, flat)``
    counts shapes ``start:stop`` into the flat counts with ``n_workers`` workers claiming
    ``chunk`` shapes at a time, and returns the (shape, row) pairs it visited.  Returns the
    flat counts of every surface and the pairs visited."""
    flat = np.zeros(packed["out_offsets"][-1], dtype=np.int64)
    visited = 0
    if n == 0 or len(flat) == 0:
        return flat, visited
    pool = numba.get_num_threads()
    if n_threads is None:
        n_threads = pool if n >= batching.min_per_thread * pool else 1
    for start in range(0, n, batching.max_per_call):
        stop = min(start + batching.max_per_call, n)
        n_workers = max(1, min(n_threads, stop - start))
        per_chunk = -(-(stop - start) // (batching.chunks_per_worker * n_workers))
        size = chunk or min(batching.max_chunk, max(batching.min_chunk, per_chunk))
        visited += int(call(start, stop, n_workers, size, flat))
    return flat, visited


def _check_cones(cones: Cones) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    try:
        apex, axis, cos_half = cones.apex, cones.axis, cones.cos_half
    except AttributeError:
        raise TypeError(f"cones must be a camplace.model.Cones, got {type(cones).__name__}") from None
    apex = np.ascontiguousarray(apex, dtype=np.float64)
    axis = np.ascontiguousarray(axis, dtype=np.float64)
    cos_half = np.ascontiguousarray(cos_half, dtype=np.float64)
    n = len(cos_half)
    if apex.shape != (n, 3) or axis.shape != (n, 3) or cos_half.shape != (n,):
        raise ValueError(f"cones must have apex (n, 3), axis (n, 3), cos_half (n,), got {apex.shape}, {axis.shape}, {cos_half.shape}")
    k, problem = _kernel.first_invalid_cone(apex, axis, cos_half, _UNIT_TOL)
    if problem == _kernel.NOT_FINITE:
        raise ValueError(f"cone {k} has a non-finite apex or axis")
    if problem == _kernel.NOT_UNIT:
        raise ValueError(f"cone {k} has an axis of length {np.linalg.norm(axis[k]):.9g}, expected a unit vector")
    if problem == _kernel.BAD_COS:
        raise ValueError(f"cone {k} has cos_half = {float(cos_half[k])!r}, expected a value in [0, 1]")
    return apex, axis, cos_half


def pack_surfaces(surfaces: Sequence[Surface]) -> dict:
    """Plain arrays describing the surfaces, and where each one lives in the flat buffers."""
    surfaces = list(surfaces)
    s = len(surfaces)
    origins = np.zeros((s, 3))
    us = np.zeros((s, 3))
    vs = np.zeros((s, 3))
    cells = np.zeros(s)
    rows = np.zeros(s, dtype=np.int64)
    cols = np.zeros(s, dtype=np.int64)
    for k, surf in enumerate(surfaces):
        name = getattr(surf, "name", k)
        try:
            o, u, v = (np.asarray(x, dtype=np.float64) for x in (surf.origin, surf.u, surf.v))
            cell = float(surf.cell)
            r, c = (int(x) for x in surf.shape)
        except (AttributeError, TypeError, ValueError):
            raise TypeError(f"surface {name!r} is not a camplace.model.Surface") from None
        if o.shape != (3,) or u.shape != (3,) or v.shape != (3,):
            raise ValueError(f"surface {name!r}: origin, u and v must have shape (3,)")
        if not (np.isfinite(o).all() and np.isfinite(u).all() and np.isfinite(v).all()):
            raise ValueError(f"surface {name!r}: origin, u and v must be finite")
        if not (np.isfinite(cell) and cell > 0):
            raise ValueError(f"surface {name!r}: cell must be a positive length [m], got {cell!r}")
        if r < 0 or c < 0:
            raise ValueError(f"surface {name!r}: shape must be non-negative, got {(r, c)}")
        gram = np.array([[u @ u, u @ v], [u @ v, v @ v]])
        if not np.all(np.abs(gram - np.eye(2)) <= _UNIT_TOL):
            raise ValueError(f"surface {name!r}: u and v must be orthonormal, got u={u}, v={v}")
        origins[k], us[k], vs[k], cells[k], rows[k], cols[k] = o, u, v, cell, r, c
    normals = np.cross(us, vs)
    if s:
        normals /= np.linalg.norm(normals, axis=1)[:, None]
    col_offsets = np.zeros(s + 1, dtype=np.int64)
    np.cumsum(cols, out=col_offsets[1:])
    diff_offsets = np.zeros(s + 1, dtype=np.int64)
    np.cumsum(rows * (cols + 1), out=diff_offsets[1:])
    out_offsets = np.zeros(s + 1, dtype=np.int64)
    np.cumsum(rows * cols, out=out_offsets[1:])
    # Rows of empty surfaces (cols == 0) hold nothing to sum.
    kept = cols > 0
    row_surface = np.repeat(np.arange(s, dtype=np.int64)[kept], rows[kept])
    row_index = np.concatenate([np.arange(r, dtype=np.int64) for r in rows[kept]] or [np.zeros(0, np.int64)])
    return dict(
        origins=origins,
        us=us,
        vs=vs,
        normals=np.ascontiguousarray(normals),
        cells=cells,
        rows=rows,
        cols=cols,
        diff_offsets=diff_offsets,
        col_points=_kernel.column_points(origins, us, cells, cols),
        col_offsets=col_offsets,
        out_offsets=out_offsets,
        row_surface=row_surface,
        row_index=row_index,
        shapes=[(int(r), int(c)) for r, c in zip(rows, cols)],
    )


def check_out(out, shapes) -> list[np.ndarray]:
    if out is None:
        return [np.zeros(shape, dtype=np.int64) for shape in shapes]
    if len(out) != len(shapes):
        raise ValueError(f"out has {len(out)} arrays for {len(shapes)} surfaces")
    for k, (arr, shape) in enumerate(zip(out, shapes)):
        if not isinstance(arr, np.ndarray) or arr.dtype != np.int64 or arr.shape != shape:
            got = f"{arr.dtype} {arr.shape}" if isinstance(arr, np.ndarray) else type(arr).__name__
            raise ValueError(f"out[{k}] must be an int64 array of shape {shape}, got {got}")
        if not arr.flags.writeable:
            raise ValueError(f"out[{k}] is read-only")
    return out
