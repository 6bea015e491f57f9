"""The merges layer's cones from marker positions, in numba: the construction of
:func:`camplace.mapping.cones.cones_from_positions` (its docstring has the geometry),
frame by frame on numba's threads.

Two passes over the frames: the first counts each frame's cones (so every frame knows
where its cones start), the second writes them.  The float operations are the NumPy
construction's, in its order (apex ``0.5 (p_i + p_j)``, half ``0.5 (p_j - p_i)``,
``d = sqrt((hx hx + hz hz) + hy hy)``, axis ``half / d``, ``cos = sqrt(1 - (r / d)^2)``),
so the cones are the same bit for bit (``tests/test_cones.py`` keeps the NumPy
construction and compares).  The odd order of ``d`` is the one NumPy's ``einsum`` took
over the three components (two SIMD lanes, x with z, then y): the former construction's,
kept so that no map changes.
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from camplace._jit import ngjit, ngjit_parallel


@ngjit
def _frame_cones(pos, radius, f, apex, axis, cos_half, at, write):
    """The cones of frame ``f`` in pair order ((i, j) then (j, i) for each i < j),
    written from ``at`` on when ``write``; returns (cones, ordered pairs of seen markers
    skipped)."""
    m = pos.shape[1]
    k = at
    skipped = 0
    for i in range(m):
        xi = pos[f, i, 0]
        yi = pos[f, i, 1]
        zi = pos[f, i, 2]
        ri = radius[i]
        for j in range(i + 1, m):
            xj = pos[f, j, 0]
            yj = pos[f, j, 1]
            zj = pos[f, j, 2]
            rj = radius[j]
            hx = 0.5 * (xj - xi)
            hy = 0.5 * (yj - yi)
            hz = 0.5 * (zj - zi)
            d = math.sqrt((hx * hx + hz * hz) + hy * hy)  # NumPy's einsum order (see above)
            if not math.isfinite(d):
                continue
            apart = 2.0 * d >= ri + rj
            to_j = 1 if apart and d > rj else 0
            to_i = 1 if apart and d > ri else 0
            skipped += 2 - to_j - to_i
            if write and to_j + to_i:
                cx = 0.5 * (xi + xj)
                cy = 0.5 * (yi + yj)
                cz = 0.5 * (zi + zj)
                ux = hx / d
                uy = hy / d
                uz = hz / d
                if to_j:
                    apex[k, 0] = cx
                    apex[k, 1] = cy
                    apex[k, 2] = cz
                    axis[k, 0] = ux
                    axis[k, 1] = uy
                    axis[k, 2] = uz
                    s = rj / d
                    cos_half[k] = math.sqrt(1.0 - s * s)
                    k += 1
                if to_i:
                    apex[k, 0] = cx
                    apex[k, 1] = cy
                    apex[k, 2] = cz
                    axis[k, 0] = -ux
                    axis[k, 1] = -uy
                    axis[k, 2] = -uz
                    s = ri / d
                    cos_half[k] = math.sqrt(1.0 - s * s)
                    k += 1
            else:
                k += to_j + to_i
    return k - at, skipped


@ngjit_parallel
def cone_arrays(pos, radius):
    """(apex (n, 3), axis (n, 3), cos_half (n,), skipped): the cones of every frame of
    ``pos`` (n_frames, n_markers, 3; NaN: not seen) and ordered pair of seen markers,
    frame-major, and the ordered pairs skipped because the spheres overlap or the apex
    lies inside the far marker."""
    n_frames = pos.shape[0]
    dummy3 = np.empty((0, 3))
    dummy1 = np.empty(0)
    per_frame = np.zeros(n_frames, dtype=np.int64)
    skipped = np.zeros(n_frames, dtype=np.int64)
    for f in prange(n_frames):
        n, s = _frame_cones(pos, radius, np.int64(f), dummy3, dummy3, dummy1, np.int64(0), np.bool_(False))
        per_frame[f] = n
        skipped[f] = s
    start = np.zeros(n_frames + 1, dtype=np.int64)
    for f in range(n_frames):
        start[f + 1] = start[f] + per_frame[f]
    n_cones = start[n_frames]
    apex = np.empty((n_cones, 3))
    axis = np.empty((n_cones, 3))
    cos_half = np.empty(n_cones)
    for f in prange(n_frames):
        _frame_cones(pos, radius, np.int64(f), apex, axis, cos_half, start[f], np.bool_(True))
    return apex, axis, cos_half, skipped.sum()
