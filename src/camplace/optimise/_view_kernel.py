"""How many marker samples fall outside each candidate camera's view, in numba: the test
of :meth:`camplace.optimise.fov.ViewCost.events` (its docstring has the rules), one
candidate per numba thread.

The counts are whole numbers per weight group (the samples of one trial share a weight),
so the weighted cost is ``counts @ weights`` of a few groups: exact, and the same whatever
order the threads run in.  ``tests/test_fov.py`` keeps the NumPy test as the twin.
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from camplace._jit import ngjit_parallel


@ngjit_parallel
def outside_counts(positions, frames, points, group, n_groups, cos_half, tan_h, tan_v, max_range):
    """(n, n_groups) int64: per candidate, the samples of each group outside its view.

    ``positions`` (n, 3) camera centres; ``frames`` (n, 3, 3) camera-to-lab rotations
    (columns: image right, image down, optical axis); ``points`` (N, 3) samples,
    ``group`` (N,) their weight group.  A sample is outside when its angle to the axis
    exceeds the circular view (``z < cos_half * d``; ``cos_half`` < -1: no circle), when
    it is not in front of the camera inside the rectangle (``tan_h`` < 0: no
    rectangle), or when it is farther than ``max_range`` (< 0: no range)."""
    n = positions.shape[0]
    out = np.zeros((n, n_groups), dtype=np.int64)
    circle = cos_half >= -1.0
    rect = tan_h >= 0.0
    reach = max_range >= 0.0
    for c in prange(n):
        px, py, pz = positions[c, 0], positions[c, 1], positions[c, 2]
        rx, ry, rz = frames[c, 0, 0], frames[c, 1, 0], frames[c, 2, 0]
        dx, dy, dz = frames[c, 0, 1], frames[c, 1, 1], frames[c, 2, 1]
        ax, ay, az = frames[c, 0, 2], frames[c, 1, 2], frames[c, 2, 2]
        for s in range(points.shape[0]):
            vx = points[s, 0] - px
            vy = points[s, 1] - py
            vz = points[s, 2] - pz
            z = vx * ax + vy * ay + vz * az
            lost = False
            if circle or reach:
                d = math.sqrt(vx * vx + vy * vy + vz * vz)
                if circle and z < cos_half * d:
                    lost = True
                if reach and d > max_range:
                    lost = True
            if rect and not lost:
                x = vx * rx + vy * ry + vz * rz
                y = vx * dx + vy * dy + vz * dz
                if not (z > 0.0 and abs(x) <= tan_h * z and abs(y) <= tan_v * z):
                    lost = True
            if lost:
                out[c, group[s]] += 1
    return out
