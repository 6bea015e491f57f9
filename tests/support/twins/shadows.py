"""Twin of the shadow rasteriser (:mod:`camplace.mapping.raster.shadows`): every rule of the body
and obstacle layers evaluated on every cell centre, shadow by shadow, with formulas of its
own.

- body: the distance between two segments as the smallest of the four end-to-segment
  distances and, when the segments are not parallel, the distance between the interior
  closest points of their lines (when both lie inside the segments);
- box: the slab test (the parameter range of the segment inside each open slab);
- cylinder: the axial slab gives a closed range of the segment's parameter, over which
  the squared distance from the axis, a convex quadratic, is smallest at its clamped
  vertex.
"""

from __future__ import annotations

import numpy as np

from support.twins.raster import cell_centres


def _dot(a, b):
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def point_segment_distance(p, a, b):
    """Distance [m] from points p (..., 3) to the segment a-b (3,)."""
    ab = np.asarray(b, float) - np.asarray(a, float)
    length2 = float(ab @ ab)
    ap = p - a
    if length2 == 0.0:
        return np.sqrt(_dot(ap, ap))
    t = np.clip(_dot(ap, np.broadcast_to(ab, ap.shape)) / length2, 0.0, 1.0)
    diff = ap - t[..., None] * ab
    return np.sqrt(_dot(diff, diff))


def _point_to_segments(points, starts, directions):
    """Distance from points (..., 3) to segments starts + [0, 1] * directions (..., 3)."""
    dd = _dot(directions, directions)
    rel = points - starts
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(dd > 0, _dot(rel, directions) / dd, 0.0)
    t = np.clip(t, 0.0, 1.0)
    diff = rel - t[..., None] * directions
    return np.sqrt(_dot(diff, diff))


def segment_distance(m, p, a, b):
    """Distance [m] between the segment m-p (p: cell centres (..., 3)) and a-b, written out
    as the minimum over candidate point pairs."""
    m = np.broadcast_to(np.asarray(m, float), p.shape)
    a3 = np.broadcast_to(np.asarray(a, float), p.shape)
    b3 = np.broadcast_to(np.asarray(b, float), p.shape)
    d1 = p - m
    d2 = b3 - a3
    candidates = [
        _point_to_segments(m, a3, d2),
        _point_to_segments(p, a3, d2),
        _point_to_segments(a3, m, d1),
        _point_to_segments(b3, m, d1),
    ]
    # Interior pair: solve the 2 x 2 normal equations of |m + s d1 - a - t d2|^2.
    r = m - a3
    aa = _dot(d1, d1)
    bb = _dot(d1, d2)
    cc = _dot(d2, d2)
    dd = _dot(d1, r)
    ee = _dot(d2, r)
    det = aa * cc - bb * bb
    with np.errstate(invalid="ignore", divide="ignore"):
        s = (bb * ee - cc * dd) / det
        t = (aa * ee - bb * dd) / det
    ok = (det > 1e-12 * aa * cc) & (s >= 0) & (s <= 1) & (t >= 0) & (t <= 1)
    gap = r + np.where(ok, s, 0.0)[..., None] * d1 - np.where(ok, t, 0.0)[..., None] * d2
    candidates.append(np.where(ok, np.sqrt(_dot(gap, gap)), np.inf))
    return np.minimum.reduce(candidates)


def capsule_shadow(centres, m, a, b, rho):
    """(rows, cols) bool: cell centres P whose segment from m passes closer than rho to a-b."""
    return segment_distance(m, centres, a, b) < rho


def box_shadow(centres, m, lo, hi):
    """(rows, cols) bool: cell centres P whose segment from m crosses the open box."""
    d = centres - m
    enter = np.zeros(centres.shape[:-1])
    leave = np.ones(centres.shape[:-1])
    ok = np.ones(centres.shape[:-1], dtype=bool)
    for k in range(3):
        dk = d[..., k]
        zero = dk == 0
        ok &= ~zero | ((lo[k] < m[k]) & (m[k] < hi[k]))
        with np.errstate(invalid="ignore", divide="ignore"):
            ta = (lo[k] - m[k]) / dk
            tb = (hi[k] - m[k]) / dk
        enter = np.where(zero, enter, np.maximum(enter, np.minimum(ta, tb)))
        leave = np.where(zero, leave, np.minimum(leave, np.maximum(ta, tb)))
    return ok & (enter < leave)


def cylinder_shadow(centres, m, lo, hi, radius, axis):
    """(rows, cols) bool: cell centres P whose segment from m crosses the open cylinder."""
    d = centres - m
    k = axis
    dk = d[..., k]
    zero = dk == 0
    with np.errstate(invalid="ignore", divide="ignore"):
        ta = (lo[k] - m[k]) / dk
        tb = (hi[k] - m[k]) / dk
    enter = np.where(zero, 0.0, np.maximum(0.0, np.minimum(ta, tb)))
    leave = np.where(zero, 1.0, np.minimum(1.0, np.maximum(ta, tb)))
    ok = np.where(zero, (lo[k] < m[k]) & (m[k] < hi[k]), enter < leave)
    others = [j for j in range(3) if j != axis]
    centre = [(lo[j] + hi[j]) / 2 for j in others]
    # Radial distance^2 along the segment: A t^2 + 2 B t + C.
    qa = sum(d[..., j] ** 2 for j in others)
    qb = sum((m[j] - c) * d[..., j] for j, c in zip(others, centre))
    qc = sum((m[j] - c) ** 2 for j, c in zip(others, centre))
    with np.errstate(invalid="ignore", divide="ignore"):
        vertex = np.where(qa > 0, -qb / qa, enter)
    t = np.clip(vertex, enter, np.maximum(enter, leave))
    return ok & (qa * t * t + 2 * qb * t + qc < radius * radius)


def strictly_inside(point, obstacle) -> bool:
    """The marker centre lies in the obstacle's open interior."""
    p = np.asarray(point, float)
    lo, hi = np.asarray(obstacle.lo, float), np.asarray(obstacle.hi, float)
    if not np.all((lo < p) & (p < hi)):
        return False
    if obstacle.kind == "box":
        return True
    centre = (lo + hi) / 2
    off = [p[j] - centre[j] for j in range(3) if j != obstacle.axis]
    return off[0] ** 2 + off[1] ** 2 < obstacle.radius**2


def count_segment_shadows(positions, radius, segments, surfaces):
    """Brute force: for every frame, marker and segment, rho from the rule and the
    capsule predicate on every cell centre."""
    positions = np.asarray(positions, float)
    radius = np.broadcast_to(np.asarray(radius, float), positions.shape[1:2])
    grids = [cell_centres(s) for s in surfaces]
    out = [np.zeros(tuple(s.shape), dtype=np.int64) for s in surfaces]
    for f in range(positions.shape[0]):
        for m in range(positions.shape[1]):
            p = positions[f, m]
            if not np.all(np.isfinite(p)):
                continue
            for s in range(len(segments.names)):
                a, b = segments.start[f, s], segments.end[f, s]
                if segments.defines[s, m] or not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
                    continue
                d = float(point_segment_distance(p[None], a, b)[0])
                rho = min(float(segments.radius[s]), max(0.0, d - float(radius[m])))
                if rho <= 0:
                    continue
                for counts, centres in zip(out, grids):
                    counts += capsule_shadow(centres, p, a, b, rho)
    return out


def count_obstacle_shadows(positions, obstacles, surfaces):
    """Brute force: for every frame, marker and obstacle (marker not inside it), the
    slab or cylinder predicate on every cell centre; also the samples inside each."""
    positions = np.asarray(positions, float)
    grids = [cell_centres(s) for s in surfaces]
    out = [np.zeros(tuple(s.shape), dtype=np.int64) for s in surfaces]
    inside = [0] * len(obstacles)
    for f in range(positions.shape[0]):
        for m in range(positions.shape[1]):
            p = positions[f, m]
            if not np.all(np.isfinite(p)):
                continue
            for k, ob in enumerate(obstacles):
                if strictly_inside(p, ob):
                    inside[k] += 1
                    continue
                lo, hi = np.asarray(ob.lo, float), np.asarray(ob.hi, float)
                for counts, centres in zip(out, grids):
                    if ob.kind == "box":
                        counts += box_shadow(centres, p, lo, hi)
                    else:
                        counts += cylinder_shadow(centres, p, lo, hi, ob.radius, ob.axis)
    return out, inside
