"""Twin of camplace's visibility kernel: one pair at a time, with the angle between two
directions from ``atan2(|a x b|, a . b)`` and each disc's angular radius from
``asin(r / d)``, exactly as the definition in :mod:`camplace.visibility` reads.  Used by
tests/test_visibility.py and benchmarks/bench_visibility.py.  The state flags are the
package's own (the encoding both sides write); everything else is computed here."""

from __future__ import annotations

import math

import numpy as np

from camplace.visibility.states import HIDDEN, MERGED, MISSING, OUTSIDE


def _angle(a, b) -> float:
    cx = a[1] * b[2] - a[2] * b[1]
    cy = a[2] * b[0] - a[0] * b[2]
    cz = a[0] * b[1] - a[1] * b[0]
    return math.atan2(math.sqrt(cx * cx + cy * cy + cz * cz), a[0] * b[0] + a[1] * b[1] + a[2] * b[2])


def states(cameras, positions, radius, *, aims=None, fov_deg=None, margin_rad=0.0, lost="both") -> np.ndarray:
    """(C, F, M) uint8 state flags, as :func:`camplace.visibility.predict_states`."""
    cams = np.asarray(cameras, dtype=float).reshape(-1, 3)
    pos = np.asarray(positions, dtype=float)
    n_frames, n_markers, _ = pos.shape
    r = np.broadcast_to(np.asarray(radius, dtype=float), (n_markers,))
    margin = np.broadcast_to(np.asarray(margin_rad, dtype=float), (len(cams),))
    out = np.zeros((len(cams), n_frames, n_markers), dtype=np.uint8)
    for c, cam in enumerate(cams):
        for f in range(n_frames):
            direction, dist, alpha, usable = {}, {}, {}, []
            for i in range(n_markers):
                p = pos[f, i]
                if not np.all(np.isfinite(p)):
                    out[c, f, i] = MISSING
                    continue
                d = p - cam
                dist[i] = math.sqrt(float(d @ d))
                direction[i] = d / dist[i] if dist[i] > 0 else np.zeros(3)
                alpha[i] = math.pi / 2 if dist[i] <= r[i] else math.asin(r[i] / dist[i])
                if fov_deg is not None and fov_deg < 360:
                    if _angle(direction[i], aims[c]) > math.radians(fov_deg) / 2:
                        out[c, f, i] = OUTSIDE
                        continue
                usable.append(i)
            for a in usable:
                for b in usable:
                    if b <= a:
                        continue
                    if np.linalg.norm(pos[f, a] - pos[f, b]) < r[a] + r[b]:
                        continue  # overlapping spheres: no cone, no test
                    angle = _angle(direction[a], direction[b])
                    if not angle < alpha[a] + alpha[b] + margin[c]:
                        continue
                    near, far = (a, b) if dist[a] <= dist[b] else (b, a)
                    if angle + alpha[far] <= alpha[near]:
                        out[c, f, far] |= HIDDEN
                    elif lost == "far":
                        out[c, f, far] |= MERGED
                    else:
                        out[c, f, a] |= MERGED
                        out[c, f, b] |= MERGED
    return out


def tie_distance(cameras, positions, radius, margin_rad=0.0) -> np.ndarray:
    """(C, F, M) smallest |angle - (alpha_i + alpha_j + margin)| [rad] over the marker's
    pairs: how close each sample is to the merge boundary (inf if it has no pair)."""
    cams = np.asarray(cameras, dtype=float).reshape(-1, 3)
    pos = np.asarray(positions, dtype=float)
    n_frames, n_markers, _ = pos.shape
    r = np.broadcast_to(np.asarray(radius, dtype=float), (n_markers,))
    out = np.full((len(cams), n_frames, n_markers), np.inf)
    for c, cam in enumerate(cams):
        for f in range(n_frames):
            for a in range(n_markers):
                for b in range(a + 1, n_markers):
                    pa, pb = pos[f, a] - cam, pos[f, b] - cam
                    if not (np.all(np.isfinite(pa)) and np.all(np.isfinite(pb))):
                        continue
                    da, db = np.linalg.norm(pa), np.linalg.norm(pb)
                    if da <= r[a] or db <= r[b]:
                        continue
                    angle = _angle(pa / da, pb / db)
                    gap = abs(angle - (math.asin(r[a] / da) + math.asin(r[b] / db) + margin_rad))
                    out[c, f, a] = min(out[c, f, a], gap)
                    out[c, f, b] = min(out[c, f, b], gap)
    return out


def exact_pair_conflicts(points, positions, radius, margin=0.0) -> np.ndarray:
    """(n,) number of (frame, unordered pair) conflicts a camera at each point (n, 3)
    would see: the exact test written out in NumPy (atan2 angle, asin radii)."""
    pos = np.asarray(positions, dtype=float)
    n_markers = pos.shape[1]
    r = np.broadcast_to(np.asarray(radius, dtype=float), (n_markers,))
    i, j = np.triu_indices(n_markers, k=1)
    out = np.zeros(len(points), dtype=np.int64)
    for p in pos:
        sep = np.linalg.norm(p[i] - p[j], axis=1)
        ok = sep >= r[i] + r[j]
        di = p[i][None] - points[:, None]
        dj = p[j][None] - points[:, None]
        ni, nj = np.linalg.norm(di, axis=-1), np.linalg.norm(dj, axis=-1)
        angle = np.arctan2(np.linalg.norm(np.cross(di, dj), axis=-1), np.sum(di * dj, axis=-1))
        out += np.sum((angle < np.arcsin(r[i] / ni) + np.arcsin(r[j] / nj) + margin) & ok, axis=1)
    return out
