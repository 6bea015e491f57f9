"""Numba kernel rasterising the shadows of body segments and obstacles (arrays and scalars
only).

A *shadow* is what one occluder hides of one marker centre ``M`` in one frame: the set of
camera positions ``P`` whose straight segment from ``M`` meets the occluder's open
interior.  Three kinds, one row of ``prm`` each:

- ``CAPSULE``: ``prm = (M, A, B, rho)``; P is shadowed when the segment M-P passes closer
  than ``rho`` to the axis segment A-B (:func:`_capsule_hit`);
- ``BOX``: ``prm = (M, lo, hi)``; the open axis-aligned box (:func:`_box_hit`, slabs);
- ``CYLINDER``: ``prm = (M, lo, hi, radius, axis)``; the open cylinder whose axis is
  parallel to coordinate ``axis`` through the centre of ``lo .. hi``
  (:func:`_cylinder_hit`).

Each shadow is convex: if segments M-P1 and M-P2 meet a convex set C at Q1 and Q2, every
point of segment P1-P2 is reached from M through a point of the segment Q1-Q2.  So its
section by a surface plane meets every row of cells in one run of columns, and the
scanline method of :mod:`camplace.mapping.raster._kernel` applies.  Per shadow and surface:

1. a range of rows that holds the section (:func:`_capsule_rows`, or the cone around the
   obstacle's bounding sphere);
2. per row, an interval of the row line that holds the section's chord and is close to
   it (:func:`_capsule_interval`, :func:`_polygon_interval`);
3. both ends of the run settled with the exact predicate on the cell centres
   (:func:`_settle`): grow while the outer neighbour is shadowed, shrink while the end is
   not.  The counts are therefore those of the predicate on every centre wherever the
   float predicate is itself convex along the row (everywhere except at ties).

Step 3 is skipped on the rows of a capsule where the shadow is exactly the open cone over
the capsule (the row beyond ``max(|MA|, |MB|) + rho`` from M, or the capsule wholly on
M's side of the surface): there the chords of step 2 are exact, and when both ends lie
farther from a cell-centre boundary than a bound on their rounding and on the
predicate's (:func:`_fast_setup`, :func:`_fast_rows`) the run is taken as it is.  A chord
may be a half-line (the row's direction inside a ball cone or inside the polyhedral cone):
its open end runs off the surface and only its finite end needs the bound.  When M lies
within rho of the axis line beyond an end cap there are no tangent planes, and the cone
over the capsule is the cone over that end's ball (:func:`_beyond_cap`), taken the same
way; the checked rows of such a capsule start from that ball's chords too (grown by a
relative 1e-6) rather than from the cone around the capsule's bounding sphere, which left
the settling step hundreds of cells to walk per row.  Rows near a tie, near M, or whose
chords are nearly empty or nearly parallel to a cone's side keep the checks.

The capsule's interval is that of the cone from M over the capsule, which is the convex
hull of the cones over its two end balls; seen on a plane, the hull of two convex sets is
the two sets and the quadrilateral between their common tangent points, here the
polyhedral cone spanned by the four rays from M to the points where the capsule touches
its two tangent planes through M.  That cone holds the shadow, and differs from it only
between M and the capsule (a plane cutting the capsule or passing between it and M), where
the shrinking step removes the columns in front of the capsule.  An obstacle's interval
is exact: in the coordinates (tau, b) of the point M + tau (P0 - M) + b u of the segment
from M to the row's point P0 + s u, the obstacle is a polygon (a cylinder's disc is
replaced by a circumscribed 16-gon, a superset the settling trims), and the chord is the
range of s = b / tau over its vertices.
"""

from __future__ import annotations

import math

import numpy as np

from camplace._jit import ngjit, ngjit_inline
from camplace.mapping.raster._atomic import fetch_add, run_workers
from camplace.mapping.raster._kernel import line_interval, row_range, to_columns
from camplace.mapping.raster._rowsum import sum_claimed_rows

CAPSULE = 0
BOX = 1
CYLINDER = 2

#: Sides of the polygon circumscribing a cylinder's disc in the row interval.
N_SIDES = 16

# Slack [cells] around the rectangle when clipping the polygons of the row ranges and row
# intervals: they only have to hold the true ones.
_SLACK = 1.0

# Largest polygon the clipper sees: 4 corners plus one vertex per half-plane (also holds
# the 2 N_SIDES projected corners of a cylinder's prism).
_MAX_VERTS = max(4 + 2 + 2 * 3 + N_SIDES + 4, 2 * N_SIDES)


@ngjit_inline
def _capsule_hit(px, py, pz, prm):
    """Whether the segment from M to P passes closer than rho to the segment A-B.

    Closest points of two segments (clamped minimiser of |M + s d1 - A - t d2|^2, as in
    Ericson, *Real-Time Collision Detection* 5.1.9), then the squared distance < rho^2.
    """
    mx = prm[0]
    my = prm[1]
    mz = prm[2]
    ax = prm[3]
    ay = prm[4]
    az = prm[5]
    d1x = px - mx
    d1y = py - my
    d1z = pz - mz
    d2x = prm[6] - ax
    d2y = prm[7] - ay
    d2z = prm[8] - az
    rx = mx - ax
    ry = my - ay
    rz = mz - az
    a = d1x * d1x + d1y * d1y + d1z * d1z
    e = d2x * d2x + d2y * d2y + d2z * d2z
    f = d2x * rx + d2y * ry + d2z * rz
    s = 0.0
    t = 0.0
    if a == 0.0:
        if e > 0.0:
            t = min(max(f / e, 0.0), 1.0)
    else:
        c = d1x * rx + d1y * ry + d1z * rz
        if e == 0.0:
            s = min(max(-c / a, 0.0), 1.0)
        else:
            b = d1x * d2x + d1y * d2y + d1z * d2z
            denom = a * e - b * b
            if denom > 0.0:
                s = min(max((b * f - c * e) / denom, 0.0), 1.0)
            t = (b * s + f) / e
            if t < 0.0:
                t = 0.0
                s = min(max(-c / a, 0.0), 1.0)
            elif t > 1.0:
                t = 1.0
                s = min(max((b - c) / a, 0.0), 1.0)
    gx = rx + d1x * s - d2x * t
    gy = ry + d1y * s - d2y * t
    gz = rz + d1z * s - d2z * t
    rho = prm[9]
    return gx * gx + gy * gy + gz * gz < rho * rho


@ngjit_inline
def _box_hit(px, py, pz, prm):
    """Whether the segment from M to P meets the open box lo..hi (slab test)."""
    t_in = -np.inf
    t_out = np.inf
    for k in range(3):
        m = prm[k]
        d = (px, py, pz)[k] - m
        lo = prm[3 + k]
        hi = prm[6 + k]
        if d == 0.0:
            if not (lo < m and m < hi):
                return False
        else:
            t0 = (lo - m) / d
            t1 = (hi - m) / d
            if t0 > t1:
                t0, t1 = t1, t0
            t_in = max(t_in, t0)
            t_out = min(t_out, t1)
    return max(t_in, 0.0) < min(t_out, 1.0)


@ngjit_inline
def _cylinder_hit(px, py, pz, prm):
    """Whether the segment from M to P meets the open cylinder: the axial slab gives an
    open interval of the segment's parameter, the disc the open interval between the
    roots of the radial quadratic; they must overlap inside [0, 1]."""
    axis = int(prm[10])
    radius = prm[9]
    t_in = 0.0
    t_out = 1.0
    qa = 0.0
    qb = 0.0
    qc = -radius * radius
    for k in range(3):
        m = prm[k]
        d = (px, py, pz)[k] - m
        lo = prm[3 + k]
        hi = prm[6 + k]
        if k == axis:
            if d == 0.0:
                if not (lo < m and m < hi):
                    return False
            else:
                t0 = (lo - m) / d
                t1 = (hi - m) / d
                if t0 > t1:
                    t0, t1 = t1, t0
                t_in = max(t_in, t0)
                t_out = min(t_out, t1)
        else:
            off = m - 0.5 * (lo + hi)
            qa += d * d
            qb += off * d
            qc += off * off
    if qa == 0.0:
        return qc < 0.0 and t_in < t_out
    disc = qb * qb - qa * qc
    if not disc > 0.0:
        return False
    r = math.sqrt(disc)
    t_in = max(t_in, (-qb - r) / qa)
    t_out = min(t_out, (-qb + r) / qa)
    return t_in < t_out


@ngjit
def _hit(kind, prm, cp, col, yvx, yvy, yvz):
    """The predicate of a shadow at the centre of cell ``col`` of a row (``cp[col]`` +
    ``yv``, summed in the order of ``Surface.cell_centres``).

    An ordinary call, not inlined: :func:`_settle` calls it eight times, and eight inlined
    copies of the three predicates were a large part of the kernel's first compile; the
    checked rows that call it are 0.01% of a trial's."""
    px = cp[col, 0] + yvx
    py = cp[col, 1] + yvy
    pz = cp[col, 2] + yvz
    if kind == CAPSULE:
        return _capsule_hit(px, py, pz, prm)
    if kind == BOX:
        return _box_hit(px, py, pz, prm)
    return _cylinder_hit(px, py, pz, prm)


@ngjit_inline
def _settle(lo, hi, kind, prm, cp, cols, yvx, yvy, yvz):
    """Make the run (lo, hi) of a row agree with the predicate: grow while the outer
    neighbour is shadowed, shrink while an end is not.  The usual case, both ends right,
    costs four tests."""
    if lo > hi:
        return lo, hi
    in_lo = _hit(kind, prm, cp, lo, yvx, yvy, yvz)
    in_hi = _hit(kind, prm, cp, hi, yvx, yvy, yvz)
    out_lo = lo == 0 or not _hit(kind, prm, cp, lo - 1, yvx, yvy, yvz)
    out_hi = hi == cols - 1 or not _hit(kind, prm, cp, hi + 1, yvx, yvy, yvz)
    if in_lo and in_hi and out_lo and out_hi:
        return lo, hi
    if in_lo:
        while lo > 0 and _hit(kind, prm, cp, lo - 1, yvx, yvy, yvz):
            lo -= 1
    else:
        lo += 1
        while lo <= hi and not _hit(kind, prm, cp, lo, yvx, yvy, yvz):
            lo += 1
        if lo > hi:
            return lo, hi
    if _hit(kind, prm, cp, hi, yvx, yvy, yvz):
        while hi < cols - 1 and _hit(kind, prm, cp, hi + 1, yvx, yvy, yvz):
            hi += 1
    else:
        hi -= 1
        while hi > lo and not _hit(kind, prm, cp, hi, yvx, yvy, yvz):
            hi -= 1
    return lo, hi


@ngjit
def _clip(xs, ys, n, a, b, c, xo, yo):
    """Clip the convex polygon (xs, ys)[:n] to a x + b y + c >= 0 (Sutherland-Hodgman);
    the result goes to (xo, yo), its vertex count is returned."""
    m = 0
    if n == 0:
        return 0
    px = xs[n - 1]
    py = ys[n - 1]
    fp = a * px + b * py + c
    for k in range(n):
        qx = xs[k]
        qy = ys[k]
        fq = a * qx + b * qy + c
        if (fp >= 0.0) != (fq >= 0.0):
            r = fp / (fp - fq)
            xo[m] = px + r * (qx - px)
            yo[m] = py + r * (qy - py)
            m += 1
        if fq >= 0.0:
            xo[m] = qx
            yo[m] = qy
            m += 1
        px = qx
        py = qy
        fp = fq
    return m


@ngjit
def _ball_cone(mx, my, mz, cx, cy, cz, rho):
    """Unit axis and c^2 of the cone from M tangent to the ball (C, rho): (ax, ay, az, c2),
    c2 = 0 (a half-space) when M is not outside the ball."""
    ax = cx - mx
    ay = cy - my
    az = cz - mz
    dist = math.sqrt(ax * ax + ay * ay + az * az)
    if dist == 0.0:
        return 0.0, 0.0, 1.0, -1.0
    ax /= dist
    ay /= dist
    az /= dist
    ratio = rho / dist
    c2 = 1.0 - ratio * ratio
    return ax, ay, az, max(c2, 0.0)


@ngjit
def _cone_rows(wx, wy, wz, ux, uy, uz, vx, vy, vz, nx, ny, nz, ax, ay, az, c2, cell, rows, cols):
    """Rows (first, last) of a surface the cone (apex at -w from the origin, unit axis a,
    c2 = cos^2 of the half-angle) can touch; first > last if none, all rows for c2 <= 0
    (a half-space or worse)."""
    if c2 < 0.0:
        return 1, 0
    if c2 < 1e-6:
        return 0, rows - 1
    dist = -(wx * nx + wy * ny + wz * nz)
    na = ax * nx + ay * ny + az * nz
    c = math.sqrt(c2)
    sin_half = math.sqrt((1.0 - c) * (1.0 + c)) + 1e-9
    if (dist > 1e-9 and na >= sin_half) or (dist < -1e-9 and na <= -sin_half):
        return 1, 0
    return row_range(wx, wy, wz, ux, uy, uz, vx, vy, vz, ax, ay, az, c2, cell, rows, cols, dist)


@ngjit
def _tangent_planes(prm, planes, ray):
    """The four faces of the polyhedral cone spanned by the rays from M to the points
    where the capsule touches its two tangent planes through M: ``planes[k]`` = (n, 0)
    with the cone {P: n . (P - M) >= 0 for all k}; ``ray`` (4, 3) is scratch space.
    Returns False when there is none (M
    within rho of the axis line, or a segment of no length)."""
    mx = prm[0]
    my = prm[1]
    mz = prm[2]
    ax = prm[3]
    ay = prm[4]
    az = prm[5]
    wx = prm[6] - ax
    wy = prm[7] - ay
    wz = prm[8] - az
    rho = prm[9]
    wl = math.sqrt(wx * wx + wy * wy + wz * wz)
    if wl == 0.0:
        return False
    wx /= wl
    wy /= wl
    wz /= wl
    # Offset q of M from the axis line, across it.
    rx = mx - ax
    ry = my - ay
    rz = mz - az
    along = rx * wx + ry * wy + rz * wz
    qx = rx - along * wx
    qy = ry - along * wy
    qz = rz - along * wz
    h = math.sqrt(qx * qx + qy * qy + qz * qz)
    if not h > rho * (1.0 + 1e-9):
        return False
    # Tangent points from q to the circle of radius rho across the axis:
    # T = (rho^2 / h^2) q +- (rho / h^2) sqrt(h^2 - rho^2) (w x q).
    k1 = rho * rho / (h * h)
    k2 = rho * math.sqrt((h - rho) * (h + rho)) / (h * h)
    px_ = wy * qz - wz * qy
    py_ = wz * qx - wx * qz
    pz_ = wx * qy - wy * qx
    # Rays from M to A + T+, B + T+, B + T-, A + T- (in cyclic order).
    for j in range(4):
        sign = 1.0 if j < 2 else -1.0
        end = 1.0 if (j == 1 or j == 2) else 0.0
        ray[j, 0] = ax + end * wl * wx + k1 * qx + sign * k2 * px_ - mx
        ray[j, 1] = ay + end * wl * wy + k1 * qy + sign * k2 * py_ - my
        ray[j, 2] = az + end * wl * wz + k1 * qz + sign * k2 * pz_ - mz
    cx = ray[0, 0] + ray[1, 0] + ray[2, 0] + ray[3, 0]
    cy = ray[0, 1] + ray[1, 1] + ray[2, 1] + ray[3, 1]
    cz = ray[0, 2] + ray[1, 2] + ray[2, 2] + ray[3, 2]
    for j in range(4):
        r1 = ray[j]
        r2 = ray[(j + 1) % 4]
        nx = r1[1] * r2[2] - r1[2] * r2[1]
        ny = r1[2] * r2[0] - r1[0] * r2[2]
        nz = r1[0] * r2[1] - r1[1] * r2[0]
        if nx * cx + ny * cy + nz * cz < 0.0:
            nx = -nx
            ny = -ny
            nz = -nz
        planes[j, 0] = nx
        planes[j, 1] = ny
        planes[j, 2] = nz
    return True


@ngjit
def _beyond_cap(p):
    """For a capsule without tangent planes: (end, inner).  ``end`` is 0 (or 1) when M
    lies beyond the cap of A (of B), -1 when it lies alongside the axis segment (then on
    the capsule's surface: the tie case rho = d); ``inner`` is True when M lies inside
    the capsule's cylinder by a relative margin (and always for a segment of no length).

    Beyond A and inside the cylinder, every ray from M that meets the open capsule meets
    the open ball at A: its distance from the axis line, a convex function along the
    ray, is below rho at M and where it meets the capsule, so below rho where the ray
    crosses the plane of A across the axis (or it meets the capsule at a point nearest A
    already).  So the cone over the capsule is the cone over that ball.
    """
    wx = p[6] - p[3]
    wy = p[7] - p[4]
    wz = p[8] - p[5]
    ww = wx * wx + wy * wy + wz * wz
    if ww == 0.0:
        return 0, True
    rx = p[0] - p[3]
    ry = p[1] - p[4]
    rz = p[2] - p[5]
    along = (rx * wx + ry * wy + rz * wz) / ww
    qx = rx - along * wx
    qy = ry - along * wy
    qz = rz - along * wz
    h2 = qx * qx + qy * qy + qz * qz
    rho = p[9]
    inner = h2 < (rho * (1.0 - 1e-6)) ** 2
    if along < 0.0:
        return 0, inner
    if along > 1.0:
        return 1, inner
    return -1, False


@ngjit
def _planes_rows(planes, wx, wy, wz, ux, uy, uz, vx, vy, vz, cell, rows, cols, xa, ya, xb, yb):
    """Rows (first, last) the polyhedral cone {n_k . (P - M) >= 0} meets on the surface
    rectangle (``w`` = origin - M), by clipping the rectangle in plane coordinates."""
    slack = _SLACK * cell
    su = cols * cell + slack
    sv = rows * cell + slack
    xa[0] = -slack
    ya[0] = -slack
    xa[1] = su
    ya[1] = -slack
    xa[2] = su
    ya[2] = sv
    xa[3] = -slack
    ya[3] = sv
    n = np.int64(4)  # not a literal 4: one specialisation of _clip (see camplace._jit)
    for k in range(4):
        nx = planes[k, 0]
        ny = planes[k, 1]
        nz = planes[k, 2]
        scale = math.sqrt(nx * nx + ny * ny + nz * nz)
        # n . (w + s u + t v) >= -tol: a little wide, never narrow.
        c = nx * wx + ny * wy + nz * wz + 1e-9 * scale * (cell + abs(wx) + abs(wy) + abs(wz))
        if k % 2 == 0:
            n = _clip(xa, ya, n, nx * ux + ny * uy + nz * uz, nx * vx + ny * vy + nz * vz, c, xb, yb)
        else:
            n = _clip(xb, yb, n, nx * ux + ny * uy + nz * uz, nx * vx + ny * vy + nz * vz, c, xa, ya)
    if n == 0:
        return 1, 0
    tmin = np.inf
    tmax = -np.inf
    for k in range(n):
        tmin = min(tmin, ya[k])
        tmax = max(tmax, ya[k])
    first = int(math.ceil(tmin / cell - 0.5)) - 1
    last = int(math.floor(tmax / cell - 0.5)) + 1
    return max(first, 0), min(last, rows - 1)


@ngjit
def _capsule_interval(w0x, w0y, w0z, ux, uy, uz, ca, cb, has_planes, planes):
    """Interval of s along the row line M + w0 + s u inside the cone over the capsule:
    the hull of the chords of the two ball cones and of the polyhedral cone between them
    (``ca``, ``cb`` = (ax, ay, az, c2) of the ball cones)."""
    lo = np.inf
    hi = -np.inf
    for cone in (ca, cb):
        if cone[3] == 0.0:
            # A half-space (the cone kernel's chord assumes c > 0).
            g0 = w0x * cone[0] + w0y * cone[1] + w0z * cone[2]
            da = ux * cone[0] + uy * cone[1] + uz * cone[2]
            if da > 0.0:
                lo = min(lo, -g0 / da)
                hi = np.inf
            elif da < 0.0:
                lo = -np.inf
                hi = max(hi, -g0 / da)
            elif g0 >= 0.0:
                lo = -np.inf
                hi = np.inf
        elif cone[3] > 0.0:
            l1, h1, _ = line_interval(w0x, w0y, w0z, ux, uy, uz, cone[0], cone[1], cone[2], cone[3])
            if l1 <= h1:
                lo = min(lo, l1)
                hi = max(hi, h1)
    if has_planes:
        l2 = -np.inf
        h2 = np.inf
        for k in range(4):
            alpha = planes[k, 0] * w0x + planes[k, 1] * w0y + planes[k, 2] * w0z
            beta = planes[k, 0] * ux + planes[k, 1] * uy + planes[k, 2] * uz
            if beta > 0.0:
                l2 = max(l2, -alpha / beta)
            elif beta < 0.0:
                h2 = min(h2, -alpha / beta)
            elif alpha < 0.0:
                l2 = np.inf
        if l2 <= h2:
            lo = min(lo, l2)
            hi = max(hi, h2)
    return lo, hi


# Relative rounding allowance of the fast rows (far above the few ulps of each step, so
# that the margins below stay bounds; a row within them of a tie takes the checked path).
_KAPPA = 1e-13


@ngjit_inline
def _col_lo(x, cols):
    """First column whose centre index offset ``x`` = s / cell - 0.5 reaches, as
    :func:`camplace.mapping.raster._kernel.to_columns` clips it."""
    if not x > -1.0:
        return 0
    if x >= cols:
        return cols
    return int(math.ceil(x))


@ngjit_inline
def _col_hi(y, cols):
    """Last column at or below ``y`` = s / cell - 0.5, clipped as by ``to_columns``."""
    if not y < cols:
        return cols - 1
    if y < 0.0:
        return -1
    return int(math.floor(y))


@ngjit
def _fast_setup(p, planes, ray, pk, with_planes):
    """Error model of the rows that skip the checks, for a capsule with tangent planes.

    Returns (ok, eps_ang, r_far): ``eps_ang`` [rad] bounds how far, seen from M, the
    predicate's float boundary can lie from the exact shadow's (its squared distance is
    off by about kappa S^2, S the size of the configuration, i.e. a distance error of
    kappa S^2 / rho at a point at least d - rho from M); ``r_far`` [m] is the distance
    beyond which every point P sees the whole capsule before it (there the shadow is the
    open cone over the capsule, whose chords the fast rows use).  ``pk[k]`` [rad] bounds
    the angular error of tangent plane k (rays off by kappa S, more as M nears the
    cylinder where the tangent points are ill-conditioned).  ok is False when M is too
    close to the capsule for such a bound (the tie case rho = d).  Without
    ``with_planes`` (the cone over one end's ball, :func:`_beyond_cap`) ``pk`` is not
    filled.
    """
    mx = p[0]
    my = p[1]
    mz = p[2]
    rho = p[9]
    abx = p[6] - p[3]
    aby = p[7] - p[4]
    abz = p[8] - p[5]
    ma = math.sqrt((p[3] - mx) ** 2 + (p[4] - my) ** 2 + (p[5] - mz) ** 2)
    mb = math.sqrt((p[6] - mx) ** 2 + (p[7] - my) ** 2 + (p[8] - mz) ** 2)
    ab2 = abx * abx + aby * aby + abz * abz
    ab = math.sqrt(ab2)
    along = 0.0
    if ab2 > 0.0:
        along = ((mx - p[3]) * abx + (my - p[4]) * aby + (mz - p[5]) * abz) / ab2
        along = min(max(along, 0.0), 1.0)
    fx = mx - p[3] - along * abx
    fy = my - p[4] - along * aby
    fz = mz - p[5] - along * abz
    d = math.sqrt(fx * fx + fy * fy + fz * fz)
    size = ma + mb + ab + rho
    gap = d - rho
    if not (gap > 1e-6 * size and rho > 0.0):
        return False, 0.0, 0.0
    eps_ang = _KAPPA * (size * size / rho + size) / gap
    if not with_planes:
        # The cone over one end's ball (_beyond_cap): no tangent planes to bound.
        return True, eps_ang, max(ma, mb) + rho
    # Distance h of M from the axis line (tangent points: sqrt(h^2 - rho^2)).
    wx = abx / ab
    wy = aby / ab
    wz = abz / ab
    rx = mx - p[3]
    ry = my - p[4]
    rz = mz - p[5]
    t = rx * wx + ry * wy + rz * wz
    qx = rx - t * wx
    qy = ry - t * wy
    qz = rz - t * wz
    h = math.sqrt(qx * qx + qy * qy + qz * qz)
    tang = (h - rho) * (h + rho)
    if not tang > 1e-12 * h * h:
        return False, 0.0, 0.0
    eps_ray = _KAPPA * size * (1.0 + rho * h / tang)
    for k in range(4):
        r1 = ray[k]
        r2 = ray[(k + 1) % 4]
        l1 = math.sqrt(r1[0] * r1[0] + r1[1] * r1[1] + r1[2] * r1[2])
        l2 = math.sqrt(r2[0] * r2[0] + r2[1] * r2[1] + r2[2] * r2[2])
        nn = math.sqrt(planes[k, 0] ** 2 + planes[k, 1] ** 2 + planes[k, 2] ** 2)
        if not nn > 0.0:
            return False, 0.0, 0.0
        pk[k] = eps_ray * (l1 + l2) / nn
    return True, eps_ang, max(ma, mb) + rho


# Rows per block of the fast rows (:func:`_fast_rows`): their buffers stay in L1.
_BLOCK = 64


@ngjit
def _fast_rows(first, nb, cell, cc, pc, sc, pk, eps_ang, r_far2, inv_cell, cols, fb, lo_buf, hi_buf, ok_buf):
    """Runs (``lo_buf[j]``, ``hi_buf[j]``) of rows ``first + j``, j < ``nb``, from the
    exact chords of the cone over the capsule (or over one end's ball when ``sc[8]`` =
    0), without testing any centre; ``ok_buf[j]`` is False when the row needs the
    checked path: it comes within ``r_far`` of M (the shadow there is not the cone), a
    chord is within its error bound of vanishing, a polyhedral half-line's faces are too
    near the row's direction (``sc[7]`` = 0), or an end lies within its error bound of a
    cell-centre boundary.  Half-line chords (``qa`` > 0, or all faces on one side) keep
    their open end at infinity.  ``fb`` (8, ``_BLOCK``) is scratch space.

    Branch-free per row, so that the compiler does the rows of a block side by side in
    vector registers (as :func:`camplace.mapping.raster._kernel._fast_rows`): one pass over the
    block per ball cone and one for the tangent planes, each with the kind of its chord
    (bounded or a half-line, towards which side) decided once per surface, and a row's
    outcomes merged by selects.  A row with |w0|^2 <= 0 (the row line through M within
    rounding) is sent to the checked path, so that no square root or division of a row
    that is taken meets a zero.

    ``sc`` = (w.u, v.u, w.w, w.v, v.v, u.u, kappa * scale of the coordinates, polyhedral
    half-lines allowed, tangent planes used) of the surface (w = origin - M); ``cc[j]``
    = (w.a, v.a, u.a, c2, qa, 1 / qa) of ball cone j; ``pc[k]`` = (n.w, n.v, 1 / (n.u),
    |n| / |n.u|) of tangent plane k.  Every quantity is that of :func:`_capsule_interval`
    rewritten in these per-surface constants: the row's point w0 = w + t v enters only
    through w0.a, w0.u, w0.w0 and n.w0.  The bound on an end s is its displacement under
    a boundary moved by ``eps_ang`` |w| (plus the coordinates' rounding), divided by the
    slope at which the row crosses it.
    """
    kap = _KAPPA
    abs_err = sc[6]
    ts = fb[0]
    wus = fb[1]
    w2s = fb[2]
    w0s = fb[3]
    los = fb[4]
    his = fb[5]
    mlos = fb[6]
    mhis = fb[7]
    uu = sc[5]
    for j in range(nb):
        t = (first + j + 0.5) * cell
        wu0 = sc[0] + t * sc[1]
        w2 = sc[2] + t * (2.0 * sc[3] + t * sc[4])
        # Squared distance of M from the row line: every point of it is beyond r_far.
        ok_buf[j] = (w2 > 0.0) & ((r_far2 < 0.0) | (w2 - wu0 * wu0 / uu > r_far2))
        ts[j] = t
        wus[j] = wu0
        w2s[j] = w2
        w0s[j] = math.sqrt(max(w2, 0.0))
        los[j] = np.inf
        his[j] = -np.inf
        mlos[j] = 0.0
        mhis[j] = 0.0
    # One ball's cone alone (sc[8] = 0) or both and the tangent planes.
    for c in range(2 if sc[8] != 0.0 else 1):
        wa = cc[c, 0]
        va = cc[c, 1]
        da = cc[c, 2]
        c2 = cc[c, 3]
        qa = cc[c, 4]
        inv_qa = cc[c, 5]
        if qa > 0.0:
            # The row's direction lies inside the cone (robustly: see _surface_constants):
            # Q >= 0 on two half-lines, one per nappe, and g = w.a has the sign of da on
            # the one towards +s.  So the chord is [larger root, inf) for da > 0, else
            # (-inf, smaller root]; only its finite end needs a margin.  (The row line
            # misses M, where alone g = 0 inside the double cone, so disc > 0.)
            up = da > 0.0
            for j in range(nb):
                t = ts[j]
                g0 = wa + t * va
                qb = g0 * da - c2 * wus[j]
                qc = g0 * g0 - c2 * w2s[j]
                disc = qb * qb - qa * qc
                r = math.sqrt(max(disc, 0.0))
                rs = r if disc > 0.0 else 1.0
                s_end = (r - qb) * inv_qa if up else (-qb - r) * inv_qa
                e = w0s[j] + abs(s_end)
                m = e * (eps_ang * e + abs_err + 4.0 * kap * e) * (0.5 / rs) + kap * (abs(qb) + r) * inv_qa + kap * e
                ok_buf[j] = ok_buf[j] & (disc > 0.0)
                lo = los[j]
                hi = his[j]
                mlo = mlos[j]
                mhi = mhis[j]
                los[j] = (s_end if s_end < lo else lo) if up else -np.inf
                his[j] = np.inf if up else (s_end if s_end > hi else hi)
                mlos[j] = max(mlo, m) if up else mlo
                mhis[j] = mhi if up else max(mhi, m)
        else:
            for j in range(nb):
                t = ts[j]
                w0 = w0s[j]
                g0 = wa + t * va
                qb = g0 * da - c2 * wus[j]
                qc = g0 * g0 - c2 * w2s[j]
                disc = qb * qb - qa * qc
                mid = -qb * inv_qa
                wm = w0 + abs(mid)
                # Error of Q (m^2) near the chord: a boundary moved by eps_ang |w| and
                # rounding.  max Q over the line is disc / |qa|.
                dq = wm * (eps_ang * wm + abs_err) + 4.0 * kap * wm * wm
                top_q = disc * (-inv_qa)
                low = top_q <= dq
                gm = g0 + mid * da
                # Near a tie of the chord's existence or of its nappe: the checked path.
                unsure = (low & (top_q >= -dq)) | ((not low) & (gm < 0.0) & (gm >= -1e-9 * wm))
                there = (not low) & (gm >= 0.0)
                r = math.sqrt(max(disc, 0.0))
                s1 = (r - qb) * inv_qa
                s2 = (-qb - r) * inv_qa
                half = 0.5 / (r if disc > 0.0 else 1.0)
                e1 = w0 + abs(s1)
                e2 = w0 + abs(s2)
                root = kap * (abs(qb) + r) * (-inv_qa)
                m1 = e1 * (eps_ang * e1 + abs_err + 4.0 * kap * e1) * half + root + kap * e1
                m2 = e2 * (eps_ang * e2 + abs_err + 4.0 * kap * e2) * half + root + kap * e2
                ok_buf[j] = ok_buf[j] & (not unsure)
                lo = los[j]
                hi = his[j]
                mlo = mlos[j]
                mhi = mhis[j]
                los[j] = s1 if there & (s1 < lo) else lo
                his[j] = s2 if there & (s2 > hi) else hi
                mlos[j] = max(mlo, m1) if there else mlo
                mhis[j] = max(mhi, m2) if there else mhi
    if sc[8] != 0.0:
        half_ok = sc[7] != 0.0
        for j in range(nb):
            t = ts[j]
            we = w0s[j]
            l2 = -np.inf
            h2 = np.inf
            ml2 = 0.0
            mh2 = 0.0
            for k in range(4):
                alpha = pc[k, 0] + t * pc[k, 1]
                inv_beta = pc[k, 2]
                sk = -alpha * inv_beta
                mk = pc[k, 3] * ((eps_ang + pk[k]) * (we + abs(sk)) + abs_err) + kap * (we + abs(sk))
                pos = inv_beta > 0.0
                l2 = sk if pos & (sk > l2) else l2
                h2 = sk if (not pos) & (sk < h2) else h2
                ml2 = max(ml2, mk) if pos else ml2
                mh2 = mh2 if pos else max(mh2, mk)
            # The row's direction inside the polyhedral cone: its chord is a half-line,
            # taken as such only where no face's error can tilt it the other way.
            bounded = (l2 > -np.inf) & (h2 < np.inf)
            wide = l2 <= h2 - (ml2 + mh2)
            ok_buf[j] = ok_buf[j] & (bounded | half_ok) & (wide | (not (l2 <= h2 + (ml2 + mh2))))
            lo = los[j]
            hi = his[j]
            los[j] = l2 if wide & (l2 < lo) else lo
            his[j] = h2 if wide & (h2 > hi) else hi
            mlos[j] = max(mlos[j], ml2) if wide else mlos[j]
            mhis[j] = max(mhis[j], mh2) if wide else mhis[j]
    top = float(cols)
    for j in range(nb):
        lo = los[j]
        hi = his[j]
        empty = lo > hi
        x = lo * inv_cell - 0.5
        mx = mlos[j] * inv_cell + 1e-9
        y = hi * inv_cell - 0.5
        my = mhis[j] * inv_cell + 1e-9
        # First column whose centre x reaches, last at or below y, clipped as by
        # to_columns (the clamp first: x and y may be infinite).
        a_lo = max(math.ceil(min(max(x - mx, -1.0), top)), 0.0)
        b_lo = max(math.ceil(min(max(x + mx, -1.0), top)), 0.0)
        a_hi = min(math.floor(min(max(y + my, -1.0), top)), top - 1.0)
        b_hi = min(math.floor(min(max(y - my, -1.0), top)), top - 1.0)
        ok_buf[j] = ok_buf[j] & (empty | ((a_lo == b_lo) & (a_hi == b_hi)))
        lo_buf[j] = 1 if empty else int(a_lo)
        hi_buf[j] = 0 if empty else int(a_hi)


@ngjit
def _surface_constants(
    wx, wy, wz, ux, uy, uz, vx, vy, vz, ca, cb, planes, origin, mx, my, mz, su, sv, cc, pc, sc, eps_ang, pk, with_planes
):
    """Fill the per-surface constants of :func:`_fast_rows`; False when the surface's rows
    cannot use it (the row direction near a ball cone's side, or parallel to a tangent
    plane).  Without ``with_planes`` only the cone ``ca`` is used."""
    sc[0] = wx * ux + wy * uy + wz * uz
    sc[1] = vx * ux + vy * uy + vz * uz
    sc[2] = wx * wx + wy * wy + wz * wz
    sc[3] = wx * vx + wy * vy + wz * vz
    sc[4] = vx * vx + vy * vy + vz * vz
    uu = ux * ux + uy * uy + uz * uz
    sc[5] = uu
    scale = math.sqrt(origin[0] ** 2 + origin[1] ** 2 + origin[2] ** 2) + su + sv + math.sqrt(mx * mx + my * my + mz * mz)
    sc[6] = _KAPPA * scale
    # Both cones' chords are then of one kind along the whole surface: bounded (the
    # row's direction outside the double cone) or half-lines (inside it); a boundary
    # moved by eps_ang changes qa by a few eps_ang, so the margin keeps the kind.
    qa_min = 1e-6 + 8.0 * eps_ang
    for j in range(2):
        cone = ca if j == 0 else cb
        da = ux * cone[0] + uy * cone[1] + uz * cone[2]
        qa = da * da - cone[3] * uu
        if not abs(qa) > qa_min:
            return False
        cc[j, 0] = wx * cone[0] + wy * cone[1] + wz * cone[2]
        cc[j, 1] = vx * cone[0] + vy * cone[1] + vz * cone[2]
        cc[j, 2] = da
        cc[j, 3] = cone[3]
        cc[j, 4] = qa
        cc[j, 5] = 1.0 / qa
    # sc[8] = 1: two ball cones and the tangent planes; 0: one ball's cone (ca).
    sc[8] = 1.0 if with_planes else 0.0
    sc[7] = 0.0
    if not with_planes:
        return True
    for k in range(4):
        nx = planes[k, 0]
        ny = planes[k, 1]
        nz = planes[k, 2]
        beta = nx * ux + ny * uy + nz * uz
        nn = math.sqrt(nx * nx + ny * ny + nz * nz)
        if not abs(beta) > 1e-9 * nn:
            return False
        pc[k, 0] = nx * wx + ny * wy + nz * wz
        pc[k, 1] = nx * vx + ny * vy + nz * vz
        pc[k, 2] = 1.0 / beta
        pc[k, 3] = nn / abs(beta)
    # Half-line chords of the polyhedral cone: the faces bounding the far side of such a
    # chord would have to turn the sign of n.u, which a face tilted by less than its
    # angular error (eps_ang + pk) cannot when |n.u| / |n| exceeds twice that error.
    # Beyond the margin of the finite end the eroded face, a concave function of s
    # rising towards the open side, then stays satisfied all the way.
    sc[7] = 1.0
    for k in range(4):
        if not pc[k, 3] * (eps_ang + pk[k]) < 0.5:
            sc[7] = 0.0
    return True


@ngjit
def _obstacle_constraints(prm, kind, cons):
    """Half-spaces c . X < e of the obstacle (a cylinder's disc circumscribed by an
    N_SIDES-gon), as rows (cx, cy, cz, e) of ``cons``; returns their number."""
    n = 0
    axis = int(prm[10]) if kind == CYLINDER else -1
    for k in range(3):
        if kind == BOX or k == axis:
            for sign in (1.0, -1.0):
                cons[n, 0] = 0.0
                cons[n, 1] = 0.0
                cons[n, 2] = 0.0
                cons[n, k] = sign
                cons[n, 3] = prm[6 + k] if sign > 0.0 else -prm[3 + k]
                n += 1
    if kind == CYLINDER:
        e1 = (axis + 1) % 3
        e2 = (axis + 2) % 3
        c1 = 0.5 * (prm[3 + e1] + prm[6 + e1])
        c2 = 0.5 * (prm[3 + e2] + prm[6 + e2])
        radius = prm[9]
        for j in range(N_SIDES):
            ang = 2.0 * math.pi * j / N_SIDES
            d1 = math.cos(ang)
            d2 = math.sin(ang)
            cons[n, 0] = 0.0
            cons[n, 1] = 0.0
            cons[n, 2] = 0.0
            cons[n, e1] = d1
            cons[n, e2] = d2
            cons[n, 3] = d1 * c1 + d2 * c2 + radius
            n += 1
    return n


@ngjit
def _polygon_interval(w0x, w0y, w0z, ux, uy, uz, mx, my, mz, cons, n_cons, su, slack, xa, ya, xb, yb):
    """Interval of s for which the segment from M to the row point M + w0 + s u meets the
    polyhedron {c . X <= e}, s restricted to [-slack, su + slack]: in the coordinates
    (tau, b) of X = M + tau w0 + b u the polyhedron is a polygon, s = b / tau."""
    xa[0] = 0.0
    ya[0] = 0.0
    xa[1] = 1.0
    ya[1] = -slack
    xa[2] = 1.0
    ya[2] = su + slack
    n = np.int64(3)
    for k in range(n_cons):
        cx = cons[k, 0]
        cy = cons[k, 1]
        cz = cons[k, 2]
        # c . X <= e  <=>  -(c . w0) tau - (c . u) b + (e - c . M) >= 0
        a = -(cx * w0x + cy * w0y + cz * w0z)
        b = -(cx * ux + cy * uy + cz * uz)
        c = cons[k, 3] - (cx * mx + cy * my + cz * mz)
        c += 1e-12 * (abs(cons[k, 3]) + abs(a) + abs(b) * (su + slack) + 1.0)
        if k % 2 == 0:
            n = _clip(xa, ya, n, a, b, c, xb, yb)
        else:
            n = _clip(xb, yb, n, a, b, c, xa, ya)
        if n == 0:
            return np.inf, -np.inf
    # The clips alternate between the buffers: an odd count leaves the result in (xb, yb).
    xs = xa if n_cons % 2 == 0 else xb
    ys = ya if n_cons % 2 == 0 else yb
    lo = np.inf
    hi = -np.inf
    for k in range(n):
        if xs[k] <= 1e-12:
            # M on the obstacle's boundary: directions leave it at every s.
            return -np.inf, np.inf
        s = ys[k] / xs[k]
        lo = min(lo, s)
        hi = max(hi, s)
    return lo, hi


@ngjit
def _union(first, last, f2, l2):
    """The smallest range holding both row ranges (either may be empty: first > last)."""
    if f2 > l2:
        return first, last
    if first > last:
        return f2, l2
    return min(first, f2), max(last, l2)


# Slots of a shadow's per-worker setup row (:func:`_prepare`), read by
# :func:`_shadow_on_surface`.
_ST_CA = 0  # ball cone of A, or the ball cone the checked rows start from
_ST_CB = 4  # ball cone of B (c2 = -1: unused)
_ST_CE = 8  # the end ball's exact cone (a marker beyond a cap)
_ST_PLANES = 12  # 4 x 3 tangent-plane normals
_ST_PK = 24  # the planes' angular error bounds
_ST_EPS = 28  # eps_ang
_ST_RFAR = 29  # r_far
_ST_FLAGS = 30  # has_planes, single, fast
_ST_SIZE = 33


@ngjit
def _prepare(kind, p, st, planes, ray, pk):
    """Fill ``st`` (a row of ``_ST_SIZE``) with what shadow (``kind``, ``p``) needs on
    every surface: its ball cones, tangent planes and the error model of its fast rows.
    ``planes``, ``ray`` and ``pk`` are scratch space."""
    mx = p[0]
    my = p[1]
    mz = p[2]
    for j in range(_ST_SIZE):
        st[j] = 0.0
    has_planes = False
    single = False
    fast = False
    eps_ang = 0.0
    r_far = 0.0
    if kind == CAPSULE:
        rho = p[9]
        a0, a1, a2, a3 = _ball_cone(mx, my, mz, p[3], p[4], p[5], rho)
        st[0] = a0
        st[1] = a1
        st[2] = a2
        st[3] = a3
        b0, b1, b2, b3 = _ball_cone(mx, my, mz, p[6], p[7], p[8], rho)
        st[4] = b0
        st[5] = b1
        st[6] = b2
        st[7] = b3
        has_planes = _tangent_planes(p, planes, ray)
        if has_planes and a3 > 0.0 and b3 > 0.0:
            fast, eps_ang, r_far = _fast_setup(p, planes, ray, pk, np.bool_(True))
        end = -1
        inner = False
        if not has_planes:
            end, inner = _beyond_cap(p)
        if end >= 0:
            # The cone over the capsule is that over one end's ball: the fast rows take
            # its exact chords; the checked rows those of the ball grown by a relative
            # 1e-6, which holds the capsule's cone also when M is on the cylinder within
            # rounding (ball B, then in the grown cylinder, meets no ray that misses the
            # grown ball A).
            e3 = 3 + 3 * end
            a0, a1, a2, a3 = _ball_cone(mx, my, mz, p[e3], p[e3 + 1], p[e3 + 2], rho)
            st[8] = a0
            st[9] = a1
            st[10] = a2
            st[11] = a3
            if inner and a3 > 0.0:
                fast, eps_ang, r_far = _fast_setup(p, planes, ray, pk, np.bool_(False))
                single = fast
            a0, a1, a2, a3 = _ball_cone(mx, my, mz, p[e3], p[e3 + 1], p[e3 + 2], rho * (1.0 + 1e-6))
            st[0] = a0
            st[1] = a1
            st[2] = a2
            st[3] = max(a3, 0.0)
            st[7] = -1.0
        elif not has_planes:
            # M lies within rho of the axis line alongside the axis segment: on the
            # capsule's side (rho = d when r_m = 0), where the cone over the capsule is a
            # half-space.  The ball cones no longer bound it; the cone around the
            # capsule's bounding sphere does, or else the half-space facing the capsule
            # (K lies in it: C is convex).
            hx = 0.5 * (p[6] - p[3])
            hy = 0.5 * (p[7] - p[4])
            hz = 0.5 * (p[8] - p[5])
            rb = (math.sqrt(hx * hx + hy * hy + hz * hz) + rho) * (1.0 + 1e-9)
            a0, a1, a2, a3 = _ball_cone(mx, my, mz, p[3] + hx, p[4] + hy, p[5] + hz, rb)
            if not a3 > 0.0:
                # Towards the nearest point of the axis segment.
                ww = 4.0 * (hx * hx + hy * hy + hz * hz)
                along = 0.0
                if ww > 0.0:
                    along = ((mx - p[3]) * hx + (my - p[4]) * hy + (mz - p[5]) * hz) * 2.0 / ww
                    along = min(max(along, 0.0), 1.0)
                a0, a1, a2, a3 = _ball_cone(mx, my, mz, p[3] + 2.0 * along * hx, p[4] + 2.0 * along * hy, p[5] + 2.0 * along * hz, np.inf)
            st[0] = a0
            st[1] = a1
            st[2] = a2
            st[3] = max(a3, 0.0)
            st[7] = -1.0
    else:
        # Rows: those of the cone around the obstacle's bounding sphere, all of them when
        # M is inside that sphere.
        hx = 0.5 * (p[6] - p[3])
        hy = 0.5 * (p[7] - p[4])
        hz = 0.5 * (p[8] - p[5])
        rb = math.sqrt(hx * hx + hy * hy + hz * hz) * (1.0 + 1e-9) + 1e-12
        a0, a1, a2, a3 = _ball_cone(mx, my, mz, p[3] + hx, p[4] + hy, p[5] + hz, rb)
        st[0] = a0
        st[1] = a1
        st[2] = a2
        st[3] = max(a3, 0.0)
    for j in range(4):
        for c in range(3):
            st[_ST_PLANES + 3 * j + c] = planes[j, c]
        st[_ST_PK + j] = pk[j]
    st[_ST_EPS] = eps_ang
    st[_ST_RFAR] = r_far
    st[_ST_FLAGS] = 1.0 if has_planes else 0.0
    st[_ST_FLAGS + 1] = 1.0 if single else 0.0
    st[_ST_FLAGS + 2] = 1.0 if fast else 0.0


@ngjit
def _obstacle_rows(p, kind, o, u, v, nrm, cell, rows, cols, pt, ps, dep, dv, du):
    """(known, first, last, n, crossing, size): rows that hold the obstacle's shadow on a
    surface, from the central projection from M of its corners (a cylinder's: those of
    the circumscribed N_SIDES-gon prism) onto the plane; known is False when a corner
    lies at M's depth within rounding, and the range is empty when all lie farther from
    the plane than M (no segment from M to the plane reaches them).

    Every point of the shadow's section is the projection of an obstacle point between M
    and the plane; with the whole obstacle nearer to the plane than M the projection is
    the convex hull of the projected corners, so the rows between their extremes (one
    row and a relative 1e-9 wider) hold it.  With corners on both sides of M's depth the
    section is unbounded along some directions parallel to the plane (see below), and
    bounded by the corners in front on the other sides.  Much tighter than the cone
    around the obstacle's bounding sphere, which holds every row when M is inside that
    sphere.  When the hull is usable (n > 0), the n projected corners are (``pt``,
    ``ps``) [m] along v and u from the origin; ``crossing`` says that some corner lies
    beyond the plane (the hull is then a superset of the section); ``size`` [m] bounds
    the coordinates involved.  ``dep``, ``dv``, ``du`` are scratch space.
    """
    mx = p[0]
    my = p[1]
    mz = p[2]
    d_m = (mx - o[0]) * nrm[0] + (my - o[1]) * nrm[1] + (mz - o[2]) * nrm[2]
    sign = 1.0 if d_m > 0.0 else -1.0
    d_m *= sign
    if not d_m > 1e-9 * cell:
        return False, 1, 0, 0, True, 0.0
    mt = (mx - o[0]) * v[0] + (my - o[1]) * v[1] + (mz - o[2]) * v[2]
    ms = (mx - o[0]) * u[0] + (my - o[1]) * u[1] + (mz - o[2]) * u[2]
    t_lo = np.inf
    t_hi = -np.inf
    s_lo = np.inf
    s_hi = -np.inf
    size = abs(mt) + abs(ms) + d_m
    n_corners = 8 if kind == BOX else 2 * N_SIDES
    axis = int(p[10]) if kind == CYLINDER else 0
    e1 = (axis + 1) % 3
    e2 = (axis + 2) % 3
    c1 = 0.5 * (p[3 + e1] + p[6 + e1])
    c2 = 0.5 * (p[3 + e2] + p[6 + e2])
    r_out = p[9] / math.cos(math.pi / N_SIDES) * (1.0 + 1e-9) if kind == CYLINDER else 0.0
    behind = 0
    n = 0
    crossing = False
    for j in range(n_corners):
        if kind == BOX:
            qx = p[6] if j & 1 else p[3]
            qy = p[7] if j & 2 else p[4]
            qz = p[8] if j & 4 else p[5]
        else:
            ang = math.pi * (2 * (j // 2) + 1) / N_SIDES
            qa = p[6 + axis] if j & 1 else p[3 + axis]
            q1 = c1 + r_out * math.cos(ang)
            q2 = c2 + r_out * math.sin(ang)
            qx = qa if axis == 0 else (q1 if e1 == 0 else q2)
            qy = qa if axis == 1 else (q1 if e1 == 1 else q2)
            qz = qa if axis == 2 else (q1 if e1 == 2 else q2)
        dx = qx - mx
        dy = qy - my
        dz = qz - mz
        # Depth of the corner below M, towards the plane: the projection scales by d_m / it.
        depth = -sign * (dx * nrm[0] + dy * nrm[1] + dz * nrm[2])
        dep[j] = depth
        dv[j] = dx * v[0] + dy * v[1] + dz * v[2]
        du[j] = dx * u[0] + dy * u[1] + dz * u[2]
        tiny = 1e-9 * (d_m + abs(dx) + abs(dy) + abs(dz))
        if depth < -tiny:
            behind += 1
            continue
        if not depth > tiny:
            return False, 1, 0, 0, True, 0.0
        crossing = crossing or depth > d_m
        lam = d_m / depth
        t = mt + lam * (dx * v[0] + dy * v[1] + dz * v[2])
        s = ms + lam * (dx * u[0] + dy * u[1] + dz * u[2])
        size = max(size, abs(t) + abs(s))
        t_lo = min(t_lo, t)
        t_hi = max(t_hi, t)
        s_lo = min(s_lo, s)
        s_hi = max(s_hi, s)
        pt[n] = t
        ps[n] = s
        n += 1
    if behind == n_corners:
        # The whole obstacle farther from the plane than M: no segment from M to the
        # plane reaches it.
        return True, 1, 0, 0, True, 0.0
    if behind:
        # Corners on both sides of M's depth: the section runs off to infinity along the
        # directions of the cone over the obstacle parallel to the plane, spanned by
        # e = depth_j d_k - depth_k d_j over corners j in front and k behind; along v
        # (or u) it is unbounded only on the sides where some e.v (e.u) points, and
        # elsewhere bounded by the projected corners in front.
        for j in range(n_corners):
            if not dep[j] > 0.0:
                continue
            for k in range(n_corners):
                if not dep[k] < 0.0:
                    continue
                scale = 1e-9 * (dep[j] - dep[k]) * (abs(dv[j]) + abs(dv[k]) + abs(du[j]) + abs(du[k]) + d_m)
                ev = dep[j] * dv[k] - dep[k] * dv[j]
                eu = dep[j] * du[k] - dep[k] * du[j]
                if ev > -scale:
                    t_hi = np.inf
                if ev < scale:
                    t_lo = -np.inf
                if eu > -scale:
                    s_hi = np.inf
                if eu < scale:
                    s_lo = -np.inf
    tol = 1e-9 * size + cell
    if s_hi < -tol or s_lo > cols * cell + tol or t_hi < -tol or t_lo > rows * cell + tol:
        return True, 1, 0, 0, True, 0.0
    first = 0
    last = rows - 1
    if t_lo > -np.inf:
        first = max(int(math.floor((t_lo - 1e-9 * size) / cell - 0.5)) - 1, 0)
    if t_hi < np.inf:
        last = min(int(math.ceil((t_hi + 1e-9 * size) / cell - 0.5)) + 1, rows - 1)
    if behind:
        # Rows known, but no hull to take their chords from.
        return True, first, last, 0, True, 0.0
    return True, first, last, n, crossing, size + cols * cell + rows * cell


@ngjit
def _hull_chains(pt, ps, n, lt, ls, ut, us):
    """The lower and upper chains (least and greatest s as t grows) of the convex hull of
    the points (``pt``, ``ps``)[:n] (Andrew's monotone chain; ``pt``, ``ps`` are sorted
    in place).  Returns their lengths."""
    for i in range(1, n):
        t = pt[i]
        s = ps[i]
        j = i - 1
        while j >= 0 and (pt[j] > t or (pt[j] == t and ps[j] > s)):
            pt[j + 1] = pt[j]
            ps[j + 1] = ps[j]
            j -= 1
        pt[j + 1] = t
        ps[j + 1] = s
    nl = 0
    nu = 0
    for i in range(n):
        t = pt[i]
        s = ps[i]
        while nl >= 2 and (lt[nl - 1] - lt[nl - 2]) * (s - ls[nl - 2]) - (ls[nl - 1] - ls[nl - 2]) * (t - lt[nl - 2]) <= 0.0:
            nl -= 1
        lt[nl] = t
        ls[nl] = s
        nl += 1
        while nu >= 2 and (ut[nu - 1] - ut[nu - 2]) * (s - us[nu - 2]) - (us[nu - 1] - us[nu - 2]) * (t - ut[nu - 2]) >= 0.0:
            nu -= 1
        ut[nu] = t
        us[nu] = s
        nu += 1
    return nl, nu


@ngjit_inline
def _chain_at(ct, cs, nc, k, t, upper):
    """(k, s, slope): the chain's s at t (segment k onwards, t rising row by row) and
    |ds/dt| of that segment (inf on a segment along s)."""
    while k < nc - 2 and ct[k + 1] < t:
        k += 1
    ta = ct[k]
    tb = ct[k + 1]
    if tb > ta:
        slope = (cs[k + 1] - cs[k]) / (tb - ta)
        return k, cs[k] + (t - ta) * slope, abs(slope)
    return k, (max(cs[k], cs[k + 1]) if upper else min(cs[k], cs[k + 1])), np.inf


@ngjit
def _capsule_row(row, cell, wx, wy, wz, ux, uy, uz, vx, vy, vz, ca, cb, has_planes, planes, p, cp, inv_cell, cols):
    """The checked run (lo, hi) of one row of a capsule's shadow: the cone's interval,
    settled with the predicate (the rows :func:`_fast_rows` leaves unsure)."""
    t = (row + 0.5) * cell
    lo_s, hi_s = _capsule_interval(wx + t * vx, wy + t * vy, wz + t * vz, ux, uy, uz, ca, cb, has_planes, planes)
    lo, hi = to_columns(lo_s, hi_s, inv_cell, cols)
    return _settle(lo, hi, np.int64(CAPSULE), p, cp, cols, t * vx, t * vy, t * vz)


@ngjit
def _shadow_on_surface(
    kind,
    p,
    st,
    o,
    u,
    v,
    nrm,
    cell,
    rows,
    cols,
    cp,
    diff,
    base,
    ca,
    cb,
    ce,
    planes,
    pk,
    cons,
    xa,
    ya,
    xb,
    yb,
    cc,
    pc,
    sc,
    hull,
    fb,
    lo_buf,
    hi_buf,
    ok_buf,
):
    """Add the runs of one shadow (set up by :func:`_prepare` in ``st``) on one surface
    to ``diff`` (a worker's flat int32 difference buffer; the surface's (rows, cols + 1)
    block starts at ``base``).  The remaining arguments are scratch space.  Returns the
    number of rows visited."""
    for j in range(4):
        ca[j] = st[_ST_CA + j]
        cb[j] = st[_ST_CB + j]
        ce[j] = st[_ST_CE + j]
        pk[j] = st[_ST_PK + j]
        for c in range(3):
            planes[j, c] = st[_ST_PLANES + 3 * j + c]
    eps_ang = st[_ST_EPS]
    r_far = st[_ST_RFAR]
    has_planes = st[_ST_FLAGS] != 0.0
    single = st[_ST_FLAGS + 1] != 0.0
    fast = st[_ST_FLAGS + 2] != 0.0
    mx = p[0]
    my = p[1]
    mz = p[2]
    ux = u[0]
    uy = u[1]
    uz = u[2]
    vx = v[0]
    vy = v[1]
    vz = v[2]
    nx = nrm[0]
    ny = nrm[1]
    nz = nrm[2]
    wx = o[0] - mx
    wy = o[1] - my
    wz = o[2] - mz
    first, last = _cone_rows(wx, wy, wz, ux, uy, uz, vx, vy, vz, nx, ny, nz, ca[0], ca[1], ca[2], ca[3], cell, rows, cols)
    n_cons = 0
    if kind == CAPSULE:
        f2, l2 = _cone_rows(wx, wy, wz, ux, uy, uz, vx, vy, vz, nx, ny, nz, cb[0], cb[1], cb[2], cb[3], cell, rows, cols)
        first, last = _union(first, last, f2, l2)
        if has_planes:
            f3, l3 = _planes_rows(planes, wx, wy, wz, ux, uy, uz, vx, vy, vz, cell, rows, cols, xa, ya, xb, yb)
            first, last = _union(first, last, f3, l3)
    if first > last:
        return 0
    poly = False
    exact = False
    nl = 0
    nu = 0
    size = 0.0
    t_min = 0.0
    t_max = 0.0
    if kind != CAPSULE:
        known, f4, l4, n_pts, crossing, size = _obstacle_rows(p, kind, o, u, v, nrm, cell, rows, cols, xa, ya, hull[0], hull[1], hull[2])
        if known:
            first = max(first, f4)
            last = min(last, l4)
            if first > last:
                return 0
            if n_pts >= 3:
                nl, nu = _hull_chains(xa, ya, n_pts, hull[0], hull[1], hull[2], hull[3])
                poly = nl >= 2 and nu >= 2
                t_min = hull[0, 0]
                t_max = hull[0, nl - 1]
                # A box wholly on M's side of the plane casts exactly the hull of its
                # projected corners; a cylinder's prism, or a box through the plane, a
                # superset that the settling trims.
                exact = kind == BOX and not crossing
        n_cons = _obstacle_constraints(p, kind, cons)
    inv_cell = 1.0 / cell
    su = cols * cell
    slack = _SLACK * cell
    width = cols + 1
    if single:
        fast_here = _surface_constants(
            wx, wy, wz, ux, uy, uz, vx, vy, vz, ce, ce, planes, o, mx, my, mz, su, rows * cell, cc, pc, sc, eps_ang, pk, np.bool_(False)
        )
    else:
        fast_here = fast and _surface_constants(
            wx, wy, wz, ux, uy, uz, vx, vy, vz, ca, cb, planes, o, mx, my, mz, su, rows * cell, cc, pc, sc, eps_ang, pk, np.bool_(True)
        )
    r_far2 = r_far * r_far * (1.0 + 1e-6) + 1e-12
    if fast_here:
        # A capsule wholly on M's side of the plane is met by the ray from M before the
        # ray reaches the plane: on the whole surface the shadow is then the cone over
        # the capsule, whatever the distance.
        side = -(wx * nx + wy * ny + wz * nz)
        s_a = (p[3] - o[0]) * nx + (p[4] - o[1]) * ny + (p[5] - o[2]) * nz
        s_b = (p[6] - o[0]) * nx + (p[7] - o[1]) * ny + (p[8] - o[2]) * nz
        tol = 1e-9 * (abs(side) + abs(s_a) + abs(s_b) + p[9] + cell)
        if (side > 0.0 and min(s_a, s_b) - p[9] > tol) or (side < 0.0 and max(s_a, s_b) + p[9] < -tol):
            r_far2 = -1.0
    if fast_here:
        # The capsule's fast rows, a block at a time; the rows left unsure by the block
        # take the checked path one by one.
        for b0 in range(first, last + 1, _BLOCK):
            nb = min(_BLOCK, last + 1 - b0)
            _fast_rows(b0, nb, cell, cc, pc, sc, pk, eps_ang, r_far2, inv_cell, cols, fb, lo_buf, hi_buf, ok_buf)
            for j in range(nb):
                row = b0 + j
                if ok_buf[j]:
                    lo = lo_buf[j]
                    hi = hi_buf[j]
                else:
                    lo, hi = _capsule_row(row, cell, wx, wy, wz, ux, uy, uz, vx, vy, vz, ca, cb, has_planes, planes, p, cp, inv_cell, cols)
                if lo <= hi:
                    at = base + row * width
                    diff[at + lo] += 1
                    diff[at + hi + 1] -= 1
        return last - first + 1
    k_lo = 0
    k_hi = 0
    mg = 1e-8 * size
    for row in range(first, last + 1):
        t = (row + 0.5) * cell
        if poly:
            if t < t_min - mg or t > t_max + mg:
                continue
            if t > t_min + mg and t < t_max - mg:
                # The obstacle's fast rows: the chord of the projected hull, taken as it
                # is (exact hull) when both ends lie farther from a centre than a bound
                # (1e-8 of the coordinates, times the edge's slope: far above the
                # rounding of the projection and of the predicate), else settled.
                k_lo, s_lo, sl_lo = _chain_at(hull[0], hull[1], nl, k_lo, t, False)
                k_hi, s_hi, sl_hi = _chain_at(hull[2], hull[3], nu, k_hi, t, True)
                m_lo = mg * (1.0 + sl_lo) * inv_cell + 1e-9
                m_hi = mg * (1.0 + sl_hi) * inv_cell + 1e-9
                x = s_lo * inv_cell - 0.5
                y = s_hi * inv_cell - 0.5
                c_lo = _col_lo(x - m_lo, cols)
                c_hi = _col_hi(y + m_hi, cols)
                if exact and c_lo == _col_lo(x + m_lo, cols) and c_hi == _col_hi(y - m_hi, cols):
                    if c_lo <= c_hi:
                        diff[base + row * width + c_lo] += 1
                        diff[base + row * width + c_hi + 1] -= 1
                    continue
                lo, hi = _settle(c_lo, c_hi, kind, p, cp, cols, t * vx, t * vy, t * vz)
                if lo <= hi:
                    diff[base + row * width + lo] += 1
                    diff[base + row * width + hi + 1] -= 1
                continue
        w0x = wx + t * vx
        w0y = wy + t * vy
        w0z = wz + t * vz
        if kind == CAPSULE:
            lo_s, hi_s = _capsule_interval(w0x, w0y, w0z, ux, uy, uz, ca, cb, has_planes, planes)
        else:
            lo_s, hi_s = _polygon_interval(w0x, w0y, w0z, ux, uy, uz, mx, my, mz, cons, n_cons, su, slack, xa, ya, xb, yb)
        lo, hi = to_columns(lo_s, hi_s, inv_cell, cols)
        lo, hi = _settle(lo, hi, kind, p, cp, cols, t * vx, t * vy, t * vz)
        if lo <= hi:
            diff[base + row * width + lo] += 1
            diff[base + row * width + hi + 1] -= 1
    return last - first + 1


@ngjit
def shadow_worker(kinds, prm, origins, us, vs, normals, cells, n_rows, n_cols, col_points, col_offsets, diff_offsets, chunk, counter, buf):
    """One worker of :func:`shadow_kernel`: claim chunks of ``chunk`` shadows from
    ``counter[0]`` until none is left; per chunk, set every shadow up once, then take
    the surfaces one by one (a worker's writes stay within one surface's block for a
    whole chunk).  Returns the rows visited."""
    n = kinds.shape[0]
    n_surfaces = origins.shape[0]
    n_chunks = (n + chunk - 1) // chunk
    st = np.zeros((chunk, _ST_SIZE))
    planes = np.zeros((4, 3))
    ray = np.zeros((4, 3))
    ca = np.zeros(4)
    cb = np.zeros(4)
    ce = np.zeros(4)
    pk = np.zeros(4)
    cons = np.zeros((6 + N_SIDES, 4))
    xa = np.zeros(_MAX_VERTS)
    ya = np.zeros(_MAX_VERTS)
    xb = np.zeros(_MAX_VERTS)
    yb = np.zeros(_MAX_VERTS)
    cc = np.zeros((2, 6))
    pc = np.zeros((4, 4))
    sc = np.zeros(9)
    # An obstacle's projected hull: lower chain (t, s), upper chain (t, s).
    hull = np.zeros((4, 2 * N_SIDES))
    # A block of fast rows: its scratch rows and its runs.
    fb = np.zeros((8, _BLOCK))
    lo_buf = np.zeros(_BLOCK, dtype=np.int64)
    hi_buf = np.zeros(_BLOCK, dtype=np.int64)
    ok_buf = np.zeros(_BLOCK, dtype=np.bool_)
    total = 0
    while True:
        claim = fetch_add(counter, 0, 1)
        if claim >= n_chunks:
            break
        start = claim * chunk
        stop = min(start + chunk, n)
        for i in range(start, stop):
            planes[:] = 0.0
            pk[:] = 0.0
            _prepare(kinds[i], prm[i], st[i - start], planes, ray, pk)
        for si in range(n_surfaces):
            rows = n_rows[si]
            cols = n_cols[si]
            if rows == 0 or cols == 0:
                continue
            cp = col_points[col_offsets[si] : col_offsets[si + 1]]
            for i in range(start, stop):
                total += _shadow_on_surface(
                    kinds[i],
                    prm[i],
                    st[i - start],
                    origins[si],
                    us[si],
                    vs[si],
                    normals[si],
                    cells[si],
                    rows,
                    cols,
                    cp,
                    buf,
                    diff_offsets[si],
                    ca,
                    cb,
                    ce,
                    planes,
                    pk,
                    cons,
                    xa,
                    ya,
                    xb,
                    yb,
                    cc,
                    pc,
                    sc,
                    hull,
                    fb,
                    lo_buf,
                    hi_buf,
                    ok_buf,
                )
    return total


def shadow_kernel(
    kinds,
    prm,
    origins,
    us,
    vs,
    normals,
    cells,
    n_rows,
    n_cols,
    col_points,
    col_offsets,
    diff_offsets,
    out_offsets,
    row_surface,
    row_index,
    n_workers,
    chunk,
    counter,
    out,
):
    """Add the counts of all shadows on all surfaces into ``out`` (flat int64).

    ``kinds[i]`` and ``prm[i]`` describe shadow i (see the module docstring); the surface
    arrays are those of :func:`camplace.mapping.raster._kernel.count_kernel`.  ``n_workers``
    workers (:func:`~camplace.mapping.raster._atomic.run_workers`: one thread each), each
    with a private int32 difference buffer, claim chunks of ``chunk`` shadows from
    ``counter[0]`` (:func:`shadow_worker`, then blocks of rows to sum from ``counter[1]``,
    :func:`~camplace.mapping.raster._rowsum.sum_claimed_rows`) until none is left;
    ``counter`` (int64, two zeros) is the caller's.  Returns the number of (shadow, row)
    pairs visited.
    """
    # int32 halves the private buffers; the caller keeps calls below 2**31 shadows.
    diff = np.zeros((n_workers, diff_offsets[origins.shape[0]]), dtype=np.int32)
    visited = run_workers(
        n_workers,
        lambda k: shadow_worker(
            kinds, prm, origins, us, vs, normals, cells, n_rows, n_cols, col_points, col_offsets, diff_offsets, chunk, counter, diff[k]
        ),
    )
    run_workers(n_workers, lambda k: sum_claimed_rows(diff, row_surface, row_index, n_cols, diff_offsets, out_offsets, counter, out))
    return sum(visited)
