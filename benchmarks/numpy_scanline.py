"""Plain-NumPy scanline counting: the baseline the numba kernel is measured against.

Same method as the numba kernel (:mod:`camplace.mapping.raster._kernel`) (per row, the quadratic of the row line
gives each cone's run of columns, whose ends are corrected with the exact predicate,
then per-row difference arrays), but vectorised over cones with a Python loop over
rows, and without the kernel's per-cone row bounds and near-miss probes: every cone
that can reach a surface is solved on every row of it.  It agrees with the predicate
except at cells within rounding of a cone's boundary.  A benchmark baseline (bench_map.py) and a
second reference in tests/test_raster.py; camplace itself does not use it.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from camplace.model import Cones, Surface


def count_cones_numpy(cones: Cones, surfaces: Sequence[Surface]) -> list[np.ndarray]:
    """Counts per surface, as :func:`camplace.mapping.raster.count_cones` (without ``out``).

    Parameters
    ----------
    cones : Cones
        ``apex`` (n, 3) [m], unit ``axis`` (n, 3), ``cos_half`` (n,) in (0, 1].
    surfaces : sequence of Surface

    Returns
    -------
    list of (rows, cols) ndarray of int64
    """
    apex = np.asarray(cones.apex, dtype=np.float64)
    axis = np.asarray(cones.axis, dtype=np.float64)
    c_all = np.asarray(cones.cos_half, dtype=np.float64)
    c2_all = c_all * c_all
    out = []
    for surf in surfaces:
        rows, cols = surf.shape
        h = surf.cell
        o, u, v = surf.origin, surf.u, surf.v
        n = surf.normal / np.linalg.norm(surf.normal)
        # Same rejection as the kernel: the nappe cannot reach the plane.
        dist = (apex - o) @ n
        na = axis @ n
        sin_half = np.sqrt((1.0 - c_all) * (1.0 + c_all)) + 1e-9
        keep = ~(((dist > 1e-9) & (na >= sin_half)) | ((dist < -1e-9) & (na <= -sin_half)))
        p, a, c2 = apex[keep], axis[keep], c2_all[keep]
        w = o - p
        diff = np.zeros((rows, cols + 1), dtype=np.int64)
        for row in range(rows):
            t = (row + 0.5) * h
            lo_s, hi_s = _line_intervals(w + t * v, u, a, c2)
            lo, hi = _columns(lo_s, hi_s, h, cols)
            lo, hi = _fix_runs(lo, hi, surf, row, p, a, c2)
            ok = lo <= hi
            diff[row] += np.bincount(lo[ok], minlength=cols + 1)
            diff[row] -= np.bincount(hi[ok] + 1, minlength=cols + 1)
        out.append(np.cumsum(diff[:, :cols], axis=1))
    return out


def _line_intervals(w0, d, a, c2):
    """Vectorised :func:`camplace.mapping.raster._kernel.line_interval` without the probes."""
    g0 = np.einsum("ij,ij->i", w0, a)
    da = a @ d
    qa = da * da - c2 * (d @ d)
    qb = g0 * da - c2 * (w0 @ d)
    qc = g0 * g0 - c2 * np.einsum("ij,ij->i", w0, w0)
    lo = np.full(len(g0), 1.0)
    hi = np.zeros(len(g0))
    with np.errstate(divide="ignore", invalid="ignore"):
        disc = qb * qb - qa * qc
        disc = np.where((qa > 0) & (disc < 0), 0.0, disc)
        q = -(qb + np.copysign(np.sqrt(np.maximum(disc, 0.0)), qb))
        r1 = np.where(q == 0, 0.0, q / qa)
        r2 = np.where(q == 0, 0.0, qc / q)
        s1 = np.minimum(r1, r2)
        s2 = np.maximum(r1, r2)
        chord = (qa < 0) & (disc >= 0) & (g0 + 0.5 * (s1 + s2) * da >= 0)
        lo = np.where(chord, s1, lo)
        hi = np.where(chord, s2, hi)
        ray = qa > 0
        lo = np.where(ray & (da > 0), s2, np.where(ray, -np.inf, lo))
        hi = np.where(ray & (da > 0), np.inf, np.where(ray, s1, hi))
        # Lines along a generator: Q is linear, intersect its half-line with g >= 0.
        lin = qa == 0
        if lin.any():
            root = -qc / (2.0 * qb)
            l_lo = np.where(qb > 0, root, -np.inf)
            l_hi = np.where(qb < 0, root, np.inf)
            dead = (qb == 0) & (qc < 0)
            g_root = -g0 / da
            l_lo = np.where(da > 0, np.maximum(l_lo, g_root), l_lo)
            l_hi = np.where(da > 0, l_hi, np.minimum(l_hi, g_root))
            l_lo = np.where(dead, 1.0, l_lo)
            l_hi = np.where(dead, 0.0, l_hi)
            lo = np.where(lin, l_lo, lo)
            hi = np.where(lin, l_hi, hi)
    return lo, hi


def _columns(lo_s, hi_s, h, cols):
    """Columns whose centre lies in [lo_s, hi_s], clipped; lo > hi when none."""
    with np.errstate(invalid="ignore"):
        x = np.clip(lo_s / h - 0.5, -1.0, cols)
        y = np.clip(hi_s / h - 0.5, -1.0, cols)
        lo = np.where(np.isnan(x), 0, np.maximum(np.ceil(x), 0)).astype(np.int64)
        hi = np.where(np.isnan(y), cols - 1, np.minimum(np.floor(y), cols - 1)).astype(np.int64)
    empty = ~(lo_s <= hi_s)
    lo[empty] = 1
    hi[empty] = 0
    return lo, hi


def _inside(surf, row, col, p, a, c2):
    """The membership predicate, in the kernel's float order, for paired cells and cones."""
    x = (col + 0.5) * surf.cell
    y = (row + 0.5) * surf.cell
    o, u, v = surf.origin, surf.u, surf.v
    wx = ((o[0] + x * u[0]) + y * v[0]) - p[:, 0]
    wy = ((o[1] + x * u[1]) + y * v[1]) - p[:, 1]
    wz = ((o[2] + x * u[2]) + y * v[2]) - p[:, 2]
    d = wx * a[:, 0] + wy * a[:, 1] + wz * a[:, 2]
    ww = wx * wx + wy * wy + wz * wz
    return (d >= 0.0) & (d * d >= c2 * ww)


def _fix_runs(lo, hi, surf, row, p, a, c2):
    """Grow or shrink every run's ends with the exact predicate until they settle."""
    cols = surf.shape[1]
    lo = lo.copy()
    hi = hi.copy()
    live = np.nonzero(lo <= hi)[0]
    if len(live) == 0:
        return lo, hi
    inside_lo = _inside(surf, row, lo[live], p[live], a[live], c2[live])
    # Left end: grow while the outer neighbour is inside, else shrink while outside.
    idx = live[inside_lo]
    while len(idx):
        cand = idx[lo[idx] > 0]
        ok = _inside(surf, row, lo[cand] - 1, p[cand], a[cand], c2[cand])
        idx = cand[ok]
        lo[idx] -= 1
    idx = live[~inside_lo]
    while len(idx):
        lo[idx] += 1
        idx = idx[lo[idx] <= hi[idx]]
        idx = idx[~_inside(surf, row, lo[idx], p[idx], a[idx], c2[idx])]
    live = live[lo[live] <= hi[live]]
    inside_hi = _inside(surf, row, hi[live], p[live], a[live], c2[live])
    idx = live[inside_hi]
    while len(idx):
        cand = idx[hi[idx] < cols - 1]
        ok = _inside(surf, row, hi[cand] + 1, p[cand], a[cand], c2[cand])
        idx = cand[ok]
        hi[idx] += 1
    idx = live[~inside_hi]
    while len(idx):
        hi[idx] -= 1
        idx = idx[hi[idx] > lo[idx]]
        idx = idx[~_inside(surf, row, hi[idx], p[idx], a[idx], c2[idx])]
    return lo, hi
