"""Twin of :func:`camplace.mapping.cones.cones_from_positions`: loop over frames and ordered
pairs, with the cone of the paper written out (apex at the midpoint, axis towards
marker j, ``sin(theta) = r_j / d``)."""

from __future__ import annotations

import itertools

import numpy as np


def cones(positions, radius):
    """(apex (n, 3), axis (n, 3), cos_half (n,), skipped): the cones of every frame and
    ordered pair of valid markers, and the ordered pairs skipped because the spheres
    overlap or the apex lies inside marker j."""
    apex, axis, cos_half, skipped = [], [], [], 0
    for frame in np.asarray(positions, dtype=float):
        for i, j in itertools.permutations(range(len(frame)), 2):
            if not (np.all(np.isfinite(frame[i])) and np.all(np.isfinite(frame[j]))):
                continue
            a = (frame[i] + frame[j]) / 2
            d = np.linalg.norm(frame[j] - a)
            if np.linalg.norm(frame[j] - frame[i]) < radius[i] + radius[j] or d <= radius[j]:
                skipped += 1
                continue
            apex.append(a)
            axis.append((frame[j] - a) / d)
            cos_half.append(np.cos(np.arcsin(radius[j] / d)))
    return np.array(apex).reshape(-1, 3), np.array(axis).reshape(-1, 3), np.array(cos_half), skipped


def cone_counts(points, positions, radius):
    """(n,) how many cones of the map contain each point (n, 3): the map's predicate,
    by brute force over the twin's cones."""
    apex, axis, cos_half, _ = cones(positions, radius)
    w = points[:, None, :] - apex[None]
    d = np.sum(w * axis[None], axis=-1)
    return np.sum((d >= 0) & (d * d >= cos_half**2 * np.sum(w * w, axis=-1)), axis=1)
