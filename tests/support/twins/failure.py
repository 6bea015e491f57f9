"""Twins of the failure of one camera (:mod:`camplace.optimise.failure`).

:func:`one_failure` removes each camera in turn and counts, marker-frame by
marker-frame, the cameras left seeing it: no "exactly N" shortcut.  :func:`brute_force`
enumerates every set of new cameras, scores each by removing each of its cameras (kept
ones too) and counting again, and keeps the sets with the least worst failure, then the
least ordinary coverage value (:func:`support.twins.coverage.coverage_value`).  Separations come
from :func:`support.twins.optimise.separations` (formulas of their own).
"""

from __future__ import annotations

import itertools

import numpy as np

from support.twins.coverage import coverage_value
from support.twins.optimise import TOL, separations


def below(columns, weight, min_cameras) -> float:
    """Weighted marker-frames that fewer than N of the given camera columns see (each
    column: one camera's seen flags over the marker-frames)."""
    total = 0.0
    for p in range(len(weight)):
        if sum(bool(col[p]) for col in columns) < min_cameras:
            total += float(weight[p])
    return total


def one_failure(seen, valid, min_cameras, weight=None) -> tuple[float, list[float]]:
    """(below N with every camera, [below N with camera j removed for each j]) for
    ``seen`` (K, ...) per camera and ``valid`` (...)."""
    seen = np.asarray(seen, dtype=bool)
    k = seen.shape[0]
    flat = [seen[j].ravel() & np.asarray(valid, dtype=bool).ravel() for j in range(k)]
    v = np.asarray(valid, dtype=bool).ravel()
    w = np.ones(len(v)) if weight is None else np.broadcast_to(np.asarray(weight, dtype=float), seen.shape[1:]).ravel()
    w = np.where(v, w, 0.0)
    none = below(flat, w, min_cameras)
    return none, [below(flat[:j] + flat[j + 1 :], w, min_cameras) for j in range(k)]


def worst_of(seen, kept_seen, weight, chosen, min_cameras) -> float:
    """The worst single failure of the layout: chosen candidates plus every kept camera."""
    cols = [seen[:, j] for j in chosen] + [kept_seen[:, f] for f in range(kept_seen.shape[1])]
    return max(below(cols[:j] + cols[j + 1 :], weight, min_cameras) for j in range(len(cols)))


def brute_force(
    sight, seen, weight, k_new, min_sep, *, kept_sight=None, kept_seen=None, measure="azimuth", min_cameras=2, margin=0.0, linear=None
):
    """(least worst single failure, least coverage value among those, the sets reaching
    both) over every set of ``k_new`` candidates pairwise ``min_sep`` apart and that far
    from the kept cameras; (inf, inf, []) if none fits."""
    sight = np.asarray(sight, dtype=float)
    seen = np.asarray(seen, dtype=bool)
    n = len(sight)
    kept_sight = np.zeros((0, 3)) if kept_sight is None else np.asarray(kept_sight, dtype=float)
    kept_seen = np.zeros((len(weight), 0), dtype=bool) if kept_seen is None else np.asarray(kept_seen, dtype=bool)
    kept_count = kept_seen.sum(axis=1)
    d = separations(sight, sight, measure)
    dk = separations(sight, kept_sight, measure) if len(kept_sight) else np.zeros((n, 0))
    best, sets = (np.inf, np.inf), []
    for combo in itertools.combinations(range(n), k_new):
        if any(d[a, b] < min_sep - TOL for a, b in itertools.combinations(combo, 2)):
            continue
        if any((dk[a] < min_sep - TOL).any() for a in combo):
            continue
        key = (
            worst_of(seen, kept_seen, weight, combo, min_cameras),
            coverage_value(seen, weight, kept_count, combo, min_cameras, margin, linear),
        )
        if key[0] < best[0] - 1e-9 or (abs(key[0] - best[0]) <= 1e-9 and key[1] < best[1] - 1e-9):
            best, sets = key, [combo]
        elif abs(key[0] - best[0]) <= 1e-9 and abs(key[1] - best[1]) <= 1e-9:
            sets.append(combo)
    return best[0], best[1], sets
