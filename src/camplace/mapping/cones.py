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
    """
    pos = np.asarray(positions, dtype=np.float64)
    r = np.asarray(radius, dtype=np.float64)
    i, j = pair_indices(pos.shape[1])
    pi, pj = pos[:, i], pos[:, j]  # (F, P, 3)
    apex = 0.5 * (pi + pj)
    half = 0.5 * (pj - pi)  # from apex to marker j; its negative points to marker i
    d = np.sqrt(np.einsum("fpk,fpk->fp", half, half))
    ri, rj = r[i][None, :], r[j][None, :]
    with np.errstate(invalid="ignore"):
        seen = np.isfinite(d)
        apart = seen & (2.0 * d >= ri + rj)
        # the ordered cone towards j exists when the apex lies outside j's sphere, and
        # symmetrically towards i
        to_j = apart & (d > rj)
        to_i = apart & (d > ri)
    n_overlapping = int(2 * np.count_nonzero(seen) - np.count_nonzero(to_j) - np.count_nonzero(to_i))

    # interleave (i -> j) and (j -> i) so that each frame's cones stay together
    keep = np.stack([to_j, to_i], axis=-1)  # (F, P, 2)
    apex2 = np.broadcast_to(apex[:, :, None, :], keep.shape + (3,))
    with np.errstate(invalid="ignore", divide="ignore"):
        unit = half / d[..., None]
        axis2 = np.stack([unit, -unit], axis=2)
        sin2 = np.stack([(rj / d) ** 2, (ri / d) ** 2], axis=-1)
    cones = Cones(
        apex=apex2[keep],
        axis=axis2[keep],
        cos_half=np.sqrt(1.0 - sin2[keep]),
    )
    return cones, n_overlapping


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
