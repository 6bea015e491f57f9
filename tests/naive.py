"""Slow, obvious twins of camplace's fast kernels, for the tests to compare against."""

from __future__ import annotations

import numpy as np


def cone_predicate(centres, apex, axis, cos_half):
    """(rows, cols) bool: which cell centres lie in the cone's nappe.

    The same formula, in the same float order, as the raster kernel:
    ``w = P - A``, ``d = w . a``, inside when ``d >= 0 and d * d >= c * c * (w . w)``.
    """
    w = centres - apex
    d = w[..., 0] * axis[0] + w[..., 1] * axis[1] + w[..., 2] * axis[2]
    ww = w[..., 0] * w[..., 0] + w[..., 1] * w[..., 1] + w[..., 2] * w[..., 2]
    return (d >= 0) & (d * d >= cos_half * cos_half * ww)


def cone_margin(centres, apex, axis, cos_half):
    """(rows, cols) float: |d * d - c * c * (w . w)| / (w . w), how far from a tie."""
    w = centres - apex
    d = w[..., 0] * axis[0] + w[..., 1] * axis[1] + w[..., 2] * axis[2]
    ww = w[..., 0] * w[..., 0] + w[..., 1] * w[..., 1] + w[..., 2] * w[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.abs(d * d - cos_half * cos_half * ww) / ww


def count_cones(cones, surfaces):
    """Brute force: evaluate the predicate of every cone on every cell centre."""
    out = []
    for surface in surfaces:
        centres = surface.cell_centres()
        counts = np.zeros(surface.shape, dtype=np.int64)
        for apex, axis, c in zip(cones.apex, cones.axis, cones.cos_half):
            counts += cone_predicate(centres, apex, axis, c)
        out.append(counts)
    return out
