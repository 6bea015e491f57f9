"""Twins of the optimiser: the placement MILP (:func:`camplace.optimise.place`) by
enumerating every set of new cameras, with separations computed here from the
candidates' positions; a candidate's cost (:func:`patch_cost`) from the cells around it.

The separations follow the definitions in :mod:`camplace.optimise.separation`, with
formulas of their own (none of its functions, nor the candidates' ``azimuth``):

- the 3-D separation of two cameras is the angle at the target between their lines of
  sight, ``2 atan2(|s1 - s2|, |s1 + s2|)`` for unit sight vectors (accurate at every
  angle, as ``acos`` of the dot product is not near 0 and 180 degrees);
- the azimuth separation is that same angle between the sight vectors projected on the
  horizontal plane (the up component dropped): the difference of azimuths, without
  computing an azimuth;
- the line angle (which way the sight points does not matter) of either is
  ``min(a, 180 - a)``.

Pairs exactly at the minimum are allowed: a pair conflicts when it is below the minimum
by more than :data:`TOL`, the tolerance the optimiser documents.
"""

from __future__ import annotations

import itertools

import numpy as np

#: Degrees: separations within this of the minimum count as equal to it (allowed).
TOL = 1e-7

_AXIS = {"x": 0, "y": 1, "z": 2}


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle [degrees] between unit vectors a (..., 3) and b (..., 3)."""
    return np.degrees(2.0 * np.arctan2(np.linalg.norm(a - b, axis=-1), np.linalg.norm(a + b, axis=-1)))


def _horizontal(sight: np.ndarray, up: str) -> np.ndarray:
    h = np.array(sight, dtype=float)
    h[..., _AXIS[up]] = 0.0
    norm = np.linalg.norm(h, axis=-1)
    # a camera straight above the target has no azimuth; the instances here have none
    assert np.all(norm > 1e-9), "a sight line is vertical: its azimuth is undefined"
    return h / norm[..., None]


def separations(s1: np.ndarray, s2: np.ndarray, measure: str, up: str = "z", line: bool = False) -> np.ndarray:
    """(n, m) separations [degrees] between sight vectors s1 (n, 3) and s2 (m, 3) from the
    target, by ``measure`` ('azimuth' or '3d'); ``line``: the line angle, in [0, 90]."""
    if measure == "azimuth":
        s1, s2 = _horizontal(s1, up), _horizontal(s2, up)
    elif measure != "3d":
        raise ValueError(measure)
    a = _angle_deg(_unit(s1)[:, None, :], _unit(s2)[None, :, :])
    return np.minimum(a, 180.0 - a) if line else a


def candidate_sights(cands) -> np.ndarray:
    """(n, 3) unit vectors from the target to each candidate, from their positions."""
    return _unit(np.asarray(cands.position, dtype=float) - np.asarray(cands.target, dtype=float))


def brute_force(cands, k_total, fixed, measure, min_sep):
    """Every feasible set of new cameras, by enumeration: (sets, costs, spread metric).

    ``sets`` are the sorted index tuples of ``k_total - len(fixed)`` candidates whose
    pairs, and whose separations from every kept camera, are all at least ``min_sep``
    [degrees] (none if the kept cameras themselves are closer); ``costs`` their summed
    costs; ``spread`` the smallest separation (the line angle for two cameras) over the
    pairs that involve a new camera, NaN when there is none.
    """
    up = cands.up
    m = len(fixed)
    k = k_total - m
    sight = candidate_sights(cands)
    kept = np.asarray(fixed.sight, dtype=float).reshape(m, 3)
    if m >= 2:  # the kept cameras themselves must be far enough apart
        kk = separations(kept, kept, measure, up)
        if np.any(kk[np.triu_indices(m, 1)] < min_sep - TOL):
            return [], np.zeros(0), np.zeros(0)
    d = separations(sight, sight, measure, up)
    allowed = np.arange(len(sight))
    if m:
        allowed = allowed[np.all(separations(sight, kept, measure, up) >= min_sep - TOL, axis=1)]
    line = k_total == 2
    dl = separations(sight, sight, measure, up, line)
    fl = separations(sight, kept, measure, up, line) if m else None
    cost = np.asarray(cands.cost, dtype=float)
    sets, costs, spread = [], [], []
    for combo in itertools.combinations(allowed.tolist(), k):
        ok = all(d[a, b] >= min_sep - TOL for a, b in itertools.combinations(combo, 2))
        if not ok:
            continue
        vals = [dl[a, b] for a, b in itertools.combinations(combo, 2)]
        if m:
            vals += list(fl[list(combo)].ravel())
        sets.append(combo)
        costs.append(float(cost[list(combo)].sum()))
        spread.append(min(vals) if vals else np.nan)
    return sets, np.array(costs), np.array(spread)


def patch_cost(occlusion, centres, point, spacing, statistic):
    """A candidate's cost by brute force: the ``statistic`` of the occlusion (rows, cols)
    of the cells whose centres (rows, cols, 3) lie in the ``spacing`` [m] square around
    the candidate's mounting ``point`` (3,): 'mean', 'max' or 'mean+max' (mean plus a
    tenth of the max)."""
    d = np.abs(centres - point)
    inside = np.all(d < spacing / 2 + 1e-9, axis=-1)
    vals = occlusion[inside]
    return {"mean": vals.mean(), "max": vals.max(), "mean+max": vals.mean() + 0.1 * vals.max()}[statistic]


def view_events(positions, target, samples, weights, fov_deg):
    """Weighted samples outside the view of each camera, one by one: the angle between
    the ray to the sample and the ray to the target, by ``atan2(|a x b|, a . b)``,
    against half the field of view."""
    import math

    out = []
    for p in positions:
        total = 0.0
        axis = [target[k] - p[k] for k in range(3)]
        for q, w in zip(samples, weights):
            ray = [q[k] - p[k] for k in range(3)]
            cx = ray[1] * axis[2] - ray[2] * axis[1]
            cy = ray[2] * axis[0] - ray[0] * axis[2]
            cz = ray[0] * axis[1] - ray[1] * axis[0]
            dot = sum(ray[k] * axis[k] for k in range(3))
            if math.hypot(*ray) == 0.0:
                continue
            angle = math.degrees(math.atan2(math.sqrt(cx * cx + cy * cy + cz * cz), dot))
            if angle > fov_deg / 2.0:
                total += w
        out.append(total)
    return out


def view_events_rect(positions, target, samples, weights, fov_rect, max_range, up="z"):
    """Weighted samples outside the rectangular view (and the range) of each camera aimed
    at ``target`` with roll 0: the camera's axes by Gram-Schmidt (right = axis x up,
    normalised; down = axis x right), each sample's horizontal and vertical angles
    ``atan2(|x|, z)``, ``atan2(|y|, z)`` against half the field of view, its distance
    against ``max_range`` (None: no limit; ``fov_rect`` None: no rectangle)."""
    import math

    import numpy as np

    up_vec = np.zeros(3)
    up_vec["xyz".index(up)] = 1.0
    out = []
    for p in np.asarray(positions, dtype=float):
        axis = np.asarray(target, dtype=float) - p
        axis = axis / np.linalg.norm(axis)
        right = np.cross(axis, up_vec)
        right = right / np.linalg.norm(right)
        down = np.cross(axis, right)
        total = 0.0
        for q, w in zip(samples, weights):
            ray = np.asarray(q, dtype=float) - p
            lost = max_range is not None and math.sqrt(float(ray @ ray)) > max_range
            if fov_rect is not None and not lost:
                x, y, z = float(ray @ right), float(ray @ down), float(ray @ axis)
                lost = (
                    not z > 0
                    or math.degrees(math.atan2(abs(x), z)) > fov_rect[0] / 2
                    or math.degrees(math.atan2(abs(y), z)) > fov_rect[1] / 2
                )
            if lost:
                total += w
        out.append(total)
    return out


def twin_tier(height, tiers, on_ceiling=None) -> list:
    """Tier of each camera by the rule in docs/many-cameras.md, one camera at a time: a
    ceiling camera in the 'ceiling' tier (if listed), a wall camera in the first band
    ``[low, high)`` that holds its height (the highest band closed at its top), else None."""
    bands = [t for t in tiers if not isinstance(t, str)]
    top = max(b[1] for b in bands) if bands else None
    out = []
    for i, h in enumerate(np.asarray(height, dtype=float).reshape(-1)):
        if on_ceiling is not None and on_ceiling[i]:
            out.append(tiers.index("ceiling") if "ceiling" in tiers else None)
            continue
        got = None
        for j, t in enumerate(tiers):
            if isinstance(t, str):
                continue
            lo, hi = t
            if lo - 1e-9 <= h and (h < hi - 1e-9 or (hi == top and h <= hi + 1e-9)):
                got = j
                break
        out.append(got)
    return out


def brute_force_tiers(cands, k_total, fixed, fixed_height, tiers, min_sep, min_sight):
    """Every feasible set under the tier rule, by enumeration: (sets, costs).

    Two cameras of one tier must be ``min_sep`` apart in azimuth (the angle between the
    horizontal projections of their sight vectors); any two cameras ``min_sight`` apart
    in 3-D; candidates in no tier are not used; kept cameras count with their tiers.
    """
    up = cands.up
    m = len(fixed)
    k = k_total - m
    sight = np.vstack([candidate_sights(cands), np.asarray(fixed.sight, dtype=float).reshape(m, 3)])
    tier = twin_tier(np.concatenate([np.asarray(cands.height, dtype=float), np.asarray(fixed_height, dtype=float)]), tiers)
    az = separations(sight, sight, "azimuth", up)
    s3 = separations(sight, sight, "3d", up)
    n = len(cands.cost)

    def ok(a, b):
        if tier[a] is not None and tier[a] == tier[b] and az[a, b] < min_sep - TOL:
            return False
        return s3[a, b] >= min_sight - TOL

    kept = list(range(n, n + m))
    if not all(ok(a, b) for a, b in itertools.combinations(kept, 2)):
        return [], np.zeros(0)
    pool = [i for i in range(n) if tier[i] is not None and all(ok(i, j) for j in kept)]
    cost = np.asarray(cands.cost, dtype=float)
    sets, costs = [], []
    for combo in itertools.combinations(pool, k):
        if all(ok(a, b) for a, b in itertools.combinations(combo, 2)):
            sets.append(combo)
            costs.append(float(cost[list(combo)].sum()))
    return sets, np.array(costs)
