"""Trials -> occlusion cones (the core primitive of the ray projection method).

For every frame and every ordered pair (i, j) of markers seen in that frame, one cone:
apex at the midpoint ``a = (p_i + p_j) / 2``, axis towards marker j, half-angle ``theta``
with ``sin(theta) = r_j / d`` where ``d = |p_j - a|`` and ``r_j`` is marker j's radius.
The cone is tangent to marker j's sphere, so a camera inside it (on the nappe towards j)
sees marker i hidden behind, or merged with, marker j (Manal & Gardinier, 2006, Fig. 1).
A frame with m markers gives m (m - 1) cones.

Pairs whose spheres overlap (``|p_i - p_j| < r_i + r_j``), or so close that the apex lies
inside marker j (``d <= r_j``), have no such cone: they are skipped and counted.
"""

from __future__ import annotations

import warnings

import numpy as np

from camplace.errors import CamplaceWarning
from camplace.model import Cones, Trial


def pair_indices(n_markers: int) -> tuple[np.ndarray, np.ndarray]:
    """Indices (i, j), i < j, of the unordered marker pairs."""
    i, j = np.triu_indices(n_markers, k=1)
    return i, j


def cones_from_positions(positions: np.ndarray, radius: np.ndarray) -> tuple[Cones, int]:
    """Cones of every frame and ordered pair of valid markers.

    Parameters
    ----------
    positions : (n_frames, n_markers, 3) array_like
        Marker centres [m]; NaN marks a missing marker.
    radius : (n_markers,) array_like
        Marker radii [m].

    Returns
    -------
    cones : Cones
        Frame-major; within a frame, pair (i, j) then (j, i) for each i < j.
    n_overlapping : int
        Ordered pairs skipped because the markers' spheres overlap.

    Built by a numba kernel, frame by frame on numba's threads
    (:func:`camplace.mapping.raster.cone_arrays`).
    """
    from camplace._jit import readonly
    from camplace.mapping.raster import cone_arrays

    pos = np.ascontiguousarray(positions, dtype=np.float64)
    r = np.ascontiguousarray(radius, dtype=np.float64)
    if pos.ndim != 3 or pos.shape[2] != 3 or r.shape != pos.shape[1:2]:
        raise ValueError(f"positions must be (n_frames, n_markers, 3) and radius (n_markers,), got {pos.shape} and {r.shape}")
    apex, axis, cos_half, n_overlapping = cone_arrays(*readonly(pos, r))
    return Cones(apex=apex, axis=axis, cos_half=cos_half), int(n_overlapping)


def make_cones(trial: Trial, frames: slice | None = None, *, warn: bool = True) -> Cones:
    """Occlusion cones of a trial (optionally of a slice of its frames).

    Parameters
    ----------
    trial : Trial
    frames : slice, optional
        Frames of ``trial.positions`` to use (all by default).
    warn : bool
        Emit a :class:`CamplaceWarning` saying how many pairs overlapped and were skipped.

    Returns
    -------
    Cones
    """
    pos = trial.positions if frames is None else trial.positions[frames]
    cones, n_overlap = cones_from_positions(pos, trial.radius)
    if warn and n_overlap:
        overlap_warning(trial.name, n_overlap, len(cones) + n_overlap)
    return cones


def overlap_warning(name: str, n_overlap: int, n_pairs: int) -> None:
    warnings.warn(
        f"{name}: skipped {n_overlap} of {n_pairs} marker pairs ({100.0 * n_overlap / max(n_pairs, 1):.2g}%) "
        "whose spheres overlap (closer than the sum of their radii): they have no occlusion cone",
        CamplaceWarning,
        stacklevel=3,
    )


def count_pairs(trial: Trial) -> int:
    """Number of ordered pairs of valid markers over all frames (upper bound on cones)."""
    n = trial.valid.sum(axis=1).astype(np.int64)
    return int(np.sum(n * (n - 1)))
