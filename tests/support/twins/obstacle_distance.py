"""Slow, obvious twin of :func:`camplace.optimise.candidates.obstacle_distance`: the
distance to the nearest point of the obstacle, found point by point."""

from __future__ import annotations

import math


def nearest_point(p, obstacle) -> list[float]:
    """The point of the closed obstacle nearest to ``p`` (``p`` itself when inside)."""
    lo, hi = [float(x) for x in obstacle.lo], [float(x) for x in obstacle.hi]
    if obstacle.kind == "box":
        return [min(max(float(p[i]), lo[i]), hi[i]) for i in range(3)]
    k = obstacle.axis
    centre = [(lo[i] + hi[i]) / 2 for i in range(3)]
    q = [float(x) for x in p]
    q[k] = min(max(q[k], lo[k]), hi[k])  # along the axis: into [lo, hi]
    across = [i for i in range(3) if i != k]
    r = math.hypot(*(q[i] - centre[i] for i in across))
    if r > obstacle.radius:  # outside the circle: onto it, towards the axis
        for i in across:
            q[i] = centre[i] + (q[i] - centre[i]) * obstacle.radius / r
    return q


def distance(p, obstacle) -> float:
    q = nearest_point(p, obstacle)
    return math.dist([float(x) for x in p], q)
