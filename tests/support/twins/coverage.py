"""Twin of the coverage placement (:func:`camplace.optimise.coverage.place_coverage`): every
set of new cameras enumerated, each scored straight from the marker-frames' seen sets.

No merged rows, no gains: for a set S of candidates, the cameras seeing marker-frame p
are the kept ones that see it plus ``sum(seen[p, S])``; the layout loses ``weight[p]``
when that is below N, and ``margin * weight[p]`` more when it is below N + 1, and pays
``linear[S].sum()``.  Separations come from :func:`support.twins.optimise.separations`
(formulas of its own).
"""

from __future__ import annotations

import itertools

import numpy as np

from support.twins.optimise import TOL, separations


def coverage_value(seen, weight, kept_count, chosen, min_cameras, margin=0.0, linear=None) -> float:
    """Tier 1 of one layout: weighted marker-frames below N (+ margin below N + 1) + linear."""
    seen = np.asarray(seen, dtype=bool)
    total = 0.0
    for p in range(seen.shape[0]):
        n = int(kept_count[p]) + sum(int(seen[p, j]) for j in chosen)
        if n < min_cameras:
            total += float(weight[p])
        if margin and n < min_cameras + 1:
            total += margin * float(weight[p])
    if linear is not None:
        total += float(sum(linear[j] for j in chosen))
    return total


def brute_force(
    sight, seen, weight, k_new, min_sep, *, kept_sight=None, kept_count=None, measure="azimuth", min_cameras=2, margin=0.0, linear=None
) -> tuple[float, list[tuple[int, ...]]]:
    """(optimal tier 1, every optimal set) over all sets of ``k_new`` candidates pairwise at
    least ``min_sep`` apart and that far from every kept camera; (inf, []) if none fits."""
    sight = np.asarray(sight, dtype=float)
    n = len(sight)
    kept_sight = np.zeros((0, 3)) if kept_sight is None else np.asarray(kept_sight, dtype=float)
    kept_count = np.zeros(len(weight), dtype=int) if kept_count is None else np.asarray(kept_count)
    d = separations(sight, sight, measure)
    dk = separations(sight, kept_sight, measure) if len(kept_sight) else np.zeros((n, 0))
    best, sets = np.inf, []
    for combo in itertools.combinations(range(n), k_new):
        if any(d[a, b] < min_sep - TOL for a, b in itertools.combinations(combo, 2)):
            continue
        if any((dk[a] < min_sep - TOL).any() for a in combo):
            continue
        v = coverage_value(seen, weight, kept_count, combo, min_cameras, margin, linear)
        if v < best - 1e-9:
            best, sets = v, [combo]
        elif abs(v - best) <= 1e-9:
            sets.append(combo)
    return best, sets


def seen_sums(seen, coef, rows) -> np.ndarray:
    """Twin of :func:`camplace.optimise._cover_kernel.seen_sums`: for every candidate j,
    ``sum over r in rows of coef[r]`` where row r is seen by j, one row at a time."""
    seen = np.asarray(seen, dtype=bool)
    out = np.zeros(seen.shape[1])
    for r in rows:
        for j in range(seen.shape[1]):
            if seen[r, j]:
                out[j] += float(coef[r])
    return out
