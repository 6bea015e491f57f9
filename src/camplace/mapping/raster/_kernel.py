"""Numba kernels of the rasteriser: they see only arrays and scalars.

A cell counts a cone when its centre ``P`` passes the membership predicate, with
``w = P - A`` and ``d = w . a``::

    d >= 0  and  d * d >= c * c * (w . w)

evaluated by :func:`_inside` with the cell centre built as in
:meth:`camplace.model.Surface.cell_centres`, term by term and in the same order, so that
the kernel and the brute-force twin in the tests take the same decision on every cell.

A single nappe with a half-angle below 90 degrees is convex, hence so is its section by a
plane intersected with the surface rectangle, and every row of cells meets it in one run
of columns.  Per cone and surface the kernel (:func:`_cones_on_surface`)

1. rejects surfaces the nappe cannot reach (the cone points away from the plane);
2. bounds the rows the section can touch (:func:`row_range`), one row wider on each
   side than the analytic extent;
3. solves, for a block of rows at a time and without a branch (so in vector registers),
   the quadratic of each row line for its chord inside the nappe, and takes the chord's
   run of columns as it is wherever both ends lie farther from every cell centre than a
   bound on the rounding of the predicate and of the quadratic (:func:`_fast_rows`);
4. on the other rows (near a tie, tangent to the section, near the apex, or along a
   direction close to the cone's), solves the row as before (:func:`_row_columns`,
   :func:`line_interval`) and corrects both ends of the run with the exact predicate,
   probing the centres next to a near miss when the run is empty (:func:`_settle_run`);
5. records the run in a per-row difference array.

The counts are therefore those of step 4 on every row, which agree with the predicate
wherever it is convex along the row.  Work per cone grows with the rows it touches, not
with the cells it covers.  One thread per worker, each with a private int32
difference buffer; workers claim (surface, chunk of cones) items from a shared atomic
counter (:mod:`camplace.mapping.raster._atomic`) surface by surface, so that a thread slowed by
the rest of the machine takes fewer chunks instead of holding up the others, and then
claim blocks of rows of the final pass, which sums the buffers and takes the prefix sums.
"""

from __future__ import annotations

import math

import numpy as np

from camplace._jit import ngjit, ngjit_inline
from camplace.mapping.raster._atomic import fetch_add, run_workers
from camplace.mapping.raster._rowsum import sum_claimed_rows

# Slack, in cells, when deciding whether a boundary point found by the row-range search
# lies on the rectangle: the row range only has to contain the true one, so erring wide
# costs a few rows and never a count.
_EDGE_SLACK = 1.0

# Rows per block of the fast rows (:func:`_fast_rows`): their buffers stay in L1.
_BLOCK = 64


@ngjit
def _inside(cp, col, yvx, yvy, yvz, px, py, pz, ax, ay, az, c2):
    """The membership predicate for the centre of cell ``col`` of a row.

    ``cp[col]`` = origin + ((col + 0.5) * cell) * u (see :func:`column_points`), ``yv`` =
    ((row + 0.5) * cell) * v, ``p`` the apex, ``a`` the axis and ``c2`` = c * c: the
    centre is ``cp[col] + yv``, summed in the order of ``Surface.cell_centres``.

    An ordinary call, not inlined in numba's IR: the checked rows (:func:`_settle_run`,
    :func:`_probe`) call it eleven times, and eleven inlined copies were a large part of
    the kernel's first compile (LLVM still inlines it).
    """
    wx = (cp[col, 0] + yvx) - px
    wy = (cp[col, 1] + yvy) - py
    wz = (cp[col, 2] + yvz) - pz
    d = wx * ax + wy * ay + wz * az
    ww = wx * wx + wy * wy + wz * wz
    return d >= 0.0 and d * d >= c2 * ww


@ngjit
def line_interval(w0x, w0y, w0z, dx, dy, dz, ax, ay, az, c2):
    """Parameters ``s`` for which ``w0 + s * d`` lies in the nappe (apex at the origin).

    Returns (lo, hi, near): the interval, possibly infinite, with ``lo > hi`` when the
    line misses the nappe.  ``near`` is a parameter worth probing when no cell centre
    falls in the interval: the middle of a chord (of either nappe), the start of a ray,
    or where the line comes closest to the double cone (the maximum of Q) when it
    misses it; NaN when there is nothing to probe.
    With Q(s) = qa s^2 + 2 qb s + qc the double-cone test and g(s) = g0 + s da the
    side of the apex, the nappe is {Q >= 0, g >= 0}.
    """
    g0 = w0x * ax + w0y * ay + w0z * az
    da = dx * ax + dy * ay + dz * az
    qa = da * da - c2 * (dx * dx + dy * dy + dz * dz)
    qb = g0 * da - c2 * (w0x * dx + w0y * dy + w0z * dz)
    qc = g0 * g0 - c2 * (w0x * w0x + w0y * w0y + w0z * w0z)
    if qa == 0.0:
        if da == 0.0:
            # Only with c = 0 (a half-space, the facing rule's delta = 0): the line runs
            # along the plane g = g0, all of it inside when g0 >= 0.
            if g0 >= 0.0:
                return -np.inf, np.inf, 0.0
            return 1.0, 0.0, np.nan
        # The line runs parallel to a generator: Q is linear and meets the nappe in a
        # half-line.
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
            # Only the other nappe: probe where d = 0, which is the apex when the line
            # runs through it along a generator.
            return lo, hi, -g0 / da
        if lo == -np.inf:
            return lo, hi, hi
        if hi == np.inf:
            return lo, hi, lo
        return lo, hi, 0.5 * (lo + hi)
    disc = qb * qb - qa * qc
    if disc < 0.0:
        if qa < 0.0:
            # A row passing within rounding of tangency may still hold a centre that
            # the predicate puts inside: point the caller at the nearest approach.
            return 1.0, 0.0, -qb / qa
        # qa > 0 means the line's direction lies inside the double cone, so it must cross
        # both nappes and the true discriminant is >= 0: this is rounding.
        disc = 0.0
    # Stable roots: no cancellation between qb and sqrt(disc), and graceful as qa -> 0.
    q = -(qb + math.copysign(math.sqrt(disc), qb))
    if q == 0.0:
        s1 = s2 = 0.0
    else:
        s1 = q / qa
        s2 = qc / q
    if s1 > s2:
        s1, s2 = s2, s1
    if qa < 0.0:
        # A bounded chord of the double cone lies on one nappe: test its middle.
        sm = 0.5 * (s1 + s2)
        if g0 + sm * da < 0.0:
            # Still probe it: a chord through the apex can land on the other nappe by
            # rounding, and the apex itself passes the predicate.
            return 1.0, 0.0, sm
        return s1, s2, sm
    # Two rays on opposite nappes; g grows along the line when da > 0.
    if da > 0.0:
        return s2, np.inf, s2
    return -np.inf, s1, s1


@ngjit
def _half_roots(qa, qb, qc):
    """Real roots of qa x^2 + 2 qb x + qc = 0: (count, x1, x2) with x1 <= x2."""
    if qa == 0.0:
        if qb == 0.0:
            return 0, 0.0, 0.0
        x = -qc / (2.0 * qb)
        return 1, x, x
    disc = qb * qb - qa * qc
    if disc < 0.0:
        return 0, 0.0, 0.0
    q = -(qb + math.copysign(math.sqrt(disc), qb))
    if q == 0.0:
        return 2, 0.0, 0.0
    x1 = q / qa
    x2 = qc / q
    if x1 > x2:
        x1, x2 = x2, x1
    return 2, x1, x2


@ngjit
def row_range(wx, wy, wz, ux, uy, uz, vx, vy, vz, ax, ay, az, c2, cell, rows, cols, dist):
    """Rows (first, last) the nappe's section can touch; first > last if none.

    ``w`` = surface origin - apex; ``dist`` = signed distance of the apex from the plane.
    The section is convex, so its extent along ``v`` inside the rectangle is reached at
    its points with a tangent along ``u``, where it crosses the rectangle's edges, or at
    a corner inside it (corners are covered by the edge intervals).  A superset of the
    true range is always safe, so every test errs wide.
    """
    su = cols * cell
    sv = rows * cell
    slack = _EDGE_SLACK * cell
    # In plane coordinates, Q(s, t) = a11 s^2 + 2 a12 s t + a22 t^2 + 2 b1 s + 2 b2 t + q0
    # is the double-cone test and g(s, t) = wa + s ua + t va the side of the apex.
    ua = ux * ax + uy * ay + uz * az
    va = vx * ax + vy * ay + vz * az
    wa = wx * ax + wy * ay + wz * az
    a11 = ua * ua - c2 * (ux * ux + uy * uy + uz * uz)
    a22 = va * va - c2 * (vx * vx + vy * vy + vz * vz)
    a12 = ua * va - c2 * (ux * vx + uy * vy + uz * vz)
    b1 = wa * ua - c2 * (wx * ux + wy * uy + wz * uz)
    b2 = wa * va - c2 * (wx * vx + wy * vy + wz * vz)
    q0 = wa * wa - c2 * (wx * wx + wy * wy + wz * wz)
    # Where dQ/ds = 0 (tangent along u), Q = 0 when al t^2 + 2 be t + ga = 0: the
    # s-discriminant of Q as a function of t.  al = -det of the quadratic part.
    al = a12 * a12 - a11 * a22
    be = a12 * b1 - a11 * b2
    ga = b1 * b1 - a11 * q0
    # Points on the other nappe have g < 0; a relative tolerance keeps the apex.
    tol = 1e-9 * (abs(wa) + su + sv + cell)
    near_apex = abs(dist) <= cell

    tmin = np.inf
    tmax = -np.inf
    if a11 < 0.0 and al < -1e-12 * (a12 * a12 + abs(a11 * a22)) and not near_apex:
        # Every direction of the plane lies outside the double cone: the section is an
        # ellipse on one nappe, and its bounding box bounds the rows and rejects the
        # rectangles it misses (the common case, and much cheaper than the general one
        # below).  An apex next to the plane (degenerate ellipse), a failed root
        # (rounding) and an ellipse just outside the rectangle take the general path.
        n_t, t1, t2 = _half_roots(al, be, ga)
        n_s, s1, s2 = _half_roots(al, a12 * b2 - a22 * b1, b2 * b2 - a22 * q0)
        if n_t == 2 and n_s == 2:
            det = -al
            s0 = (a12 * b2 - a22 * b1) / det
            t0 = (a12 * b1 - a11 * b2) / det
            if wa + s0 * ua + t0 * va < -tol:
                return 1, 0
            if s2 < -slack or s1 > su + slack or t2 < -slack or t1 > sv + slack:
                return 1, 0
            tmin = max(t1, 0.0)
            tmax = min(t2, sv)
    if tmin > tmax:
        # Edges s = 0 and s = su, parametrised by t.
        for k in range(2):
            s = su * k
            lo, hi, _ = line_interval(wx + s * ux, wy + s * uy, wz + s * uz, vx, vy, vz, ax, ay, az, c2)
            if lo <= hi and hi >= -slack and lo <= sv + slack:
                tmin = min(tmin, max(lo, 0.0))
                tmax = max(tmax, min(hi, sv))
        # Edges t = 0 and t = sv: only whether the section reaches them matters.
        for k in range(2):
            t = sv * k
            lo, hi, _ = line_interval(wx + t * vx, wy + t * vy, wz + t * vz, ux, uy, uz, ax, ay, az, c2)
            if lo <= hi and hi >= -slack and lo <= su + slack:
                tmin = min(tmin, t)
                tmax = max(tmax, t)
        # Interior points with a tangent along u, at s = -(a12 t + b1) / a11.
        if a11 != 0.0:
            n, t1, t2 = _half_roots(al, be, ga)
            for k in range(n):
                t = t1 if k == 0 else t2
                s = -(a12 * t + b1) / a11
                if -slack <= s <= su + slack and -slack <= t <= sv + slack and wa + s * ua + t * va >= -tol:
                    tmin = min(tmin, max(t, 0.0))
                    tmax = max(tmax, min(t, sv))
        # An apex on (or next to) the plane makes the conic degenerate and the roots
        # above ill-conditioned; the section then starts at the apex, so keep its foot.
        if near_apex:
            sa = -(wx * ux + wy * uy + wz * uz)
            ta = -(wx * vx + wy * vy + wz * vz)
            if -slack <= sa <= su + slack and -slack <= ta <= sv + slack:
                tmin = min(tmin, max(ta, 0.0))
                tmax = max(tmax, min(ta, sv))

    if tmin > tmax:
        return 1, 0
    # Rows whose centre (row + 0.5) * cell lies in [tmin, tmax], one more on each side.
    first = int(math.ceil(tmin / cell - 0.5)) - 1
    last = int(math.floor(tmax / cell - 0.5)) + 1
    return max(first, 0), min(last, rows - 1)


@ngjit
def to_columns(lo_s, hi_s, inv_cell, cols):
    """Columns whose centre (col + 0.5) * cell lies in [lo_s, hi_s], clipped to the row;
    lo > hi if none.  Written so that infinities clip instead of overflowing."""
    if not lo_s <= hi_s:
        return 1, 0
    x = lo_s * inv_cell - 0.5
    if not x > -1.0:
        lo = 0
    elif x >= cols:
        lo = cols
    else:
        lo = int(math.ceil(x))
    y = hi_s * inv_cell - 0.5
    if not y < cols:
        hi = cols - 1
    elif y < 0.0:
        hi = -1
    else:
        hi = int(math.floor(y))
    return lo, hi


@ngjit
def _row_columns(w0x, w0y, w0z, ux, uy, uz, ax, ay, az, c2, ua, qa, inv_qa, inv_cell, cols):
    """First pass over a row: the analytic run of columns (lo, hi), lo > hi if none,
    and the ``near`` position of :func:`line_interval` to probe when it is empty.

    ``ua`` = u . a and ``qa`` = ua^2 - c2 u.u (with ``inv_qa`` = 1 / qa) are the same
    for every row of a cone.
    """
    if not qa < -1e-6:
        lo_s, hi_s, near = line_interval(w0x, w0y, w0z, ux, uy, uz, ax, ay, az, c2)
        lo, hi = to_columns(lo_s, hi_s, inv_cell, cols)
        return lo, hi, near
    # The row's direction is clearly outside the double cone (the usual case): the
    # row meets it in a chord, found as in line_interval but multiplying by 1 / qa.
    # The roots' cancellation costs an absolute error of about eps * |qb / qa|, far
    # below a cell while |qa| is not small; the ends are checked with the predicate.
    g0 = w0x * ax + w0y * ay + w0z * az
    qb = g0 * ua - c2 * (w0x * ux + w0y * uy + w0z * uz)
    qc = g0 * g0 - c2 * (w0x * w0x + w0y * w0y + w0z * w0z)
    disc = qb * qb - qa * qc
    middle = -qb * inv_qa
    if disc < 0.0 or g0 + middle * ua < 0.0:
        return 1, 0, middle
    r = math.sqrt(disc)
    lo, hi = to_columns((r - qb) * inv_qa, (-qb - r) * inv_qa, inv_cell, cols)
    return lo, hi, middle


@ngjit_inline
def _probe(s, cp, inv_cell, cols, yvx, yvy, yvz, px, py, pz, ax, ay, az, c2):
    """A column next to position ``s`` along the row whose centre passes the
    predicate, or -1 (the columns on either side of ``s`` are tried, clipped)."""
    x = s * inv_cell - 0.5
    if not x > 0.0:
        col = 0
    elif x >= cols - 1:
        col = cols - 2
    else:
        col = int(math.floor(x))
    if col >= 0 and _inside(cp, col, yvx, yvy, yvz, px, py, pz, ax, ay, az, c2):
        return col
    if col + 1 < cols and _inside(cp, col + 1, yvx, yvy, yvz, px, py, pz, ax, ay, az, c2):
        return col + 1
    return -1


@ngjit_inline
def _settle_run(lo, hi, near, apex_s, apex_row, cp, inv_cell, cols, yvx, yvy, yvz, px, py, pz, ax, ay, az, c2):
    """Second pass over a row: make the run (lo, hi) agree with the predicate.

    ``apex_row`` says the apex lies on (or next to) the plane within a cell of this row,
    at position ``apex_s`` along it.
    """
    if lo > hi and near == near:
        # No centre in the analytic interval (or a near miss): a centre within
        # rounding of the boundary may still pass the predicate, so try the two
        # centres that bracket the nearest approach.
        col = _probe(near, cp, inv_cell, cols, yvx, yvy, yvz, px, py, pz, ax, ay, az, c2)
        if col >= 0:
            lo = hi = col
    if lo > hi and apex_row:
        # Next to an apex on the plane the row's quadratic is degenerate and `near`
        # meaningless, yet a centre at the apex itself passes the predicate.
        col = _probe(apex_s, cp, inv_cell, cols, yvx, yvy, yvz, px, py, pz, ax, ay, az, c2)
        if col >= 0:
            lo = hi = col
    if lo > hi:
        return lo, hi
    # The analytic ends can be off by a cell where a centre lies within rounding of the
    # cone's boundary: grow while the outer neighbour is inside, shrink while the end
    # is outside.  The run then agrees with the predicate wherever the predicate is
    # itself convex along the row.  The usual case, both ends right, costs four tests.
    in_lo = _inside(cp, lo, yvx, yvy, yvz, px, py, pz, ax, ay, az, c2)
    in_hi = _inside(cp, hi, yvx, yvy, yvz, px, py, pz, ax, ay, az, c2)
    out_lo = lo == 0 or not _inside(cp, lo - 1, yvx, yvy, yvz, px, py, pz, ax, ay, az, c2)
    out_hi = hi == cols - 1 or not _inside(cp, hi + 1, yvx, yvy, yvz, px, py, pz, ax, ay, az, c2)
    if in_lo and in_hi and out_lo and out_hi:
        return lo, hi
    if in_lo:
        while lo > 0 and _inside(cp, lo - 1, yvx, yvy, yvz, px, py, pz, ax, ay, az, c2):
            lo -= 1
    else:
        lo += 1
        while lo <= hi and not _inside(cp, lo, yvx, yvy, yvz, px, py, pz, ax, ay, az, c2):
            lo += 1
        if lo > hi:
            return lo, hi
    if _inside(cp, hi, yvx, yvy, yvz, px, py, pz, ax, ay, az, c2):
        while hi < cols - 1 and _inside(cp, hi + 1, yvx, yvy, yvz, px, py, pz, ax, ay, az, c2):
            hi += 1
    else:
        hi -= 1
        while hi > lo and not _inside(cp, hi, yvx, yvy, yvz, px, py, pz, ax, ay, az, c2):
            hi -= 1
    return lo, hi


# What first_invalid_cone found.
NOT_FINITE = 1
NOT_UNIT = 2
BAD_COS = 3


@ngjit
def first_invalid_cone(apex, axis, cos_half, tol):
    """(index, problem) of the first cone with a non-finite apex or axis, an axis whose
    length is off 1 by more than ``tol``, or cos_half outside [0, 1] (0: a half-space,
    the facing layer's delta = 0); (-1, 0) if none.
    One pass instead of NumPy's several temporaries over the cone arrays."""
    for k in range(cos_half.shape[0]):
        ok = True
        for j in range(3):
            ok = ok and math.isfinite(apex[k, j]) and math.isfinite(axis[k, j])
        if not ok:
            return k, NOT_FINITE
        norm = math.sqrt(axis[k, 0] * axis[k, 0] + axis[k, 1] * axis[k, 1] + axis[k, 2] * axis[k, 2])
        if not abs(norm - 1.0) <= tol:
            return k, NOT_UNIT
        if not (cos_half[k] >= 0.0 and cos_half[k] <= 1.0):
            return k, BAD_COS
    return -1, 0


def column_points(origins, us, cells, n_cols):
    """(sum of cols, 3) table: ``origin + ((col + 0.5) * cell) * u`` of every column of
    every surface, in surface order; the first term of every cell centre, computed
    once rather than per test (same operations as ``Surface.cell_centres``)."""
    parts = [np.zeros((0, 3))]
    for o, u, cell, cols in zip(origins, us, cells, n_cols):
        x = (np.arange(cols, dtype=np.float64) + 0.5) * cell
        parts.append(o + x[:, None] * u)
    return np.ascontiguousarray(np.concatenate(parts))


# Relative rounding allowance of the rows that skip the checks (:func:`_fast_rows`): some
# 450 ulps, several times the few dozen that the predicate's and the row quadratic's
# float steps can lose, so that the margins below stay bounds.
_KAPPA = 1e-13


@ngjit_inline
def _fast_rows(first, nb, cell, wa, va, wu, vu, ww, wv2, vv, ua, c2, qa, inv_qa, big, inv_cell, cols, lo_buf, hi_buf, ok_buf):
    """Runs (``lo_buf[j]``, ``hi_buf[j]``) of rows ``first + j``, j < ``nb``, without
    testing a centre; ``ok_buf[j]`` is False where the row needs the checked path
    (:func:`_row_columns`, :func:`_settle_run`).  Branch-free, so that the compiler
    does the rows of a block side by side in vector registers.

    For a cone and surface with ``qa`` = (u.a)^2 - c2 u.u < -1e-6, the row line's
    quadratic is Q(s) = qa s^2 + 2 qb s + qc, with qb and qc from the row's point
    w0 = w + t v through w0.a = ``wa`` + t ``va``, w0.u = ``wu`` + t ``vu`` and
    w0.w0 = ``ww`` + t (``wv2`` + t ``vv``) (w = origin - apex).  ``big`` bounds every
    coordinate and every |P - A| of the surface's centres: |origin|_1 + |apex|_1 +
    2 (extent along u + along v).  Then, with E = kappa big^2 (a bound on both the float
    predicate's error at a centre and the error of the computed coefficients):

    - if the computed discriminant is below minus its error bound by more than
      E |qa|, Q < -E along the whole line and every centre fails the predicate;
    - otherwise, if it exceeds twice its error bound, Q is a concave parabola with
      slope of size at least r = sqrt(disc) / sqrt(2) near its roots, and every centre
      farther than (E + coefficient error) / r + rounding of the roots from both
      computed roots has |Q| > E: the predicate's sign there is that of Q.  When the
      centres next to both ends are that far, the centres between the roots are
      exactly those that pass, unless the chord lies on the other nappe (the sign of
      d at its middle, certain because Q(middle) >= disc / |qa| >> its error), when
      none does.

    Rows near a tie, tangent rows and rows near the apex are therefore the only ones
    left to the checks, and the counts are those of the checked path on every row.
    """
    big2 = big * big
    top = float(cols)
    for j in range(nb):
        t = (first + j + 0.5) * cell
        g0 = wa + t * va
        qb = g0 * ua - c2 * (wu + t * vu)
        qc = g0 * g0 - c2 * (ww + t * (wv2 + t * vv))
        disc = qb * qb - qa * qc
        err = 4.0 * _KAPPA * (qb * qb - qa * (abs(qc) + big2))
        empty = disc < 2.0 * _KAPPA * qa * big2 - err
        r = math.sqrt(max(disc, 0.0))
        s1 = (r - qb) * inv_qa
        s2 = (-qb - r) * inv_qa
        size = big + abs(s1) + abs(s2)
        # An end's error bound [m] times r: the predicate's and the coefficients' errors
        # over the slope, the discriminant's error through the root, the roots' own
        # rounding.
        bound = 2.0 * _KAPPA * size * size - 0.5 * err * inv_qa + r * _KAPPA * (size - (abs(qb) + r) * inv_qa)
        # Distances [m] of the ends from the nearest centre (col + 0.5) * cell, times r.
        x = s1 * inv_cell - 0.5
        y = s2 * inv_cell - 0.5
        dx = (abs(x - math.floor(x + 0.5)) - _KAPPA * (abs(x) + 1.0)) * cell * r
        dy = (abs(y - math.floor(y + 0.5)) - _KAPPA * (abs(y) + 1.0)) * cell * r
        chord = (disc > 2.0 * err) & (dx > bound) & (dy > bound)
        # No centre passes: Q < 0 all along, or the chord on the other nappe.
        none = empty | (g0 - qb * inv_qa * ua < 0.0)
        # Columns whose centre lies in [s1, s2], clipped as by to_columns.
        lo = min(max(math.ceil(x), 0.0), top)
        hi = min(max(math.floor(y), -1.0), top - 1.0)
        lo_buf[j] = 1 if none else int(lo)
        hi_buf[j] = 0 if none else int(hi)
        ok_buf[j] = empty | chord


@ngjit_inline
def _ellipse_rows(ua, va, wa, wu, wv, ww, uu, uv, vv, c2, cell, rows, cols, near_apex):
    """(known, first, last): the rows of :func:`row_range` when the section is clearly an
    ellipse, from the dot products of the cone's axis a, w = origin - apex and the
    surface's u and v (``ua`` = u.a, ...); known is False where :func:`row_range` must
    decide (not an ellipse, the apex next to the plane, a root lost to rounding, or an
    ellipse reaching the rectangle only within the slack).

    The same bounding box as :func:`row_range`'s ellipse case, with one division
    instead of six: away from a parabola (al keeps all but six of its digits) and with the
    ellipse's centre within 10^4 times the surface's size, the roots' cancellation costs
    an absolute error far inside the row of slack on each side.
    """
    a11 = ua * ua - c2 * uu
    a22 = va * va - c2 * vv
    a12 = ua * va - c2 * uv
    if near_apex or not a11 < 0.0:
        return False, 1, 0
    al = a12 * a12 - a11 * a22
    # Far from a parabola, so that al, the one divisor, keeps most of its digits.
    if not al < -1e-6 * (a12 * a12 + abs(a11 * a22)):
        return False, 1, 0
    b1 = wa * ua - c2 * wu
    b2 = wa * va - c2 * wv
    q0 = wa * wa - c2 * ww
    be = a12 * b1 - a11 * b2
    bs = a12 * b2 - a22 * b1
    disc_t = be * be - al * (b1 * b1 - a11 * q0)
    disc_s = bs * bs - al * (b2 * b2 - a22 * q0)
    if not (disc_t >= 0.0 and disc_s >= 0.0):
        return False, 1, 0
    inv = 1.0 / al
    rt = math.sqrt(disc_t)
    rs = math.sqrt(disc_s)
    t1 = (rt - be) * inv
    t2 = (-be - rt) * inv
    s1 = (rs - bs) * inv
    s2 = (-bs - rs) * inv
    su = cols * cell
    sv = rows * cell
    slack = _EDGE_SLACK * cell
    tol = 1e-9 * (abs(wa) + su + sv + cell)
    if not abs(be * inv) + abs(bs * inv) < 1e4 * (su + sv + cell):
        # A centre so far away that the roots' cancellation could cost a row.
        return False, 1, 0
    # The ellipse's centre on the other nappe, or the ellipse beside the rectangle.
    if wa - bs * inv * ua - be * inv * va < -tol:
        return True, 1, 0
    if s2 < -slack or s1 > su + slack or t2 < -slack or t1 > sv + slack:
        return True, 1, 0
    tmin = max(t1, 0.0)
    tmax = min(t2, sv)
    if tmin > tmax:
        return False, 1, 0
    first = int(math.ceil(tmin / cell - 0.5)) - 1
    last = int(math.floor(tmax / cell - 0.5)) + 1
    return True, max(first, 0), min(last, rows - 1)


@ngjit
def _cones_on_surface(apex, axis, cos_half, start, stop, o, u, v, nrm, cell, rows, cols, cp, diff, base):
    """Add the runs of cones ``start:stop`` on one surface to ``diff`` (a worker's flat
    int32 difference buffer; the surface's (rows, cols + 1) block starts at ``base``).
    Returns the number of (cone, row) pairs visited."""
    ox = o[0]
    oy = o[1]
    oz = o[2]
    ux = u[0]
    uy = u[1]
    uz = u[2]
    vx = v[0]
    vy = v[1]
    vz = v[2]
    nx = nrm[0]
    ny = nrm[1]
    nz = nrm[2]
    inv_cell = 1.0 / cell
    width = cols + 1
    uu = ux * ux + uy * uy + uz * uz
    vu = vx * ux + vy * uy + vz * uz
    vv = vx * vx + vy * vy + vz * vz
    o_size = abs(ox) + abs(oy) + abs(oz) + 2.0 * (rows + cols) * cell
    lo_buf = np.empty(_BLOCK, dtype=np.int64)
    hi_buf = np.empty(_BLOCK, dtype=np.int64)
    ok_buf = np.empty(_BLOCK, dtype=np.bool_)
    total = 0
    for i in range(start, stop):
        px = apex[i, 0]
        py = apex[i, 1]
        pz = apex[i, 2]
        ax = axis[i, 0]
        ay = axis[i, 1]
        az = axis[i, 2]
        c = cos_half[i]
        wx = ox - px
        wy = oy - py
        wz = oz - pz
        # The nappe reaches the plane only if some direction within the half-angle of
        # the axis points towards it: n.a < sin(theta) for an apex on the positive
        # side.  The margin keeps the rejection safe against rounding in n.a and
        # sin(theta).
        dist = -(wx * nx + wy * ny + wz * nz)
        na = ax * nx + ay * ny + az * nz
        if (dist > 1e-9 and na > 0.0) or (dist < -1e-9 and na < 0.0):
            sin_half = math.sqrt((1.0 - c) * (1.0 + c)) + 1e-9
            if abs(na) >= sin_half:
                continue
        c2 = c * c
        near_apex = abs(dist) <= cell
        apex_s = -(wx * ux + wy * uy + wz * uz)
        apex_t = -(wx * vx + wy * vy + wz * vz)
        ua = ux * ax + uy * ay + uz * az
        va = vx * ax + vy * ay + vz * az
        wa = wx * ax + wy * ay + wz * az
        wu = -apex_s
        ww = wx * wx + wy * wy + wz * wz
        wv2 = -2.0 * apex_t
        known, first, last = _ellipse_rows(ua, va, wa, wu, -apex_t, ww, uu, vu, vv, c2, cell, rows, cols, near_apex)
        if not known:
            first, last = row_range(wx, wy, wz, ux, uy, uz, vx, vy, vz, ax, ay, az, c2, cell, rows, cols, dist)
        if first > last:
            continue
        total += last - first + 1
        qa = ua * ua - c2 * uu
        inv_qa = 1.0 / qa
        fast = qa < -1e-6
        big = o_size + abs(px) + abs(py) + abs(pz)
        for start in range(first, last + 1, _BLOCK):
            nb = min(_BLOCK, last + 1 - start)
            if fast:
                _fast_rows(start, nb, cell, wa, va, wu, vu, ww, wv2, vv, ua, c2, qa, inv_qa, big, inv_cell, cols, lo_buf, hi_buf, ok_buf)
            for j in range(nb):
                row = start + j
                lo = lo_buf[j]
                hi = hi_buf[j]
                if not (fast and ok_buf[j]) or near_apex:
                    t = (row + 0.5) * cell
                    apex_row = near_apex and abs(t - apex_t) <= cell
                    if not (fast and ok_buf[j]) or apex_row:
                        lo, hi, near = _row_columns(
                            wx + t * vx, wy + t * vy, wz + t * vz, ux, uy, uz, ax, ay, az, c2, ua, qa, inv_qa, inv_cell, cols
                        )
                        lo, hi = _settle_run(
                            lo, hi, near, apex_s, apex_row, cp, inv_cell, cols, t * vx, t * vy, t * vz, px, py, pz, ax, ay, az, c2
                        )
                if lo <= hi:
                    at = base + row * width
                    diff[at + lo] += 1
                    diff[at + hi + 1] -= 1
    return total


@ngjit
def count_worker(
    apex,
    axis,
    cos_half,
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
    chunk,
    counter,
    buf,
):
    """One worker of :func:`count_kernel`: claim (surface, chunk of ``chunk`` cones) items
    from ``counter[0]`` until none is left and add their runs to ``buf`` (the worker's
    flat int32 difference buffer).  Returns the (cone, row) pairs visited."""
    n = apex.shape[0]
    n_surfaces = origins.shape[0]
    n_chunks = (n + chunk - 1) // chunk
    total = 0
    while True:
        # Claims go surface by surface (all chunks of surface 0, then of surface 1,
        # ...): a worker's writes then stay within one surface's block, which
        # measured 1.5x faster than taking every surface for each chunk.
        claim = fetch_add(counter, 0, 1)
        if claim >= n_chunks * n_surfaces:
            break
        si = claim // n_chunks
        start = (claim - si * n_chunks) * chunk
        stop = min(start + chunk, n)
        if n_rows[si] == 0 or n_cols[si] == 0:
            continue
        total += _cones_on_surface(
            apex,
            axis,
            cos_half,
            start,
            stop,
            origins[si],
            us[si],
            vs[si],
            normals[si],
            cells[si],
            n_rows[si],
            n_cols[si],
            col_points[col_offsets[si] : col_offsets[si + 1]],
            buf,
            diff_offsets[si],
        )
    return total


def count_kernel(
    apex,
    axis,
    cos_half,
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
    """Add the counts of all cones on all surfaces into ``out`` (flat int64).

    ``col_points[col_offsets[si] + col]`` is :func:`column_points` of surface ``si``.
    ``diff_offsets[si]`` is where surface ``si``'s (rows, cols + 1) difference block
    starts in a worker's buffer (the last entry is the buffer length), ``out_offsets[si]``
    where its (rows, cols) counts start in ``out``; global row g is row ``row_index[g]``
    of surface ``row_surface[g]``.

    ``n_workers`` workers (:func:`~camplace.mapping.raster._atomic.run_workers`: one
    thread each), each with a private int32 difference buffer, claim chunks of ``chunk``
    cones from ``counter[0]`` (:func:`count_worker`, and then blocks of rows to sum from
    ``counter[1]``, :func:`~camplace.mapping.raster._rowsum.sum_claimed_rows`) until
    none is left; ``counter`` (int64, two zeros) is the caller's.
    Returns the number of (cone, row) pairs visited.
    """
    # int32 halves the private buffers; a worker adds at most one per cone to an entry,
    # and the caller keeps calls below 2**31 cones.
    diff = np.zeros((n_workers, diff_offsets[origins.shape[0]]), dtype=np.int32)
    visited = run_workers(
        n_workers,
        lambda k: count_worker(
            apex,
            axis,
            cos_half,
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
            chunk,
            counter,
            diff[k],
        ),
    )
    run_workers(n_workers, lambda k: sum_claimed_rows(diff, row_surface, row_index, n_cols, diff_offsets, out_offsets, counter, out))
    return sum(visited)
