"""A plain numba scanline rasteriser of body-segment and obstacle shadows: the baseline
that :func:`camplace.mapping.raster.count_segment_shadows` and
:func:`camplace.mapping.raster.count_obstacle_shadows` are timed against
(``benchmarks/bench_shadows.py``).

Written once, without tuning, from the geometry alone; it shares no code with
``camplace.mapping.raster._shadow_kernel`` (only the numba flags of :mod:`camplace._jit`, the
shadow arrays of :mod:`camplace.mapping.raster.shadows` and the float order of a cell centre,
``(origin + x u) + y v``).  Surface by surface, per shadow, per row of cells its section
can touch:

- **capsule** (segment A-B of radius rho, marker centre M): the shadow lies in the cone
  from M over the capsule, the convex hull of the cones over the two end balls, i.e.
  those two cones and the wedge between them spanned by the four rays from M to the
  capsule's tangent points.  The row line M + w0 + s u meets a ball cone where
  (d.c)^2 > (|c|^2 - rho^2) |d|^2 with d.c > 0 (d = w0 + s u, c = C - M): a quadratic in
  s whose coefficients are linear or quadratic in the row's offset; the wedge where
  n_k . d >= 0 for its four faces: linear in s.  The chord is the hull of the three.
  Beyond ``max(|MA|, |MB|) + rho`` from M every point sees the whole capsule before it and
  the shadow *is* that cone: such rows take the chord's columns as they are.  Nearer rows
  settle both ends with the predicate (the closest approach of segments M-P and A-B,
  interior critical point or the best of the four edges of the parameter square).
- **box**: the segment M + tau (w0 + s u), 0 < tau <= 1, meets the open box where
  (tau, sigma = tau s) lies in a convex polygon of eight lines (six faces, tau = 0,
  tau = 1); the chord's ends are the extreme ratios sigma / tau, found among the
  polygon's vertices by intersecting every pair of lines (vertex enumeration).
- **cylinder** (axis along a coordinate): in the same (tau, sigma) plane the disc
  condition is a conic; the extreme ratios are where a line through M is tangent to it
  (a quadratic in s) or at the corners with the caps' lines and tau = 1, each kept only
  if feasible.

Rows come from the row ranges of the two ball cones (where the row's quadratic has real
roots: a quadratic in the row's offset) and of the wedge (the surface's rectangle clipped
by its four faces), one row wider on each side; an obstacle uses the cone around its
bounding sphere.  Threads take equal contiguous blocks of shadows (plain ``prange``),
each with a private int32 difference array; a last pass, parallel over rows, sums them.

The counts equal the predicate's wherever no centre lies within rounding of a shadow's
boundary (``bench_shadows.py`` and ``tests/test_shadows.py`` assert that they are
identical to camplace's on the real trial); ``checked=True`` settles every row.
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from camplace._jit import ngjit, ngjit_inline, ngjit_parallel

CAPSULE = 0
BOX = 1
CYLINDER = 2


@ngjit_inline
def _capsule_in(mx, my, mz, px, py, pz, p):
    """Closest approach of segments M-P and A-B below rho (squared distances)."""
    d1x = px - mx
    d1y = py - my
    d1z = pz - mz
    d2x = p[6] - p[3]
    d2y = p[7] - p[4]
    d2z = p[8] - p[5]
    rx = mx - p[3]
    ry = my - p[4]
    rz = mz - p[5]
    a = d1x * d1x + d1y * d1y + d1z * d1z
    b = d1x * d2x + d1y * d2y + d1z * d2z
    e = d2x * d2x + d2y * d2y + d2z * d2z
    c = d1x * rx + d1y * ry + d1z * rz
    f = d2x * rx + d2y * ry + d2z * rz
    rho2 = p[9] * p[9]
    det = a * e - b * b
    best = np.inf
    if det > 0.0:
        s = (b * f - c * e) / det
        t = (a * f - b * c) / det
        if 0.0 <= s <= 1.0 and 0.0 <= t <= 1.0:
            gx = rx + s * d1x - t * d2x
            gy = ry + s * d1y - t * d2y
            gz = rz + s * d1z - t * d2z
            return gx * gx + gy * gy + gz * gz < rho2
    # The minimum of the convex distance lies on an edge of the parameter square.
    for edge in range(4):
        if edge < 2:
            s = float(edge)
            t = 0.0
            if e > 0.0:
                t = min(max((f + s * b) / e, 0.0), 1.0)
        else:
            t = float(edge - 2)
            s = 0.0
            if a > 0.0:
                s = min(max((t * b - c) / a, 0.0), 1.0)
        gx = rx + s * d1x - t * d2x
        gy = ry + s * d1y - t * d2y
        gz = rz + s * d1z - t * d2z
        best = min(best, gx * gx + gy * gy + gz * gz)
    return best < rho2


@ngjit_inline
def _obstacle_in(kind, mx, my, mz, px, py, pz, p):
    """Segment M-P meets the open box or cylinder: the open interval of its parameter
    inside each slab (and inside the disc) must overlap within (0, 1)."""
    lo = 0.0
    hi = 1.0
    axis = int(p[10]) if kind == CYLINDER else -1
    qa = 0.0
    qb = 0.0
    qc = 0.0
    for k in range(3):
        m = mx if k == 0 else (my if k == 1 else mz)
        d = (px if k == 0 else (py if k == 1 else pz)) - m
        if kind == BOX or k == axis:
            if d == 0.0:
                if not (p[3 + k] < m < p[6 + k]):
                    return False
            else:
                t0 = (p[3 + k] - m) / d
                t1 = (p[6 + k] - m) / d
                lo = max(lo, min(t0, t1))
                hi = min(hi, max(t0, t1))
        else:
            off = m - 0.5 * (p[3 + k] + p[6 + k])
            qa += d * d
            qb += 2.0 * off * d
            qc += off * off
    if kind == CYLINDER:
        qc -= p[9] * p[9]
        if qa == 0.0:
            if not qc < 0.0:
                return False
        else:
            disc = qb * qb - 4.0 * qa * qc
            if not disc > 0.0:
                return False
            r = math.sqrt(disc)
            lo = max(lo, (-qb - r) / (2.0 * qa))
            hi = min(hi, (-qb + r) / (2.0 * qa))
    return lo < hi


@ngjit_inline
def _in(kind, mx, my, mz, px, py, pz, p):
    if kind == CAPSULE:
        return _capsule_in(mx, my, mz, px, py, pz, p)
    return _obstacle_in(kind, mx, my, mz, px, py, pz, p)


@ngjit_inline
def _centre_in(kind, p, ox, oy, oz, ux, uy, uz, cell, col, yx, yy, yz):
    x = (col + 0.5) * cell
    return _in(kind, p[0], p[1], p[2], (ox + x * ux) + yx, (oy + x * uy) + yy, (oz + x * uz) + yz, p)


@ngjit
def _settle(kind, p, ox, oy, oz, ux, uy, uz, cell, cols, yx, yy, yz, lo, hi):
    """Grow each end while the outer neighbour is in, shrink it while it is out."""
    if lo > hi:
        return lo, hi
    if _centre_in(kind, p, ox, oy, oz, ux, uy, uz, cell, lo, yx, yy, yz):
        while lo > 0 and _centre_in(kind, p, ox, oy, oz, ux, uy, uz, cell, lo - 1, yx, yy, yz):
            lo -= 1
    else:
        while lo <= hi and not _centre_in(kind, p, ox, oy, oz, ux, uy, uz, cell, lo, yx, yy, yz):
            lo += 1
        if lo > hi:
            return lo, hi
    if _centre_in(kind, p, ox, oy, oz, ux, uy, uz, cell, hi, yx, yy, yz):
        while hi < cols - 1 and _centre_in(kind, p, ox, oy, oz, ux, uy, uz, cell, hi + 1, yx, yy, yz):
            hi += 1
    else:
        while hi > lo and not _centre_in(kind, p, ox, oy, oz, ux, uy, uz, cell, hi, yx, yy, yz):
            hi -= 1
    return lo, hi


@ngjit_inline
def _columns(lo_s, hi_s, cell, cols):
    """Columns whose centre (col + 0.5) cell lies in [lo_s, hi_s], clipped."""
    if not lo_s <= hi_s:
        return 1, 0
    x = lo_s / cell - 0.5
    y = hi_s / cell - 0.5
    lo = 0 if not x > 0.0 else (cols if x >= cols else int(math.ceil(x)))
    hi = cols - 1 if not y < cols - 1 else (-1 if y < 0.0 else int(math.floor(y)))
    return lo, hi


@ngjit_inline
def _ball_chord(g, e, w0u, ww0, uu, k):
    """(lo, hi) of s where d = w0 + s u points into the open ball seen from M:
    (d.c)^2 > k |d|^2 and d.c > 0, with d.c = g + s e, k = |c|^2 - rho^2 > 0."""
    qa = e * e - k * uu
    qb = g * e - k * w0u
    qc = g * g - k * ww0
    disc = qb * qb - qa * qc
    if qa < 0.0:
        if not disc > 0.0:
            return np.inf, -np.inf
        r = math.sqrt(disc)
        s1 = (-qb + r) / qa
        s2 = (-qb - r) / qa
        if g + 0.5 * (s1 + s2) * e < 0.0:
            return np.inf, -np.inf
        return s1, s2
    if qa > 0.0:
        if not disc > 0.0:
            # Q > 0 on the whole line: the nappe in front where d.c > 0.
            if e > 0.0:
                return -g / e, np.inf
            if e < 0.0:
                return -np.inf, -g / e
            return (-np.inf, np.inf) if g > 0.0 else (np.inf, -np.inf)
        r = math.sqrt(disc)
        if e > 0.0:
            return (-qb + r) / qa, np.inf
        return -np.inf, (-qb - r) / qa
    return -np.inf, np.inf


@ngjit_inline
def _quad_rows(b0, b1, c0, c1, c2, qa, cell, rows):
    """Rows whose offset t = (row + 0.5) cell may have disc(t) = qb^2 - qa qc >= 0
    (qb = b0 + b1 t, qc = c0 + c1 t + c2 t^2), one row wider each side; all rows when
    qa >= 0 (the row direction inside the double cone)."""
    if not qa < 0.0:
        return 0, rows - 1
    d2 = b1 * b1 - qa * c2
    d1 = 2.0 * b0 * b1 - qa * c1
    d0 = b0 * b0 - qa * c0
    if not d2 < 0.0:
        return 0, rows - 1
    disc = d1 * d1 - 4.0 * d2 * d0
    if disc < 0.0:
        return 1, 0
    r = math.sqrt(disc)
    t_lo = (-d1 + r) / (2.0 * d2)
    t_hi = (-d1 - r) / (2.0 * d2)
    lo = max(int(math.floor(t_lo / cell - 0.5)) - 1, 0) if t_lo > -cell else 0
    hi = min(int(math.ceil(t_hi / cell - 0.5)) + 1, rows - 1) if t_hi < (rows + 1) * cell else rows - 1
    if t_hi < -cell or t_lo > (rows + 1) * cell:
        return 1, 0
    return lo, hi


@ngjit
def _wedge_rows(nrm, wx, wy, wz, ux, uy, uz, vx, vy, vz, cell, rows, cols, xs, ys, xt, yt):
    """Rows of the rectangle (one cell wider) on which n_k . (w + s u + t v) >= 0 for all
    four faces can hold: the rectangle clipped by each half-plane in turn."""
    n = 4
    xs[0] = -cell
    ys[0] = -cell
    xs[1] = (cols + 1) * cell
    ys[1] = -cell
    xs[2] = (cols + 1) * cell
    ys[2] = (rows + 1) * cell
    xs[3] = -cell
    ys[3] = (rows + 1) * cell
    for k in range(4):
        a = nrm[k, 0] * ux + nrm[k, 1] * uy + nrm[k, 2] * uz
        b = nrm[k, 0] * vx + nrm[k, 1] * vy + nrm[k, 2] * vz
        c = nrm[k, 0] * wx + nrm[k, 1] * wy + nrm[k, 2] * wz
        c += 1e-9 * (abs(a) + abs(b)) * (rows + cols + 2) * cell + 1e-9 * abs(c)
        m = 0
        for j in range(n):
            j2 = (j + 1) % n
            f1 = a * xs[j] + b * ys[j] + c
            f2 = a * xs[j2] + b * ys[j2] + c
            if f1 >= 0.0:
                xt[m] = xs[j]
                yt[m] = ys[j]
                m += 1
            if (f1 >= 0.0) != (f2 >= 0.0):
                r = f1 / (f1 - f2)
                xt[m] = xs[j] + r * (xs[j2] - xs[j])
                yt[m] = ys[j] + r * (ys[j2] - ys[j])
                m += 1
        n = m
        for j in range(n):
            xs[j] = xt[j]
            ys[j] = yt[j]
        if n == 0:
            return 1, 0
    t_lo = np.inf
    t_hi = -np.inf
    for j in range(n):
        t_lo = min(t_lo, ys[j])
        t_hi = max(t_hi, ys[j])
    return max(int(math.floor(t_lo / cell - 0.5)) - 1, 0), min(int(math.ceil(t_hi / cell - 0.5)) + 1, rows - 1)


@ngjit
def _wedge(p, nrm, rays):
    """Face normals of the wedge of rays from M to the capsule's four tangent points
    (orthonormal frame around the axis, tangent angle acos(rho / h)); False when M lies
    within a relative 1e-6 of the capsule's infinite cylinder, or A = B."""
    wx = p[6] - p[3]
    wy = p[7] - p[4]
    wz = p[8] - p[5]
    length = math.sqrt(wx * wx + wy * wy + wz * wz)
    if length == 0.0:
        return False
    wx /= length
    wy /= length
    wz /= length
    rx = p[0] - p[3]
    ry = p[1] - p[4]
    rz = p[2] - p[5]
    along = rx * wx + ry * wy + rz * wz
    qx = rx - along * wx
    qy = ry - along * wy
    qz = rz - along * wz
    h = math.sqrt(qx * qx + qy * qy + qz * qz)
    rho = p[9]
    if not h > rho * (1.0 + 1e-6):
        return False
    qx /= h
    qy /= h
    qz /= h
    ex = wy * qz - wz * qy
    ey = wz * qx - wx * qz
    ez = wx * qy - wy * qx
    cos_phi = rho / h
    sin_phi = math.sqrt(1.0 - cos_phi * cos_phi)
    for j in range(4):
        side = 1.0 if j < 2 else -1.0
        at = length if j == 1 or j == 2 else 0.0
        for c in range(3):
            w = wx if c == 0 else (wy if c == 1 else wz)
            q = qx if c == 0 else (qy if c == 1 else qz)
            e = ex if c == 0 else (ey if c == 1 else ez)
            rays[j, c] = p[3 + c] + at * w + rho * (cos_phi * q + side * sin_phi * e) - p[c]
    for j in range(4):
        a = rays[j]
        b = rays[(j + 1) % 4]
        o = rays[(j + 2) % 4]
        nx = a[1] * b[2] - a[2] * b[1]
        ny = a[2] * b[0] - a[0] * b[2]
        nz = a[0] * b[1] - a[1] * b[0]
        s = 1.0 if nx * o[0] + ny * o[1] + nz * o[2] >= 0.0 else -1.0
        nrm[j, 0] = s * nx
        nrm[j, 1] = s * ny
        nrm[j, 2] = s * nz
    return True


@ngjit
def _box_chord(p, w0x, w0y, w0z, ux, uy, uz, lines):
    """(lo, hi): extreme s = sigma / tau over the polygon of (tau, sigma) with
    lo_k < M_k + tau w0_k + sigma u_k < hi_k and 0 <= tau <= 1, by vertex enumeration
    (``lines`` (8, 3) scratch: a tau + b sigma <= c)."""
    n = 0
    for k in range(3):
        w = w0x if k == 0 else (w0y if k == 1 else w0z)
        u = ux if k == 0 else (uy if k == 1 else uz)
        lines[n, 0] = w
        lines[n, 1] = u
        lines[n, 2] = p[6 + k] - p[k]
        lines[n + 1, 0] = -w
        lines[n + 1, 1] = -u
        lines[n + 1, 2] = p[k] - p[3 + k]
        n += 2
    lines[6, 0] = 1.0
    lines[6, 1] = 0.0
    lines[6, 2] = 1.0
    lines[7, 0] = -1.0
    lines[7, 1] = 0.0
    lines[7, 2] = 0.0
    lo = np.inf
    hi = -np.inf
    for i in range(8):
        for j in range(i + 1, 8):
            det = lines[i, 0] * lines[j, 1] - lines[i, 1] * lines[j, 0]
            if det == 0.0:
                continue
            tau = (lines[i, 2] * lines[j, 1] - lines[i, 1] * lines[j, 2]) / det
            sig = (lines[i, 0] * lines[j, 2] - lines[i, 2] * lines[j, 0]) / det
            ok = True
            for k in range(8):
                if k != i and k != j:
                    if lines[k, 0] * tau + lines[k, 1] * sig > lines[k, 2] + 1e-12 * (
                        abs(lines[k, 2]) + abs(lines[k, 0]) + abs(lines[k, 1] * sig) + 1.0
                    ):
                        ok = False
                        break
            if ok:
                if not tau > 1e-12:
                    # A vertex on the line through M along u: the chord runs off that way.
                    if sig > 1e-12:
                        hi = np.inf
                    elif sig < -1e-12:
                        lo = -np.inf
                    else:
                        return -np.inf, np.inf
                    continue
                s = sig / tau
                lo = min(lo, s)
                hi = max(hi, s)
    return lo, hi


@ngjit
def _cylinder_chord(p, w0x, w0y, w0z, ux, uy, uz):
    """(lo, hi): extreme s = sigma / tau over {(tau, sigma): 0 <= tau <= 1, the axial
    slab, the disc}: the disc is the conic
    A tau^2 + 2 B tau sigma + C sigma^2 + 2 D tau + 2 E sigma + F <= 0; candidates are the
    lines through M tangent to it and its crossings with the caps' lines and tau = 1."""
    axis = int(p[10])
    e1 = (axis + 1) % 3
    e2 = (axis + 2) % 3
    w = (w0x, w0y, w0z)
    u = (ux, uy, uz)
    o1 = p[e1] - 0.5 * (p[3 + e1] + p[6 + e1])
    o2 = p[e2] - 0.5 * (p[3 + e2] + p[6 + e2])
    ca = w[e1] * w[e1] + w[e2] * w[e2]
    cb = w[e1] * u[e1] + w[e2] * u[e2]
    cc = u[e1] * u[e1] + u[e2] * u[e2]
    cd = o1 * w[e1] + o2 * w[e2]
    ce = o1 * u[e1] + o2 * u[e2]
    cf = o1 * o1 + o2 * o2 - p[9] * p[9]
    wa = w[axis]
    ua = u[axis]
    ma = p[axis]
    lo_a = p[3 + axis]
    hi_a = p[6 + axis]
    lo = np.inf
    hi = -np.inf
    # Tangent lines sigma = s tau: the quadratic in tau has a double root:
    # (A + 2 B s + C s^2) tau^2 + 2 (D + E s) tau + F = 0, (D + E s)^2 = F (A + 2 B s + C s^2).
    qa = ce * ce - cf * cc
    qb = cd * ce - cf * cb
    qc = cd * cd - cf * ca
    if qa != 0.0:
        disc = qb * qb - qa * qc
        if disc >= 0.0:
            r = math.sqrt(disc)
            for sgn in (-1.0, 1.0):
                s = (-qb + sgn * r) / qa
                den = ca + 2.0 * cb * s + cc * s * s
                if den > 0.0:
                    tau = -(cd + ce * s) / den
                    x = ma + tau * (wa + s * ua)
                    if 0.0 < tau <= 1.0 and lo_a < x < hi_a:
                        lo = min(lo, s)
                        hi = max(hi, s)
    # Crossings of the conic with the lines tau = 1 and (for each cap) ma + tau wa + sigma ua = cap.
    for line in range(3):
        # The line as (tau, sigma) = (t0, s0) + x (dt, ds).
        if line == 0:
            t0 = 1.0
            s0 = 0.0
            dt = 0.0
            ds = 1.0
        else:
            cap = lo_a if line == 1 else hi_a
            if ua != 0.0:
                t0 = 0.0
                s0 = (cap - ma) / ua
                dt = 1.0
                ds = -wa / ua
            elif wa != 0.0:
                t0 = (cap - ma) / wa
                s0 = 0.0
                dt = 0.0
                ds = 1.0
            else:
                continue
        a2 = ca * dt * dt + 2.0 * cb * dt * ds + cc * ds * ds
        a1 = ca * t0 * dt + cb * (t0 * ds + s0 * dt) + cc * s0 * ds + cd * dt + ce * ds
        a0 = ca * t0 * t0 + 2.0 * cb * t0 * s0 + cc * s0 * s0 + 2.0 * cd * t0 + 2.0 * ce * s0 + cf
        if a2 == 0.0:
            continue
        disc = a1 * a1 - a2 * a0
        if disc < 0.0:
            continue
        r = math.sqrt(disc)
        for sgn in (-1.0, 1.0):
            x = (-a1 + sgn * r) / a2
            tau = t0 + x * dt
            sig = s0 + x * ds
            if not (1e-12 < tau <= 1.0 + 1e-12):
                continue
            if line == 0:
                ax_ = ma + tau * wa + sig * ua
                if not (lo_a - 1e-12 <= ax_ <= hi_a + 1e-12):
                    continue
            lo = min(lo, sig / tau)
            hi = max(hi, sig / tau)
    # The line tau = 0 (M + sigma u): where the cylinder holds it, the chord runs off
    # to that side.
    if cc > 0.0:
        disc = ce * ce - cc * cf
        if disc > 0.0:
            r = math.sqrt(disc)
            g1 = (-ce - r) / cc
            g2 = (-ce + r) / cc
            if ua != 0.0:
                a1 = (lo_a - ma) / ua
                a2 = (hi_a - ma) / ua
                g1 = max(g1, min(a1, a2))
                g2 = min(g2, max(a1, a2))
            elif not (lo_a < ma < hi_a):
                g2 = g1 - 1.0
            if g1 < g2:
                if g2 > 0.0:
                    hi = np.inf
                if g1 < 0.0:
                    lo = -np.inf
    # Corners of tau = 1 with the caps, inside the disc.
    if ua != 0.0:
        for cap in (lo_a, hi_a):
            sig = (cap - ma - wa) / ua
            if ca + 2.0 * cb * sig + cc * sig * sig + 2.0 * cd + 2.0 * ce * sig + cf <= 0.0:
                lo = min(lo, sig)
                hi = max(hi, sig)
    return lo, hi


@ngjit_parallel
def reference_shadow_kernel(kinds, prm, origins, us, vs, cells, n_rows, n_cols, n_threads, checked, out):
    """Counts of all shadows into ``out`` (flat int64, surface after surface); returns
    the (shadow, row) pairs visited and the non-empty runs."""
    n = kinds.shape[0]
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
    for k in prange(n_threads):
        total = 0
        runs = 0
        nrm = np.zeros((4, 3))
        xs = np.zeros(16)
        ys = np.zeros(16)
        xt = np.zeros(16)
        yt = np.zeros(16)
        lines = np.zeros((8, 3))
        rays = np.zeros((4, 3))
        bc = np.zeros((2, 4))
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
            cell = cells[si]
            uu = ux * ux + uy * uy + uz * uz
            uv = ux * vx + uy * vy + uz * vz
            vv = vx * vx + vy * vy + vz * vz
            at = diff_at[si]
            for i in range(k * n // n_threads, (k + 1) * n // n_threads):
                kind = kinds[i]
                p = prm[i]
                mx = p[0]
                my = p[1]
                mz = p[2]
                wx = ox - mx
                wy = oy - my
                wz = oz - mz
                wu = wx * ux + wy * uy + wz * uz
                wv = wx * vx + wy * vy + wz * vz
                ww = wx * wx + wy * wy + wz * wz
                # Balls: (C, radius) of the capsule's ends, or the obstacle's bounding sphere.
                n_balls = 2 if kind == CAPSULE else 1
                first = 1
                last = 0
                for j in range(n_balls):
                    if kind == CAPSULE:
                        cx = p[3 + 3 * j] - mx
                        cy = p[4 + 3 * j] - my
                        cz = p[5 + 3 * j] - mz
                        rad = p[9]
                    else:
                        cx = 0.5 * (p[3] + p[6]) - mx
                        cy = 0.5 * (p[4] + p[7]) - my
                        cz = 0.5 * (p[5] + p[8]) - mz
                        rad = 0.5 * math.sqrt((p[6] - p[3]) ** 2 + (p[7] - p[4]) ** 2 + (p[8] - p[5]) ** 2)
                        rad = rad * (1.0 + 1e-9) + 1e-12
                    kk = cx * cx + cy * cy + cz * cz - rad * rad
                    gw = cx * wx + cy * wy + cz * wz
                    gv = cx * vx + cy * vy + cz * vz
                    e = cx * ux + cy * uy + cz * uz
                    bc[j, 0] = gw
                    bc[j, 1] = gv
                    bc[j, 2] = e
                    bc[j, 3] = kk
                    if not kk > 0.0:
                        # M on or in the ball: every row may hold some of it.
                        f = 0
                        l_ = rows - 1
                    else:
                        qa = e * e - kk * uu
                        f, l_ = _quad_rows(
                            gw * e - kk * wu,
                            gv * e - kk * uv,
                            gw * gw - kk * ww,
                            2.0 * (gw * gv - kk * wv),
                            gv * gv - kk * vv,
                            qa,
                            cell,
                            rows,
                        )
                    if f <= l_:
                        if first > last:
                            first = f
                            last = l_
                        else:
                            first = min(first, f)
                            last = max(last, l_)
                has_wedge = kind == CAPSULE and _wedge(p, nrm, rays)
                if has_wedge:
                    f, l_ = _wedge_rows(nrm, wx, wy, wz, ux, uy, uz, vx, vy, vz, cell, rows, cols, xs, ys, xt, yt)
                    if f <= l_:
                        if first > last:
                            first = f
                            last = l_
                        else:
                            first = min(first, f)
                            last = max(last, l_)
                no_wedge = 0
                if kind == CAPSULE and not has_wedge:
                    no_wedge = _no_wedge(p)
                    if no_wedge == 2:
                        first = 0
                        last = rows - 1
                if first > last:
                    continue
                # Beyond r_far from M a point sees the whole capsule before it.
                r_far = 0.0
                if kind == CAPSULE:
                    ma2 = (p[3] - mx) ** 2 + (p[4] - my) ** 2 + (p[5] - mz) ** 2
                    mb2 = (p[6] - mx) ** 2 + (p[7] - my) ** 2 + (p[8] - mz) ** 2
                    r_far = math.sqrt(max(ma2, mb2)) + p[9]
                for row in range(first, last + 1):
                    total += 1
                    t = (row + 0.5) * cell
                    w0x = wx + t * vx
                    w0y = wy + t * vy
                    w0z = wz + t * vz
                    w0u = wu + t * uv
                    ww0 = ww + t * (2.0 * wv + t * vv)
                    settle = checked
                    if kind == CAPSULE:
                        lo_s = np.inf
                        hi_s = -np.inf
                        for j in range(2):
                            if bc[j, 3] > 0.0:
                                l1, h1 = _ball_chord(bc[j, 0] + t * bc[j, 1], bc[j, 2], w0u, ww0, uu, bc[j, 3])
                            else:
                                l1 = -np.inf
                                h1 = np.inf
                                settle = True
                            if l1 <= h1:
                                lo_s = min(lo_s, l1)
                                hi_s = max(hi_s, h1)
                        if has_wedge:
                            l2 = -np.inf
                            h2 = np.inf
                            for f in range(4):
                                alpha = nrm[f, 0] * w0x + nrm[f, 1] * w0y + nrm[f, 2] * w0z
                                beta = nrm[f, 0] * ux + nrm[f, 1] * uy + nrm[f, 2] * uz
                                if beta > 0.0:
                                    l2 = max(l2, -alpha / beta)
                                elif beta < 0.0:
                                    h2 = min(h2, -alpha / beta)
                                elif alpha < 0.0:
                                    l2 = np.inf
                            if l2 <= h2:
                                lo_s = min(lo_s, l2)
                                hi_s = max(hi_s, h2)
                        elif no_wedge == 2:
                            # M within rho of the axis line alongside the segment: the
                            # ball cones do not hold the shadow; walk the whole row.
                            lo_s = -np.inf
                            hi_s = np.inf
                            settle = True
                        elif no_wedge == 1:
                            settle = True
                        # Distance of M from the row line.
                        if not ww0 - w0u * w0u / uu > r_far * r_far * (1.0 + 1e-6) + 1e-12:
                            settle = True
                    elif kind == BOX:
                        lo_s, hi_s = _box_chord(p, w0x, w0y, w0z, ux, uy, uz, lines)
                    else:
                        lo_s, hi_s = _cylinder_chord(p, w0x, w0y, w0z, ux, uy, uz)
                    lo, hi = _columns(lo_s, hi_s, cell, cols)
                    if settle:
                        lo, hi = _settle(kind, p, ox, oy, oz, ux, uy, uz, cell, cols, t * vx, t * vy, t * vz, lo, hi)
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


@ngjit
def _no_wedge(p):
    """For a capsule without a wedge: 0 when the cone over it is the hull of its end
    balls' cones (a point segment, or M inside the cylinder beyond a cap), 1 when M lies
    on the cylinder within a relative 1e-6 beyond a cap (settle), 2 when M lies within
    rho of the axis line alongside the segment (walk the whole row)."""
    wx = p[6] - p[3]
    wy = p[7] - p[4]
    wz = p[8] - p[5]
    ww = wx * wx + wy * wy + wz * wz
    if ww == 0.0:
        return 0
    rx = p[0] - p[3]
    ry = p[1] - p[4]
    rz = p[2] - p[5]
    along = (rx * wx + ry * wy + rz * wz) / ww
    if 0.0 <= along <= 1.0:
        return 2
    h2 = (rx - along * wx) ** 2 + (ry - along * wy) ** 2 + (rz - along * wz) ** 2
    return 0 if h2 < (p[9] * (1.0 - 1e-6)) ** 2 else 1


def count_shadows_reference(kinds, prm, surfaces, n_threads=None, checked=False):
    """Counts per surface of the shadows (``kinds``, ``prm``) of
    :func:`camplace.mapping.raster.shadows.segment_shadows` or ``obstacle_shadows``.

    Parameters
    ----------
    kinds : (n,) int64
    prm : (n, 10 or 11) float64
    surfaces : sequence of camplace.model.Surface
        Grids with orthonormal ``u``, ``v``.
    n_threads : int, optional
        Blocks of shadows, one per thread (default: numba's thread count).
    checked : bool
        Settle both ends of every run with the predicate.

    Returns
    -------
    counts : list of (rows, cols) ndarray of int64
    visited : int
        The (shadow, row) pairs whose run was computed.
    intervals : int
        Those whose run was not empty.
    """
    import numba

    surfaces = list(surfaces)
    kinds = np.ascontiguousarray(kinds, dtype=np.int64)
    prm = np.ascontiguousarray(prm, dtype=np.float64)
    if prm.shape[1] < 11:
        prm = np.ascontiguousarray(np.hstack([prm, np.zeros((len(prm), 11 - prm.shape[1]))]))
    origins = np.array([s.origin for s in surfaces], dtype=np.float64).reshape(-1, 3)
    us = np.array([s.u for s in surfaces], dtype=np.float64).reshape(-1, 3)
    vs = np.array([s.v for s in surfaces], dtype=np.float64).reshape(-1, 3)
    cells = np.array([s.cell for s in surfaces], dtype=np.float64)
    rows = np.array([s.shape[0] for s in surfaces], dtype=np.int64)
    cols = np.array([s.shape[1] for s in surfaces], dtype=np.int64)
    flat = np.zeros(int((rows * cols).sum()), dtype=np.int64)
    n_threads = numba.get_num_threads() if n_threads is None else n_threads
    n_threads = max(1, min(n_threads, max(len(kinds), 1)))
    visited, intervals = reference_shadow_kernel(kinds, prm, origins, us, vs, cells, rows, cols, n_threads, bool(checked), flat)
    out, at = [], 0
    for r, c in zip(rows, cols):
        out.append(flat[at : at + r * c].reshape(int(r), int(c)))
        at += int(r * c)
    return out, int(visited), int(intervals)
