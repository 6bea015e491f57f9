"""Angular separation between cameras, seen from the target point.

Two measures (``separation=``):

``"azimuth"`` (default)
    The horizontal angle about the up axis between the two cameras' lines of sight to the
    target: the difference of their azimuths on the circle, in [0, 180] degrees.
    Elevation is ignored, so two cameras above one another are 0 degrees apart.
    *Adjacent* cameras are neighbours in azimuth order around the target (the cameras
    you meet walking round the room).  The optimiser requires **every pair** to be at
    least ``min_separation_deg`` apart; this is the same as requiring it of every
    adjacent pair, because the arc between two non-adjacent cameras contains a whole
    gap between adjacent ones (both ways round), so it is at least as wide as that gap.
    A camera straight above the target has no azimuth (it is given 0); prefer ``"3d"``
    when cameras may go on the ceiling.

``"3d"``
    The full angle between the two lines of sight, in [0, 180] degrees.  Directions on a
    sphere have no cyclic order, so a camera's *adjacent* camera is its angular nearest
    neighbour; every pair at least ``min_separation_deg`` apart is the same as every
    camera's nearest neighbour being at least that far.

Pairs exactly ``min_separation_deg`` apart are allowed: a pair conflicts only when its
separation is below ``min_separation_deg - ANGLE_TOL``.
"""

from __future__ import annotations

import numpy as np
from scipy import sparse

from camplace.config import schema

#: Degrees: separations within this of the minimum count as equal to it (allowed).
ANGLE_TOL = 1e-7

MEASURES = schema.choices("separation.measure")


def circular_difference(a: np.ndarray, b: np.ndarray, period: float = 360.0) -> np.ndarray:
    """Angle [degrees, 0..period/2] between azimuths ``a`` and ``b`` (broadcast) on a circle
    of ``period`` degrees (180: the angle between the two lines, whichever way they point)."""
    d = np.abs(np.asarray(a, dtype=float) - np.asarray(b, dtype=float)) % period
    return np.minimum(d, period - d)


def line_angle(angle_deg: np.ndarray) -> np.ndarray:
    """Angle [degrees, 0..90] between two lines of sight whatever their sense: 0 for
    cameras on the same line (side by side, or facing each other), 90 ideal."""
    a = np.asarray(angle_deg, dtype=float)
    return np.minimum(a, 180.0 - a)


def sight_angle(s1: np.ndarray, s2: np.ndarray) -> np.ndarray:
    """Angle [degrees, 0..180] between unit vectors ``s1`` (..., 3) and ``s2`` (..., 3).

    Uses atan2 of the cross and dot products, which stays accurate near 0 and 180.
    """
    s1 = np.asarray(s1, dtype=float)
    s2 = np.asarray(s2, dtype=float)
    cross = np.linalg.norm(np.cross(s1, s2), axis=-1)
    dot = np.sum(s1 * s2, axis=-1)
    return np.degrees(np.arctan2(cross, dot))


def pairwise(azimuth: np.ndarray, sight: np.ndarray, measure: str) -> np.ndarray:
    """(n, n) separations [degrees] between n cameras given by azimuth (n,) and unit sight
    vectors (n, 3) from the target."""
    if measure == "azimuth":
        a = np.asarray(azimuth, dtype=float)
        return circular_difference(a[:, None], a[None, :])
    s = np.asarray(sight, dtype=float)
    return sight_angle(s[:, None, :], s[None, :, :])


def between(az_a, sight_a, az_b, sight_b, measure: str) -> np.ndarray:
    """(n, m) separations [degrees] between two sets of cameras."""
    if measure == "azimuth":
        return circular_difference(np.asarray(az_a, dtype=float)[:, None], np.asarray(az_b, dtype=float)[None, :])
    return sight_angle(np.asarray(sight_a, dtype=float)[:, None, :], np.asarray(sight_b, dtype=float)[None, :, :])


def conflicts(separation: np.ndarray, min_separation_deg: float) -> np.ndarray:
    """Boolean mask: separations that are too small."""
    return np.asarray(separation) < min_separation_deg - ANGLE_TOL


def azimuth_windows(group_azimuth: np.ndarray, width_deg: float, period: float = 360.0) -> sparse.csr_matrix:
    """Clique cover of the azimuth conflict graph by angular windows.

    ``group_azimuth`` (G,) holds the distinct azimuths, sorted ascending in [0, 360).
    Returns a (m, G) 0/1 matrix W: the constraint ``W @ z <= 1`` (``z_g`` = cameras chosen
    at azimuth g) allows exactly the sets whose azimuths are pairwise at least
    ``width_deg`` apart.  With ``period=180`` the azimuths are line directions (taken
    modulo 180) and the same holds on that circle.

    Why it is exact.  Window ``W(a)`` holds the azimuths ``b`` with forward (counter-
    clockwise) gap ``(b - a) mod 360 < w``, where ``w = width_deg - ANGLE_TOL``.
    *Every window is a clique*: two members have forward gaps ``f1, f2`` in ``[0, w)``,
    and their circular distance is at most ``|f1 - f2| < w``.  *Every conflicting pair
    is in some window*: if ``a, b`` are closer than ``w`` on the circle, then either the
    forward gap from ``a`` to ``b`` is below ``w`` (both are in ``W(a)``) or the forward
    gap from ``b`` to ``a`` is (both are in ``W(b)``).  So "at most one per window" is
    equivalent to "no conflicting pair".  The windows start at every distinct azimuth
    and wrap round past 360 (the azimuths are doubled to ``[0, 720)`` to find their
    ends); a window's open end means azimuths exactly ``width_deg`` apart never share
    one.  Windows contained in the previous one (same end) are dropped: the rows left
    are the maximal cliques of this circular-arc graph, at most G of them.  A window of
    a single azimuth is kept (it is maximal when its azimuth is alone within the width,
    and still says "one camera per azimuth" when several candidates share it); a caller
    with one item per azimuth can drop those rows.
    """
    g = np.asarray(group_azimuth, dtype=float)
    n = len(g)
    w = float(width_deg) - ANGLE_TOL
    if n == 0 or w <= 0:
        return sparse.csr_matrix((0, n))
    doubled = np.concatenate([g, g + period])
    end = np.searchsorted(doubled, g + w, side="left")  # exclusive, in doubled indices
    end = np.minimum(end, np.arange(n) + n)
    length = end - np.arange(n)
    if np.any(length >= n):
        # One window holds every azimuth: they all conflict with one another.
        return sparse.csr_matrix(np.ones((1, n)))
    # W(s) is inside W(s-1) when they end at the same place (for s = 0, the previous
    # window is W(n-1), whose end is counted from the first lap).
    prev_end = np.concatenate([[end[-1] - n], end[:-1]])
    keep = end != prev_end
    starts = np.nonzero(keep)[0]
    rows, cols = [], []
    for r, s in enumerate(starts):
        members = np.arange(s, end[s]) % n
        rows.append(np.full(len(members), r))
        cols.append(members)
    if not starts.size:
        return sparse.csr_matrix((0, n))
    rows = np.concatenate(rows)
    cols = np.concatenate(cols)
    return sparse.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(len(starts), n))


def max_fit_azimuth(azimuth: np.ndarray, width_deg: float, fixed: np.ndarray = ()) -> int:
    """Largest number of cameras that can be chosen among the azimuths (any order, repeats
    allowed) pairwise at least ``width_deg`` apart and at least that far from every
    ``fixed`` azimuth.

    Exact: with fixed cameras, the free arcs between them are intervals and the greedy
    (take the first azimuth that fits, then the next that is far enough) is optimal on
    an interval.  Without fixed cameras, every start is tried: the greedy from a given
    first camera is optimal among the sets that contain it.
    """
    a = np.unique(np.asarray(azimuth, dtype=float) % 360.0)
    w = float(width_deg) - ANGLE_TOL
    fixed = np.asarray(fixed, dtype=float).reshape(-1) % 360.0
    if len(a) == 0:
        return 0
    if w <= 0:
        return np.iinfo(np.int64).max
    if len(fixed):
        ok = np.all(circular_difference(a[:, None], fixed[None, :]) >= w, axis=1)
        a = a[ok]
        if len(a) == 0:
            return 0
        f = np.sort(fixed)
        count = 0
        for i, lo in enumerate(f):
            hi = f[(i + 1) % len(f)] + (360.0 if i + 1 == len(f) else 0.0)
            seg = np.sort(np.where(a < lo, a + 360.0, a))
            seg = seg[(seg > lo) & (seg < hi)]
            count += _greedy_line(seg, w)
        return count
    # Greedy jumps: from azimuth j, the next camera is the first azimuth at least w on.
    n = len(a)
    doubled = np.concatenate([a, a + 360.0, [np.inf]])
    nxt = np.searchsorted(doubled, doubled + w, side="left")
    best = 0
    for i in range(n):
        last_allowed = a[i] + 360.0 - w  # the last camera must also clear the first one
        pos, c = i, 1
        while True:
            pos = nxt[pos]
            if pos >= 2 * n or doubled[pos] > last_allowed:
                break
            c += 1
        best = max(best, c)
    return best


def _greedy_line(points: np.ndarray, w: float) -> int:
    count = 0
    last = -np.inf
    for x in points:
        if x - last >= w:
            count += 1
            last = x
    return count


def fibonacci_sphere(n: int) -> np.ndarray:
    """(n, 3) nearly uniform unit vectors (the Fibonacci lattice)."""
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    phi = np.pi * (3.0 - np.sqrt(5.0)) * i
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def cap_cliques(sight: np.ndarray, centres: np.ndarray, width_deg: float, line: bool = False) -> sparse.csr_matrix:
    """(m, n) 0/1 rows: for each cap centre, the candidates whose sight vectors are within
    ``(width_deg - ANGLE_TOL) / 2`` of it.

    Two directions inside one cap are closer than ``width_deg - ANGLE_TOL`` (triangle
    inequality on the sphere), so each row is a clique of the 3-D conflict graph; and a
    conflicting pair lies in the cap centred on its midpoint.  Rows with fewer than two
    members, and repeated rows, are dropped.  With ``line=True`` a cap is the pair of
    antipodal caps about ``centre`` and ``-centre``: a clique for the angle between lines
    (:func:`line_angle`).
    """
    sight = np.asarray(sight, dtype=float).reshape(-1, 3)
    centres = np.asarray(centres, dtype=float).reshape(-1, 3)
    n = len(sight)
    r = 0.5 * (float(width_deg) - ANGLE_TOL)
    if n == 0 or len(centres) == 0 or r <= 0:
        return sparse.csr_matrix((0, n))
    # cos is monotone on [0, 180]; compare dot products, with the exact angle near the edge
    cos_r = np.cos(np.radians(r))
    rows = []
    for start in range(0, len(centres), 256):
        c = centres[start : start + 256]
        dot = c @ sight.T
        if line:
            dot = np.abs(dot)
        inside = dot > cos_r - 1e-9
        near = np.abs(dot - cos_r) <= 1e-9
        if near.any():
            ci, si = np.nonzero(near)
            ang = sight_angle(c[ci], sight[si])
            inside[ci, si] = (line_angle(ang) if line else ang) < r
        rows.append(sparse.csr_matrix(inside))
    m = sparse.vstack(rows).tocsr()
    m = m[np.asarray(m.sum(axis=1)).ravel() >= 2]
    if m.shape[0] > 1:
        m.sort_indices()
        keys = {}
        for i in range(m.shape[0]):
            key = m.indices[m.indptr[i] : m.indptr[i + 1]].tobytes()
            keys.setdefault(key, i)
        m = m[sorted(keys.values())]
    return sparse.csr_matrix(m, dtype=float)


def midpoint(s1: np.ndarray, s2: np.ndarray) -> np.ndarray:
    """Unit vector halfway between unit vectors ``s1`` and ``s2`` (not antipodal)."""
    m = np.asarray(s1, dtype=float) + np.asarray(s2, dtype=float)
    return m / np.linalg.norm(m)


# ----------------------------------------------------------------------------- height tiers
#
# The rule for many cameras (docs/many-cameras.md).  K cameras cannot all be
# ``min_deg`` apart in azimuth once K > 360 / min_deg; labs then mount them in rings at
# several heights (tiers) and on a ceiling truss.  With the lab's ``mounting.tiers`` and
# K * min_deg > 360, the constraint becomes:
#
# - two cameras in the same tier: at least ``min_deg`` apart in azimuth (the paper's rule,
#   within one ring: the adjacent cameras of a ring are its azimuth neighbours);
# - any two cameras: lines of sight at least ``min_sight_deg`` apart (the full 3-D angle
#   at the target), so no two cameras, in one tier or two, look along nearly one line.
#
# A tier is a height band [low, high) above the floor on the walls (the last band is
# closed at its top), or the ceiling (``"ceiling"``: every candidate on the ceiling,
# whatever its height).  Candidates in no tier are not used by the tier rule.

#: The word that makes the ceiling (a truss) a tier of its own in ``mounting.tiers``.
CEILING_TIER = "ceiling"

#: Tier index of a camera in no tier.
NO_TIER = -1


def tier_of(height: np.ndarray, on_ceiling: np.ndarray, tiers) -> np.ndarray:
    """(n,) tier index of each camera (:data:`NO_TIER` for none).

    ``height`` (n,) [m] above the floor, ``on_ceiling`` (n,) bool, ``tiers`` a sequence
    of ``(low, high)`` bands [m] or :data:`CEILING_TIER`.  A ceiling camera is in the
    ceiling tier if there is one, else in no tier; a wall camera is in the first band with
    ``low <= height < high`` (``<= high`` for the highest band).
    """
    height = np.asarray(height, dtype=float).reshape(-1)
    on_ceiling = np.asarray(on_ceiling, dtype=bool).reshape(-1)
    out = np.full(len(height), NO_TIER, dtype=np.int64)
    bands = [(i, t) for i, t in enumerate(tiers) if not isinstance(t, str)]
    top = max((t[1] for _, t in bands), default=-np.inf)
    for i, (lo, hi) in reversed(bands):  # the first band listed wins where two overlap
        inside = (height >= lo - 1e-9) & ((height < hi - 1e-9) | ((hi >= top) & (height <= hi + 1e-9)))
        out[inside & ~on_ceiling] = i
    out[on_ceiling] = NO_TIER
    for i, t in enumerate(tiers):
        if isinstance(t, str) and t == CEILING_TIER:
            out[on_ceiling] = i
    return out


def tiered_active(n_cameras: int, min_deg: float, tiers) -> bool:
    """True when the tier rule applies: the lab has tiers and more cameras are asked for
    than fit around the target at ``min_deg`` (K * min_deg > 360)."""
    return bool(tiers) and float(min_deg) > ANGLE_TOL and int(n_cameras) * float(min_deg) > 360.0 + 1e-9


def tier_separation(az_a, tier_a, az_b, tier_b) -> np.ndarray:
    """(n, m) azimuth separation [degrees] of pairs in the same tier; ``inf`` for pairs in
    different tiers, or with a camera in no tier (the within-tier rule does not apply)."""
    d = circular_difference(np.asarray(az_a, dtype=float)[:, None], np.asarray(az_b, dtype=float)[None, :])
    ta = np.asarray(tier_a)[:, None]
    tb = np.asarray(tier_b)[None, :]
    return np.where((ta == tb) & (ta != NO_TIER), d, np.inf)


def tier_conflicts(az_a, sight_a, tier_a, az_b, sight_b, tier_b, min_deg: float, min_sight_deg: float) -> np.ndarray:
    """(n, m) bool: pairs that break the tier rule (same tier closer than ``min_deg`` in
    azimuth, or any pair closer than ``min_sight_deg`` in 3-D)."""
    bad = conflicts(tier_separation(az_a, tier_a, az_b, tier_b), min_deg)
    if min_sight_deg > ANGLE_TOL:
        s = sight_angle(np.asarray(sight_a, dtype=float)[:, None, :], np.asarray(sight_b, dtype=float)[None, :, :])
        bad |= conflicts(s, min_sight_deg)
    return bad


def tier_windows(azimuth: np.ndarray, tier: np.ndarray, width_deg: float):
    """(groups (G, n), windows (m, G)) of the within-tier azimuth rule over n candidates:
    a group per (tier, distinct azimuth), and per tier the maximal angular windows of
    :func:`azimuth_windows` over its groups (exact, for the same reason), stacked.  Windows
    of a single candidate are dropped.  Candidates in no tier get no group row of use
    (their own group, in no window)."""
    azimuth = np.asarray(azimuth, dtype=float)
    tier = np.asarray(tier, dtype=np.int64)
    n = len(azimuth)
    keys = np.stack([tier, azimuth], axis=1)
    uniq, inverse = np.unique(keys, axis=0, return_inverse=True)
    inverse = inverse.ravel()
    groups = sparse.csr_matrix((np.ones(n), (inverse, np.arange(n))), shape=(len(uniq), n))
    size = np.bincount(inverse, minlength=len(uniq))
    blocks = []
    for t in np.unique(uniq[:, 0]):
        if t == NO_TIER:
            continue
        members = np.flatnonzero(uniq[:, 0] == t)  # sorted by azimuth within the tier
        w = azimuth_windows(uniq[members, 1], width_deg)
        if not w.shape[0]:
            continue
        w = sparse.csr_matrix(w)
        full = sparse.csr_matrix((w.data, members[w.indices], w.indptr), shape=(w.shape[0], len(uniq)))
        blocks.append(full)
    if not blocks:
        return groups, sparse.csr_matrix((0, len(uniq)))
    windows = sparse.vstack(blocks).tocsr()
    windows = windows[windows @ size >= 2]
    return groups, windows


def max_fit_tiers(azimuth, tier, width_deg: float, fixed_azimuth=(), fixed_tier=()) -> dict:
    """Most cameras per tier (dict tier -> count) pairwise at least ``width_deg`` apart in
    azimuth within their tier and clear of the kept cameras of that tier: exact for the
    within-tier rule (:func:`max_fit_azimuth` per tier); the sight rule can only lower it."""
    azimuth = np.asarray(azimuth, dtype=float)
    tier = np.asarray(tier, dtype=np.int64)
    fa = np.asarray(fixed_azimuth, dtype=float).reshape(-1)
    ft = np.asarray(fixed_tier, dtype=np.int64).reshape(-1)
    out = {}
    for t in np.unique(tier):
        if t == NO_TIER:
            continue
        out[int(t)] = int(max_fit_azimuth(azimuth[tier == t], width_deg, fa[ft == t]))
    return out


def widest_fit(fits, k: int, hi: float = 360.0, resolution: float = 0.01) -> float:
    """Largest width [degrees] (to ``resolution``, rounded down) at which ``fits(width)``
    (a count, non-increasing in the width) is at least ``k``; 0 if none."""
    if fits(resolution) < k:
        return 0.0
    lo, top = resolution, float(hi)
    if fits(top) >= k:
        return top
    while top - lo > resolution:
        mid = 0.5 * (lo + top)
        if fits(mid) >= k:
            lo = mid
        else:
            top = mid
    # round down to the resolution; bisection stops just short of a step it can reach
    got = round(float(np.floor(lo / resolution) * resolution), 9)
    while got + resolution <= hi + 1e-9 and fits(got + resolution) >= k:
        got = round(got + resolution, 9)
    return got


# ----------------------------------------------------------------------------- runs of windows
#
# A window row of ``W @ z <= 1`` holds a run of consecutive azimuth groups (two runs when
# it wraps round past 360 degrees).  With the running sums ``p_g = z_0 + ... + z_g`` a run
# from group a to group b is ``p_b - p_(a-1)``, so the whole row is two to four entries of
# +-1 over ``p``, whatever the window's width: on the ceiling of a big hall (thousands of
# distinct azimuths, each window a tenth of them) the windows held 1.4 M nonzeros, their
# running-sum form 37 thousand, and the solver's time per lazy round fell from 9.4 to
# 0.6 s.  The two forms are linear images of each other, so their relaxations are the same.

#: The running-sum form is used when the windows hold at least this many nonzeros and
#: four times the running form's: small models keep their plain rows (and their solves).
RUNS_MIN_NONZEROS = 20_000


def window_runs(windows: sparse.spmatrix) -> sparse.csr_matrix:
    """(m, G) matrix R with ``W @ z == R @ p`` for the running sums ``p = cumsum(z)``.

    Each maximal run of consecutive columns ``a..b`` of a row of ``windows`` (0/1) gives
    +1 at column b and -1 at column a - 1 (none when a = 0); a row of r runs has at most
    2 r entries.  Entries of other values than 1 in ``windows`` are not allowed.
    """
    w = sparse.csr_matrix(windows)
    w.sort_indices()
    m, g = w.shape
    if w.nnz == 0:
        return sparse.csr_matrix((m, g))
    if np.any(w.data != 1):
        raise ValueError("window_runs: the windows must be 0/1")
    cols = w.indices.astype(np.int64)
    row = np.repeat(np.arange(m), np.diff(w.indptr))
    first = np.ones(len(cols), dtype=bool)
    first[1:] = (row[1:] != row[:-1]) | (cols[1:] != cols[:-1] + 1)
    last = np.ones(len(cols), dtype=bool)
    last[:-1] = first[1:]
    end_r, end_c = row[last], cols[last]
    starts = first & (cols > 0)
    start_r, start_c = row[starts], cols[starts] - 1
    r = np.concatenate([end_r, start_r])
    c = np.concatenate([end_c, start_c])
    v = np.concatenate([np.ones(len(end_r)), -np.ones(len(start_r))])
    out = sparse.csr_matrix((v, (r, c)), shape=(m, g))
    out.eliminate_zeros()
    return out


def use_runs(windows: sparse.spmatrix | None, runs: sparse.spmatrix | None = None) -> bool:
    """Whether the running-sum form pays: the windows hold at least
    :data:`RUNS_MIN_NONZEROS` nonzeros and four times its own."""
    if windows is None or windows.nnz < RUNS_MIN_NONZEROS:
        return False
    runs = window_runs(windows) if runs is None else runs
    return 4 * (runs.nnz + 2 * windows.shape[1]) <= windows.nnz


def running_sums(n: int) -> sparse.csr_matrix:
    """(n, n) D with ``D @ p == z`` for ``p = cumsum(z)``: ``p_0`` and ``p_g - p_(g-1)``."""
    return sparse.csr_matrix(sparse.eye(n) - sparse.eye(n, k=-1))
