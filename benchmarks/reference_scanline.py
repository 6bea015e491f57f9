"""A plain numba scanline rasteriser of occlusion cones: the baseline that
:func:`camplace.mapping.raster.count_cones` is timed against (``benchmarks/bench_map.py``).

The textbook method, written once and without tuning: surface by surface, per cone whose
nappe can reach the surface, per row of cells its section can touch,

1. the chord of the row line inside the nappe, from the row's quadratic (its coefficients
   updated from the row's offset along ``v``; the general solver with stable roots where
   the row's direction comes close to the cone's);
2. the run of columns whose centres lie on the chord;
3. the run recorded in a private per-thread int32 difference array.

The rows come from the section's extent along ``v`` inside the rectangle: the bounding
box of an ellipse, otherwise the side edges' chords, the top and bottom edges and the
points with a tangent along ``u``, one row wider on each side.  Threads take equal
contiguous blocks of cones (plain ``prange``); a last pass, parallel over rows, sums the
buffers and takes the prefix sums.  Work per cone is one quadratic per row: this is the
cost per (cone, row) interval that the production kernel is held to.

With ``checked=False`` (the baseline) the ends are the chord's own, so the counts equal
the predicate's wherever no centre lies within rounding of a cone's boundary: on real
trials, everywhere (``bench_map.py`` and ``tests/test_raster.py`` assert that they are
identical to camplace's).  ``checked=True`` adds what makes the counts exact by
construction, as camplace's are: both ends settled with the membership predicate on the
cell centres (grow while the outer neighbour is inside, shrink while the end is outside),
and the two centres next to a near miss probed.  It shares no code with
``camplace.mapping.raster._kernel``: only the numba flags (:mod:`camplace._jit`) and the float
order of a cell centre, ``(origin + x u) + y v``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from camplace._jit import ngjit, ngjit_inline, ngjit_parallel


@ngjit_inline
def _inside(ox, oy, oz, ux, uy, uz, cell, col, yx, yy, yz, px, py, pz, ax, ay, az, c2):
    """The predicate for the centre of column ``col`` of the row at ``y`` v."""
    x = (col + 0.5) * cell
    wx = ((ox + x * ux) + yx) - px
    wy = ((oy + x * uy) + yy) - py
    wz = ((oz + x * uz) + yz) - pz
    d = wx * ax + wy * ay + wz * az
    return d >= 0.0 and d * d >= c2 * (wx * wx + wy * wy + wz * wz)


@ngjit
def _chord(w0x, w0y, w0z, dx, dy, dz, ax, ay, az, c2):
    """(lo, hi, near): parameters s with w0 + s d in the nappe (apex at 0), lo > hi if
    none, and the point of nearest approach to probe then (NaN if none)."""
    g0 = w0x * ax + w0y * ay + w0z * az
    da = dx * ax + dy * ay + dz * az
    qa = da * da - c2 * (dx * dx + dy * dy + dz * dz)
    qb = g0 * da - c2 * (w0x * dx + w0y * dy + w0z * dz)
    qc = g0 * g0 - c2 * (w0x * w0x + w0y * w0y + w0z * w0z)
    if qa == 0.0:
        if da == 0.0:  # c = 0 (a half-space) and the line parallel to its plane
            return (-np.inf, np.inf, 0.0) if g0 >= 0.0 else (1.0, 0.0, np.nan)
        # Along a generator: Q is linear, g >= 0 a half-line.
        lo = -np.inf
        hi = np.inf
        if qb > 0.0:
            lo = -qc / (2.0 * qb)
        elif qb < 0.0:
            hi = -qc / (2.0 * qb)
        elif qc < 0.0:
            return 1.0, 0.0, -g0 / da
        if da > 0.0:
            lo = max(lo, -g0 / da)
        else:
            hi = min(hi, -g0 / da)
        if lo > hi:
            return lo, hi, -g0 / da
        return lo, hi, lo if hi == np.inf else hi
    disc = qb * qb - qa * qc
    if disc < 0.0:
        if qa < 0.0:
            return 1.0, 0.0, -qb / qa
        disc = 0.0
    q = -(qb + math.copysign(math.sqrt(disc), qb))
    s1 = q / qa if q != 0.0 else 0.0
    s2 = qc / q if q != 0.0 else 0.0
    if s1 > s2:
        s1, s2 = s2, s1
    if qa < 0.0:
        mid = 0.5 * (s1 + s2)
        if g0 + mid * da < 0.0:
            return 1.0, 0.0, mid
        return s1, s2, mid
    if da > 0.0:
        return s2, np.inf, s2
    return -np.inf, s1, s1


@ngjit
def _roots(qa, qb, qc):
    """Real roots of qa x^2 + 2 qb x + qc: (count, x1 <= x2)."""
    if qa == 0.0:
        if qb == 0.0:
            return 0, 0.0, 0.0
        return 1, -qc / (2.0 * qb), -qc / (2.0 * qb)
    disc = qb * qb - qa * qc
    if disc < 0.0:
        return 0, 0.0, 0.0
    q = -(qb + math.copysign(math.sqrt(disc), qb))
    if q == 0.0:
        return 2, 0.0, 0.0
    return 2, min(q / qa, qc / q), max(q / qa, qc / q)


@ngjit
def _rows(wx, wy, wz, ux, uy, uz, vx, vy, vz, ax, ay, az, c2, cell, rows, cols, dist):
    """First and last row the section can touch (first > last if none), one row wide
    on each side; ``w`` = origin - apex."""
    su = cols * cell
    sv = rows * cell
    ua = ux * ax + uy * ay + uz * az
    va = vx * ax + vy * ay + vz * az
    wa = wx * ax + wy * ay + wz * az
    wu = wx * ux + wy * uy + wz * uz
    wv = wx * vx + wy * vy + wz * vz
    # Q(s, t) = a11 s^2 + 2 a12 s t + a22 t^2 + 2 b1 s + 2 b2 t + q0 (u, v orthonormal).
    a11 = ua * ua - c2
    a22 = va * va - c2
    a12 = ua * va
    b1 = wa * ua - c2 * wu
    b2 = wa * va - c2 * wv
    q0 = wa * wa - c2 * (wx * wx + wy * wy + wz * wz)
    al = a12 * a12 - a11 * a22
    tol = 1e-9 * (abs(wa) + su + sv + cell)
    tmin = np.inf
    tmax = -np.inf
    if a11 < 0.0 and al < -1e-12 * (a12 * a12 + abs(a11 * a22)) and abs(dist) > cell:
        # An ellipse: its bounding box, if on the nappe and on the rectangle.
        n_t, t1, t2 = _roots(al, a12 * b1 - a11 * b2, b1 * b1 - a11 * q0)
        n_s, s1, s2 = _roots(al, a12 * b2 - a22 * b1, b2 * b2 - a22 * q0)
        if n_t == 2 and n_s == 2:
            s0 = (a12 * b2 - a22 * b1) / -al
            t0 = (a12 * b1 - a11 * b2) / -al
            if wa + s0 * ua + t0 * va < -tol or s2 < -cell or s1 > su + cell:
                return 1, 0
            tmin = max(t1, 0.0)
            tmax = min(t2, sv)
            if tmin > tmax:
                return 1, 0
    if tmin > tmax:
        for k in range(2):
            s = su * k
            lo, hi, _ = _chord(wx + s * ux, wy + s * uy, wz + s * uz, vx, vy, vz, ax, ay, az, c2)
            if lo <= hi and hi >= -cell and lo <= sv + cell:
                tmin = min(tmin, max(lo, 0.0))
                tmax = max(tmax, min(hi, sv))
            t = sv * k
            lo, hi, _ = _chord(wx + t * vx, wy + t * vy, wz + t * vz, ux, uy, uz, ax, ay, az, c2)
            if lo <= hi and hi >= -cell and lo <= su + cell:
                tmin = min(tmin, t)
                tmax = max(tmax, t)
        if a11 != 0.0:
            n, t1, t2 = _roots(al, a12 * b1 - a11 * b2, b1 * b1 - a11 * q0)
            for k in range(n):
                t = t1 if k == 0 else t2
                s = -(a12 * t + b1) / a11
                if -cell <= s <= su + cell and -cell <= t <= sv + cell and wa + s * ua + t * va >= -tol:
                    tmin = min(tmin, max(t, 0.0))
                    tmax = max(tmax, min(t, sv))
        if abs(dist) <= cell and -cell <= -wu <= su + cell and -cell <= -wv <= sv + cell:
            # The apex next to the plane: the section starts at its foot.
            tmin = min(tmin, max(-wv, 0.0))
            tmax = max(tmax, min(-wv, sv))
    if tmin > tmax:
        return 1, 0
    first = int(math.ceil(tmin / cell - 0.5)) - 1
    last = int(math.floor(tmax / cell - 0.5)) + 1
    return max(first, 0), min(last, rows - 1)


@ngjit_inline
def _column(s, cell, cols):
    """The column whose centre is at or below position ``s``, clipped to [0, cols - 2]."""
    x = s / cell - 0.5
    if not x > 0.0:
        return 0
    if x >= cols - 1:
        return cols - 2
    return int(math.floor(x))


@ngjit
def _run(ox, oy, oz, ux, uy, uz, vx, vy, vz, wx, wy, wz, px, py, pz, ax, ay, az, c2, cell, cols, row, apex_row, apex_s, checked):
    """The run (lo, hi) of columns of ``row``, lo > hi if none: the chord's, settled with
    the predicate when ``checked``."""
    t = (row + 0.5) * cell
    yx = t * vx
    yy = t * vy
    yz = t * vz
    lo_s, hi_s, near = _chord(wx + yx, wy + yy, wz + yz, ux, uy, uz, ax, ay, az, c2)
    lo = 1
    hi = 0
    if lo_s <= hi_s:
        x = lo_s / cell - 0.5
        y = hi_s / cell - 0.5
        lo = 0 if not x > -1.0 else (cols if x >= cols else int(math.ceil(x)))
        hi = cols - 1 if not y < cols else (-1 if y < 0.0 else int(math.floor(y)))
    if not checked:
        return lo, hi
    for k in range(2):
        if lo > hi and (near == near if k == 0 else apex_row):
            col = _column(near if k == 0 else apex_s, cell, cols)
            for c in range(max(col, 0), min(col + 2, cols)):
                if lo > hi and _inside(ox, oy, oz, ux, uy, uz, cell, c, yx, yy, yz, px, py, pz, ax, ay, az, c2):
                    lo = hi = c
    if lo > hi:
        return lo, hi
    while lo <= hi and not _inside(ox, oy, oz, ux, uy, uz, cell, lo, yx, yy, yz, px, py, pz, ax, ay, az, c2):
        lo += 1
    while hi >= lo and not _inside(ox, oy, oz, ux, uy, uz, cell, hi, yx, yy, yz, px, py, pz, ax, ay, az, c2):
        hi -= 1
    if lo > hi:
        return lo, hi
    while lo > 0 and _inside(ox, oy, oz, ux, uy, uz, cell, lo - 1, yx, yy, yz, px, py, pz, ax, ay, az, c2):
        lo -= 1
    while hi < cols - 1 and _inside(ox, oy, oz, ux, uy, uz, cell, hi + 1, yx, yy, yz, px, py, pz, ax, ay, az, c2):
        hi += 1
    return lo, hi


@ngjit_parallel
def reference_kernel(apex, axis, cos_half, origins, us, vs, cells, n_rows, n_cols, n_threads, checked, out):
    """Add the counts of all cones into ``out``, a flat int64 array of the surfaces'
    (rows, cols) blocks in order.  Returns the (cone, row) pairs visited and the
    number of them whose run was not empty (the intervals written)."""
    n = apex.shape[0]
    n_surf = origins.shape[0]
    width = n_cols + 1
    diff_at = np.zeros(n_surf + 1, dtype=np.int64)
    out_at = np.zeros(n_surf + 1, dtype=np.int64)
    for si in range(n_surf):
        diff_at[si + 1] = diff_at[si] + n_rows[si] * width[si]
        out_at[si + 1] = out_at[si] + n_rows[si] * n_cols[si]
    diff = np.zeros((n_threads, diff_at[n_surf]), dtype=np.int32)
    visited = np.zeros(n_threads, dtype=np.int64)
    nonempty = np.zeros(n_threads, dtype=np.int64)
    normals = np.empty((n_surf, 3))
    for si in range(n_surf):
        normals[si, 0] = us[si, 1] * vs[si, 2] - us[si, 2] * vs[si, 1]
        normals[si, 1] = us[si, 2] * vs[si, 0] - us[si, 0] * vs[si, 2]
        normals[si, 2] = us[si, 0] * vs[si, 1] - us[si, 1] * vs[si, 0]
    for k in prange(n_threads):
        total = 0
        runs = 0
        # Surface by surface, so that a thread's writes stay within one surface's block.
        for si in range(n_surf):
            rows = n_rows[si]
            cols = n_cols[si]
            if rows == 0 or cols == 0:
                continue
            ox = origins[si, 0]
            oy = origins[si, 1]
            oz = origins[si, 2]
            ux = us[si, 0]
            uy = us[si, 1]
            uz = us[si, 2]
            vx = vs[si, 0]
            vy = vs[si, 1]
            vz = vs[si, 2]
            nx = normals[si, 0]
            ny = normals[si, 1]
            nz = normals[si, 2]
            cell = cells[si]
            at = diff_at[si]
            for i in range(k * n // n_threads, (k + 1) * n // n_threads):
                px = apex[i, 0]
                py = apex[i, 1]
                pz = apex[i, 2]
                ax = axis[i, 0]
                ay = axis[i, 1]
                az = axis[i, 2]
                c = cos_half[i]
                c2 = c * c
                wx = ox - px
                wy = oy - py
                wz = oz - pz
                # The nappe reaches the plane only if a direction within the half-angle
                # of the axis points towards it.
                dist = -(wx * nx + wy * ny + wz * nz)
                na = ax * nx + ay * ny + az * nz
                sin_half = math.sqrt((1.0 - c) * (1.0 + c)) + 1e-9
                if (dist > 1e-9 and na >= sin_half) or (dist < -1e-9 and na <= -sin_half):
                    continue
                first, last = _rows(wx, wy, wz, ux, uy, uz, vx, vy, vz, ax, ay, az, c2, cell, rows, cols, dist)
                apex_s = -(wx * ux + wy * uy + wz * uz)
                apex_t = -(wx * vx + wy * vy + wz * vz)
                # The row line w + t v + s u: its quadratic's coefficients are linear and
                # quadratic in t, so each row costs a handful of multiply-adds, one
                # square root and no division.
                ua = ux * ax + uy * ay + uz * az
                qa = ua * ua - c2 * (ux * ux + uy * uy + uz * uz)
                inv_qa = 1.0 / qa
                inv_cell = 1.0 / cell
                va = vx * ax + vy * ay + vz * az
                wa = wx * ax + wy * ay + wz * az
                vu = vx * ux + vy * uy + vz * uz
                vv = vx * vx + vy * vy + vz * vz
                ww = wx * wx + wy * wy + wz * wz
                simple = not checked and qa < -1e-6
                for row in range(first, last + 1):
                    total += 1
                    t = (row + 0.5) * cell
                    if simple:
                        # A bounded chord (the row's direction lies outside the cone).
                        g0 = wa + t * va
                        qb = g0 * ua - c2 * (t * vu - apex_s)
                        qc = g0 * g0 - c2 * (ww + t * (t * vv - 2.0 * apex_t))
                        disc = qb * qb - qa * qc
                        if disc < 0.0 or g0 - qb * inv_qa * ua < 0.0:
                            continue
                        r = math.sqrt(disc)
                        x = (r - qb) * inv_qa * inv_cell - 0.5
                        y = (-qb - r) * inv_qa * inv_cell - 0.5
                        lo = 0 if not x > -1.0 else (cols if x >= cols else int(math.ceil(x)))
                        hi = cols - 1 if not y < cols else (-1 if y < 0.0 else int(math.floor(y)))
                    else:
                        apex_row = abs(dist) <= cell and abs(t - apex_t) <= cell
                        lo, hi = _run(
                            ox,
                            oy,
                            oz,
                            ux,
                            uy,
                            uz,
                            vx,
                            vy,
                            vz,
                            wx,
                            wy,
                            wz,
                            px,
                            py,
                            pz,
                            ax,
                            ay,
                            az,
                            c2,
                            cell,
                            cols,
                            row,
                            apex_row,
                            apex_s,
                            checked,
                        )
                    if lo <= hi:
                        runs += 1
                        diff[k, at + row * width[si] + lo] += 1
                        diff[k, at + row * width[si] + hi + 1] -= 1
        visited[k] = total
        nonempty[k] = runs
    n_all = 0
    for si in range(n_surf):
        n_all += n_rows[si] if n_cols[si] > 0 else 0
    row_of = np.empty((n_all, 2), dtype=np.int64)
    g = 0
    for si in range(n_surf):
        if n_cols[si] > 0:
            for row in range(n_rows[si]):
                row_of[g, 0] = si
                row_of[g, 1] = row
                g += 1
    for g in prange(n_all):
        si = row_of[g, 0]
        row = row_of[g, 1]
        src = diff_at[si] + row * width[si]
        dst = out_at[si] + row * n_cols[si]
        running = 0
        for col in range(n_cols[si]):
            for k in range(n_threads):
                running += diff[k, src + col]
            out[dst + col] += running
    return visited.sum(), nonempty.sum()


def count_cones_reference(cones, surfaces, n_threads=None, checked=False):
    """Counts per surface, as :func:`camplace.mapping.raster.count_cones` (no checks, no ``out``).

    Parameters
    ----------
    cones : camplace.model.Cones
        Valid cones (unit axes, cos_half in (0, 1]).
    surfaces : sequence of camplace.model.Surface
        Grids with orthonormal ``u``, ``v``.
    n_threads : int, optional
        Blocks of cones, one per thread (default: numba's thread count).
    checked : bool
        Settle both ends of every run with the predicate (and probe near misses), which
        makes the counts exact wherever the float predicate is convex along the row;
        without it the ends are the chord's own, exact wherever no centre lies within
        rounding of the cone's boundary.

    Returns
    -------
    counts : list of (rows, cols) ndarray of int64
    visited : int
        The (cone, row) pairs whose run was computed.
    intervals : int
        Those whose run was not empty.
    """
    import numba

    surfaces = list(surfaces)
    apex = np.ascontiguousarray(cones.apex, dtype=np.float64).reshape(-1, 3)
    axis = np.ascontiguousarray(cones.axis, dtype=np.float64).reshape(-1, 3)
    cos_half = np.ascontiguousarray(cones.cos_half, dtype=np.float64)
    origins = np.array([s.origin for s in surfaces], dtype=np.float64).reshape(-1, 3)
    us = np.array([s.u for s in surfaces], dtype=np.float64).reshape(-1, 3)
    vs = np.array([s.v for s in surfaces], dtype=np.float64).reshape(-1, 3)
    cells = np.array([s.cell for s in surfaces], dtype=np.float64)
    rows = np.array([s.shape[0] for s in surfaces], dtype=np.int64)
    cols = np.array([s.shape[1] for s in surfaces], dtype=np.int64)
    flat = np.zeros(int((rows * cols).sum()), dtype=np.int64)
    n_threads = numba.get_num_threads() if n_threads is None else n_threads
    n_threads = max(1, min(n_threads, len(cos_half)))
    visited, intervals = reference_kernel(apex, axis, cos_half, origins, us, vs, cells, rows, cols, n_threads, bool(checked), flat)
    out, at = [], 0
    for r, c in zip(rows, cols):
        out.append(flat[at : at + r * c].reshape(int(r), int(c)))
        at += int(r * c)
    return out, int(visited), int(intervals)


@ngjit_parallel
def _reference_cone_slots(pos, radius, apex, axis, cos_half, keep):
    """Every frame's cone of every ordered pair (i, j), i != j, in slot ``f m (m - 1) + p``
    (p counts the ordered pairs in (i, j) order): apex at the midpoint, axis towards j,
    ``cos = sqrt(1 - (r_j / d)^2)`` with d half the distance; ``keep`` says whether it
    exists (both markers seen, spheres apart, the apex outside marker j)."""
    n_frames, m = pos.shape[0], pos.shape[1]
    per = m * (m - 1)
    for f in prange(n_frames):
        p = f * per
        for i in range(m):
            for j in range(m):
                if i == j:
                    continue
                dx = pos[f, j, 0] - pos[f, i, 0]
                dy = pos[f, j, 1] - pos[f, i, 1]
                dz = pos[f, j, 2] - pos[f, i, 2]
                d = 0.5 * math.sqrt(dx * dx + dy * dy + dz * dz)
                ok = d == d and d < np.inf and 2.0 * d >= radius[i] + radius[j] and d > radius[j]
                keep[p] = ok
                if ok:
                    apex[p, 0] = 0.5 * (pos[f, i, 0] + pos[f, j, 0])
                    apex[p, 1] = 0.5 * (pos[f, i, 1] + pos[f, j, 1])
                    apex[p, 2] = 0.5 * (pos[f, i, 2] + pos[f, j, 2])
                    axis[p, 0] = 0.5 * dx / d
                    axis[p, 1] = 0.5 * dy / d
                    axis[p, 2] = 0.5 * dz / d
                    s = radius[j] / d
                    cos_half[p] = math.sqrt(1.0 - s * s)
                p += 1


def reference_cones(positions, radius):
    """The merges layer's cones of ``positions`` (n_frames, n_markers, 3; NaN: not seen),
    built here with no camplace code: one slot per frame and ordered pair, filled in
    parallel over the frames, then the existing ones taken (a plain ``Cones``)."""
    from camplace.model import Cones

    pos = np.ascontiguousarray(positions, dtype=np.float64)
    r = np.ascontiguousarray(radius, dtype=np.float64)
    n = pos.shape[0] * pos.shape[1] * (pos.shape[1] - 1)
    apex, axis, cos_half, keep = np.empty((n, 3)), np.empty((n, 3)), np.empty(n), np.zeros(n, dtype=np.bool_)
    _reference_cone_slots(pos, r, apex, axis, cos_half, keep)
    return Cones(apex[keep], axis[keep], cos_half[keep])


def reference_map(positions, radius, surfaces, n_threads=None):
    """The merges layer end to end, as :func:`camplace.occlusion_map` makes it from a
    trial: :func:`reference_cones`, then :func:`count_cones_reference`.  Returns the
    counts per surface (the baseline ``bench_map.py --end-to-end`` times the production
    map against)."""
    return count_cones_reference(reference_cones(positions, radius), surfaces, n_threads)[0]
