"""Twin of the rasteriser (:mod:`camplace.mapping.raster`): evaluate the membership predicate of
every cone on every cell centre."""

from __future__ import annotations

import numpy as np


def cell_centres(surface) -> np.ndarray:
    """(rows, cols, 3) centres [m] of a surface's cells, from the grid convention
    ``origin + (col + 0.5) * cell * u + (row + 0.5) * cell * v`` (summed in that order,
    as the kernel sums them, so that both decide ties alike)."""
    rows, cols = (int(n) for n in surface.shape)
    origin, u, v = (np.asarray(x, dtype=np.float64) for x in (surface.origin, surface.u, surface.v))
    cell = float(surface.cell)
    col = np.arange(cols, dtype=np.float64)[None, :, None]
    row = np.arange(rows, dtype=np.float64)[:, None, None]
    return origin + ((col + 0.5) * cell) * u + ((row + 0.5) * cell) * v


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
        centres = cell_centres(surface)
        counts = np.zeros(tuple(int(n) for n in surface.shape), dtype=np.int64)
        for apex, axis, c in zip(cones.apex, cones.axis, cones.cos_half):
            counts += cone_predicate(centres, apex, axis, c)
        out.append(counts)
    return out
